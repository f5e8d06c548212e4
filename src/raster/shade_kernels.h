// The lighting model over structure-of-arrays batches of surface points (a tile's fragments,
// a mesh's vertices for Gouraud, its faces for flat shading). One specialised loop per
// (light kind, specular model, attenuation, diffuse) combination, chosen once per material and
// light, so a scene without specular, attenuation or spots never evaluates them per point.
// The formulas are shading/phong.h's: its constants (kd Ld, ks Ls, the cone's chord bound) are formed once
// per material and light, its per-point formulas are inlined into the loops; only the powers
// differ (shading/fast_pow.h here, std::pow in double). tests/conformance_test.cpp holds the two
// to each other term by term.
#pragma once
#include <cmath>
#include <cstdint>
#include <vector>

#include "render_api/mistakes.h"
#include "scene/scene.h"
#include "shading/fast_pow.h"
#include "shading/simd.h"

namespace phongref {

// Points to shade: position, unit normal (already facing the viewer if two-sided), unit view vector.
struct PointBatch {
    const float *px, *py, *pz, *nx, *ny, *nz, *vx, *vy, *vz;
};
// Where a light's terms go; each pointer to n floats, added to (+=). lambert may be null.
// ar, ag, ab: the part of the ambient term that varies per point, which only the
// attenuated_ambient mistake has (KernelLight::attenuated_ambient); null otherwise.
struct TermOutput {
    float *dr, *dg, *db, *sr, *sg, *sb;
    float* lambert;
    float *ar = nullptr, *ag = nullptr, *ab = nullptr;
};

enum class KernelLightKind : uint8_t { point, directional, spot };
enum class KernelSpecular : uint8_t { none, phong, blinn_phong };

// A light as the kernels see it, with the material's colours folded in (phong.h's kd_Ld, ks_Ls).
struct KernelLight {
    KernelLightKind kind = KernelLightKind::point;
    KernelSpecular specular = KernelSpecular::none;
    bool attenuated = false;
    bool diffuse = false;
    float position[3] = {0, 0, 0};
    float l[3] = {0, 1, 0};          // directional: unit direction to the light
    float spot_axis[3] = {0, -1, 0};  // s
    float spot_exponent = 0;
    float spot_chord2_max = 4;  // phong.h spot_chord2_max: the cone as a bound on |l + s|^2
    float att_a = 1, att_b = 0, att_c = 0;
    float kd_Ld[3] = {0, 0, 0}, ks_Ls[3] = {0, 0, 0};
    float shininess = 1;
    int shininess_int = -1, spot_power_int = -1;  // >= 0: the exponent is this whole number
    // Mistakes evaluated per point (docs/mistakes.md), each set only where this light and
    // material can show it; with none set shade_batch takes the loops that do not test them.
    bool unclamped_n_dot_l = false, highlight_behind = false, reversed_light = false;
    bool unnormalised_half_vector = false;  // specular == blinn_phong only
    bool attenuated_ambient = false;        // adds ka La_i att_i spot_i to TermOutput's ar, ag, ab
    bool reflect_wrong_sign = false;        // specular == phong only: the cosine -(r.v)
    bool half_vector_minus_view = false;    // specular == blinn_phong only: h from l - v
    bool specular_unclamped = false;        // a specular term: S = NaN where its cosine is < 0
    // unnormalised_half_vector with a shininess whose power can pass float's range (2^128) and a
    // black channel of ks_Ls: the student's ks * Ls * inf is NaN in that channel.
    bool overflow_nan = false;
    // Mistakes::skip_outside_cone for a spot light with may_be_undefined(): its NaN only inside the cone.
    bool skip_outside_cone = false;
    // Lit per vertex (Gouraud, flat; make_context sets it): the unnormalised half vector's power
    // stops at 2^64 rather than being +inf where float's pow overflows (shade_kernels.cpp).
    bool cap_overflow = false;
    float ka_La[3] = {0, 0, 0};
    bool mistaken() const {
        return unclamped_n_dot_l || highlight_behind || reversed_light || unnormalised_half_vector || attenuated_ambient ||
               reflect_wrong_sign || half_vector_minus_view || specular_unclamped;
    }
    // Some of this light's terms can be NaN at a point, which the frame then writes as 0 (render.cpp,
    // blacken_undefined).
    bool may_be_undefined() const { return specular_unclamped || overflow_nan; }
    bool contributes() const { return diffuse || specular != KernelSpecular::none || attenuated_ambient; }
};

// unnormalised_half_vector: GLSL's float pow(x, alpha) = exp2(alpha log2(x)) passes FLT_MAX, and is
// inf, from alpha log2(x) >= 128. n.(l + v) <= |l + v| <= 2, so only a shininess of at least 128
// can get there.
inline constexpr float kFloatPowerOverflowLog2 = 128.0f;
inline bool unnormalised_half_power_can_overflow(double shininess) { return shininess >= kFloatPowerOverflowLog2; }

// Folds a light and a material into a KernelLight, deciding which terms exist at all. With
// mistakes, the light and material as the student used them: swapped model, scaled shininess,
// no attenuation, Ld and Ls swapped, ks ignored, the spot's exponent ignored or its cutoff
// compared as an angle, and the per-point flags above. light_in_view_space,
// eye_space_world_lights and ambient_per_light are the caller's (they need the camera or the
// scene): it passes the light already changed.
KernelLight make_kernel_light(const Light& light, const Material& material, const Mistakes& mistakes = {});

// Adds light's diffuse and specular terms for points [0, n) of the batch into out.
void shade_batch(const KernelLight& light, const PointBatch& points, int n, const TermOutput& out);

}  // namespace phongref
