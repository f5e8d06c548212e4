// Seeded random scenes for cross-validation: valid scene files (docs/scene-format.md) covering
// every light kind, attenuation case, material, shape and camera, identical on any machine.
// Not for: rendering, exporting or judging images; mutations of scenes are in mutate.h.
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
// docs/scene-format.md. Deterministic: the same (seed, index, options) and mesh files give
// byte-identical text on any machine and compiler (own PRNG and own exp2/log2/sin/cos on IEEE + - * / sqrt
// only, no std distributions, no libm transcendentals). Scene i does not depend on scenes < i.
std::string random_scene_json(uint64_t seed, uint64_t index, const RandomSceneOptions& options = {});

// The number form the generator writes: rounded to 6 significant digits, then the shortest
// text that reads back to that double ("0.1", "1.23457e-05", "90"); -0 is written "0".
std::string short_number(double x);

}  // namespace phongref
