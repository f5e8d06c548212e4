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
};

inline constexpr int kMistakeCount = 15;
inline constexpr std::array<Mistake, kMistakeCount> kAllMistakes = {
    Mistake::unnormalised_normal, Mistake::swapped_model,       Mistake::unnormalised_half_vector,
    Mistake::unclamped_n_dot_l,   Mistake::highlight_behind,    Mistake::reversed_light,
    Mistake::fixed_view_vector,   Mistake::light_in_view_space, Mistake::no_attenuation,
    Mistake::attenuated_ambient,  Mistake::flat_normals,        Mistake::gamma_missing,
    Mistake::gamma_twice,         Mistake::shininess_scaled,    Mistake::ld_ls_swapped,
};

// A set of mistakes, any subset; they compose (docs/mistakes.md, "Combinations").
struct Mistakes {
    uint32_t set = 0;              // bit int(m) for each mistake m
    double shininess_factor = 1;   // shininess_scaled only: finite, >= 0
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

}  // namespace phongref
