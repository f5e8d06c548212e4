// The scene model as phongref's own JSON (docs/scene-format.md): what `phongref convert` writes
// for a .json target, and the pieces the glTF export keeps in its `extras` so that
// phongref -> glTF -> phongref loses nothing. Numbers are written in shortest round-trip form,
// so a value read back is the same double. Not for: reading (load_scene.h).
#pragma once
#include <nlohmann/json.hpp>

#include <string>

#include "scene/scene.h"

namespace phongref {

// The scene as far as any image of it depends on it, as exporters write it: materials no object
// uses dropped (the others keep their order, indices renumbered) and, when no used material has
// a specular term, every light's Ls back to its default (it then changes no pixel).
Scene needed_parts(const Scene& scene);

nlohmann::json camera_json(const Camera& camera);  // the "camera" block (without "image")
nlohmann::json light_json(const Light& light);
// A material's JSON without its name (the key): only what differs from the defaults, or with
// every_field every field (the OBJ sidecar's, which the MTL's statements then override).
nlohmann::json material_json(const Material& material, bool every_field = false);
// An object's JSON; `mesh_file`, when not empty, is written as {"type": "obj", "file": ...}
// for a mesh, else a mesh is written inline. `with_mesh_data` false leaves out the inline arrays
// (the glTF export's extras, whose geometry is in the buffers).
nlohmann::json object_json(const Object& object, const std::string& material_name, const std::string& mesh_file,
                           bool with_mesh_data = true);
// The top-level settings: description, image, ambient, shading, sides, crossval.
nlohmann::json settings_json(const Scene& scene);

// The whole scene. Meshes loaded from a file are written as "obj" objects naming that file
// relative to `out_dir` (the folder of the JSON being written); inline meshes inline.
nlohmann::json scene_to_json(const Scene& scene, const std::string& out_dir);

}  // namespace phongref
