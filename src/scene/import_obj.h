// Wavefront OBJ + MTL read as a whole scene: every group of faces becomes an object with the
// material its `usemtl` names, and what OBJ cannot say (image, camera, lights, shading, sides,
// ambient, the specular model) comes from a native JSON sidecar or from documented defaults
// (docs/convert.md). Not for: an `obj` object inside a native scene (load_scene.cpp reads
// those as one mesh, ignoring materials), or writing OBJ (exporters/obj/obj_export.h).
#pragma once
#include <string>

#include "base/error.h"
#include "scene/import_scene.h"

namespace phongref {

// The sidecar the importer looks for and the exporter writes: <folder>/<stem>.scene.json,
// stem being the OBJ's file name without its last extension ("car.obj" -> "car.scene.json").
std::string obj_sidecar_path(const std::string& obj_path);

// The defaults used when there is no sidecar (docs/convert.md, "Without a sidecar").
inline constexpr int kObjDefaultImageSide = 512;
inline constexpr double kObjDefaultFovY = 45;
// The material of faces that follow no `usemtl`, unless the MTL or the sidecar defines it.
inline constexpr const char* kObjDefaultMaterial = "default";

// Reads obj_path, the MTL files its `mtllib` lines name (relative to the OBJ's folder) and the
// sidecar (options.sidecar, else obj_sidecar_path(obj_path) if that file exists). Errors are one
// line, "<file>:<line>: <cause>" or "<file>: <cause>", and never come with a partly read scene;
// options.strict turns every "left out" warning into such an error.
Expected<ImportedScene> import_obj_scene(const std::string& obj_path, const ImportOptions& options);

}  // namespace phongref
