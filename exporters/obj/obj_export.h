// Scene -> Wavefront OBJ + MTL + a native JSON sidecar (docs/convert.md). The OBJ holds the
// rasteriser's own triangles in world space with per-vertex normals, so any OBJ viewer shows the
// scene's geometry; the MTL holds the materials objects use; the sidecar holds what OBJ cannot
// (image, camera, lights, ambient, shading, sides, every material with its specular model), so
// that src/scene/import_obj.h reads the three back as the scene's tessellation.
// Not for: reading OBJ (src/scene/import_obj.h); never includes the renderer.
#pragma once
#include <string>
#include <vector>

#include "base/error.h"
#include "scene/scene.h"

namespace phongref {

struct ObjExportOptions {
    // Write <stem>.scene.json beside the OBJ (obj_sidecar_path). Without it the camera, lights,
    // image size, ambient, shading, sides, specular models and unused materials are lost.
    bool sidecar = true;
};

// Writes obj_path, <stem>.mtl beside it (named by the OBJ's mtllib line) and the sidecar
// <stem>.scene.json, all or none of them, also when a signal ends the process (renamed together
// once all are written: text_file.h's OutputBatch); on failure the folder is left as it was. Returns the warnings: one line per kind of thing OBJ cannot
// hold, naming the objects or materials ("<obj_path>: objects 'ball' (sphere) ... written as
// their triangles ..."). Names are made safe for OBJ/MTL lines: every blank, control character
// and '#' becomes '_', an empty name becomes object<i> / material<i>, and a name already taken
// gets ".2", ".3", ...; the sidecar uses the same names. Fails (one line, nothing written) for a
// scene without objects, since an OBJ without faces is no scene.
Expected<std::vector<std::string>> export_obj_scene(const Scene& scene, const std::string& obj_path,
                                                    const ObjExportOptions& options = {});

}  // namespace phongref
