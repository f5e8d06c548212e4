// The rasteriser's entry points: the scanline rasteriser of the model of docs/shading.md, and
// whether a mistake can change a scene's image. Its options and results are render_api's
// (render_types.h), which the analytic reference (analytic/raycast.h) shares.
// Not for: file I/O, exporters or comparison.
#pragma once
#include <vector>

#include "base/error.h"
#include "render_api/render_types.h"
#include "scene/scene.h"

namespace phongref {

// Rasterise the tessellated scene. Never fails for a validated scene.
RenderResult render(const Scene& scene, const RenderOptions& options = {});
// The same with the scene's meshes already tessellated (tessellate(scene)), so repeated frames
// of one scene, as the benchmark draws them, do not tessellate again.
struct WorldMesh;
RenderResult render(const Scene& scene, const std::vector<WorldMesh>& meshes, const RenderOptions& options = {});

// Whether mistake m can change the colour image render(scene, options + m) by more than float
// rounding: a cheap structural test of the scene (lights, materials, shapes, camera) and of
// options.shading and options.mistakes.shininess_factor, not a render. false: the image is
// bit-identical to the correct one (for unnormalised_normal on quads and boxes only, equal up to
// rounding), so a grader may skip that variant; true: it may differ. docs/mistakes.md says, per
// mistake, what a scene needs to show it.
bool mistake_changes_scene(const Scene& scene, Mistake m, const RenderOptions& options = {});

}  // namespace phongref
