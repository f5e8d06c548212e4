// import_gltf_scene's first stages (import_gltf.h), before tinygltf sees the file: reading it
// (a .glb's container checked and cut to what tinygltf reads) and the checks of its JSON that
// tinygltf would get wrong. Not for: callers who want a scene (import_gltf_scene).
#pragma once
#include <cstddef>
#include <string>

#include "base/error.h"

namespace phongref {

struct GltfBytes {
    std::string bytes;      // the file; a .glb's length field set to handed_over
    std::string json_text;  // the JSON: the whole .gltf, or a .glb's JSON chunk
    size_t handed_over = 0; // the bytes tinygltf is given: a .glb's header, JSON and BIN chunks
    bool binary = false;    // by the extension: .glb
};

// The file, at most kMaxGltfFileBytes; a .glb whose container is malformed fails with the
// offset and cause ("path: offset N: ...").
Expected<GltfBytes> read_gltf_bytes(const std::string& path);
// The JSON's indices that tinygltf 2.7 would read into an int silently wrong, and data URIs
// larger than kMaxGltfDataUriBytes decoded; the message has no file name.
Expected<bool> check_gltf_json(const std::string& json_text);

}  // namespace phongref
