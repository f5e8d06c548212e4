// Reads a JSON scene file (format: docs/scene-format.md, schema: docs/scene.schema.json) into the
// validated Scene model. Not for: tessellation (tessellate.h) or anything that renders.
#pragma once
#include <string>

#include "base/error.h"
#include "scene/scene.h"

namespace phongref {

// Sphere tessellation limits the loader accepts: segments >= 3 and rings >= 2 are the smallest
// closed UV spheres; 4096 each bounds one sphere at 2 * 4096 * 4095 = 33.5M triangles (about
// 1.6 GB of world-space data), so a typo fails at load time instead of exhausting memory.
inline constexpr int kMinSphereSegments = 3;
inline constexpr int kMinSphereRings = 2;
inline constexpr int kMaxSphereSegments = 4096;
inline constexpr int kMaxSphereRings = 4096;

// Largest magnitude of any number in a scene, and of any point of an object in world space after
// its transform (docs/scene-format.md, "Limits"): the renderer works in float, and with
// coordinates below 1e12 squared distances (1e24) and their products with colours stay far from
// float's 3.4e38.
inline constexpr double kMaxSceneMagnitude = 1e12;

struct LoadOptions {
    // OBJ files may lie outside the scene file's folder (absolute paths, "..", symlinks out of it).
    bool allow_outside = false;
};

// Loads and validates a scene file; relative OBJ paths resolve against the file's folder, and
// an OBJ outside that folder is refused unless options.allow_outside.
// Errors are one line: "<file>: <JSON pointer>: <cause>", or "<file>:<line>:<column>: <cause>"
// for JSON syntax errors. Never returns a partly loaded scene.
Expected<Scene> load_scene_file(const std::string& path, const LoadOptions& options = {});
// The same from text in memory; file_label names the source in error messages and base_dir
// resolves relative OBJ paths.
Expected<Scene> load_scene_text(const std::string& json_text, const std::string& file_label,
                                const std::string& base_dir, const LoadOptions& options = {});
// The native loader's rules that bound an object's geometry, for scenes built by other readers
// (import_scene.cpp checks every imported scene with them and with load_scene_text):
// the largest |coordinate| any point of the object has in world space (NaN or inf if its
// transform overflows), and the cause the loader gives when that is beyond kMaxSceneMagnitude
// (empty if it is not).
double world_reach(const Object& object);
std::string world_reach_problem(const Object& object);
// A mesh as the loader accepts one: triangles, every index in range, positions finite and
// within kMaxSceneMagnitude, normals absent or one per position, each finite and not zero.
// The cause, or empty.
std::string mesh_problem(const TriangleMesh& mesh);

// A direction (a normal, an axis, camera up) as the loader keeps it: as written when its length
// is 1 to rounding (4e-16), else divided by its length. v must have a finite, non-zero length.
Vec3d loaded_direction(Vec3d v);
// One reference token of the loader's JSON pointers (RFC 6901: '~' -> "~0", '/' -> "~1").
std::string pointer_token(const std::string& key);

// The scene `phongref` renders when given no scene file: a red Blinn-Phong sphere over a grey
// ground quad, two point lights and a little ambient light, 640x480.
const char* default_scene_json();

}  // namespace phongref
