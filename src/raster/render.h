// The rasteriser's entry points: the scanline rasteriser of the model of docs/shading.md, and
// whether a mistake can change a scene's image. Its options and results are render_api's
// (render_types.h), which the analytic reference (analytic/raycast.h) shares.
// Not for: file I/O, exporters or comparison.
#pragma once
#include <memory>
#include <vector>

#include "base/error.h"
#include "render_api/render_types.h"
#include "scene/scene.h"

namespace phongref {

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

// Whether mistake m can change the colour image render(scene, options + m) by more than float
// rounding: a cheap structural test of the scene (lights, materials, shapes, camera) and of
// options.shading and options.mistakes.shininess_factor, not a render. false: the image is
// bit-identical to the correct one (for unnormalised_normal on quads and boxes only, equal up to
// rounding), so a grader may skip that variant; true: it may differ. docs/mistakes.md says, per
// mistake, what a scene needs to show it.
bool mistake_changes_scene(const Scene& scene, Mistake m, const RenderOptions& options = {});

// The ways of writing `mistakes` that draw different images of this scene: the mistakes as
// given and, where a spot light's terms can be NaN for a used material, the same with
// Mistakes::skip_outside_cone set (the two forms of the light loop, docs/mistakes.md). One entry
// for every other scene, so that a grader renders a second form only where it can differ.
std::vector<Mistakes> mistake_forms(const Scene& scene, const Mistakes& mistakes);

}  // namespace phongref
