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

}  // namespace phongref
