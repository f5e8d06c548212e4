// libFuzzer target for the OBJ + MTL scene importer (import_scene -> import_obj_scene and the
// native loader's rules after import, src/scene/import_scene.h).
// Input: the OBJ, optionally followed by kPartMarker and scene.mtl (what `mtllib scene.mtl`
// names), and another marker and the sidecar scene.scene.json, the three files of an exported
// OBJ scene. An error is a normal outcome; a crash, leak, sanitizer report or a scene that
// breaks its contract is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_support.h"
#include "scene/import_scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace phongref;
    const auto parts = fuzz::split_parts({reinterpret_cast<const char*>(data), size}, 3);
    const std::string path = fuzz::put_parts(parts, {"scene.obj", "scene.mtl", "scene.scene.json"});
    auto imported = import_scene(path, ImportOptions{});
    fuzz::note_outcome("import_obj_scene", imported ? nullptr : &imported.error().message);
    if (imported) fuzz::check_scene(imported->scene, "import_obj_scene");
    return 0;
}
