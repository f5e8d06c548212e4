// Scene files of every format phongref reads, chosen by extension: the native JSON
// (load_scene.h), glTF 2.0 (.gltf, .glb: import_gltf.h) and Wavefront OBJ + MTL (.obj:
// import_obj.h). Every command loads scenes through import_scene. Not for: writing (exporters/).
#pragma once
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "base/error.h"
#include "scene/scene.h"

namespace phongref {

enum class SceneFormat { native, gltf, glb, obj };
// By the path's extension, case-insensitive: .json native, .gltf, .glb, .obj; nullopt otherwise.
std::optional<SceneFormat> scene_format_of(const std::string& path);

struct ImportOptions {
    // OBJ: a native JSON scene holding what OBJ lacks (image, camera, lights, shading, ...);
    // empty: <stem>.scene.json beside the OBJ if it exists, else documented defaults
    // (docs/convert.md: a camera framing the bounding box, one headlight).
    std::string sidecar;
    // External files (glTF buffers, OBJ's MTL, a native scene's meshes) may lie outside the
    // scene file's folder (absolute paths, "..", symlinks out of it): refused unless set.
    bool allow_outside = false;
    // What the source holds that phongref cannot (textures, skins, animation, ...) is an error
    // instead of a warning.
    bool strict = false;
};

struct ImportedScene {
    Scene scene;
    // One line per kind of thing left out or approximated, naming the objects affected
    // ("glTF material 'Skin': metallic-roughness mapped to Phong (docs/convert.md)").
    std::vector<std::string> warnings;
    // Where each part of the scene came from, for errors found after import: a native JSON
    // pointer prefix ("/objects/3", "/lights/0/position", "/materials/red") and the place in the
    // source it stands for, file included ("x.glb: /nodes/5", "x.mtl:12"). The longest prefix
    // that matches a pointer wins; a part without one is named by its native pointer.
    std::vector<std::pair<std::string, std::string>> places;
};

// Errors: one line "<file>: <place>: <cause>" (place a JSON pointer, an accessor index or
// line:column), never a partly loaded scene. A glTF or OBJ scene is held to the native loader's
// rules after import (check_imported_scene), so every scene any command sees is one the native
// format could hold.
Expected<ImportedScene> import_scene(const std::string& path, const ImportOptions& options = {});

// The native loader's rules (load_scene.cpp) over a scene another reader built: every mesh as
// mesh_problem and world_reach_problem check it, and everything else written as native JSON
// (scene_to_json's pieces, mesh arrays left out) and read back by load_scene_text. Error: the
// culprit's place from `imported.places` (else "<file>: <native pointer>") and the loader's cause.
Expected<bool> check_imported_scene(const ImportedScene& imported, const std::string& file);

}  // namespace phongref
