#include "raster/setup.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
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

// 32 bytes to a 32-byte-aligned address, bypassing the cache where the machine can.
inline void stream_store(float* to, const void* from) {
#ifdef __AVX__
    _mm256_stream_ps(to, _mm256_loadu_ps(static_cast<const float*>(from)));
#else
    std::memcpy(to, from, 32);
#endif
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

void store_planes(const EdgeCorners& v, const float* const* values_of, int groups, int64_t area2, int32_t X0, int32_t Y0,
                  float* out) {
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
        // Streaming stores: this memory was last read by whichever thread ran its tiles, and
        // taking the lines back from that core's cache cost set-up as much as its arithmetic.
        float* o = out + 3 * kPlaneGroup * g;
        stream_store(o, &c);
        stream_store(o + kPlaneGroup, &sx);
        stream_store(o + 2 * kPlaneGroup, &sy);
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
inline void stream_record(SetupTriangle* to, const EdgeCorners& c, const int32_t* bias, int32_t material, int32_t min_x,
                          int32_t min_y, int32_t max_x, int32_t max_y) {
    static_assert(sizeof(SetupTriangle) == 64 && offsetof(SetupTriangle, max_y) == 52);
#ifdef __AVX__
    const __m256i lo = _mm256_setr_epi32(c.x0, c.x1, c.x2, c.y0, c.y1, c.y2, bias[0], bias[1]);
    const __m256i hi = _mm256_setr_epi32(bias[2], material, min_x, min_y, max_x, max_y, 0, 0);
    _mm256_stream_si256(reinterpret_cast<__m256i*>(to), lo);
    _mm256_stream_si256(reinterpret_cast<__m256i*>(to) + 1, hi);
#else
    *to = SetupTriangle{{c.x0, c.x1, c.x2}, {c.y0, c.y1, c.y2}, {bias[0], bias[1], bias[2]}, material,
                        min_x, min_y, max_x, max_y};
#endif
}

void emit_triangle(const PlaneVertex* in, int stride, const Viewport& vp, bool cull_back_faces, int32_t material,
                   SetupChunk& chunk, BinPlan& plan) {
    const int32_t ax = in[0].x, ay = in[0].y, bx = in[1].x, by = in[1].y, cx = in[2].x, cy = in[2].y;
    int64_t area2 = int64_t(bx - ax) * (cy - ay) - int64_t(by - ay) * (cx - ax);
    if (area2 == 0) return;  // degenerate after snapping: covers no sample
    // Counter-clockwise in NDC (y up) is a front face; in y-down sample space it has area2 < 0.
    if (area2 > 0 && cull_back_faces) return;
    // Samples whose centre (i + 1/2) lies within the snapped bounding box; most triangles of a
    // dense mesh cover none and stop here, before their record is written. ceil((b - 1/2) / 256)
    // and floor((b - 1/2) / 256) as arithmetic shifts, which round towards -infinity.
    const int32_t bx0 = std::min({ax, bx, cx}), bx1 = std::max({ax, bx, cx});
    const int32_t by0 = std::min({ay, by, cy}), by1 = std::max({ay, by, cy});
    const int64_t half = kSubpixelOne / 2;
    const int32_t min_x = int32_t(std::max<int64_t>(0, (bx0 - half + kSubpixelOne - 1) >> kSubpixelBits));
    const int32_t min_y = int32_t(std::max<int64_t>(0, (by0 - half + kSubpixelOne - 1) >> kSubpixelBits));
    const int32_t max_x = int32_t(std::min<int64_t>(vp.width - 1, (bx1 - half) >> kSubpixelBits));
    const int32_t max_y = int32_t(std::min<int64_t>(vp.height - 1, (by1 - half) >> kSubpixelBits));
    if (min_x > max_x || min_y > max_y) return;
    // Stored with area2 > 0: a front face swaps its second and third vertices.
    const bool front = area2 < 0;
    const EdgeCorners c{ax, ay, front ? cx : bx, front ? cy : by, front ? bx : cx, front ? by : cy};
    area2 = front ? -area2 : area2;
    const int32_t bias[3] = {-int32_t(!is_top_left(c.x0, c.y0, c.x1, c.y1)), -int32_t(!is_top_left(c.x1, c.y1, c.x2, c.y2)),
                             -int32_t(!is_top_left(c.x2, c.y2, c.x0, c.y0))};
    // Most triangles of a dense mesh span at most 2 x 2 sample centres: test those exactly
    // here, so one that covers none costs no planes, bins or coverage work.
    if (max_x - min_x <= 1 && max_y - min_y <= 1 && !covers_a_sample_2x2(c, bias, min_x, min_y, max_x, max_y)) return;
    const TileRect r{tile_of(min_x, vp), tile_of(min_y, vp), tile_of(max_x, vp), tile_of(max_y, vp)};
    if (r.x0 == r.x1 && r.y0 == r.y1) {
        plan.tile.push_back(uint32_t(r.y0 * vp.tiles_x + r.x0));
    } else {
        plan.tile.push_back(kManyTiles);
        plan.rects.push_back(r);
    }
    stream_record(&chunk.triangles.emplace_back(), c, bias, material, min_x, min_y, max_x, max_y);
    const size_t at = chunk.planes.size();
    chunk.planes.resize(at + size_t(plane_floats(stride)));
    const float* values[3] = {in[0].values, front ? in[2].values : in[1].values, front ? in[1].values : in[2].values};
    store_planes(c, values, plane_groups(stride), area2, min_x, min_y, &chunk.planes[at]);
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

void setup_chunk(const VertexStream& s, const Viewport& vp, bool cull_back_faces, size_t first, size_t last,
                 SetupChunk& chunk) {
    chunk.triangles.clear();
    chunk.planes.clear();
    chunk.triangles.reserve(last - first);
    chunk.planes.reserve((last - first) * size_t(plane_floats(s.stride)));
    const float gx = float(kGuardBandSamples / vp.width), gy = float(kGuardBandSamples / vp.height);
    const int stride = s.stride;
    ClipPolygon poly;
    std::vector<float> clipped_values, attr_f;
    BinPlan plan;
    plan.tile.reserve(last - first);
    for (size_t t = first; t < last; ++t) {
        const uint32_t* idx = &s.triangles[3 * t];
        const ScreenVertex* sv[3] = {&s.screen[idx[0]], &s.screen[idx[1]], &s.screen[idx[2]]};
        const uint32_t o0 = sv[0]->outcode, o1 = sv[1]->outcode, o2 = sv[2]->outcode;
        if (o0 & o1 & o2) continue;  // wholly outside one plane
        const int32_t material = s.triangle_material[t];
        if ((o0 | o1 | o2) == 0) {
            const size_t nv = size_t(kPlaneGroup) * plane_groups(stride);
            PlaneVertex pv[3];
            for (int k = 0; k < 3; ++k) pv[k] = {sv[k]->x, sv[k]->y, &s.plane_values[nv * idx[k]]};
            emit_triangle(pv, stride, vp, cull_back_faces, material, chunk, plan);
            continue;
        }
        // Crosses the near or far plane or the guard band: clip in double, from the world
        // position, then fan the polygon.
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
        clip_polygon(poly, stride, int(o0 | o1 | o2), gx, gy);
        if (poly.count < 3) continue;
        PlaneVertex pv[kMaxPolygon + 1];
        const size_t nv = size_t(kPlaneGroup) * plane_groups(stride);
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
            emit_triangle(fan, stride, vp, cull_back_faces, material, chunk, plan);
        }
    }
    streaming_store_fence();  // the streaming stores above are visible before the tiles read them
    bin_triangles(vp, plan, chunk);
}

}  // namespace phongref
