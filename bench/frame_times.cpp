// Per-frame times of one benchmark scene drawn frame after frame, as percentiles of each stage:
// the way two builds of the rasteriser are compared here (bench/README.md, "Each worker's own
// share"), run alternately. Medians over thousands of frames move by about 1% from run to run
// on this VM, where Google Benchmark's means also carry the machine's slow stretches.
// Not for: the goals' figures, which are phongref_bench's (render_bench.cpp).
//
//   build/phongref_frame_times SCENE WIDTH HEIGHT THREADS FRAMES
//   build/phongref_frame_times reference_scenes/bench/sphere.json 512 512 2 4000
#include <malloc.h>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <string>
#include <vector>

#include "raster/render.h"
#include "scene/load_scene.h"
#include "scene/tessellate.h"

namespace {

using namespace phongref;

bool parse_count(const char* text, int lo, int hi, int& out) {
    const char* end = text + std::char_traits<char>::length(text);
    const auto [p, ec] = std::from_chars(text, end, out);
    return ec == std::errc() && p == end && out >= lo && out <= hi;
}

void print_percentiles(const char* stage, std::vector<double> ms) {
    double mean = 0;
    for (double v : ms) mean += v;
    mean /= double(ms.size());
    std::sort(ms.begin(), ms.end());
    auto at = [&](double q) { return ms[size_t(q * double(ms.size() - 1))]; };
    std::printf("%-7s mean %8.3f  min %8.3f  p10 %8.3f  p50 %8.3f  p90 %8.3f  p99 %8.3f  max %8.3f ms\n", stage, mean,
                ms.front(), at(0.1), at(0.5), at(0.9), at(0.99), ms.back());
}

}  // namespace

int main(int argc, char** argv) {
    int width = 0, height = 0, threads = 0, frames = 0;
    if (argc != 6) {
        std::fprintf(stderr, "usage: %s SCENE WIDTH HEIGHT THREADS FRAMES\n", argv[0]);
        return 2;
    }
    if (!parse_count(argv[2], 1, 16384, width) || !parse_count(argv[3], 1, 16384, height) ||
        !parse_count(argv[4], 1, 256, threads) || !parse_count(argv[5], 1, 1000000, frames)) {
        std::fprintf(stderr, "%s: WIDTH and HEIGHT must be 1 to 16384, THREADS 1 to 256, FRAMES 1 to 1000000\n", argv[0]);
        return 2;
    }
    auto scene = load_scene_file(argv[1]);
    if (!scene) {
        std::fprintf(stderr, "%s\n", scene.error().message.c_str());
        return 1;
    }
    // As phongref_bench: the returned image's memory is reused from frame to frame.
    mallopt(M_MMAP_THRESHOLD, 1 << 30);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    Scene s = scene.value();
    const std::vector<WorldMesh> meshes = tessellate(s);
    s.camera.width = width;
    s.camera.height = height;
    RenderOptions options;
    options.threads = threads;
    options.shading = ShadingMode::phong;
    RenderContext context;
    std::vector<double> frame, vertex, setup, tiles;
    for (int i = 0; i < frames; ++i) {
        const RenderResult r = render(s, meshes, options, context);
        frame.push_back(r.stats.seconds * 1e3);
        vertex.push_back(r.stats.vertex_seconds * 1e3);
        setup.push_back(r.stats.setup_seconds * 1e3);
        tiles.push_back(r.stats.tiles_seconds * 1e3);
    }
    print_percentiles("frame", frame);
    print_percentiles("vertex", vertex);
    print_percentiles("set-up", setup);
    print_percentiles("tiles", tiles);
    return 0;
}
