// Blender 3.4 / Cycles as a cross-validation adapter (adapter.h): exports each scene in exact
// mode (the model as shader nodes) and physical mode (BSDFs and mapped lights,
// exporters/blender/), renders every job of every scene in ONE Blender process
// (blender_runner.h) and decodes the coverage pass. What each mode is held to, and the
// thresholds with their measurements: docs/blender.md. Not for: the checks (core.h).
#pragma once
#include "crossval/adapter.h"

namespace phongref {

struct BlenderAdapterOptions {
    bool exact = true;     // the whole image in exact mode
    bool physical = true;  // Emission against the ambient term; per light, Lambert falloff and highlights
    int samples = 1;       // Cycles samples per pixel (pixel-centre sampling: more change nothing)
};

Adapter blender_adapter(const BlenderAdapterOptions& options = {});
Thresholds blender_thresholds();

// Above this Glossy roughness (Blinn-Phong exponent below 2/0.4^4 - 2 = 76) the peak of the
// Cycles lobe drifts from the Blinn-Phong peak (measured 0.25-0.84 px at 0.47-0.64, 1-1.8 px at
// 0.76-0.9), so a light's highlights are not measurable there in physical mode.
inline constexpr double kMaxHighlightRoughness = 0.4;

}  // namespace phongref
