// Frame time of the system of record on the benchmark scenes (bench/README.md's targets), and the
// time of a whole `phongref render` process. Run: build/phongref_bench (see bench/README.md).
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <vector>

#include <chrono>
#include <cstdlib>
#include <string>

#include "machine.h"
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

// What a frame of the scene at w x h is made of, from one render with passes (not timed).
std::map<std::string, bench::FrameCounts>& frame_counts() {
    static std::map<std::string, bench::FrameCounts> counts;
    return counts;
}
std::string counts_key(const std::string& scene_name, int w, int h) {
    return scene_name + "/" + std::to_string(w) + "x" + std::to_string(h);
}
void count_frame(const Prepared& p, const std::string& key) {
    if (frame_counts().count(key)) return;
    RenderOptions options;
    options.shading = ShadingMode::phong;
    options.passes = true;
    const RenderResult r = render(p.scene, p.meshes, options);
    bench::FrameCounts n;
    for (const WorldMesh& m : p.meshes) n.vertices += double(m.positions.size());
    n.triangles = double(r.stats.triangles_in);
    n.drawn = double(r.stats.triangles_drawn);
    const Image& coverage = r.passes.coverage;
    const Image& depth = r.passes.depth;
    for (size_t i = 0; i < coverage.size(); ++i) n.fragments += coverage.data()[i];  // one sample per pixel
    for (size_t i = 0; i < depth.size(); ++i) n.shaded += std::isfinite(depth.data()[i]) ? 1 : 0;
    n.pixels = double(p.scene.camera.width) * p.scene.camera.height;
    n.lights = double(p.scene.lights.size());
    frame_counts()[key] = n;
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
    // Least of each over the iterations too: on a shared machine the mean carries other jobs' time.
    double vertex_min = INFINITY, setup_min = INFINITY, tiles_min = INFINITY, frame_min = INFINITY;
    // Frames drawn one after another reuse one context's buffers, as a long-running renderer's.
    RenderContext context;
    count_frame(p, counts_key(scene_name, p.scene.camera.width, p.scene.camera.height));
    for (auto _ : state) {
        RenderResult r = render(p.scene, p.meshes, options, context);
        benchmark::DoNotOptimize(r.color.data());
        tiles += r.stats.tiles_seconds;
        setup += r.stats.setup_seconds;
        vertex += r.stats.vertex_seconds;
        vertex_min = std::min(vertex_min, r.stats.vertex_seconds);
        setup_min = std::min(setup_min, r.stats.setup_seconds);
        tiles_min = std::min(tiles_min, r.stats.tiles_seconds);
        frame_min = std::min(frame_min, r.stats.seconds);
    }
    const double n = double(state.iterations());
    state.counters["triangles_per_s"] =
        benchmark::Counter(double(triangle_count(p.meshes)) * n, benchmark::Counter::kIsRate);
    state.counters["vertex_ms"] = vertex / n * 1e3;
    state.counters["setup_ms"] = setup / n * 1e3;
    state.counters["tiles_ms"] = tiles / n * 1e3;
    state.counters["vertex_min_ms"] = vertex_min * 1e3;
    state.counters["setup_min_ms"] = setup_min * 1e3;
    state.counters["tiles_min_ms"] = tiles_min * 1e3;
    state.counters["frame_min_ms"] = frame_min * 1e3;
}

void BM_Sphere20k(benchmark::State& state) { frame(state, "sphere.json"); }
void BM_Sphere1M(benchmark::State& state) { frame(state, "sphere_1m.json"); }

// A whole process: start, load, tessellate, render, write the image (`ext`: .exr or .png, whose
// encoding, sRGB and 8-bit zlib, is the process's last stage).
void process_to(benchmark::State& state, const char* ext) {
    const std::string out = "/tmp/phongref-bench-" + std::to_string(getpid()) + ext;
    const std::string cmd = std::string(PHONGREF_CLI) + " render " + PHONGREF_SOURCE_DIR +
                            "/reference_scenes/bench/sphere.json -q --threads 2 -o " + out;
    for (auto _ : state)
        if (std::system(cmd.c_str()) != 0) state.SkipWithError("phongref render failed");
    std::remove(out.c_str());
}
void BM_ProcessToExr(benchmark::State& state) { process_to(state, ".exr"); }
void BM_ProcessToPng(benchmark::State& state) { process_to(state, ".png"); }

// args: kernel (bench::StreamKernel), threads
void BM_Stream(benchmark::State& state) {
    const auto kernel = bench::StreamKernel(state.range(0));
    const int threads = int(state.range(1));
    bench::stream_pass(kernel, threads);  // first touch of the arrays, outside the timing
    for (auto _ : state) bench::stream_pass(kernel, threads);
    state.counters["GB_per_s"] =
        benchmark::Counter(bench::stream_bytes(kernel) * 1e-9 * double(state.iterations()), benchmark::Counter::kIsRate);
}

// args: threads
void BM_Fma(benchmark::State& state) {
    const int threads = int(state.range(0));
    constexpr int kIterations = 1 << 20;
    for (auto _ : state) bench::fma_pass(threads, kIterations);
    state.counters["G_lane_fma_per_s"] = benchmark::Counter(
        bench::fma_pass_lane_fmas(kIterations) * threads * 1e-9 * double(state.iterations()), benchmark::Counter::kIsRate);
}

}  // namespace

BENCHMARK(BM_Stream)->ArgNames({"kernel", "threads"})
    ->ArgsProduct({{0, 1, 2, 3}, {1, 2}})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Fma)->ArgNames({"threads"})->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Sphere20k)->ArgNames({"w", "h", "threads"})
    ->Args({1920, 1080, 1})->Args({1920, 1080, 2})->Args({512, 512, 1})->Args({512, 512, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Sphere1M)->ArgNames({"w", "h", "threads"})->Args({1920, 1080, 1})->Args({1920, 1080, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ProcessToExr)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(10);
BENCHMARK(BM_ProcessToPng)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(10);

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
            for (const auto& [name, counter] : r.counters) counters_[r.run_name.str()][name] = counter.value;
        }
    }
    void Finalize() override {
        ConsoleReporter::Finalize();
        struct Row {
            const char *label, *one, *two;
            double target_ms;
        };
        // Issue 25's goals (bench/README.md); the 25 s of the reference-comparison run is
        // crossval_bench's.
        const Row rows[] = {
            {"20k triangles, 1920x1080", "BM_Sphere20k/w:1920/h:1080/threads:1/real_time",
             "BM_Sphere20k/w:1920/h:1080/threads:2/real_time", 4},
            {"20k triangles, 512x512", "BM_Sphere20k/w:512/h:512/threads:1/real_time",
             "BM_Sphere20k/w:512/h:512/threads:2/real_time", 1},
            {"1M triangles, 1920x1080", "BM_Sphere1M/w:1920/h:1080/threads:1/real_time",
             "BM_Sphere1M/w:1920/h:1080/threads:2/real_time", 25},
            {"process to EXR, 1920x1080", nullptr, "BM_ProcessToExr/iterations:10/real_time", 250},
            {"process to PNG, 1920x1080", nullptr, "BM_ProcessToPng/iterations:10/real_time", 80},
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
        print_limits();
    }

private:
    double counter(const std::string& run, const char* name) const {
        const auto it = counters_.find(run);
        if (it == counters_.end()) return 0;
        const auto c = it->second.find(name);
        return c == it->second.end() ? 0 : c->second;
    }

    // Each frame's least time from the measured triad bandwidth and FMA rate (bench/README.md,
    // "The limit"), and the measured frame and stages as a share of it.
    void print_limits() const {
        double gbps[3] = {}, gfma[3] = {};
        for (int t = 1; t <= 2; ++t) {
            gbps[t] = counter("BM_Stream/kernel:3/threads:" + std::to_string(t) + "/real_time", "GB_per_s");
            gfma[t] = counter("BM_Fma/threads:" + std::to_string(t) + "/real_time", "G_lane_fma_per_s");
        }
        if (gbps[1] <= 0 || gfma[1] <= 0) return;  // the machine benchmarks were filtered out
        std::printf("\nmachine: triad %.1f GB/s (1 thread), %.1f GB/s (2); f32 lane FMAs %.1f G/s (1), %.1f G/s (2)\n",
                    gbps[1], gbps[2], gfma[1], gfma[2]);
        std::printf("%-26s %3s %16s %16s %16s %8s %9s %9s %6s\n", "least time / measured, ms", "thr", "vertex",
                    "set-up", "tiles+store", "store", "frame", "measured", "share");
        struct Frame {
            const char *label, *key, *run;
        };
        const Frame frames[] = {{"20k triangles, 1920x1080", "sphere.json/1920x1080", "BM_Sphere20k/w:1920/h:1080"},
                                {"20k triangles, 512x512", "sphere.json/512x512", "BM_Sphere20k/w:512/h:512"},
                                {"1M triangles, 1920x1080", "sphere_1m.json/1920x1080", "BM_Sphere1M/w:1920/h:1080"}};
        double process_limit_ms = 0;
        for (const Frame& f : frames) {
            const auto n = frame_counts().find(f.key);
            if (n == frame_counts().end()) continue;
            bench::StageWork work[bench::kStages];
            bench::frame_work(n->second, work);
            const bench::FrameCounts& c = n->second;
            std::printf("%-26s counts: %.0f vertices, %.0f triangles, %.0f drawn, %.0f fragments, %.0f shaded, %.0f pixels\n",
                        f.label, c.vertices, c.triangles, c.drawn, c.fragments, c.shaded, c.pixels);
            for (int t = 1; t <= 2; ++t) {
                const std::string run = std::string(f.run) + "/threads:" + std::to_string(t) + "/real_time";
                const auto ms = ms_.find(run);
                if (ms == ms_.end() || gbps[t] <= 0 || gfma[t] <= 0) continue;
                double least[bench::kStages], frame_ms = 0;
                for (int k = 0; k < bench::kStages; ++k) {
                    least[k] = 1e3 * std::max(work[k].bytes / (gbps[t] * 1e9), work[k].lane_ops / (gfma[t] * 1e9));
                    frame_ms += least[k];
                }
                auto stage = [](double limit, double measured) {
                    char text[32];
                    std::snprintf(text, sizeof text, "%.2f/%.2f %3.0f%%", limit, measured,
                                  measured > 0 ? 100 * limit / measured : 0.0);
                    return std::string(text);
                };
                std::printf("%-26s %3d %16s %16s %16s %8.2f %9.2f %9.2f %5.0f%%\n", f.label, t,
                            stage(least[0], counter(run, "vertex_ms")).c_str(),
                            stage(least[1], counter(run, "setup_ms")).c_str(),
                            stage(least[2] + least[3], counter(run, "tiles_ms")).c_str(), least[3], frame_ms, ms->second,
                            100 * frame_ms / ms->second);
                if (t == 2 && std::string(f.key) == "sphere.json/1920x1080") process_limit_ms = frame_ms;
            }
        }
        // The process: that frame, then its 1920 x 1080 RGB float EXR written by one thread (start-up,
        // loading and tessellation left out, so this is a lower bound too).
        const auto process = ms_.find("BM_ProcessToExr/iterations:10/real_time");
        if (process != ms_.end() && process_limit_ms > 0) {
            const double limit = process_limit_ms + 1e3 * 1920.0 * 1080 * 12 / (gbps[1] * 1e9);
            std::printf("%-26s %3d %16s %16s %16s %8s %9.2f %9.2f %5.0f%%\n", "process to EXR, 1920x1080", 2, "", "", "",
                        "", limit, process->second, 100 * limit / process->second);
        }
    }

    std::map<std::string, double> ms_;
    std::map<std::string, std::map<std::string, double>> counters_;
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
