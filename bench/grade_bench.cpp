// The grading speed goal (bench/README.md, docs/grading.md): `phongref grade` on 300 students x 10 scenes
// at 512 x 512 takes at most 60 s on this 2-core machine, references and mistake variants
// rendered once per scene, with a tenth of the images wrong. The class: generated scenes
// (scenegen, the cross-validation's random scenes, at 512 x 512); 70% of the students hand in
// phongref's render, 10% a 4 x 4 supersampled one, 10% a 2 x 2 supersampled one, and 10% a wrong
// image, wrong in turn in four ways: one catalogue mistake, another, a pair of mistakes, and
// phongref's render with two discs of 8-bit codes wrapped around (317 and 29 pixels, the
// outliers criterion's case), so that every stage of the diagnosis runs. One process, as a
// teaching assistant runs it, writing every report and image. The grader's own phase times
// (PHONGREF_GRADE_TIMES) are summed over the scenes into counters, so a phase added later (the
// fits) is reported with no change here. bench/README.md and docs/grading.md have the figures.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "grade_run.h"

#include "raster/render.h"
#include "scene/load_scene.h"
#include "scenegen/random_scene.h"
#include "base/text_file.h"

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
                "attenuation = 1\nspecular-model = 1\nterm-colours = 1\noutliers = 1\n";
        std::ofstream(d + "/assignment.toml") << toml;
        // Each distinct image once, then hard links: the grader reads 3000 files either way.
        fs::create_directories(d + "/images");
        auto variant_path = [&](const std::string& v, int s) { return d + "/images/" + v + "_s" + std::to_string(s) + ".png"; };
        std::vector<std::pair<std::string, RenderOptions>> variants;
        variants.push_back({"correct", {}});
        for (int n : {2, 4}) {
            RenderOptions aa;
            aa.aa = n;
            variants.push_back({"aa" + std::to_string(n), aa});
        }
        std::vector<std::string> wrong;  // the wrong images, in the order the students hand them in
        for (size_t i = 0; i < kAllMistakes.size(); ++i) {
            const Mistake m = kAllMistakes[i], other = kAllMistakes[(i + 5) % kAllMistakes.size()];
            RenderOptions o;
            o.mistakes.add(m);
            o.mistakes.shininess_factor = 2;
            variants.push_back({std::string(mistake_name(m)), o});
            // A pair of mistakes (never the two contradictory gamma ones).
            const bool gammas = (m == Mistake::gamma_missing || m == Mistake::gamma_twice) &&
                                (other == Mistake::gamma_missing || other == Mistake::gamma_twice);
            if (!gammas && other != m) {
                o.mistakes.add(other);
                variants.push_back({std::string(mistake_name(m)) + "+" + std::string(mistake_name(other)), o});
            }
        }
        RenderContext context;  // the class's images are frames one after another
        for (const auto& [name, o] : variants)
            for (int s = 0; s < kScenes; ++s)
                if (!write_image(variant_path(name, s), render(scenes[size_t(s)], o, context).color)) std::abort();
        // phongref's render as handed in, with the 8-bit codes of two discs moved by 128.
        for (int s = 0; s < kScenes; ++s) {
            Image im = render(scenes[size_t(s)], {}, context).color;
            for (auto [cx, cy, radius] : {std::array<int, 3>{kSide / 2, kSide / 2, 10}, {kSide / 3, 2 * kSide / 3, 3}})
                for (int y = cy - radius; y <= cy + radius; ++y)
                    for (int x = cx - radius; x <= cx + radius; ++x)
                        if ((x - cx) * (x - cx) + (y - cy) * (y - cy) <= radius * radius)
                            for (int c = 0; c < 3; ++c) im.at(x, y, c) = srgb_decode_8bit((srgb_encode_8bit(im.at(x, y, c)) + 128) % 256);
            if (!write_image(variant_path("wrapped", s), im)) std::abort();
        }
        // Four kinds of wrong image in turn: a mistake, the next mistake, a pair, wrapped codes.
        for (size_t k = 0, single = 0, pair = 0; k < 30; ++k) {
            const size_t kind = k % 4;
            if (kind == 3) {
                wrong.push_back("wrapped");
                continue;
            }
            for (;;) {  // the next variant of this kind (a name with '+' is a pair)
                const size_t at = 3 + (kind == 2 ? pair++ : single++) % (variants.size() - 3);
                if ((variants[at].first.find('+') != std::string::npos) == (kind == 2)) {
                    wrong.push_back(variants[at].first);
                    break;
                }
            }
        }
        for (int k = 0; k < kStudents; ++k) {
            const std::string who = d + "/class/student" + std::to_string(1000 + k);
            fs::create_directories(who);
            const int r = k % 10;
            const std::string v = r < 7 ? "correct" : r == 7 ? "aa4" : r == 8 ? "aa2" : wrong[size_t(k / 10) % wrong.size()];
            for (int s = 0; s < kScenes; ++s) fs::create_hard_link(variant_path(v, s), who + "/s" + std::to_string(s) + ".png");
        }
        return d;
    }();
    return dir;
}

// The grader's phase times (lines "grade: <scene> <phase> <seconds> s" on stderr), summed per
// phase over the scenes.
std::map<std::string, double> phase_seconds(const std::string& log) {
    std::map<std::string, double> out;
    std::ifstream in(log);
    std::string line;
    while (std::getline(in, line)) {
        std::istringstream words(line);
        std::string tag, scene, phase, unit;
        double seconds = 0;
        if (words >> tag >> scene >> phase >> seconds >> unit && tag == "grade:" && unit == "s") out[phase] += seconds;
    }
    return out;
}

// How many images failed a criterion (the ones the diagnosis, and any fit, runs for): the scenes
// of grades.json with a diagnosis.
int diagnosed_images(const std::string& grades) {
    std::ifstream in(grades);
    std::stringstream text;
    text << in.rdbuf();
    int n = 0;
    for (size_t at = text.str().find("\"diagnosis\":"); at != std::string::npos; at = text.str().find("\"diagnosis\":", at + 1)) ++n;
    return n;
}

void BM_GradeClass300x10(benchmark::State& state) {
    const std::string d = class_dir();
    for (auto _ : state) {
        const bench::GradeRun run = bench::run_grade(PHONGREF_CLI, d);
        if (!run.ok) {
            state.SkipWithError("phongref grade failed; see grade.log in the benchmark folder");
            return;
        }
        const double s = run.seconds;
        state.SetIterationTime(s);
        state.counters["seconds_per_image"] = s / (kStudents * kScenes);
        // The grader's CPU time (user + system): on a shared machine the wall time depends on the
        // load, and this over the 2 cores bounds what an idle machine would take.
        state.counters["grade_cpu_s"] = run.cpu_seconds;
        const int diagnosed = diagnosed_images(d + "/out/grades.json");
        state.counters["diagnosed_images"] = diagnosed;
        for (const auto& [phase, seconds] : phase_seconds(d + "/grade.log")) {
            state.counters["phase_" + phase + "_s"] = seconds;
            // A fitting phase (docs/grading.md, "Fits") runs once per diagnosed image: its time per image.
            if (phase.find("fit") != std::string::npos && diagnosed > 0) state.counters["phase_" + phase + "_s_per_image"] = seconds / diagnosed;
        }
    }
}
BENCHMARK(BM_GradeClass300x10)->UseManualTime()->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
