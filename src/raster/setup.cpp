#include "raster/setup.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "base/platform.h"  // the SIMD intrinsics on x86

namespace phongref {

namespace {

// A polygon vertex during clipping: clip position then the attributes, in one array of doubles,
// and which of the triangle's vertices it is (-1: made by the clipper). The clipper works in
// double: a triangle it clips can reach far beyond the view (a ground plane 1e6 across), and
// float clip positions of such vertices are off by |x| 2^-24, which moved the visible part of that
// plane by 1% (docs/stability.md, huge_triangles_near_plane).
constexpr int kMaxPolygon = 9;        // a triangle clipped by 6 planes has at most 3 + 6 vertices

struct ClipVertex {
    std::vector<double> v;  // 4 + stride
    int source = -1;
};
struct ClipPolygon {
    int count = 0;
    std::array<ClipVertex, kMaxPolygon + 1> v;
};

// Signed distance to plane p of the clip volume (inside where >= 0): near z + w, far w - z,
// and the guard-band planes G w +- x, G w +- y.
template <class T>
inline T plane_distance(int p, const T* c, T gx, T gy) {
    switch (p) {
        case 0: return c[2] + c[3];
        case 1: return c[3] - c[2];
        case 2: return gx * c[3] + c[0];
        case 3: return gx * c[3] - c[0];
        case 4: return gy * c[3] + c[1];
        default: return gy * c[3] - c[1];
    }
}

inline int outcode(const float* c, float gx, float gy) {
    int code = 0;
    for (int p = 0; p < 6; ++p)
        if (!(plane_distance(p, c, gx, gy) >= 0)) code |= 1 << p;
    return code;
}

// Sutherland-Hodgman against each plane in turn. Attributes interpolate linearly in clip
// space, which is what makes them perspective-correct after the divide.
void clip_polygon(ClipPolygon& poly, int stride, int planes, double gx, double gy) {
    const int n_values = 4 + stride;
    std::array<ClipVertex, kMaxPolygon + 1> out;
    for (int p = 0; p < 6; ++p) {
        if (!(planes & (1 << p)) || poly.count == 0) continue;
        int out_count = 0;
        for (int i = 0; i < poly.count; ++i) {
            const ClipVertex& a = poly.v[i];
            const ClipVertex& b = poly.v[(i + 1) % poly.count];
            const double da = plane_distance(p, a.v.data(), gx, gy), db = plane_distance(p, b.v.data(), gx, gy);
            if (da >= 0 && out_count <= kMaxPolygon) out[out_count++] = a;
            if ((da >= 0) != (db >= 0) && out_count <= kMaxPolygon) {
                const double t = da / (da - db);
                ClipVertex& q = out[out_count++];
                q.v.resize(n_values);
                q.source = -1;
                for (int k = 0; k < n_values; ++k) q.v[k] = a.v[k] + t * (b.v[k] - a.v[k]);
            }
        }
        for (int i = 0; i < out_count; ++i) std::swap(poly.v[i], out[i]);
        poly.count = out_count;
    }
}

// Top-left rule for the orientation used here (area2 > 0 in y-down sample space, which is
// clockwise on screen): a top edge is horizontal and runs towards +x; a left edge runs
// upwards (towards -y). Samples exactly on other edges belong to the neighbour.
inline bool is_top_left(int32_t ax, int32_t ay, int32_t bx, int32_t by) {
    return (ay == by && bx > ax) || by < ay;
}

// A set-up vertex: snapped position, and the values its triangle's planes pass through.
struct PlaneVertex {
    int32_t x, y;
    const float* values;  // plane_groups(stride) groups of kPlaneGroup
};

// The largest |snapped coordinate| set-up lets through: 2^28, the bound the edge functions are
// exact for (setup.h). The guard band keeps projected vertices within 2^27, but a vertex the
// clipper interpolates in float from coordinates near 1e12 can land far outside the band (its
// rounding is ~1e12 * 2^-24 in clip units, divided by a small w), and converting a double
// beyond int32's range to int32 is undefined behaviour (UBSan saw INT_MIN). Such a
// vertex is clamped to the limit: it stays at least 2^19 samples outside the image, so only the
// slope of a triangle that float clipping had already misplaced changes, and a NaN (which no
// loaded scene produces) becomes the limit too instead of an undefined conversion.
inline constexpr double kMaxSnapped = double(int64_t(1) << 28);

inline int32_t snap(double v) {
    // Round to the nearest 1/256 (floor(v + 1/2), inline: llround is a libm call per vertex).
    const double s = std::floor(v * double(kSubpixelOne) + 0.5);
    if (!(s >= -kMaxSnapped)) return int32_t(-kMaxSnapped);
    if (!(s <= kMaxSnapped)) return int32_t(kMaxSnapped);
    return int32_t(s);
}

// Copies `bytes` (a multiple of 32) to a 32-byte-aligned address, bypassing the cache where the
// machine can, in whole 64-byte lines where the address allows: this memory was last read by
// whichever thread ran its tiles, and taking the lines back from that core's cache cost set-up as
// much as its arithmetic.
inline void stream_copy(void* to, const void* from, size_t bytes) {
    char* d = static_cast<char*>(to);
    const char* f = static_cast<const char*>(from);
#ifdef __AVX__
    if (bytes >= 32 && reinterpret_cast<uintptr_t>(d) % 64 != 0) {
        _mm256_stream_si256(reinterpret_cast<__m256i*>(d), _mm256_loadu_si256(reinterpret_cast<const __m256i*>(f)));
        d += 32, f += 32, bytes -= 32;
    }
#ifdef __AVX512F__
    for (; bytes >= 64; d += 64, f += 64, bytes -= 64)
        _mm512_stream_si512(reinterpret_cast<__m512i*>(d), _mm512_loadu_si512(f));
#endif
    for (; bytes >= 32; d += 32, f += 32, bytes -= 32)
        _mm256_stream_si256(reinterpret_cast<__m256i*>(d), _mm256_loadu_si256(reinterpret_cast<const __m256i*>(f)));
#endif
    std::memcpy(d, f, bytes);
}

using f64x8 = double __attribute__((vector_size(64)));
using f32x8 = float __attribute__((vector_size(32)));

// The planes through (x_k, y_k, a_k), k = 0..2, eight at a time: the gradient solves
// g . (P_k - P_0) = a_k - a_0 for k = 1, 2 by Cramer's rule, whose determinant is area2, and
// the value is moved to the centre of sample (X0, Y0). Double keeps the cancellation in the
// gradient of a thin triangle harmless.
// Corners and plane values come as scalars (EdgeCorners), never as an array of vertex
// structs: copying those with 16-byte moves and reading fields back stalled store-to-load
// forwarding.
struct EdgeCorners {
    int32_t x0, y0, x1, y1, x2, y2;
};

// `stream`: straight to the chunk with streaming stores, else to a staging batch (Staged).
[[gnu::always_inline]] inline void store_planes(const EdgeCorners& v, const float* const* values_of, int groups,
                                                int64_t area2, int32_t X0, int32_t Y0, float* out, bool stream) {
    const double dx1 = double(v.x1) - v.x0, dy1 = double(v.y1) - v.y0;
    const double dx2 = double(v.x2) - v.x0, dy2 = double(v.y2) - v.y0;
    const double inv_area2 = 1.0 / double(area2);
    const double ox = double(X0) * kSubpixelOne + kSubpixelOne / 2 - v.x0;
    const double oy = double(Y0) * kSubpixelOne + kSubpixelOne / 2 - v.y0;
    for (int g = 0; g < groups; ++g) {
        auto values = [&](int k) {
            f32x8 a;
            __builtin_memcpy(&a, values_of[k] + kPlaneGroup * g, sizeof a);
            return __builtin_convertvector(a, f64x8);
        };
        const f64x8 a0 = values(0), u = values(1) - a0, w = values(2) - a0;
        const f64x8 gx = (u * dy2 - w * dy1) * inv_area2, gy = (w * dx1 - u * dx2) * inv_area2;
        const f32x8 c = __builtin_convertvector(a0 + gx * ox + gy * oy, f32x8);
        const f32x8 sx = __builtin_convertvector(gx * double(kSubpixelOne), f32x8);
        const f32x8 sy = __builtin_convertvector(gy * double(kSubpixelOne), f32x8);
        float* o = out + 3 * kPlaneGroup * g;
        if (stream) {
            stream_copy(o, &c, sizeof c);
            stream_copy(o + kPlaneGroup, &sx, sizeof sx);
            stream_copy(o + 2 * kPlaneGroup, &sy, sizeof sy);
        } else {
            __builtin_memcpy(o, &c, sizeof c);
            __builtin_memcpy(o + kPlaneGroup, &sx, sizeof sx);
            __builtin_memcpy(o + 2 * kPlaneGroup, &sy, sizeof sy);
        }
    }
}

// Where a triangle's record goes in the bins, kept beside the chunk so binning never reads back
// the records, which went out with streaming stores and are no longer in the cache. Most
// triangles of a dense mesh lie in one tile: for them `tile` is that tile and binning is one
// increment and one store. A triangle over several tiles has tile = kManyTiles and its tile
// rectangle in the chunk's list of those.
struct TileRect {
    int32_t x0, y0, x1, y1;
};
inline constexpr uint32_t kManyTiles = ~uint32_t(0);
struct BinPlan {
    std::vector<uint32_t> tile;   // per emitted triangle
    std::vector<TileRect> rects;  // per triangle with tile == kManyTiles, in input order
};

// A sample-space coordinate (>= 0, inside the image) to its tile column or row. With one sample
// per pixel, and any power-of-two --aa, the tile is 64 samples and this is a shift: the division
// it replaces was a tenth of set-up.
inline int32_t tile_of(int32_t v, const Viewport& vp) { return vp.tile == kTileSize ? v >> 6 : v / vp.tile; }
static_assert(kTileSize == 1 << 6);

// Whether a triangle whose sample box is at most 2 x 2 covers one of those samples. The edge
// functions are evaluated once at the box's first sample and stepped exactly, as coverage
// does, and the up to four results are combined without a branch: which of them a triangle of
// a dense mesh passes is close to random, and mispredicted branches were a third of set-up.
inline bool covers_a_sample_2x2(const EdgeCorners& c, const int32_t* bias, int32_t min_x, int32_t min_y, int32_t max_x,
                                int32_t max_y) {
    const int64_t half = kSubpixelOne / 2;
    const int64_t X = int64_t(min_x) * kSubpixelOne + half, Y = int64_t(min_y) * kSubpixelOne + half;
    const int32_t px[3] = {c.x0, c.x1, c.x2}, py[3] = {c.y0, c.y1, c.y2};
    int64_t e00[3], e10[3], e01[3], e11[3];
    for (int k = 0; k < 3; ++k) {
        const int j = (k + 1) % 3;
        const int64_t ex = int64_t(px[j] - px[k]), ey = int64_t(py[j] - py[k]);
        e00[k] = ex * (Y - py[k]) - ey * (X - px[k]) + bias[k];
        e10[k] = e00[k] - ey * kSubpixelOne;
        e01[k] = e00[k] + ex * kSubpixelOne;
        e11[k] = e01[k] - ey * kSubpixelOne;
    }
    // A sample is covered where no edge function is negative: the sign bit of their OR is clear.
    const int64_t out00 = e00[0] | e00[1] | e00[2], out10 = e10[0] | e10[1] | e10[2];
    const int64_t out01 = e01[0] | e01[1] | e01[2], out11 = e11[0] | e11[1] | e11[2];
    const int64_t wide = -int64_t(max_x > min_x), tall = -int64_t(max_y > min_y);  // all ones or 0
    // A sample outside the box counts as outside: its OR is forced negative.
    const int64_t all_out = out00 & (out10 | ~wide) & (out01 | ~tall) & (out11 | ~(wide & tall));
    return all_out >= 0;
}

// The record's 64 bytes to a 64-byte-aligned address, built in registers (a record assembled
// field by field on the stack and read back as vectors waited for store forwarding).
inline void store_record(SetupTriangle* to, const EdgeCorners& c, const int32_t* bias, int32_t material, int32_t min_x,
                         int32_t min_y, int32_t max_x, int32_t max_y, bool stream) {
    static_assert(sizeof(SetupTriangle) == 64 && offsetof(SetupTriangle, max_y) == 52);
#ifdef __AVX__
    const __m256i lo = _mm256_setr_epi32(c.x0, c.x1, c.x2, c.y0, c.y1, c.y2, bias[0], bias[1]);
    const __m256i hi = _mm256_setr_epi32(bias[2], material, min_x, min_y, max_x, max_y, 0, 0);
    if (stream) {
        _mm256_stream_si256(reinterpret_cast<__m256i*>(to), lo);
        _mm256_stream_si256(reinterpret_cast<__m256i*>(to) + 1, hi);
    } else {
        _mm256_store_si256(reinterpret_cast<__m256i*>(to), lo);
        _mm256_store_si256(reinterpret_cast<__m256i*>(to) + 1, hi);
    }
#else
    (void)stream;
    *to = SetupTriangle{{c.x0, c.x1, c.x2}, {c.y0, c.y1, c.y2}, {bias[0], bias[1], bias[2]}, material,
                        min_x, min_y, max_x, max_y};
#endif
}

// Where records and planes go. Batched (large chunks): built in a batch that stays in L1 and
// copied to the chunk a batch at a time with streaming stores of whole cache lines; written one
// triangle at a time with 32-byte streaming stores, the stores were half of emitting a triangle
// of the 1M-triangle frame. Direct (smaller chunks): streamed to the chunk per triangle, which
// measured faster there (bench/README.md, issue 25).
template <bool kBatched>
struct Staged;

// Direct: the chunk's vectors are sized to their capacity up front, written through these
// pointers and trimmed to the n written at flush. Trivially copyable, so that emit_range can
// keep it in registers: per-triangle emplace_back and resize reloaded the vectors' pointers
// after every streaming store (a store through a vector type may alias them).
template <>
struct Staged<false> {
    static constexpr bool stream = true;  // the stores of one triangle
    SetupChunk* chunk;
    int floats;  // plane_floats(stride)
    size_t n = 0, capacity = 0;
    SetupTriangle* record_base = nullptr;
    float* plane_base = nullptr;
    Staged(SetupChunk& c, int plane_floats) : chunk(&c), floats(plane_floats), n(c.triangles.size()) {
        reserve(std::max<size_t>({c.triangles.capacity(), n, 64}));
    }
    void reserve(size_t triangles) {
        capacity = triangles;
        chunk->triangles.resize(capacity);  // default-initialised: nothing is written
        chunk->planes.resize(capacity * size_t(floats));
        record_base = chunk->triangles.data();
        plane_base = chunk->planes.data();
    }
    SetupTriangle* record() {
        if (n == capacity) reserve(2 * capacity);
        return record_base + n;
    }
    float* plane_slot() { return plane_base + n * size_t(floats); }
    void done() { ++n; }
    void flush() {
        chunk->triangles.resize(n);
        chunk->planes.resize(n * size_t(floats));
        capacity = n;
    }
};

template <>
struct Staged<true> {
    static constexpr int kBatch = 32;  // a batch's planes are whole lines: 32 x 96 bytes per group
    static constexpr bool stream = false;  // the stores of one triangle
    SetupChunk& chunk;
    int floats;  // plane_floats(stride)
    int n = 0;
    alignas(64) SetupTriangle records[kBatch];
    BigVector<float> planes;
    Staged(SetupChunk& c, int plane_floats) : chunk(c), floats(plane_floats), planes(size_t(kBatch) * plane_floats) {}
    SetupTriangle* record() { return &records[n]; }
    float* plane_slot() { return &planes[size_t(n) * floats]; }
    void done() {
        if (++n == kBatch) flush();
    }
    void flush() {
        const size_t r = chunk.triangles.size(), p = chunk.planes.size();
        chunk.triangles.resize(r + n);
        chunk.planes.resize(p + size_t(n) * floats);
        stream_copy(&chunk.triangles[r], records, size_t(n) * sizeof(SetupTriangle));
        stream_copy(&chunk.planes[p], planes.data(), size_t(n) * floats * sizeof(float));
        n = 0;
    }
};

// A snapped triangle's shape as set-up tests it: area2 (stored sign), the covered sample box
// (inclusive, inside the image), its corners reordered so area2 > 0, and the top-left biases.
struct TriangleShape {
    int64_t area2;         // as snapped: < 0 for a front face
    int32_t min_x, min_y, max_x, max_y;
    EdgeCorners c;         // area2 > 0 order: a front face swaps its second and third vertices
    int32_t bias[3];
    bool front;
};

[[gnu::always_inline]] inline TriangleShape triangle_shape(int32_t ax, int32_t ay, int32_t bx, int32_t by, int32_t cx,
                                                          int32_t cy, const Viewport& vp) {
    TriangleShape s;
    s.area2 = int64_t(bx - ax) * (cy - ay) - int64_t(by - ay) * (cx - ax);
    // Samples whose centre (i + 1/2) lies within the snapped bounding box: ceil((b - 1/2) / 256)
    // and floor((b - 1/2) / 256) as arithmetic shifts, which round towards -infinity.
    const int32_t bx0 = std::min({ax, bx, cx}), bx1 = std::max({ax, bx, cx});
    const int32_t by0 = std::min({ay, by, cy}), by1 = std::max({ay, by, cy});
    const int64_t half = kSubpixelOne / 2;
    s.min_x = int32_t(std::max<int64_t>(0, (bx0 - half + kSubpixelOne - 1) >> kSubpixelBits));
    s.min_y = int32_t(std::max<int64_t>(0, (by0 - half + kSubpixelOne - 1) >> kSubpixelBits));
    s.max_x = int32_t(std::min<int64_t>(vp.width - 1, (bx1 - half) >> kSubpixelBits));
    s.max_y = int32_t(std::min<int64_t>(vp.height - 1, (by1 - half) >> kSubpixelBits));
    // Counter-clockwise in NDC (y up) is a front face; in y-down sample space it has area2 < 0.
    s.front = s.area2 < 0;
    s.c = EdgeCorners{ax, ay, s.front ? cx : bx, s.front ? cy : by, s.front ? bx : cx, s.front ? by : cy};
    s.bias[0] = -int32_t(!is_top_left(s.c.x0, s.c.y0, s.c.x1, s.c.y1));
    s.bias[1] = -int32_t(!is_top_left(s.c.x1, s.c.y1, s.c.x2, s.c.y2));
    s.bias[2] = -int32_t(!is_top_left(s.c.x2, s.c.y2, s.c.x0, s.c.y0));
    return s;
}

// Whether set-up keeps a triangle: not degenerate after snapping, not a culled back face, a
// non-empty sample box, and, for a box of at most 2 x 2 sample centres (most triangles of a
// dense mesh), one of those samples covered (the exact test, so that one covering none costs no
// planes, bins or coverage work).
inline bool keeps_triangle(const TriangleShape& s, bool cull_back_faces) {
    if (s.area2 == 0 || (s.area2 > 0 && cull_back_faces) || s.min_x > s.max_x || s.min_y > s.max_y) return false;
    const bool small = s.max_x - s.min_x <= 1 && s.max_y - s.min_y <= 1;
    return !small || covers_a_sample_2x2(s.c, s.bias, s.min_x, s.min_y, s.max_x, s.max_y);
}

// Chunks of at least this many triangles are tested eight at a time in a first pass (keeps_8)
// before any record is made. render.cpp makes such chunks only for frames above 262,144
// triangles, dense meshes where about half the triangles cover no sample and the tests taken
// one by one were mispredicted branches; on the 20k-triangle frame (96% kept, chunks of 2048)
// the first pass cost more than it saved (bench/README.md, issue 25).
inline constexpr size_t kFirstPassTriangles = 4096;

#if defined(__AVX512F__) && defined(__AVX512VL__) && defined(__AVX512DQ__)
// keeps_triangle for the eight triangles t .. t + 7 of the stream at once (one int64 lane
// each, the same integer operations, so the same decisions) and the rule for those crossing
// the clip volume (kept for the clipper unless wholly outside one plane): bit i of the result
// is triangle t + i.
using i64x8 = int64_t __attribute__((vector_size(64)));
using i32x8 = int32_t __attribute__((vector_size(32)));
using u32x8 = uint32_t __attribute__((vector_size(32)));
using i32x16 = int32_t __attribute__((vector_size(64)));
// tri: triangle t's three indices in its run, offset: the run's vertex offset.
inline uint32_t keeps_8(const VertexStream& s, const uint32_t* tri, uint32_t offset, const Viewport& vp,
                        bool cull_back_faces) {
    static_assert(sizeof(StreamVertex) == 12 && offsetof(StreamVertex, y) == 4 &&
                  offsetof(StreamVertex, outcode) == 8);
    // The 24 indices of the eight triangles from three loads, vertex k of lane i being index
    // 3 i + k; the vertices' x and y as one 8-byte gather, their outcodes as a 4-byte one.
    i32x8 part[3];
    __builtin_memcpy(part, tri, sizeof part);
    const i32x16 first16 =
        __builtin_shufflevector(part[0], part[1], 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    const i32x16 last8 = __builtin_shufflevector(part[2], part[2], 0, 1, 2, 3, 4, 5, 6, 7, 0, 1, 2, 3, 4, 5, 6, 7);
    const i32x8 vertex_of[3] = {__builtin_shufflevector(first16, last8, 0, 3, 6, 9, 12, 15, 18, 21),
                                __builtin_shufflevector(first16, last8, 1, 4, 7, 10, 13, 16, 19, 22),
                                __builtin_shufflevector(first16, last8, 2, 5, 8, 11, 14, 17, 20, 23)};
    const int* screen = reinterpret_cast<const int*>(s.screen.data());
    i64x8 x[3], y[3], out_any = {}, out_all = ~i64x8{};
    for (int k = 0; k < 3; ++k) {
        const i64x8 vertex = __builtin_convertvector(u32x8(vertex_of[k]) + offset, i64x8);
        const __m512i at = __m512i(vertex + (vertex << 1));  // 3 ints per StreamVertex
        const i64x8 xy = i64x8(_mm512_mask_i64gather_epi64(_mm512_setzero_si512(), 0xff, at, screen, 4));
        x[k] = (xy << 32) >> 32;  // the low int32, sign-extended (x86 is little-endian)
        y[k] = xy >> 32;
        const __m256i code = _mm512_mask_i64gather_epi32(_mm256_setzero_si256(), 0xff, at, screen + 2, 4);
        out_any |= __builtin_convertvector(u32x8(code), i64x8);
        out_all &= __builtin_convertvector(u32x8(code), i64x8);
    }
    const i64x8 ax = x[0], ay = y[0], bx = x[1], by = y[1], cx = x[2], cy = y[2];
    const i64x8 area2 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
    auto vmin = [](i64x8 a, i64x8 b) { return a < b ? a : b; };
    auto vmax = [](i64x8 a, i64x8 b) { return a > b ? a : b; };
    const i64x8 zero = {}, half = zero + kSubpixelOne / 2;
    const i64x8 min_x = vmax(zero, (vmin(ax, vmin(bx, cx)) - half + (kSubpixelOne - 1)) >> kSubpixelBits);
    const i64x8 min_y = vmax(zero, (vmin(ay, vmin(by, cy)) - half + (kSubpixelOne - 1)) >> kSubpixelBits);
    const i64x8 max_x = vmin(zero + (vp.width - 1), (vmax(ax, vmax(bx, cx)) - half) >> kSubpixelBits);
    const i64x8 max_y = vmin(zero + (vp.height - 1), (vmax(ay, vmax(by, cy)) - half) >> kSubpixelBits);
    const i64x8 small = (max_x - min_x <= 1) & (max_y - min_y <= 1);
    const i64x8 culled = cull_back_faces ? area2 > 0 : zero;
    i64x8 inside_kept = (area2 != 0) & ~culled & (min_x <= max_x) & (min_y <= max_y);
    // covers_a_sample_2x2, lane by lane, where a lane is small; bias -1 where an edge is not
    // top-left (is_top_left). Groups of large triangles (coarse meshes) skip it.
    if (_mm512_movepi64_mask(__m512i(small & inside_kept & (out_any == 0))) != 0) {
        const i64x8 front = area2 < 0;
        const i64x8 px[3] = {ax, front ? cx : bx, front ? bx : cx}, py[3] = {ay, front ? cy : by, front ? by : cy};
        const i64x8 X = min_x * kSubpixelOne + half, Y = min_y * kSubpixelOne + half;
        i64x8 out00 = zero, out10 = zero, out01 = zero, out11 = zero;
        for (int k = 0; k < 3; ++k) {
            const int j = (k + 1) % 3;
            const i64x8 top_left = ((py[k] == py[j]) & (px[j] > px[k])) | (py[j] < py[k]);
            const i64x8 ex = px[j] - px[k], ey = py[j] - py[k];
            const i64x8 e00 = ex * (Y - py[k]) - ey * (X - px[k]) + ~top_left;
            const i64x8 e10 = e00 - ey * kSubpixelOne, e01 = e00 + ex * kSubpixelOne, e11 = e01 - ey * kSubpixelOne;
            out00 |= e00;
            out10 |= e10;
            out01 |= e01;
            out11 |= e11;
        }
        const i64x8 wide = max_x > min_x, tall = max_y > min_y;
        const i64x8 all_out = out00 & (out10 | ~wide) & (out01 | ~tall) & (out11 | ~(wide & tall));
        inside_kept &= ~small | (all_out >= 0);
    }
    const i64x8 kept = out_any == 0 ? inside_kept : i64x8(out_all == 0);  // Clang types the comparison as long long lanes
    return _mm512_movepi64_mask(__m512i(kept));
}
#endif

// Record, planes and bin plan of a triangle keeps_triangle accepted.
template <class Out>
[[gnu::always_inline]] inline void emit_kept(const TriangleShape& s, const float* const* vertex_values, int stride,
                                             const Viewport& vp, int32_t material, Out& out, BinPlan& plan) {
    const TileRect r{tile_of(s.min_x, vp), tile_of(s.min_y, vp), tile_of(s.max_x, vp), tile_of(s.max_y, vp)};
    if (r.x0 == r.x1 && r.y0 == r.y1) {
        plan.tile.push_back(uint32_t(r.y0 * vp.tiles_x + r.x0));
    } else {
        plan.tile.push_back(kManyTiles);
        plan.rects.push_back(r);
    }
    store_record(out.record(), s.c, s.bias, material, s.min_x, s.min_y, s.max_x, s.max_y, out.stream);
    const float* values[3] = {vertex_values[0], s.front ? vertex_values[2] : vertex_values[1],
                              s.front ? vertex_values[1] : vertex_values[2]};
    store_planes(s.c, values, plane_groups(stride), s.front ? -s.area2 : s.area2, s.min_x, s.min_y, out.plane_slot(),
                 out.stream);
    out.done();
}

// A triangle of a clipped polygon's fan: tested and, if kept, emitted.
template <class Out>
void emit_triangle(const PlaneVertex* in, int stride, const Viewport& vp, bool cull_back_faces, int32_t material,
                   Out& out, BinPlan& plan) {
    const TriangleShape s = triangle_shape(in[0].x, in[0].y, in[1].x, in[1].y, in[2].x, in[2].y, vp);
    if (!keeps_triangle(s, cull_back_faces)) return;
    const float* values[3] = {in[0].values, in[1].values, in[2].values};
    emit_kept(s, values, stride, vp, material, out, plan);
}

// Counting sort of the chunk's triangles into tiles, input order kept within each tile.
void bin_triangles(const Viewport& vp, const BinPlan& plan, SetupChunk& chunk) {
    const int tiles = vp.tiles_x * vp.tiles_y;
    chunk.bin_begin.assign(tiles + 1, 0);
    uint32_t* count = chunk.bin_begin.data() + 1;
    for (uint32_t t : plan.tile)
        if (t != kManyTiles) ++count[t];
    for (const TileRect& r : plan.rects)
        for (int ty = r.y0; ty <= r.y1; ++ty)
            for (int tx = r.x0; tx <= r.x1; ++tx) ++count[ty * vp.tiles_x + tx];
    for (int i = 0; i < tiles; ++i) chunk.bin_begin[i + 1] += chunk.bin_begin[i];
    chunk.bin_items.resize(chunk.bin_begin[tiles]);
    std::vector<uint32_t> fill(chunk.bin_begin.begin(), chunk.bin_begin.end() - 1);
    uint32_t* items = chunk.bin_items.data();
    const TileRect* rect = plan.rects.data();
    for (uint32_t i = 0; i < plan.tile.size(); ++i) {
        if (plan.tile[i] != kManyTiles) {
            items[fill[plan.tile[i]]++] = i;
            continue;
        }
        for (int ty = rect->y0; ty <= rect->y1; ++ty)
            for (int tx = rect->x0; tx <= rect->x1; ++tx) items[fill[ty * vp.tiles_x + tx]++] = i;
        ++rect;
    }
}

// The perspective divide and viewport transform of a clip position inside the guard band.
template <class T>
ScreenVertex project(const T* c, const Viewport& vp) {
    const double inv_w = 1.0 / double(c[3]);
    ScreenVertex s;
    s.x = snap((double(c[0]) * inv_w * 0.5 + 0.5) * vp.width);
    s.y = snap((0.5 - double(c[1]) * inv_w * 0.5) * vp.height);
    s.z = float(double(c[2]) * inv_w);
    s.inv_w = float(inv_w);
    return s;
}

}  // namespace

void plane_values(const ScreenVertex& v, const float* attr, int stride, float* out) {
    out[kPlaneDepth] = v.z;
    out[kPlaneInvW] = v.inv_w;
    for (int j = 0; j < stride; ++j) out[kPlaneFirstAttribute + j] = attr[j] * v.inv_w;
    for (int k = plane_count(stride); k < kPlaneGroup * plane_groups(stride); ++k) out[k] = 0.0f;
}

ScreenVertex screen_vertex(const float* c, const Viewport& vp) {
    // Guard band in NDC units: |x/w| <= gx keeps sample coordinates within +-kGuardBandSamples.
    const float gx = float(kGuardBandSamples / vp.width), gy = float(kGuardBandSamples / vp.height);
    const uint32_t code = uint32_t(outcode(c, gx, gy));
    if (code != 0) return {0, 0, 0, 0, code};
    return project(c, vp);
}

namespace {

// The clipper's buffers, kept over a chunk so that each clipped triangle reuses them.
struct ClipScratch {
    ClipPolygon poly;
    std::vector<float> clipped_values, attr_f;
};

// A triangle crossing the near or far plane or the guard band (outcodes `planes`): clipped in
// double from the world positions, the polygon fanned, each fan triangle tested and emitted.
template <class Out>
[[gnu::noinline]] void clip_and_emit(const VertexStream& s, const Viewport& vp, bool cull_back_faces,
                                     const uint32_t* idx, const StreamVertex* const* sv, int planes,
                                     int32_t material, ClipScratch& scratch, Out& staged, BinPlan& plan) {
    const int stride = s.stride;
    const float gx = float(kGuardBandSamples / vp.width), gy = float(kGuardBandSamples / vp.height);
    const size_t nv = size_t(kPlaneGroup) * plane_groups(stride);
    ClipPolygon& poly = scratch.poly;
    std::vector<float>& clipped_values = scratch.clipped_values;
    std::vector<float>& attr_f = scratch.attr_f;
    poly.count = 3;
    for (int k = 0; k < 3; ++k) {
        ClipVertex& cv = poly.v[k];
        cv.v.resize(size_t(4 + stride));
        cv.source = k;
        const float* w = &s.world[3 * idx[k]];
        const double* m = s.view_projection;
        for (int r = 0; r < 4; ++r)
            cv.v[r] = m[4 * r] * w[0] + m[4 * r + 1] * w[1] + m[4 * r + 2] * w[2] + m[4 * r + 3];
        const float* a = &s.attr[size_t(stride) * idx[k]];
        for (int j = 0; j < stride; ++j) cv.v[4 + j] = a[j];
    }
    clip_polygon(poly, stride, planes, gx, gy);
    if (poly.count < 3) return;
    PlaneVertex pv[kMaxPolygon + 1];
    clipped_values.resize(nv * poly.count);
    attr_f.resize(size_t(stride));
    for (int k = 0; k < poly.count; ++k) {
        const ClipVertex& cv = poly.v[k];
        // A vertex of the triangle inside every plane keeps the position and values its
        // neighbours share (the vertex stage's), so that the mesh stays watertight.
        if (cv.source >= 0 && sv[cv.source]->outcode == 0) {
            pv[k] = {sv[cv.source]->x, sv[cv.source]->y, &s.plane_values[nv * idx[cv.source]]};
            continue;
        }
        const ScreenVertex p = project(cv.v.data(), vp);
        for (int j = 0; j < stride; ++j) attr_f[j] = float(cv.v[4 + j]);
        plane_values(p, attr_f.data(), stride, &clipped_values[nv * k]);
        pv[k] = {p.x, p.y, &clipped_values[nv * k]};
    }
    for (int k = 1; k + 1 < poly.count; ++k) {
        const PlaneVertex fan[3] = {pv[0], pv[k], pv[k + 1]};
        emit_triangle(fan, stride, vp, cull_back_faces, material, staged, plan);
    }
}

// The index runs (TriangleIndices) of a stream walked in triangle order, from a chunk's first
// triangle on.
struct RunCursor {
    const IndexRun* next;  // the run after `run`, or `end`
    const IndexRun* end;
    IndexRun run;
    size_t run_end;  // the first triangle past `run`
    RunCursor(const TriangleIndices& ti, size_t first) {
        if (ti.runs.empty()) {
            next = end = nullptr;
            run = IndexRun{0, ti.own.data(), 0};
            run_end = SIZE_MAX;
            return;
        }
        end = ti.runs.data() + ti.runs.size();
        // The last run starting at or before `first` (empty runs before it skipped).
        next = std::upper_bound(ti.runs.data(), end, first, [](size_t t, const IndexRun& r) { return t < r.first; });
        run = next[-1];
        run_end = next == end ? SIZE_MAX : next->first;
    }
    // Moves to the run holding triangle t (at or after the current one).
    [[gnu::always_inline]] void seek(size_t t) {
        while (t >= run_end) {
            run = *next++;
            run_end = next == end ? SIZE_MAX : next->first;
        }
    }
    // Triangle t's stream vertex indices (t in the current run).
    [[gnu::always_inline]] void indices(size_t t, uint32_t* idx) const {
        const uint32_t* raw = run.indices + 3 * (t - run.first);
        for (int k = 0; k < 3; ++k) idx[k] = raw[k] + run.vertex_offset;
    }
};

// Records, planes and bin plan of triangles [first, last) (kFirstPass: of the kept[0 ..
// kept_count) that the first pass kept, already tested), clipping those that cross the clip volume.
template <bool kFirstPass>
void emit_range(const VertexStream& s, const Viewport& vp, bool cull_back_faces, size_t first, size_t last,
                const uint32_t* kept, size_t kept_count, SetupChunk& chunk, BinPlan& plan) {
    const int stride = s.stride;
    ClipScratch clip;
    const size_t nv = size_t(kPlaneGroup) * plane_groups(stride);
    Staged<kFirstPass> staged(chunk, plane_floats(stride));
    const size_t count = kFirstPass ? kept_count : last - first;
    // Run by run (TriangleIndices), so that the loop over a run's triangles holds only its
    // indices' address and vertex offset.
    RunCursor runs(s.triangles, first);
    for (size_t n = 0; n < count;) {
        runs.seek(kFirstPass ? kept[n] : first + n);
        const size_t run_end = runs.run_end;
        const size_t n_end = kFirstPass ? size_t(std::lower_bound(kept + n, kept + count, run_end) - kept)
                                        : std::min(count, run_end - first);
        const uint32_t* run_indices = runs.run.indices;
        const size_t run_first = runs.run.first;
        const uint32_t offset = runs.run.vertex_offset;
        for (; n < n_end; ++n) {
            const size_t t = kFirstPass ? kept[n] : first + n;
            const uint32_t* raw = run_indices + 3 * (t - run_first);
            const uint32_t idx[3] = {raw[0] + offset, raw[1] + offset, raw[2] + offset};
            const StreamVertex* sv[3] = {&s.screen[idx[0]], &s.screen[idx[1]], &s.screen[idx[2]]};
            const uint32_t o0 = sv[0]->outcode, o1 = sv[1]->outcode, o2 = sv[2]->outcode;
            if (!kFirstPass && (o0 & o1 & o2)) continue;  // wholly outside one plane
            const int32_t material = s.triangle_material[t];
            if ((o0 | o1 | o2) == 0) {
                const TriangleShape shape =
                    triangle_shape(sv[0]->x, sv[0]->y, sv[1]->x, sv[1]->y, sv[2]->x, sv[2]->y, vp);
                if (!kFirstPass && !keeps_triangle(shape, cull_back_faces)) continue;
                const float* values[3] = {&s.plane_values[nv * idx[0]], &s.plane_values[nv * idx[1]],
                                          &s.plane_values[nv * idx[2]]};
                emit_kept(shape, values, stride, vp, material, staged, plan);
                continue;
            }
            // Crosses the near or far plane or the guard band (rare): out of line, so that its
            // locals do not take the registers of the loop above (set-up spilled to the stack),
            // with copies of the indices and vertices, whose addresses the loop never takes.
            const uint32_t clip_idx[3] = {idx[0], idx[1], idx[2]};
            const StreamVertex* clip_sv[3] = {sv[0], sv[1], sv[2]};
            if constexpr (kFirstPass) {
                clip_and_emit(s, vp, cull_back_faces, clip_idx, clip_sv, int(o0 | o1 | o2), material, clip, staged,
                              plan);
            } else {
                // A copy goes out of line, so that `staged` itself never has its address taken.
                Staged<false> out = staged;
                clip_and_emit(s, vp, cull_back_faces, clip_idx, clip_sv, int(o0 | o1 | o2), material, clip, out, plan);
                staged = out;
            }
        }
    }
    staged.flush();
}

}  // namespace

void setup_chunk(const VertexStream& s, const Viewport& vp, bool cull_back_faces, size_t first, size_t last,
                 SetupChunk& chunk) {
    chunk.triangles.clear();
    chunk.planes.clear();
    chunk.triangles.reserve(last - first);
    chunk.planes.reserve((last - first) * size_t(plane_floats(s.stride)));
    BinPlan plan;
    plan.tile.reserve(last - first);
    // Pass 1 on large chunks, without a branch per triangle: the triangles set-up keeps (those
    // wholly inside the clip volume tested in full, those crossing it kept for the clipper), in
    // input order. Smaller chunks test each triangle in the loop below.
    std::vector<uint32_t> kept;
    size_t kept_count = 0;
    const bool first_pass = last - first >= kFirstPassTriangles;
    if (first_pass) {
        kept.resize(last - first);
        // Run by run: eight triangles at a time within a run, the rest one by one.
        RunCursor runs(s.triangles, first);
        for (size_t t = first; t < last;) {
            runs.seek(t);
            const size_t run_last = std::min(last, runs.run_end);
#if defined(__AVX512F__) && defined(__AVX512VL__) && defined(__AVX512DQ__)
            const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
            for (; t + 8 <= run_last; t += 8) {
                const uint32_t mask = keeps_8(s, runs.run.indices + 3 * (t - runs.run.first), runs.run.vertex_offset,
                                              vp, cull_back_faces);
                _mm256_mask_compressstoreu_epi32(&kept[kept_count], __mmask8(mask),
                                                 _mm256_add_epi32(_mm256_set1_epi32(int32_t(t)), lane));
                kept_count += size_t(__builtin_popcount(mask));
            }
#endif
            for (; t < run_last; ++t) {
                uint32_t idx[3];
                runs.indices(t, idx);
                const StreamVertex &v0 = s.screen[idx[0]], &v1 = s.screen[idx[1]], &v2 = s.screen[idx[2]];
                const TriangleShape shape = triangle_shape(v0.x, v0.y, v1.x, v1.y, v2.x, v2.y, vp);
                const bool keep = (v0.outcode | v1.outcode | v2.outcode) == 0
                                      ? keeps_triangle(shape, cull_back_faces)
                                      : (v0.outcode & v1.outcode & v2.outcode) == 0;  // not wholly outside one plane
                kept[kept_count] = uint32_t(t);
                kept_count += keep;
            }
        }
    }
    if (first_pass)
        emit_range<true>(s, vp, cull_back_faces, first, last, kept.data(), kept_count, chunk, plan);
    else
        emit_range<false>(s, vp, cull_back_faces, first, last, nullptr, 0, chunk, plan);
    streaming_store_fence();  // the streaming stores above are visible before the tiles read them
    bin_triangles(vp, plan, chunk);
}

}  // namespace phongref
