// The local illumination model of docs/shading.md as pure functions of one surface point,
// templated on the scalar so the analytic reference (double) and the tests share the exact
// formulas the rasteriser's vectorised kernels (raster/shade_kernels.h) implement.
// Not for: anything about pixels, triangles or files.
#pragma once
#include <cmath>

#include "scene/scene.h"

namespace phongref {

template <class T>
struct SurfacePoint {
    Vec3T<T> p;  // world position
    Vec3T<T> n;  // unit shading normal, already flipped towards the viewer when two-sided
    Vec3T<T> v;  // unit direction to the eye
};

// OpenGL fixed-function attenuation (glLight GL_*_ATTENUATION): att = 1 / (a + b d + c d^2).
template <class T>
T attenuation_factor(const Attenuation& k, T d) {
    return T(1) / (T(k.a) + T(k.b) * d + T(k.c) * d * d);
}

// OpenGL spot factor: (max(-l.s, 0))^exponent inside the cone, 0 outside
// (glLight GL_SPOT_EXPONENT / GL_SPOT_CUTOFF). l points from the surface to the light.
template <class T>
T spot_factor(const SpotLight& s, Vec3T<T> l) {
    const T cos_angle = -dot(l, cast<T>(s.direction));
    if (cos_angle < T(std::cos(s.cutoff * 3.14159265358979323846 / 180.0))) return T(0);
    return s.exponent == 0 ? T(1) : T(std::pow(std::max(cos_angle, T(0)), T(s.exponent)));
}

// Specular factor S for unit n, l, v with n.l > 0 (zero otherwise, the caller's job):
//   Phong (Phong 1975; lecture "Specular Reflection"): S = max(r.v, 0)^alpha, r = 2(n.l)n - l
//   Blinn-Phong (Blinn 1977; lecture "Halfway vector"): S = max(n.h, 0)^alpha, h = normalize(l + v)
// The cosine is clamped to 1 as well: rounding can push it a few ulp above 1, which a large
// alpha would turn into a visible overshoot.
template <class T>
T specular_factor(SpecularModel model, T shininess, Vec3T<T> n, Vec3T<T> l, Vec3T<T> v) {
    T c;
    if (model == SpecularModel::phong) {
        c = dot(reflect(l, n), v);
    } else {
        const Vec3T<T> sum = l + v;
        const T len = length(sum);
        if (!(len > T(0))) return T(0);  // l = -v: no half vector, and n.l > 0 cannot hold with n.v >= 0
        c = dot(n, sum / len);
    }
    c = std::min(std::max(c, T(0)), T(1));
    return std::pow(c, shininess);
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
                const T d = length(to_light);
                const Vec3T<T> l = d > T(0) ? to_light / d : Vec3T<T>{};
                T factor = d > T(0) ? attenuation_factor(k.attenuation, d) : T(0);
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
    if (!(n_dot_l > T(0))) return t;  // S_i = 0 and no diffuse where n.l <= 0
    t.n_dot_l = n_dot_l;
    t.diffuse = cast<T>(m.kd * light.colours.Ld) * (ls.factor * n_dot_l);
    const T S = specular_factor(m.model, T(m.shininess), s.n, ls.l, s.v);
    t.specular = cast<T>(m.ks * light.colours.Ls) * (ls.factor * S);
    return t;
}

// The ambient and emission part, the same at every point of a material:
// ke + ka (La_global + sum_i La_i). Ambient is not attenuated (the lecture: "the same at every point").
inline Rgbd ambient_term(const Scene& scene, const Material& m) {
    Rgbd La = scene.ambient;
    for (const Light& light : scene.lights) La += light.colours.La;
    return m.ke + m.ka * La;
}

}  // namespace phongref
