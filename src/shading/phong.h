// The local illumination model of docs/shading.md, written once. Three layers:
//   1. constants of a scene, a material and a light (double, formed once per draw): the ambient
//      sum, kd Ld and ks Ls, the spot cone's bound. The rasteriser's kernels, the analytic reference and
//      both exporters take them from here.
//   2. per-point formulas generic over the scalar: double here and in the tests, 16 float lanes
//      (shading/simd.h's f32x16) in the rasteriser's kernels, which inline them into their
//      vectorised loops. They use only + - * /, comparisons and ?:, which GCC's vector types
//      take lane by lane, so both instantiate one expression.
//   3. the model at one surface point in double (sample_light, shade_light), built from 1 and 2,
//      with std::pow where the kernels use shading/fast_pow.h.
// Depends only on the scene model, so the exporters may include it (never the renderer).
// Not for: anything about pixels, triangles or files.
#pragma once
#include <algorithm>
#include <cmath>
#include <utility>
#include <variant>
#include <vector>

#include "scene/scene.h"

namespace phongref {

// ---- 1. Constants of a scene, material and light ----------------------------------------------

// The scene's angles are in degrees (docs/scene-format.md), the formulas' in radians.
inline double radians(double degrees) { return degrees * 3.14159265358979323846 / 180.0; }

// La = La_global + sum_i La_i: every light's ambient row joins the scene's ambient light
// unattenuated, whatever the light's position (lecture "Ambient Reflection": "the same at every
// point"; docs/shading.md "Ambient is not attenuated", where phongref departs from OpenGL).
// keep(i) leaves light i's La_i out where it is false (the rasteriser's attenuated_ambient
// mistake adds it per point instead); the sum is taken in light order either way.
template <class Keep>
Rgbd la_total(const Rgbd& La_global, const std::vector<Light>& lights, Keep keep) {
    Rgbd La = La_global;
    for (size_t i = 0; i < lights.size(); ++i)
        if (keep(i)) La += lights[i].colours.La;
    return La;
}
inline Rgbd la_total(const Scene& scene) {
    return la_total(scene.ambient, scene.lights, [](size_t) { return true; });
}

// The ambient and emission part, the same at every point of a material: ke + ka La
// (lecture "Ambient Reflection": I_a = ka La; glMaterial GL_EMISSION adds ke unlit).
inline Rgbd ambient_term(const Material& m, const Rgbd& La) { return m.ke + m.ka * La; }
inline Rgbd ambient_term(const Scene& scene, const Material& m) { return ambient_term(m, la_total(scene)); }

// Whether the ambient pass of the scene is non-black: some object's material has
// ke + ka La != 0 (materials no object uses do not count).
inline bool has_ambient_term(const Scene& scene) {
    const Rgbd La = la_total(scene);
    for (const Object& o : scene.objects)
        if (!is_black(ambient_term(scene.materials[size_t(o.material)], La))) return true;
    return false;
}

// The per-channel products of the Phong reflection model (docs/shading.md: I = sum R (x) L): the
// diffuse row kd (x) Ld_i and the specular row ks (x) Ls_i, constant per material and light.
inline Rgbd kd_Ld(const Material& m, const Light& light) { return m.kd * light.colours.Ld; }
inline Rgbd ks_Ls(const Material& m, const Light& light) { return m.ks * light.colours.Ls; }

// The attenuation of a point or spot light, null for a directional one (which has none).
inline const Attenuation* attenuation_of(const Light& light) {
    if (const auto* p = std::get_if<PointLight>(&light.kind)) return &p->attenuation;
    if (const auto* s = std::get_if<SpotLight>(&light.kind)) return &s->attenuation;
    return nullptr;
}
inline Attenuation* attenuation_of(Light& light) { return const_cast<Attenuation*>(attenuation_of(std::as_const(light))); }

// The position of a point or spot light, null for a directional one (which has none).
inline const Vec3d* position_of(const Light& light) {
    if (const auto* p = std::get_if<PointLight>(&light.kind)) return &p->position;
    if (const auto* s = std::get_if<SpotLight>(&light.kind)) return &s->position;
    return nullptr;
}

// Whether att_i varies over the scene: a point or spot light whose a + b d + c d^2 is not 1.
inline bool is_attenuated(const Light& light) {
    const Attenuation* k = attenuation_of(light);
    return k && !k->is_none();
}

// What a scene holds, term by term: only materials some object uses count, and per light only
// a non-black colour row (kd Ld, ks Ls). Which checks, passes and criteria apply follows from it.
struct SceneTerms {
    bool ambient = false;             // some used material has ke + ka La != 0
    std::vector<bool> diffuse;        // per light: kd Ld != 0 for some used material
    std::vector<bool> specular;       // per light: ks Ls != 0 for some used material
    bool any_diffuse() const { return std::find(diffuse.begin(), diffuse.end(), true) != diffuse.end(); }
    bool any_specular() const { return std::find(specular.begin(), specular.end(), true) != specular.end(); }
};
inline SceneTerms scene_terms(const Scene& s) {
    SceneTerms t;
    t.diffuse.assign(s.lights.size(), false);
    t.specular.assign(s.lights.size(), false);
    t.ambient = has_ambient_term(s);
    for (const Object& o : s.objects) {
        const Material& m = s.materials[size_t(o.material)];
        for (size_t i = 0; i < s.lights.size(); ++i) {
            t.diffuse[i] = t.diffuse[i] || !is_black(kd_Ld(m, s.lights[i]));
            t.specular[i] = t.specular[i] || !is_black(ks_Ls(m, s.lights[i]));
        }
    }
    return t;
}

// cos(cutoff), the spot cone's bound on -l.s (glLight GL_SPOT_CUTOFF, a half-angle in degrees).
inline double cos_cutoff(const SpotLight& s) { return std::cos(radians(s.cutoff)); }

// 4 sin^2(cutoff / 2), the same cone as a bound on the squared chord |l + s|^2 between -l and the
// axis s: for unit l and s, |l + s|^2 = 2 - 2 (-l.s), so -l.s >= cos(cutoff) exactly where
// |l + s|^2 <= 2 - 2 cos(cutoff) = 4 sin^2(cutoff / 2). The renderers test this form: near the
// axis -l.s is 1 - theta^2 / 2, which float cannot tell from 1 below theta ~ 3e-4 rad
// (cos(1e-3 degrees) = 1 - 1.5e-10 rounds to 1.0f, so every point that close to the axis passed),
// while |l + s|^2 ~ theta^2 keeps float's relative precision (docs/stability.md, spot_cutoff_1e-3).
inline double spot_chord2_max(const SpotLight& s) {
    const double half_sine = std::sin(radians(s.cutoff) / 2);
    return 4 * half_sine * half_sine;
}

// ---- 2. Per-point formulas, generic over the scalar --------------------------------------------

// The distance term's denominator a + b d + c d^2 (lecture "Diffuse Reflection"; glLight
// GL_CONSTANT/LINEAR/QUADRATIC_ATTENUATION). d2 = d^2 is passed in: the kernels have |p_light - p|^2
// before the square root, which is also the more accurate square.
template <class T, class K>
[[gnu::always_inline]] inline T attenuation_denominator(K a, K b, K c, T d, T d2) {
    return a + b * d + c * d2;
}

// att = 1 / (a + b d + c d^2), and 0 where d = 0: a light at the point has no direction (l = 0,
// so n.l = 0), and with a = 0 the 1/0 would turn that 0 into NaN (docs/shading.md, "Light at the
// surface point").
template <class T, class K>
[[gnu::always_inline]] inline T light_attenuation(K a, K b, K c, T d, T d2) {
    return d > 0 ? 1 / attenuation_denominator(a, b, c, d, d2) : T{};
}

// Both for a light's Attenuation at a distance d in double: what the exporters' fade fits, the
// cross-validation and grading evaluate along a distance, where no d^2 is at hand. c d^2 is
// formed as (c d) d, the order those callers have always used, so that their fits and figures
// stay bit for bit what they were.
inline double attenuation_denominator(const Attenuation& k, double d) {
    return attenuation_denominator(k.a, k.b, k.c * d, d, d);
}
inline double light_attenuation(const Attenuation& k, double d) { return light_attenuation(k.a, k.b, k.c * d, d, d); }

// The slope of ln(a + b d + c d^2) against ln d, (b d + 2 c d^2) / (a + b d + c d^2): how fast
// the distance term grows, i.e. how an image without attenuation departs from one with it.
inline double attenuation_log_slope(const Attenuation& k, double d) {
    return (k.b * d + 2 * k.c * d * d) / attenuation_denominator(k, d);
}

// The spot cone test -l.s >= cos(cutoff), boundary included (docs/shading.md, "The spot edge is
// hard"), on the squared chord: |l + s|^2 <= 4 sin^2(cutoff / 2) (spot_chord2_max). Equal in exact
// arithmetic, and not blind to narrow cones in float; the kernels, spot_factor, the crossval masks
// and the Blender export all test this form. A bool for double, a lane mask for vectors.
template <class T, class K>
[[gnu::always_inline]] inline auto inside_spot_chord(T chord2, K chord2_max) {
    return chord2 <= chord2_max;
}

// "Lit": n.l > 0, strictly. Where n.l <= 0 a light adds neither diffuse nor specular
// (docs/shading.md, "No highlight where the light is behind the surface").
template <class T>
[[gnu::always_inline]] inline auto is_lit(T n_dot_l) {
    return n_dot_l > 0;
}

// A cosine clamped to [0, 1] before it is raised to a power: rounding can push r.v, n.h or -l.s a
// few ulp above 1, which a large exponent would turn into a visible overshoot (docs/shading.md,
// "Cosine before the power").
template <class T>
[[gnu::always_inline]] inline T clamp_cosine(T c) {
    return c < 0 ? T{} : (c > 1 ? T{} + 1 : c);
}

// Phong's cosine r.v with r = 2(n.l)n - l, the mirror reflection of l about n (Phong 1975;
// lecture "How to compute the reflection vector?"), expanded to 2(n.l)(n.v) - l.v so that no
// vector r is formed.
template <class T>
[[gnu::always_inline]] inline T phong_cosine(T n_dot_l, T n_dot_v, T l_dot_v) {
    return 2 * n_dot_l * n_dot_v - l_dot_v;
}

// Blinn-Phong's cosine n.h with the halfway vector h = (l + v) / |l + v| (Blinn 1977; lecture
// "Shiny materials (specularity)"), from n.(l + v) and 1 / |l + v|: the caller takes the square
// root (std::sqrt or the vector one) and decides what l + v = 0 gives.
template <class T>
[[gnu::always_inline]] inline T blinn_phong_cosine(T n_dot_sum, T inv_sum_length) {
    return n_dot_sum * inv_sum_length;
}

// ---- 3. The model at one surface point, double ------------------------------------------------

template <class T>
struct SurfacePoint {
    Vec3T<T> p;  // world position
    Vec3T<T> n;  // unit shading normal, already flipped towards the viewer when two-sided
    Vec3T<T> v;  // unit direction to the eye
};

// OpenGL spot factor: max(-l.s, 0)^exponent inside the cone, 0 outside
// (glLight GL_SPOT_EXPONENT / GL_SPOT_CUTOFF). l points from the surface to the light.
template <class T>
T spot_factor(const SpotLight& s, Vec3T<T> l) {
    const T cos_angle = -dot(l, cast<T>(s.direction));
    const Vec3T<T> chord = l + cast<T>(s.direction);
    if (!inside_spot_chord(dot(chord, chord), T(spot_chord2_max(s)))) return T(0);
    return std::pow(clamp_cosine(cos_angle), T(s.exponent));  // pow(x, 0) = 1: exponent 0 gives 1
}

// Specular factor S for unit n, l, v with n.l > 0 (zero otherwise, the caller's job):
//   Phong (Phong 1975; lecture "Specular Reflection"): S = clamp(r.v, 0, 1)^alpha
//   Blinn-Phong (Blinn 1977; lecture "Halfway vector"): S = clamp(n.h, 0, 1)^alpha
template <class T>
T specular_factor(SpecularModel model, T shininess, Vec3T<T> n, Vec3T<T> l, Vec3T<T> v) {
    T c;
    if (model == SpecularModel::phong) {
        c = phong_cosine(dot(n, l), dot(n, v), dot(l, v));
    } else {
        const Vec3T<T> sum = l + v;
        const T sum2 = dot(sum, sum);
        if (!(sum2 > T(0))) return T(0);  // l = -v: no half vector, and n.l > 0 cannot hold with n.v >= 0
        c = blinn_phong_cosine(dot(n, sum), T(1) / std::sqrt(sum2));
    }
    return std::pow(clamp_cosine(c), shininess);
}

// Direction to the light, distance, and the light's scalar factor att * spot at point p.
template <class T>
struct LightSample {
    Vec3T<T> l;  // unit, surface to light
    T distance;  // +inf for directional lights
    T factor;    // att_i * spot_i
};

template <class T>
LightSample<T> sample_light(const Light& light, Vec3T<T> p) {
    return std::visit(
        [&](const auto& k) -> LightSample<T> {
            using K = std::decay_t<decltype(k)>;
            if constexpr (std::is_same_v<K, DirectionalLight>) {
                return {-cast<T>(k.direction), T(INFINITY), T(1)};
            } else {
                const Vec3T<T> to_light = cast<T>(k.position) - p;
                const T d2 = dot(to_light, to_light);
                const T d = std::sqrt(d2);
                const Vec3T<T> l = d > T(0) ? to_light / d : Vec3T<T>{};
                T factor = light_attenuation(T(k.attenuation.a), T(k.attenuation.b), T(k.attenuation.c), d, d2);
                if constexpr (std::is_same_v<K, SpotLight>) factor *= spot_factor(k, l);
                return {l, d, factor};
            }
        },
        light.kind);
}

// One light's share at a point: att_i spot_i (kd Ld max(n.l, 0) + ks Ls S).
template <class T>
struct LightTerms {
    T n_dot_l = 0;  // max(n.l, 0), unattenuated: what the falloff check fits a cosine law to
    RgbT<T> diffuse, specular;
};

template <class T>
LightTerms<T> shade_light(const Light& light, const Material& m, const SurfacePoint<T>& s) {
    LightTerms<T> t;
    const LightSample<T> ls = sample_light(light, s.p);
    const T n_dot_l = dot(s.n, ls.l);
    if (!is_lit(n_dot_l)) return t;
    t.n_dot_l = n_dot_l;
    t.diffuse = cast<T>(kd_Ld(m, light)) * (ls.factor * n_dot_l);
    const T S = specular_factor(m.model, T(m.shininess), s.n, ls.l, s.v);
    t.specular = cast<T>(ks_Ls(m, light)) * (ls.factor * S);
    return t;
}

}  // namespace phongref
