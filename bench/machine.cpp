// STREAM-like bandwidth and vector FMA throughput (bench/machine.h).
#include "machine.h"

#include <memory>
#include <vector>

#include "base/huge_pages.h"
#include "base/parallel.h"
#include "shading/simd.h"

namespace phongref::bench {

namespace {

// Slices handed out by the pool: many more than threads, so a slow-to-wake worker cannot leave
// the pass to one core; each is 1 MiB per array, long enough to keep the prefetchers streaming.
constexpr int kSlices = 256;
constexpr size_t kSlice = kStreamElements / kSlices;
constexpr int kFmaChains = 12;
constexpr int kFmaItemsPerThread = 8;

struct Arrays {
    BigVector<double> a, b, c;  // huge pages: 768 MiB of 4 KiB first touches would take seconds here
    Arrays() : a(kStreamElements), b(kStreamElements), c(kStreamElements) {
        // First touch on the pool's threads, as the passes will use them.
        parallel_for(kSlices, 2, [&](int s, int) {
            for (size_t i = s * kSlice; i < (s + 1) * kSlice; ++i) a[i] = 1.0, b[i] = 2.0, c[i] = 0.0;
        });
    }
};

Arrays& arrays() {
    static Arrays arrays;
    return arrays;
}

}  // namespace

double stream_bytes(StreamKernel k) {
    const double per_element = (k == StreamKernel::copy || k == StreamKernel::scale) ? 16 : 24;
    return per_element * double(kStreamElements);
}

void stream_pass(StreamKernel k, int threads) {
    Arrays& A = arrays();
    double* __restrict a = A.a.data();
    double* __restrict b = A.b.data();
    double* __restrict c = A.c.data();
    const double q = 3.0;
    parallel_for(kSlices, threads, [&](int s, int) {
        const size_t first = s * kSlice, last = first + kSlice;
        switch (k) {
            case StreamKernel::copy:
                for (size_t i = first; i < last; ++i) c[i] = a[i];
                break;
            case StreamKernel::scale:
                for (size_t i = first; i < last; ++i) b[i] = q * c[i];
                break;
            case StreamKernel::add:
                for (size_t i = first; i < last; ++i) c[i] = a[i] + b[i];
                break;
            case StreamKernel::triad:
                for (size_t i = first; i < last; ++i) a[i] = b[i] + q * c[i];
                break;
        }
    });
}

double fma_pass_lane_fmas(int iterations) { return double(kVectorLanes) * kFmaChains * double(iterations); }

void fma_pass(int threads, int iterations) {
    const int items = threads * kFmaItemsPerThread, per_item = iterations / kFmaItemsPerThread;
    std::vector<float> sink(size_t(items) * 16);
    parallel_for(items, threads, [&](int item, int) {
        // acc -> 1 as it iterates (m = 1 - 2^-10, a = 2^-10): no overflow, no denormals.
        const f32x16 m = f32x16{} + (1.0f - 1.0f / 1024), add = f32x16{} + 1.0f / 1024;
        f32x16 acc[kFmaChains];
        for (int k = 0; k < kFmaChains; ++k) acc[k] = f32x16{} + float(k + item);
        for (int i = 0; i < per_item; ++i)
            for (int k = 0; k < kFmaChains; ++k) acc[k] = acc[k] * m + add;  // contracted to one FMA
        f32x16 sum = {};
        for (int k = 0; k < kFmaChains; ++k) sum += acc[k];
        store(&sink[size_t(item) * 16], sum);
    });
    asm volatile("" : : "r"(sink.data()) : "memory");
}

void frame_work(const FrameCounts& n, StageWork out[kStages]) {
    // Per vertex: reads position and normal (24 B); writes world position, StreamVertex, normal and
    // its 8 plane values (12 + 12 + 12 + 32 B). Per triangle: writes the material (4 B; set-up
    // reads the indices in place). Lane ops per vertex: clip position 16, outcode 17, the divide,
    // snap and depth in double 20 (x2), plane values 3.
    out[0] = {"vertex", n.vertices * (24 + 68) + n.triangles * 4, n.vertices * 76};
    // Reads each triangle's indices and material (16 B) and each vertex's StreamVertex and plane
    // values once (12 + 32 B); writes each drawn triangle's record, planes and one bin entry
    // (64 + 96 + 4 B). Lane ops: 50 per triangle (outcodes, area, orientation, box), 300 per
    // drawn triangle (one group of 8 planes in double, 136 lane ops x2, and its edges).
    out[1] = {"set-up", n.triangles * 16 + n.vertices * 44 + n.drawn * 164, n.triangles * 50 + n.drawn * 300};
    // Reads each drawn triangle's record, planes and bin entry once. Lane ops: 23 per coverage
    // fragment (edges and depth in int64 and float, four planes evaluated), 45 per shaded sample
    // (inputs, view vector, facing, the sum) and 45 per light for Blinn-Phong from a point light.
    out[2] = {"tiles, fragments", n.drawn * 164, n.fragments * 23 + n.shaded * (45 + 45 * n.lights)};
    // One sample per pixel: the resolve is the store of the RGB float colour.
    out[3] = {"resolve, store", n.pixels * 12, 0};
}

}  // namespace phongref::bench
