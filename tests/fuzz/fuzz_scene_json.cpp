// libFuzzer target for the native JSON scene loader (load_scene_text, src/scene/load_scene.h).
// Input: the scene text, optionally followed by kPartMarker and an OBJ written as mesh.obj, and
// another marker and an MTL written as mesh.mtl, so that `{"type": "obj", "file": "mesh.obj"}`
// objects reach tinyobjloader and the loader's handling of what it returns. An error is a normal
// outcome; a crash, leak, sanitizer report or a scene that breaks its contract is a finding.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    phongref::fuzz::load_native_input(data, size);
    return 0;
}
