// The types both renderers of the system of record take and return (the rasteriser,
// raster/render.h, and the analytic reference, analytic/raycast.h), and that every caller
// reads: options, output passes, statistics. Owned by neither side, so the comparison and
// grading can name a render's result without including a renderer, and the two renderers share
// no header but this one and the model's.
// Not for: rendering (raster/, analytic/) or comparing images (compare/).
#pragma once
#include <cstddef>
#include <optional>
#include <vector>

#include "image/image.h"
#include "render_api/mistakes.h"
#include "scene/scene.h"

namespace phongref {

struct RenderOptions {
    int aa = 1;       // N: N x N ordered-grid samples per pixel, box-filtered
    int threads = 0;  // 0: one per hardware thread
    std::optional<ShadingMode> shading;  // overrides the scene's shading mode
    bool passes = false;     // fill RenderResult::passes
    bool per_light = false;  // also the per-light diffuse, specular and lambert passes
    // Student mistakes to inject (render_api/mistakes.h, docs/mistakes.md); empty: the model as
    // specified, through the very same code as without the field.
    Mistakes mistakes;
};

// Output passes (AOVs), each width x height, linear float, after the same box filter as the
// colour (so colour == ambient + diffuse + specular up to rounding). Empty unless asked for.
// With mistakes the passes hold the mistaken terms, so that sum still holds, except for
// gamma_missing and gamma_twice, which change the colour image only.
struct RenderPasses {
    Image ambient;   // 3 ch: ke + ka (La_global + sum La_i)
    Image diffuse;   // 3 ch: sum_i att_i spot_i kd Ld_i max(n.l_i, 0)
    Image specular;  // 3 ch: sum_i att_i spot_i ks Ls_i S_i
    std::vector<Image> diffuse_light, specular_light;  // per light, 3 ch (per_light only)
    std::vector<Image> lambert_light;  // per light, 1 ch: max(n.l_i, 0), unattenuated (per_light only)
    Image normal;    // 3 ch: world-space shading normal (after the two-sided flip), 0 where empty
    Image depth;     // 1 ch: eye-space distance along the view axis, +inf where empty
    Image coverage;  // 1 ch: fragments that passed the coverage test (before the depth test),
                     // averaged over the samples of a pixel; 0 where empty
};

struct RenderStats {
    size_t triangles_in = 0, triangles_drawn = 0;  // after culling and clipping
    double seconds = 0;                            // wall time of the render call
    // Wall time of each stage, for the benchmark: tessellation, vertex stage, set-up and
    // binning, and per tile coverage, fragments and the resolve of samples into pixels.
    double tessellate_seconds = 0, vertex_seconds = 0, setup_seconds = 0, tiles_seconds = 0;
};

struct RenderResult {
    Image color;  // 3 ch linear
    RenderPasses passes;
    RenderStats stats;
};

}  // namespace phongref
