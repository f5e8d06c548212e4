// Seeded random scenes for cross-validation: valid scene files (docs/scene-format.md) covering
// every light kind, attenuation case, material, shape and camera, which the cross-validation
// can check. Not for: exporting or judging images; mutations of scenes are in mutate.h.
#pragma once
#include <cstdint>
#include <string>

namespace phongref {

struct RandomSceneOptions {
    // Folder holding the reference meshes (reference_scenes/meshes: octahedron.obj, suzanne.obj,
    // spot.obj), written into the scene joined with the file name: absolute if this is, else
    // relative, which the loader resolves against the scene file's folder. The generator reads
    // the files' vertices (once per process) to frame the meshes and set them on the ground.
    // "" = no OBJ meshes.
    std::string mesh_dir;
    // Image size range in pixels, each side drawn independently. Small on purpose: the
    // cross-validation renders each scene many times.
    int min_side = 128, max_side = 224;
};

// The scene number `index` of the stream `seed`, as JSON text in the format of
// docs/scene-format.md, and one the cross-validation can check: the first of the draws
// 0, 1, 2, ... (random_scene_draw) that meets the checkability rule (src/masks/checkable.h:
// every object shows kMinCheckablePixels compared pixels, every light lights as many; the
// numbers and why are in docs/crossval-report.md). Scene i does not depend on scenes < i.
// Deterministic on a given build. Across machines and compilers each draw's text is identical,
// but the rule is judged on phongref's float render: a draw within a pixel of the rule's limit
// could be accepted on one build and redrawn on another.
std::string random_scene_json(uint64_t seed, uint64_t index, const RandomSceneOptions& options = {});

// Draw number `draw` of scene (seed, index), unchecked. Byte-identical on any machine and
// compiler (own PRNG and own exp2/log2/sin/cos on IEEE + - * / sqrt only, no std
// distributions, no libm transcendentals). Draw 0 is the scene the generator made before it
// checked its scenes.
std::string random_scene_draw(uint64_t seed, uint64_t index, uint64_t draw, const RandomSceneOptions& options = {});

// random_scene_json gives up redrawing after this many draws and returns the last one (the
// tests measure how many draws 1000 scenes need: at most a few).
inline constexpr uint64_t kMaxRandomSceneDraws = 64;

// The number form the generator writes: rounded to 6 significant digits, then the shortest
// text that reads back to that double ("0.1", "1.23457e-05", "90"); -0 is written "0".
std::string short_number(double x);

}  // namespace phongref
