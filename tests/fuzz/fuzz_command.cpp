// libFuzzer target for a whole command: scene text -> load_scene_text -> the size check every
// command makes -> tessellate -> the POV-Ray export (rasteriser triangles, and the analytic mode)
// and the Blender export (physical and exact), all in memory. Input as for scene_json: the scene
// text, optionally followed by kPartMarker and mesh.obj, then another marker and mesh.mtl. A
// refusal at any stage is a normal outcome; a crash, leak, sanitizer report, or an export of a
// scene the loader accepted that yields a non-finite number, is a finding (one found the
// exports writing inf for transforms the loader let through).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstdio>
#include <string>

#include "blender/blender_export.h"
#include "fuzz_support.h"
#include "povray/povray_export.h"
#include "scene/load_scene.h"
#include "scene/tessellate.h"

namespace {

// The fuzzer looks for wrong code paths, not for large scenes: above this many triangles an
// input only costs time (a 4096 x 4096 sphere takes seconds per export), so it is skipped. 2^16
// keeps every run well under the 10 s per-input limit of run_fuzzers.sh.
constexpr int64_t kFuzzTriangles = int64_t(1) << 16;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace phongref;
    const std::optional<Scene> scene = fuzz::load_native_input(data, size);
    if (!scene) return 0;
    if (!check_scene_size(*scene, "fuzz.json") || scene_triangle_count(*scene) > kFuzzTriangles) return 0;
    const std::vector<WorldMesh> meshes = tessellate(*scene);
    for (const WorldMesh& m : meshes)
        for (const Vec3& p : m.positions)
            if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
                std::fprintf(stderr, "fuzz_command: a loaded scene tessellated to a non-finite position\n");
                std::abort();
            }
    for (bool analytic : {false, true}) {
        PovrayOptions o;
        o.analytic = analytic;
        auto pov = export_povray(*scene, o);
        // The rasteriser's triangles of a loaded scene are always exportable: every number the
        // loader accepts, and every world position, is within 1e12.
        if (!pov && !analytic) {
            std::fprintf(stderr, "fuzz_command: export_povray refused a loaded scene: %s\n", pov.error().message.c_str());
            std::abort();
        }
    }
    for (BlenderMode mode : {BlenderMode::physical, BlenderMode::exact}) {
        BlenderOptions o;
        o.mode = mode;
        auto py = export_blender(*scene, o);
        if (py && py->script.find("float('inf')") != std::string::npos) {
            std::fprintf(stderr, "fuzz_command: the Blender export wrote inf for a loaded scene\n");
            std::abort();
        }
    }
    return 0;
}
