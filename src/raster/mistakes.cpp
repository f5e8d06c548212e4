// Names and descriptions of the student mistakes, and which of them a scene can show at all.
// How each is rendered lives where its formula is evaluated (shade_kernels.cpp, render.cpp);
// docs/mistakes.md has both sides.
#include "render_api/mistakes.h"

#include <algorithm>
#include <cmath>
#include <variant>

#include "raster/render.h"
#include "raster/shade_kernels.h"
#include "scene/camera.h"
#include "shading/phong.h"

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
     "The colour is raised to 1/2.2 by hand and then encoded again by the sRGB image, so the image looks washed out."},
    {Mistake::shininess_scaled, "shininess-scaled",
     "The shininess exponent is off by a factor (as with a roughness or exponent convention mixed up), so highlights are too wide or too narrow."},
    {Mistake::ld_ls_swapped, "ld-ls-swapped",
     "The light's diffuse and specular colours are swapped: kd Ls as the diffuse term and ks Ld as the specular term."},
    {Mistake::reflect_wrong_sign, "reflect-wrong-sign",
     "The reflection vector is reflect(l, n) instead of reflect(-l, n), so it points into the surface and the Phong highlight is lost (or appears at grazing angles)."},
    {Mistake::half_vector_minus_view, "half-vector-minus-view",
     "The Blinn-Phong half vector is normalize(l - v) instead of normalize(l + v), so the highlight is lost or misplaced."},
    {Mistake::per_vertex_lighting, "per-vertex-lighting",
     "The lighting is evaluated per vertex and interpolated (Gouraud shading) where per-pixel Phong shading was asked for."},
    {Mistake::eye_space_world_lights, "eye-space-world-lights",
     "Points and normals are transformed to eye space by the view matrix while the lights' world coordinates are used unchanged."},
    {Mistake::normals_model_matrix, "normals-model-matrix",
     "The normals are transformed by the model matrix instead of its inverse transpose, which tilts them on non-uniformly scaled objects."},
    {Mistake::ks_ignored, "ks-ignored",
     "The specular term uses the light's Ls alone, without the material's ks."},
    {Mistake::spot_exponent_ignored, "spot-exponent-ignored",
     "The spot light's exponent is left out, so the cone is lit evenly up to a hard edge."},
    {Mistake::cutoff_as_angle, "cutoff-as-angle",
     "The spot cone compares the cosine dot(-l, s) with the cutoff angle in radians instead of with cos(cutoff)."},
    {Mistake::specular_unclamped, "specular-unclamped",
     "The specular power is pow(dot(r, v), alpha) without max(..., 0): where dot(r, v) < 0 on the lit side the result is NaN, written as black."},
    {Mistake::view_from_origin, "view-from-origin",
     "The view vector is computed from the world origin, normalize(-p), instead of from the eye position."},
    {Mistake::emission_missing, "emission-missing",
     "The material's emission ke is left out."},
    {Mistake::ambient_per_light, "ambient-per-light",
     "The global ambient ka La is added once per light inside the light loop, and the lights' own La are left out."},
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


}  // namespace

Rgbd ambient_per_light_La(const Scene& scene) {
    Rgbd La = {0, 0, 0};
    for (size_t i = 0; i < scene.lights.size(); ++i) La += scene.ambient;
    return La;
}

bool shininess_factor_applies(double factor) { return factor >= 0 && std::isfinite(factor) && factor != 1; }

bool conformal_transform(const Mat4& m) {
    double g[3][3];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            g[i][j] = 0;
            for (int k = 0; k < 3; ++k) g[i][j] += m(i, k) * m(j, k);
        }
    // A rotation built from sin and cos is orthogonal only up to rounding: 1e-9 of the scale
    // tilts a normal by ~1e-9 rad, far below what a float image shows, and is still "conformal".
    const double s = std::max({g[0][0], g[1][1], g[2][2]}), eps = 1e-9 * s;
    return std::abs(g[0][1]) <= eps && std::abs(g[0][2]) <= eps && std::abs(g[1][2]) <= eps &&
           std::abs(g[0][0] - g[1][1]) <= eps && std::abs(g[1][1] - g[2][2]) <= eps && std::abs(g[0][0] - g[2][2]) <= eps;
}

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
    auto diffuse = [](const Material& m, const Light& l) { return !is_black(kd_Ld(m, l)); };
    auto specular = [](const Material& m, const Light& l) { return !is_black(ks_Ls(m, l)); };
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
            // Also a black channel of ks Ls under a shininess whose power can pass float's
            // range: ks * Ls * inf is NaN there (shade_kernels.h).
            return any_pair([&](const Material& m, const Light& l) {
                const Rgbd row = ks_Ls(m, l);
                const bool black_channel = row.r == 0 || row.g == 0 || row.b == 0;
                return m.model == SpecularModel::blinn_phong &&
                       (shaped_specular(m, l) || (black_channel && unnormalised_half_power_can_overflow(m.shininess)));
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
            return any_pair([&](const Material& m, const Light& l) { return is_attenuated(l) && lit(m, l); });
        case Mistake::attenuated_ambient:
            // make_kernel_light's own decision: where ka La_i != 0 and att_i spot_i is not 1.
            return any_pair([](const Material& m, const Light& l) {
                return make_kernel_light(l, m, Mistakes{}.add(Mistake::attenuated_ambient)).attenuated_ambient;
            });
        case Mistake::flat_normals: return mode != ShadingMode::flat && curved_object();
        case Mistake::gamma_missing:
        case Mistake::gamma_twice:
            // decode(c) = c and encode(c) = c only at 0 and 1; any drawn object may show it.
            return !scene.objects.empty();
        case Mistake::shininess_scaled: {
            const double f = options.mistakes.shininess_factor;
            if (!shininess_factor_applies(f)) return false;  // make_kernel_light ignores it
            return any_pair(shaped_specular);
        }
        case Mistake::ld_ls_swapped:
            return any_pair([](const Material& m, const Light& l) {
                return m.kd * l.colours.Ls != m.kd * l.colours.Ld || m.ks * l.colours.Ld != m.ks * l.colours.Ls;
            });
        case Mistake::reflect_wrong_sign:
            return any_pair([&](const Material& m, const Light& l) {
                return m.model == SpecularModel::phong && shaped_specular(m, l);
            });
        case Mistake::half_vector_minus_view:
            return any_pair([&](const Material& m, const Light& l) {
                return m.model == SpecularModel::blinn_phong && shaped_specular(m, l);
            });
        case Mistake::per_vertex_lighting: return mode == ShadingMode::phong && any_pair(lit);
        case Mistake::eye_space_world_lights: return view_matrix(scene.camera) != Mat4{} && any_pair(lit);
        case Mistake::normals_model_matrix:
            // make_context leaves the normals of a conformal transform alone; flat shading lights
            // with face normals from the positions.
            if (mode == ShadingMode::flat) return false;
            for (const Object& o : scene.objects)
                if (!conformal_transform(o.transform) &&
                    any_pair([&](const Material& m, const Light& l) { return &m == &scene.materials[size_t(o.material)] && lit(m, l); }))
                    return true;
            return false;
        case Mistake::ks_ignored:
            return any_pair([](const Material& m, const Light& l) { return m.ks * l.colours.Ls != l.colours.Ls; });
        case Mistake::spot_exponent_ignored:
            return any_pair([&](const Material& m, const Light& l) {
                const auto* s = std::get_if<SpotLight>(&l.kind);
                return s && s->exponent != 0 && lit(m, l);
            });
        case Mistake::cutoff_as_angle:
            return any_pair([&](const Material& m, const Light& l) { return std::holds_alternative<SpotLight>(l.kind) && lit(m, l); });
        // The student's pow runs for every light, also with ks Ls = 0 (0 x NaN is NaN).
        case Mistake::specular_unclamped: return any_pair([](const Material&, const Light&) { return true; });
        case Mistake::view_from_origin: {
            // A perspective eye at the origin sees v = normalize(-p) already (make_context then
            // leaves v alone); an orthographic v is the constant -forward, not -p.
            const bool origin_eye = std::holds_alternative<PerspectiveCamera>(scene.camera.projection) &&
                                    scene.camera.eye == Vec3d{0, 0, 0};
            return !origin_eye && any_pair(shaped_specular);
        }
        case Mistake::emission_missing:
        case Mistake::ambient_per_light: {
            // The ambient term is one float colour per material (make_context): compare them.
            const Rgbd La = la_total(scene);
            const Rgbd La_per_light = ambient_per_light_La(scene);
            for (const Material* m : materials) {
                Material student = *m;
                Rgbd student_La = La;
                if (mistake == Mistake::emission_missing) student.ke = {0, 0, 0};
                else student_La = La_per_light;
                if (cast<float>(ambient_term(*m, La)) != cast<float>(ambient_term(student, student_La))) return true;
            }
            return false;
        }
    }
    return true;
}

std::vector<Mistakes> mistake_forms(const Scene& scene, const Mistakes& mistakes) {
    Mistakes skipping = mistakes;
    skipping.skip_outside_cone = true;
    // make_kernel_light's own decision, so that the second form exists exactly where the kernels
    // draw it differently (a light's kind and the mistakes' NaN do not depend on the camera).
    for (const Material* m : used_materials(scene))
        for (const Light& light : scene.lights)
            if (make_kernel_light(light, *m, skipping).skip_outside_cone) {
                Mistakes other = mistakes;
                other.skip_outside_cone = !mistakes.skip_outside_cone;
                return {mistakes, other};
            }
    return {mistakes};
}

}  // namespace phongref
