// The system of record's entry points: the scanline rasteriser and the analytic ray-cast
// reference, both evaluating the model of docs/shading.md at the same pixel centres.
// Not for: file I/O, exporters or comparison.
#pragma once
#include <memory>
#include <optional>
#include <vector>

#include "image/image.h"
#include "raster/mistakes.h"
#include "scene/error.h"
#include "scene/scene.h"

namespace phongref {

struct RenderOptions {
    int aa = 1;       // N: N x N ordered-grid samples per pixel, box-filtered
    int threads = 0;  // 0: one per hardware thread
    std::optional<ShadingMode> shading;  // overrides the scene's shading mode
    bool passes = false;     // fill RenderResult::passes
    bool per_light = false;  // also the per-light diffuse, specular and lambert passes
    // Student mistakes to inject (raster/mistakes.h, docs/mistakes.md); empty: the model as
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

// The rasteriser's per-frame buffers (vertex stream, set-up chunks, each worker's tile
// scratch), owned by the caller so that the caller decides how long that memory lives. A
// renderer drawing frame after frame passes one context to every render() call and its buffers
// are reused: first touching fresh pages costs ~20 us each on the VMs phongref is measured on
// (bench/README.md), ~10 ms for a 1M-triangle frame. The buffers are freed when the context is
// destroyed. One context serves one render() call at a time; it may move between threads.
// Empty until its first frame. The images a frame returns are the caller's, never the context's.
struct FrameBuffers;
struct RenderContext {
    RenderContext();
    ~RenderContext();
    RenderContext(RenderContext&&) noexcept;
    RenderContext& operator=(RenderContext&&) noexcept;
    std::unique_ptr<FrameBuffers> buffers;  // null until the first frame
};
// The bytes of buffer capacity the context holds (0 for an empty one).
size_t held_bytes(const RenderContext& context);

// Rasterise the tessellated scene. Never fails for a validated scene. Without a context the
// call makes a temporary one, so its buffers are freed when it returns.
RenderResult render(const Scene& scene, const RenderOptions& options = {});
RenderResult render(const Scene& scene, const RenderOptions& options, RenderContext& context);
// The same with the scene's meshes already tessellated (tessellate(scene)), so repeated frames
// of one scene, as the benchmark draws them, do not tessellate again.
struct WorldMesh;
RenderResult render(const Scene& scene, const std::vector<WorldMesh>& meshes, const RenderOptions& options = {});
RenderResult render(const Scene& scene, const std::vector<WorldMesh>& meshes, const RenderOptions& options, RenderContext& context);
// Ray-cast the exact spheres and planes in double precision through the same sample
// positions. Fails (one line) for scenes with other shapes, shading modes other than phong,
// sphere transforms that are not similarities, or a non-empty options.mistakes.
Expected<RenderResult> render_analytic(const Scene& scene, const RenderOptions& options = {});

// Whether mistake m can change the colour image render(scene, options + m) by more than float
// rounding: a cheap structural test of the scene (lights, materials, shapes, camera) and of
// options.shading and options.mistakes.shininess_factor, not a render. false: the image is
// bit-identical to the correct one (for unnormalised_normal on quads and boxes only, equal up to
// rounding), so a grader may skip that variant; true: it may differ. docs/mistakes.md says, per
// mistake, what a scene needs to show it.
bool mistake_changes_scene(const Scene& scene, Mistake m, const RenderOptions& options = {});

}  // namespace phongref
