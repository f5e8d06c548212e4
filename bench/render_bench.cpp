// Frame time of the system of record on the benchmark scenes (bench/README.md's targets), and the
// time of a whole `phongref render` process. Run: build/phongref_bench (see bench/README.md).
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <unistd.h>

#include <cstdio>
#include <map>
#include <vector>

#include <chrono>
#include <cstdlib>
#include <string>

#include "raster/render.h"
#include "scene/load_scene.h"
#include "scene/tessellate.h"

namespace {

using namespace phongref;

struct Prepared {
    Scene scene;
    std::vector<WorldMesh> meshes;
};

const Prepared& prepared(const std::string& name) {
    static std::map<std::string, Prepared> cache;
    auto it = cache.find(name);
    if (it != cache.end()) return it->second;
    auto scene = load_scene_file(std::string(PHONGREF_SOURCE_DIR) + "/reference_scenes/bench/" + name);
    if (!scene) {
        std::fprintf(stderr, "%s\n", scene.error().message.c_str());
        std::exit(1);
    }
    Prepared p{scene.value(), tessellate(scene.value())};
    return cache.emplace(name, std::move(p)).first->second;
}

// args: width, height, threads
void frame(benchmark::State& state, const std::string& scene_name) {
    Prepared p = prepared(scene_name);
    p.scene.camera.width = int(state.range(0));
    p.scene.camera.height = int(state.range(1));
    RenderOptions options;
    options.threads = int(state.range(2));
    options.shading = ShadingMode::phong;
    double tiles = 0, setup = 0, vertex = 0;
    // Frames drawn one after another reuse one context's buffers, as a long-running renderer's.
    RenderContext context;
    for (auto _ : state) {
        RenderResult r = render(p.scene, p.meshes, options, context);
        benchmark::DoNotOptimize(r.color.data());
        tiles += r.stats.tiles_seconds;
        setup += r.stats.setup_seconds;
        vertex += r.stats.vertex_seconds;
    }
    const double n = double(state.iterations());
    state.counters["triangles_per_s"] =
        benchmark::Counter(double(triangle_count(p.meshes)) * n, benchmark::Counter::kIsRate);
    state.counters["vertex_ms"] = vertex / n * 1e3;
    state.counters["setup_ms"] = setup / n * 1e3;
    state.counters["tiles_ms"] = tiles / n * 1e3;
}

void BM_Sphere20k(benchmark::State& state) { frame(state, "sphere.json"); }
void BM_Sphere1M(benchmark::State& state) { frame(state, "sphere_1m.json"); }

// A whole process: start, load, tessellate, render, write the EXR.
void BM_ProcessToExr(benchmark::State& state) {
    const std::string out = "/tmp/phongref-bench-" + std::to_string(getpid()) + ".exr";
    const std::string cmd = std::string(PHONGREF_CLI) + " render " + PHONGREF_SOURCE_DIR +
                            "/reference_scenes/bench/sphere.json -q --threads 2 -o " + out;
    for (auto _ : state)
        if (std::system(cmd.c_str()) != 0) state.SkipWithError("phongref render failed");
    std::remove(out.c_str());
}

}  // namespace

BENCHMARK(BM_Sphere20k)->ArgNames({"w", "h", "threads"})
    ->Args({1920, 1080, 1})->Args({1920, 1080, 2})->Args({512, 512, 1})->Args({512, 512, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Sphere1M)->ArgNames({"w", "h", "threads"})->Args({1920, 1080, 1})->Args({1920, 1080, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ProcessToExr)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(10);

// The console table, then the targets' figures side by side: each frame time (the median when
// --benchmark_repetitions is given), the speed-up from one to two threads, and the target.
class SummaryReporter : public benchmark::ConsoleReporter {
public:
    void ReportRuns(const std::vector<Run>& runs) override {
        ConsoleReporter::ReportRuns(runs);
        for (const Run& r : runs) {
            if (r.error_occurred) continue;
            if (r.run_type == Run::RT_Aggregate && r.aggregate_name != "median") continue;
            ms_[r.run_name.str()] = r.GetAdjustedRealTime();  // every benchmark here reports in ms
        }
    }
    void Finalize() override {
        ConsoleReporter::Finalize();
        struct Row {
            const char *label, *one, *two;
            double target_ms;
        };
        const Row rows[] = {
            {"20k triangles, 1920x1080", "BM_Sphere20k/w:1920/h:1080/threads:1/real_time",
             "BM_Sphere20k/w:1920/h:1080/threads:2/real_time", 8},
            {"20k triangles, 512x512", "BM_Sphere20k/w:512/h:512/threads:1/real_time",
             "BM_Sphere20k/w:512/h:512/threads:2/real_time", 2},
            {"1M triangles, 1920x1080", "BM_Sphere1M/w:1920/h:1080/threads:1/real_time",
             "BM_Sphere1M/w:1920/h:1080/threads:2/real_time", 60},
            {"process to EXR, 1920x1080", nullptr, "BM_ProcessToExr/iterations:10/real_time", 250},
        };
        std::printf("\n%-28s %10s %10s %9s %10s\n", "figure", "1 thread", "2 threads", "speed-up", "target");
        for (const Row& row : rows) {
            const auto two = ms_.find(row.two);
            if (two == ms_.end()) continue;
            const auto one = row.one ? ms_.find(row.one) : ms_.end();
            char one_text[32] = "", speedup[32] = "";
            if (one != ms_.end()) {
                std::snprintf(one_text, sizeof one_text, "%.2f ms", one->second);
                std::snprintf(speedup, sizeof speedup, "%.2fx", one->second / two->second);
            }
            std::printf("%-28s %10s %7.2f ms %9s %7.0f ms  %s\n", row.label, one_text, two->second, speedup, row.target_ms,
                        two->second <= row.target_ms ? "met" : "NOT met");
        }
    }

private:
    std::map<std::string, double> ms_;
};

int main(int argc, char** argv) {
    // A renderer that draws frame after frame keeps its buffers; tell glibc to keep freed
    // memory too, so each frame measures rendering, not the VM's page faults (bench/README.md).
    mallopt(M_MMAP_THRESHOLD, 1 << 30);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    benchmark::Initialize(&argc, argv);
    SummaryReporter reporter;
    benchmark::RunSpecifiedBenchmarks(&reporter);
    benchmark::Shutdown();
    return 0;
}
