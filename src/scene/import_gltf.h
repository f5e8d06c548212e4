// glTF 2.0 (.gltf with external or data-URI buffers, .glb) as a phongref scene, read with
// tinygltf: the default scene's node hierarchy (TRS and matrix transforms), triangle meshes,
// the first camera, KHR_lights_punctual lights and materials, mapped as docs/convert.md
// derives. A file phongref wrote carries the exact model in `extras.phongref` and reads back
// unchanged. Not for: writing glTF (exporters/gltf/).
#pragma once

#include <cstdint>
#include <string>

#include "scene/import_scene.h"
#include "scene/roughness.h"

namespace phongref {

// Limits of what a glTF file may ask for (docs/convert.md): beyond them the file is refused
// before anything large is allocated.
inline constexpr int64_t kMaxGltfTriangles = 50'000'000;             // ~2.4 GB of world-space data
inline constexpr int64_t kMaxGltfDataUriBytes = int64_t(256) << 20;  // one data URI, decoded
inline constexpr int64_t kMaxGltfFileBytes = int64_t(4) << 30;       // a .glb or .gltf file or buffer

Expected<ImportedScene> import_gltf_scene(const std::string& path, const ImportOptions& options = {});

// shininess_from_roughness and roughness_from_shininess: scene/roughness.h.

// KHR_lights_punctual intensity (cd for point and spot, lux for directional) to phongref's
// light colour: colour * intensity / (683 pi). docs/convert.md derives it from Blender 3.4's
// exporter (W -> cd: / (4 pi) * 683; W/m^2 -> lux: * 683) and phongref's own Blender mapping
// (point power 4 pi^2 Ld W, sun strength pi Ld), so phongref -> Blender -> glTF -> phongref
// keeps Ld; point and spot lights get inverse-square attenuation (0, 0, 1).
inline constexpr double kLumensPerWatt = 683;
double gltf_intensity_to_colour_scale();

}  // namespace phongref
