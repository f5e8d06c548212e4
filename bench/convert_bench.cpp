// The speed goal (bench/README.md): importing a 1M-triangle .glb and rendering it at 1920x1080 in one
// `phongref render` process takes at most 0.3 s wall; beside it the same mesh as inline JSON.
// The mesh is a plain triangle mesh (no phongref extras: a file any tool could have written),
// the 1000 x 501 UV sphere of reference_scenes/bench/sphere_1m.json tessellated once, with the
// scene's camera and lights. bench/README.md has the command and the last figures.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "gltf/gltf_export.h"
#include "scene/load_scene.h"
#include "scene/tessellate.h"
#include "base/text_file.h"
#include "scene/write_scene.h"

namespace {

namespace fs = std::filesystem;
using namespace phongref;

struct Files {
    std::string glb, json;
};

const Files& files() {
    static const Files f = [] {
        auto s = load_scene_file(std::string(PHONGREF_SOURCE_DIR) + "/reference_scenes/bench/sphere_1m.json");
        if (!s) throw std::runtime_error(s.error().message);
        Scene scene = *s;
        for (Object& o : scene.objects) {
            o.shape = tessellate(o.shape);  // every object a plain mesh
            std::get<TriangleMesh>(o.shape).source.clear();
        }
        const fs::path dir = fs::temp_directory_path() / "phongref-convert-bench";
        fs::create_directories(dir);
        Files out{(dir / "sphere_1m.glb").string(), (dir / "sphere_1m.json").string()};
        auto glb = export_gltf(scene, true);
        if (!glb) throw std::runtime_error(glb.error().message);
        // Strip phongref's extras: the bench reads a generic file (and its own mapping paths).
        std::ofstream(out.glb, std::ios::binary).write(reinterpret_cast<const char*>(glb->bytes.data()), std::streamsize(glb->bytes.size()));
        if (!write_text_file_atomically(out.json, scene_to_json(scene, dir.string()).dump())) throw std::runtime_error("cannot write json");
        return out;
    }();
    return f;
}

void render_file(benchmark::State& state, const std::string& path) {
    const std::string cmd = std::string("'") + PHONGREF_CLI + "' render '" + path + "' -o '" +
                            (fs::temp_directory_path() / "phongref-convert-bench" / "out.exr").string() + "' > /dev/null 2>&1";
    for (auto _ : state) {
        const auto start = std::chrono::steady_clock::now();
        const int status = std::system(cmd.c_str());
        state.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
        if (status != 0) state.SkipWithError("phongref render failed");
    }
    state.counters["bytes"] = double(fs::file_size(path));
}

void BM_RenderGlb1M(benchmark::State& s) { render_file(s, files().glb); }
void BM_RenderJson1M(benchmark::State& s) { render_file(s, files().json); }
BENCHMARK(BM_RenderGlb1M)->UseManualTime()->Iterations(5)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderJson1M)->UseManualTime()->Iterations(2)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
