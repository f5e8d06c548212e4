// What this machine allows, measured: STREAM-like memory bandwidth (copy, scale, add, triad over
// arrays far larger than the caches) and the vector FMA rate on the widest type the build uses
// (f32x16, src/shading/simd.h). phongref_bench turns them into each stage's least time (bench/README.md).
// Not for: timing phongref itself (render_bench.cpp does that).
#pragma once
#include <cstddef>

namespace phongref::bench {

enum class StreamKernel { copy, scale, add, triad };

// Doubles per array: 3 arrays of 256 MiB, 768 MiB in all: beyond every cache this VM reports
// (getconf LEVEL3_CACHE_SIZE: 508 MiB for the socket; a core's own share is far smaller), so
// every pass streams from memory.
inline constexpr size_t kStreamElements = size_t(1) << 25;

// Bytes a pass counts, as STREAM counts them (reads + writes, no write-allocate): copy and scale
// 16 per element, add and triad 24.
double stream_bytes(StreamKernel k);
// One pass of the kernel over the arrays on `threads` threads of the pool (base/parallel.h).
void stream_pass(StreamKernel k, int threads);

// Lane FMAs each thread does in fma_pass(threads, iterations): 16 lanes x 12 chains x iterations.
double fma_pass_lane_fmas(int iterations);
// `iterations` steps of 12 independent f32x16 chains acc = acc * m + a on each of `threads`
// threads (enough chains to cover the FMA latency, so the units' throughput is what bounds it).
void fma_pass(int threads, int iterations);

// What one frame of the benchmark scenes is made of (Phong shading, one sample per pixel).
struct FrameCounts {
    double vertices = 0, triangles = 0;  // into the vertex stage
    double drawn = 0;                    // triangles set-up keeps (RenderStats::triangles_drawn)
    double fragments = 0;                // samples that pass a coverage test, overdraw included
    double shaded = 0;                   // samples lit once each (covered at the end of their tile)
    double pixels = 0, lights = 0;
};
// The least work of each stage: bytes to or from memory and f32 lane operations (a double
// lane counts two), as bench/README.md ("The limit") derives them.
struct StageWork {
    const char* stage;
    double bytes, lane_ops;
};
inline constexpr int kStages = 4;  // vertex, set-up, tiles and fragments, resolve and store
void frame_work(const FrameCounts& n, StageWork out[kStages]);

}  // namespace phongref::bench
