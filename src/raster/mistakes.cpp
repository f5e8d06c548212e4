// Names and descriptions of the student mistakes, and which of them a scene can show at all.
// How each is rendered lives where its formula is evaluated (shade_kernels.cpp, render.cpp);
// docs/mistakes.md has both sides.
#include "raster/mistakes.h"

#include <algorithm>
#include <cmath>
#include <variant>

#include "raster/render.h"
#include "scene/camera.h"

namespace phongref {

namespace {

struct MistakeInfo {
    Mistake mistake;
    std::string_view name, description;
};

constexpr MistakeInfo kInfo[] = {
    {Mistake::unnormalised_normal, "unnormalised-normal",
     "The interpolated normal is not renormalised per fragment, so it is shorter than 1 inside the faces of a curved mesh."},
    {Mistake::swapped_model, "swapped-model",
     "Phong's r.v is used where the material asks for Blinn-Phong's n.h, and the other way round."},
    {Mistake::unnormalised_half_vector, "unnormalised-half-vector",
     "Blinn-Phong with h = l + v left unnormalised, so the highlight is max(n.(l + v), 0)^alpha, brighter and wider."},
    {Mistake::unclamped_n_dot_l, "unclamped-n-dot-l",
     "The diffuse term uses n.l without max(n.l, 0), so it turns negative where the light is behind the surface."},
    {Mistake::highlight_behind, "highlight-behind",
     "The specular term is not gated by n.l > 0, so a highlight can appear where the light is behind the surface."},
    {Mistake::reversed_light, "reversed-light",
     "The light vector points from the light to the surface (l = -l), so the side facing away from the light is lit."},
    {Mistake::fixed_view_vector, "fixed-view-vector",
     "The view vector is the constant (0, 0, 1) of eye space instead of the direction from each point to the eye."},
    {Mistake::light_in_view_space, "light-in-view-space",
     "The lights are transformed to eye space by the view matrix while points and normals stay in world space."},
    {Mistake::no_attenuation, "no-attenuation",
     "The distance attenuation 1/(a + b d + c d^2) of point and spot lights is left out."},
    {Mistake::attenuated_ambient, "attenuated-ambient",
     "Each light's ambient colour is scaled by that light's attenuation and spot factor, as OpenGL's fixed pipeline does."},
    {Mistake::flat_normals, "flat-normals",
     "The face normal is used for every fragment where smooth vertex normals were asked for."},
    {Mistake::gamma_missing, "gamma-missing",
     "The linear colour is written to an sRGB image without encoding it, so the image looks too dark."},
    {Mistake::gamma_twice, "gamma-twice",
     "The colour is sRGB-encoded twice before it is written, so the image looks washed out."},
    {Mistake::shininess_scaled, "shininess-scaled",
     "The shininess exponent is off by a factor (as with a roughness or exponent convention mixed up), so highlights are too wide or too narrow."},
    {Mistake::ld_ls_swapped, "ld-ls-swapped",
     "The light's diffuse and specular colours are swapped: kd Ls as the diffuse term and ks Ld as the specular term."},
};
static_assert(std::size(kInfo) == kMistakeCount);

const MistakeInfo& info(Mistake m) { return kInfo[size_t(m)]; }

// The materials some object uses: a material no object uses cannot show anything.
std::vector<const Material*> used_materials(const Scene& scene) {
    std::vector<const Material*> out;
    for (const Object& o : scene.objects) {
        const Material* m = &scene.materials[size_t(o.material)];
        if (std::find(out.begin(), out.end(), m) == out.end()) out.push_back(m);
    }
    return out;
}

bool attenuated(const Light& light) {
    return std::visit(
        [](const auto& k) {
            if constexpr (std::is_same_v<std::decay_t<decltype(k)>, DirectionalLight>) return false;
            else return !k.attenuation.is_none();
        },
        light.kind);
}

}  // namespace

std::string_view mistake_name(Mistake m) { return info(m).name; }
std::string_view mistake_description(Mistake m) { return info(m).description; }

std::optional<Mistake> parse_mistake(std::string_view name) {
    for (const MistakeInfo& i : kInfo)
        if (i.name == name) return i.mistake;
    return std::nullopt;
}

// Each condition is the one under which the renderer takes a different path or different
// constants at all (make_kernel_light sets a kernel flag only where its term exists, and so on),
// so false means the same arithmetic: a bit-identical image.
bool mistake_changes_scene(const Scene& scene, Mistake mistake, const RenderOptions& options) {
    const ShadingMode mode = options.shading.value_or(scene.shading);
    const std::vector<const Material*> materials = used_materials(scene);
    // Whether some used material lit by some light has a diffuse (specular) term, in the rows
    // the correct model uses or, for ld_ls_swapped, the swapped ones.
    auto any_pair = [&](auto&& pred) {
        for (const Material* m : materials)
            for (const Light& light : scene.lights)
                if (pred(*m, light)) return true;
        return false;
    };
    auto diffuse = [](const Material& m, const Light& l) { return !is_black(m.kd * l.colours.Ld); };
    auto specular = [](const Material& m, const Light& l) { return !is_black(m.ks * l.colours.Ls); };
    auto lit = [&](const Material& m, const Light& l) { return diffuse(m, l) || specular(m, l); };
    // With alpha = 0 every highlight is 1 wherever lit, whatever the cosine: r.v against n.h,
    // or a v, cannot show.
    auto shaped_specular = [&](const Material& m, const Light& l) { return specular(m, l) && m.shininess != 0; };
    auto curved_object = [&] {
        for (const Object& o : scene.objects)
            if ((std::holds_alternative<Sphere>(o.shape) || std::holds_alternative<TriangleMesh>(o.shape)) &&
                any_pair([&](const Material& m, const Light& l) { return &m == &scene.materials[size_t(o.material)] && lit(m, l); }))
                return true;
        return false;
    };
    switch (mistake) {
        case Mistake::unnormalised_normal:
            // Gouraud and flat light with unit vertex and face normals, and a quad's or box's
            // interpolated normal is unit already (up to rounding).
            return mode == ShadingMode::phong && curved_object();
        case Mistake::swapped_model: return any_pair(shaped_specular);
        case Mistake::unnormalised_half_vector:
            return any_pair([&](const Material& m, const Light& l) {
                return m.model == SpecularModel::blinn_phong && shaped_specular(m, l);
            });
        case Mistake::unclamped_n_dot_l: return any_pair(diffuse);
        case Mistake::highlight_behind: return any_pair(specular);
        case Mistake::reversed_light: return any_pair(lit);
        case Mistake::fixed_view_vector:
            return std::holds_alternative<PerspectiveCamera>(scene.camera.projection) && any_pair(shaped_specular);
        case Mistake::light_in_view_space: {
            // The lights move unless the view matrix is the identity (eye at the origin looking
            // down -Z with +Y up), which moves nothing.
            const Mat4 view = view_matrix(scene.camera);
            return view != Mat4{} && any_pair(lit);
        }
        case Mistake::no_attenuation:
            return any_pair([&](const Material& m, const Light& l) { return attenuated(l) && lit(m, l); });
        case Mistake::attenuated_ambient:
            return any_pair([&](const Material& m, const Light& l) {
                return !is_black(m.ka * l.colours.La) && (attenuated(l) || std::holds_alternative<SpotLight>(l.kind));
            });
        case Mistake::flat_normals: return mode != ShadingMode::flat && curved_object();
        case Mistake::gamma_missing:
        case Mistake::gamma_twice:
            // decode(c) = c and encode(c) = c only at 0 and 1; any drawn object may show it.
            return !scene.objects.empty();
        case Mistake::shininess_scaled: {
            const double f = options.mistakes.shininess_factor;
            if (f == 1 || !(f >= 0) || !std::isfinite(f)) return false;  // make_kernel_light ignores those
            return any_pair(shaped_specular);
        }
        case Mistake::ld_ls_swapped:
            return any_pair([](const Material& m, const Light& l) {
                return m.kd * l.colours.Ls != m.kd * l.colours.Ld || m.ks * l.colours.Ld != m.ks * l.colours.Ls;
            });
    }
    return true;
}

}  // namespace phongref
