// A scene as glTF 2.0 (.gltf with an external .bin, or .glb), written with tinygltf: a node per
// object (its object-space triangles and its transform), the camera, KHR_lights_punctual lights
// and for each used material the closest core material (baseColorFactor = kd, a roughness from
// the shininess); the exact model (ka, ks, shininess, the specular model, the light matrix
// rows, attenuation, spot exponent, the analytic shapes, global settings) in `extras.phongref`,
// so that phongref reads back the same scene. Only what the scene needs is written: no unused
// material, light extension, extras field or byte. docs/convert.md has the mapping.
// Not for: reading (src/scene/import_gltf.h) or rendering.
#pragma once
#include <string>
#include <vector>

#include "base/error.h"
#include "scene/scene.h"

namespace phongref {

struct GltfFile {
    std::string json;                 // the .gltf text (buffer 0 named by `bin_name`), or empty for .glb
    std::vector<unsigned char> bytes; // the .glb, or the .bin of a .gltf
    std::vector<std::string> warnings;
};

// In memory. `bin_name` (a .gltf's buffer file, relative to it) is ignored for binary.
Expected<GltfFile> export_gltf(const Scene& scene, bool binary, const std::string& bin_name = "scene.bin");

// To disk by extension (.gltf: also <stem>.bin beside it; .glb), each file complete or absent.
// Returns the warnings and the files written.
struct GltfWritten {
    std::vector<std::string> files, warnings;
};
Expected<GltfWritten> export_gltf_file(const Scene& scene, const std::string& path);

}  // namespace phongref
