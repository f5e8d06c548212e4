// Common student mistakes, as options of the rasteriser (RenderOptions::mistakes): a grading
// harness re-renders a scene with a mistake injected and compares the student's image with it.
// Each one is a change to the formulas of docs/shading.md inside the same kernels, not a
// second renderer; docs/mistakes.md gives, per mistake, the GLSL a student writes, the formula
// phongref evaluates and when a scene cannot show it.
// Not for: deciding which mistake an image shows (the grader's job).
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include "scene/scene.h"

namespace phongref {

enum class Mistake : uint8_t {
    unnormalised_normal,       // Phong shading: the interpolated normal is not renormalised per sample
    swapped_model,             // r.v where the material asks for n.h, and the reverse
    unnormalised_half_vector,  // Blinn-Phong with h = l + v: S = max(n.(l + v), 0)^alpha
    unclamped_n_dot_l,         // diffuse takes n.l itself, negative where the light is behind
    highlight_behind,          // the highlight is not gated by n.l > 0
    reversed_light,            // l points from the light to the surface (diffuse and specular)
    fixed_view_vector,         // v = the camera's backward axis everywhere, also in perspective
    light_in_view_space,       // lights moved to eye space by the view matrix, points left in world space
    no_attenuation,            // att_i = 1 for every light
    attenuated_ambient,        // La_i scaled by att_i spot_i at the point (OpenGL's rule)
    flat_normals,              // the face normal where smooth normals were asked
    gamma_missing,             // output: c -> srgb_decode(clamp(c, 0, 1))
    gamma_twice,               // output: c -> srgb_encode(clamp(c, 0, 1))
    shininess_scaled,          // alpha -> alpha * Mistakes::shininess_factor
    ld_ls_swapped,             // kd Ls as the diffuse row, ks Ld as the specular row
    reflect_wrong_sign,        // Phong with r = reflect(l, n) = -r: S = clamp(-(r.v), 0, 1)^alpha
    half_vector_minus_view,    // Blinn-Phong with h = normalize(l - v)
    per_vertex_lighting,       // Phong shading asked, lit per vertex (Gouraud) instead
    eye_space_world_lights,    // points and normals in eye space, the lights' world coordinates unchanged
    normals_model_matrix,      // normals through the model matrix instead of its inverse transpose
    ks_ignored,                // the specular row is Ls alone
    spot_exponent_ignored,     // spot_i = 1 inside the cone
    cutoff_as_angle,           // the cone test -l.s >= cutoff in radians instead of cos(cutoff)
    specular_unclamped,        // pow(r.v, alpha) without max(., 0): NaN, a black pixel, where r.v < 0
    view_from_origin,          // v = normalize(-p): from the world origin, not the eye
    emission_missing,          // ke left out
    ambient_per_light,         // ka La_global added once per light, the lights' La_i left out
};

inline constexpr int kMistakeCount = 27;
inline constexpr std::array<Mistake, kMistakeCount> kAllMistakes = {
    Mistake::unnormalised_normal, Mistake::swapped_model,       Mistake::unnormalised_half_vector,
    Mistake::unclamped_n_dot_l,   Mistake::highlight_behind,    Mistake::reversed_light,
    Mistake::fixed_view_vector,   Mistake::light_in_view_space, Mistake::no_attenuation,
    Mistake::attenuated_ambient,  Mistake::flat_normals,        Mistake::gamma_missing,
    Mistake::gamma_twice,         Mistake::shininess_scaled,    Mistake::ld_ls_swapped,
    Mistake::reflect_wrong_sign,  Mistake::half_vector_minus_view, Mistake::per_vertex_lighting,
    Mistake::eye_space_world_lights, Mistake::normals_model_matrix, Mistake::ks_ignored,
    Mistake::spot_exponent_ignored, Mistake::cutoff_as_angle,   Mistake::specular_unclamped,
    Mistake::view_from_origin,    Mistake::emission_missing,    Mistake::ambient_per_light,
};
// Mistakes::set holds one bit per mistake.
static_assert(kMistakeCount <= 32, "widen Mistakes::set");

// A set of mistakes, any subset; they compose (docs/mistakes.md, "Combinations").
struct Mistakes {
    uint32_t set = 0;              // bit int(m) for each mistake m
    double shininess_factor = 1;   // shininess_scaled only: finite, >= 0
    // How the student's loop leaves a spot light out beyond its cone, which shows only where that
    // light's terms are NaN (specular_unclamped, unnormalised_half_vector's overflow): false, the
    // OpenGL 1.x form `spot * (diffuse + specular)` with spot = 0 there, and 0 x NaN is NaN; true,
    // `if (outside) continue;`, the light skipped there (docs/mistakes.md, specular-unclamped).
    bool skip_outside_cone = false;
    static constexpr uint32_t bit(Mistake m) { return uint32_t(1) << unsigned(m); }
    constexpr bool has(Mistake m) const { return (set & bit(m)) != 0; }
    constexpr Mistakes& add(Mistake m) { set |= bit(m); return *this; }
    constexpr Mistakes& remove(Mistake m) { set &= ~bit(m); return *this; }
    constexpr bool empty() const { return set == 0; }
    friend constexpr bool operator==(const Mistakes&, const Mistakes&) = default;
};

// Kebab-case names, as the CLI's --mistake takes them: "swapped-model", "gamma-twice", ...
std::string_view mistake_name(Mistake m);
std::optional<Mistake> parse_mistake(std::string_view name);
// One sentence for reports: what the student did.
std::string_view mistake_description(Mistake m);

// Shared by the renderer and mistake_changes_scene, so that both decide the same way.
// ambient_per_light: the ambient colour the student's loop adds up, La_global once per light.
Rgbd ambient_per_light_La(const Scene& scene);
// shininess_scaled: whether the factor changes alpha at all. 1 does not, and one outside
// [0, inf) has no meaning (the CLI refuses it), so the renderer ignores it.
bool shininess_factor_applies(double factor);
// normals_model_matrix: whether M's linear part is a rotation times a uniform scale (M M^T = s I
// to 1e-9 of s), where a normal through M points as one through the inverse transpose does.
bool conformal_transform(const Mat4& m);

}  // namespace phongref
