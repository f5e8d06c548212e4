// The analytic reference's entry point: the exact spheres and planes ray-cast in double
// precision through the rasteriser's sample positions, the yardstick for tessellation error.
// Not for: the rasteriser (raster/render.h), whose options and result types it shares (render_api).
#pragma once
#include "base/error.h"
#include "render_api/render_types.h"
#include "scene/scene.h"

namespace phongref {

// Ray-cast the exact spheres and planes in double precision through the same sample
// positions. Fails (one line) for scenes with other shapes, shading modes other than phong,
// sphere transforms that are not similarities, or a non-empty options.mistakes.
Expected<RenderResult> render_analytic(const Scene& scene, const RenderOptions& options = {});

}  // namespace phongref
