// Issue 11's speed goal: `phongref grade` on 300 students x 10 scenes at 512 x 512 takes at most
// 60 s on this 2-core machine, references and mistake variants rendered once per scene. The
// class: generated scenes (scenegen, the cross-validation's random scenes, at 512 x 512); 70%
// of the students hand in phongref's render, 10% a 4 x 4 supersampled one and 20% an image with
// one injected mistake (each mistake in turn), which the grader then diagnoses. One process, as a
// teaching assistant runs it, writing every report and image. bench/README.md has the figures.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "raster/render.h"
#include "scene/load_scene.h"
#include "scenegen/random_scene.h"
#include "scene/text_file.h"

namespace {

namespace fs = std::filesystem;
using namespace phongref;

constexpr int kStudents = 300, kScenes = 10, kSide = 512;

// The assignment and the submissions folder, written once per process under the temp folder.
const std::string& class_dir() {
    static const std::string dir = [] {
        const std::string d = (fs::temp_directory_path() / "phongref-grade-bench").string();
        fs::remove_all(d);
        fs::create_directories(d + "/scenes");
        // The reference meshes copied beside the scenes: a scene may name only files in its folder.
        fs::copy(std::string(PHONGREF_SOURCE_DIR) + "/reference_scenes/meshes", d + "/scenes/meshes", fs::copy_options::recursive);
        RandomSceneOptions ro;
        ro.mesh_dir = d + "/scenes/meshes";
        ro.min_side = ro.max_side = kSide;
        std::string toml = "title = \"grade benchmark\"\nwidth = 512\nheight = 512\n";
        std::vector<Scene> scenes;
        for (int i = 0; i < kScenes; ++i) {
            const std::string name = "s" + std::to_string(i);
            const std::string text = random_scene_json(11, uint64_t(i), ro);
            std::ofstream(d + "/scenes/" + name + ".json") << text;
            LoadOptions lo;
            lo.allow_outside = true;
            auto s = load_scene_text(text, name, d + "/scenes", lo);
            if (!s) std::abort();
            scenes.push_back(*s);
            toml += "[[scenes]]\nfile = \"scenes/" + name + ".json\"\nimage = \"" + name + ".png\"\n";
        }
        toml += "[rubric]\noverall = 4\nfalloff = 1\nhighlight-position = 1\nhighlight-size = 1\nambient = 1\n"
                "attenuation = 1\nspecular-model = 1\nterm-colours = 1\n";
        std::ofstream(d + "/assignment.toml") << toml;
        // Each distinct image once, then hard links: the grader reads 3000 files either way.
        fs::create_directories(d + "/images");
        auto variant_path = [&](const std::string& v, int s) { return d + "/images/" + v + "_s" + std::to_string(s) + ".png"; };
        std::vector<std::pair<std::string, RenderOptions>> variants;
        variants.push_back({"correct", {}});
        RenderOptions aa;
        aa.aa = 4;
        variants.push_back({"aa4", aa});
        for (Mistake m : kAllMistakes) {
            RenderOptions o;
            o.mistakes.add(m);
            o.mistakes.shininess_factor = 2;
            variants.push_back({std::string(mistake_name(m)), o});
        }
        for (const auto& [name, o] : variants)
            for (int s = 0; s < kScenes; ++s)
                if (!write_image(variant_path(name, s), render(scenes[size_t(s)], o).color)) std::abort();
        for (int k = 0; k < kStudents; ++k) {
            const std::string who = d + "/class/student" + std::to_string(1000 + k);
            fs::create_directories(who);
            const int r = k % 10;
            const std::string v = r < 7 ? "correct" : r == 7 ? "aa4" : std::string(mistake_name(kAllMistakes[size_t(k / 10) % kAllMistakes.size()]));
            for (int s = 0; s < kScenes; ++s) fs::create_hard_link(variant_path(v, s), who + "/s" + std::to_string(s) + ".png");
        }
        return d;
    }();
    return dir;
}

void BM_GradeClass300x10(benchmark::State& state) {
    const std::string d = class_dir();
    const std::string command = std::string("'") + PHONGREF_CLI + "' grade " + d + "/assignment.toml " + d + "/class --out " + d +
                                "/out --quiet > " + d + "/grade.log 2>&1";
    for (auto _ : state) {
        fs::remove_all(d + "/out");
        const auto t0 = std::chrono::steady_clock::now();
        if (std::system(command.c_str()) != 0) {
            state.SkipWithError("phongref grade failed; see grade.log in the benchmark folder");
            return;
        }
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        state.SetIterationTime(s);
        state.counters["seconds_per_image"] = s / (kStudents * kScenes);
    }
}
BENCHMARK(BM_GradeClass300x10)->UseManualTime()->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
