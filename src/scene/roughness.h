// The correspondence between a microfacet roughness and the Blinn-Phong shininess, written once
// for the glTF loader and exporter and the Blender exporter. Not for: shading (shading/phong.h).
#pragma once

#include <algorithm>
#include <cmath>

namespace phongref {

inline constexpr double kMaxMappedShininess = 10000;

// The Blinn-Phong exponent whose lobe matches a microfacet lobe of width alpha = roughness^2
// (glTF's roughness is perceptual; Cycles' Ashikhmin-Shirley uses the same alpha): n = 2 / alpha^2
// - 2 (Walter et al. 2007, "Microfacet Models for Refraction through Rough Surfaces", eq. 33, the
// Beckmann-Phong correspondence), at most kMaxMappedShininess.
inline double shininess_from_roughness(double roughness) {
    const double r = std::clamp(roughness, 0.0, 1.0);
    const double alpha = r * r;
    if (alpha <= 0) return kMaxMappedShininess;
    return std::clamp(2 / (alpha * alpha) - 2, 0.0, kMaxMappedShininess);
}

// Its inverse: roughness = (2 / (n + 2))^(1/4).
inline double roughness_from_shininess(double shininess) {
    const double alpha = std::sqrt(2 / (std::max(shininess, 0.0) + 2));
    return std::sqrt(alpha);
}

}  // namespace phongref
