#include "raster/setup.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace phongref {

namespace {

// A polygon vertex during clipping: clip position then the attributes, in one float array.
constexpr int kMaxPolygon = 9;        // a triangle clipped by 6 planes has at most 3 + 6 vertices

struct ClipPolygon {
    int count = 0;
    std::array<std::vector<float>, kMaxPolygon + 1> v;  // 4 + stride floats each
};

// Signed distance to plane p of the clip volume (inside where >= 0): near z + w, far w - z,
// and the guard-band planes G w +- x, G w +- y.
inline float plane_distance(int p, const float* c, float gx, float gy) {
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
void clip_polygon(ClipPolygon& poly, int stride, int planes, float gx, float gy) {
    const int n_floats = 4 + stride;
    std::array<std::vector<float>, kMaxPolygon + 1> out;
    for (int p = 0; p < 6; ++p) {
        if (!(planes & (1 << p)) || poly.count == 0) continue;
        int out_count = 0;
        for (int i = 0; i < poly.count; ++i) {
            const std::vector<float>& a = poly.v[i];
            const std::vector<float>& b = poly.v[(i + 1) % poly.count];
            const float da = plane_distance(p, a.data(), gx, gy), db = plane_distance(p, b.data(), gx, gy);
            if (da >= 0 && out_count <= kMaxPolygon) out[out_count++] = a;
            if ((da >= 0) != (db >= 0) && out_count <= kMaxPolygon) {
                const float t = da / (da - db);
                std::vector<float>& q = out[out_count++];
                q.resize(n_floats);
                for (int k = 0; k < n_floats; ++k) q[k] = a[k] + t * (b[k] - a[k]);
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
    float z, inv_w;
    const float* attr;  // stride floats (not yet divided by w)
};

inline int32_t snap(double v) {
    // Round to the nearest 1/256 (floor(v + 1/2), inline: llround is a libm call per vertex).
    return int32_t(std::floor(v * double(kSubpixelOne) + 0.5));
}

// The plane through (x_k, y_k, a_k), k = 0..2, as (value at the centre of sample (X0, Y0),
// d/dX, d/dY) per sample. The gradient solves g . (P_k - P_0) = a_k - a_0 for k = 1, 2 (Cramer's
// rule, whose determinant is area2); double keeps the cancellation in it harmless.
struct PlaneFrame {
    double dx1, dy1, dx2, dy2;  // P_1 - P_0 and P_2 - P_0, fixed point
    double inv_area2;
    double ox, oy;              // centre of sample (X0, Y0) - P_0, fixed point
};
inline void store_plane(const PlaneFrame& f, double a0, double a1, double a2, float* out) {
    const double u = a1 - a0, w = a2 - a0;
    const double gx = (u * f.dy2 - w * f.dy1) * f.inv_area2, gy = (w * f.dx1 - u * f.dx2) * f.inv_area2;
    out[0] = float(a0 + gx * f.ox + gy * f.oy);
    out[1] = float(gx * kSubpixelOne);
    out[2] = float(gy * kSubpixelOne);
}

void emit_triangle(const PlaneVertex* in, int stride, const Viewport& vp, bool cull_back_faces, int32_t material,
                   SetupChunk& chunk) {
    const int32_t x[3] = {in[0].x, in[1].x, in[2].x}, y[3] = {in[0].y, in[1].y, in[2].y};
    int64_t area2 = int64_t(x[1] - x[0]) * (y[2] - y[0]) - int64_t(y[1] - y[0]) * (x[2] - x[0]);
    if (area2 == 0) return;  // degenerate after snapping: covers no sample
    // Counter-clockwise in NDC (y up) is a front face; in y-down sample space it has area2 < 0.
    int order[3] = {0, 1, 2};
    if (area2 < 0) {
        std::swap(order[1], order[2]);
        area2 = -area2;
    } else if (cull_back_faces) {
        return;
    }
    // Samples whose centre (i + 1/2) lies within the snapped bounding box; most triangles of a
    // dense mesh cover none and stop here, before their record is written.
    const int32_t bx0 = std::min({x[0], x[1], x[2]}), bx1 = std::max({x[0], x[1], x[2]});
    const int32_t by0 = std::min({y[0], y[1], y[2]}), by1 = std::max({y[0], y[1], y[2]});
    const int64_t half = kSubpixelOne / 2;
    auto ceil_div = [](int64_t a, int64_t b) { return a >= 0 ? (a + b - 1) / b : -((-a) / b); };
    auto floor_div = [](int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); };
    const int32_t min_x = int32_t(std::max<int64_t>(0, ceil_div(bx0 - half, kSubpixelOne)));
    const int32_t min_y = int32_t(std::max<int64_t>(0, ceil_div(by0 - half, kSubpixelOne)));
    const int32_t max_x = int32_t(std::min<int64_t>(vp.width - 1, floor_div(bx1 - half, kSubpixelOne)));
    const int32_t max_y = int32_t(std::min<int64_t>(vp.height - 1, floor_div(by1 - half, kSubpixelOne)));
    if (min_x > max_x || min_y > max_y) return;
    SetupTriangle& t = chunk.triangles.emplace_back();
    const PlaneVertex v[3] = {in[order[0]], in[order[1]], in[order[2]]};
    for (int k = 0; k < 3; ++k) {
        t.x[k] = v[k].x;
        t.y[k] = v[k].y;
    }
    for (int k = 0; k < 3; ++k) {
        const int j = (k + 1) % 3;
        t.bias[k] = is_top_left(t.x[k], t.y[k], t.x[j], t.y[j]) ? 0 : -1;
    }
    t.material = material;
    t.min_x = min_x;
    t.min_y = min_y;
    t.max_x = max_x;
    t.max_y = max_y;

    const size_t at = chunk.planes.size();
    chunk.planes.resize(at + 3 * size_t(plane_count(stride)));
    float* planes = &chunk.planes[at];
    const PlaneFrame f{double(v[1].x) - v[0].x, double(v[1].y) - v[0].y, double(v[2].x) - v[0].x,
                       double(v[2].y) - v[0].y, 1.0 / double(area2),
                       double(min_x) * kSubpixelOne + kSubpixelOne / 2 - v[0].x,
                       double(min_y) * kSubpixelOne + kSubpixelOne / 2 - v[0].y};
    store_plane(f, v[0].z, v[1].z, v[2].z, planes + 3 * kPlaneDepth);
    const double w0 = v[0].inv_w, w1 = v[1].inv_w, w2 = v[2].inv_w;
    store_plane(f, w0, w1, w2, planes + 3 * kPlaneInvW);
    for (int j = 0; j < stride; ++j)
        store_plane(f, v[0].attr[j] * w0, v[1].attr[j] * w1, v[2].attr[j] * w2, planes + 3 * (kPlaneFirstAttribute + j));
}

void bin_triangles(const Viewport& vp, SetupChunk& chunk) {
    const int tiles = vp.tiles_x * vp.tiles_y;
    chunk.bin_begin.assign(tiles + 1, 0);
    for (const SetupTriangle& t : chunk.triangles)
        for (int ty = t.min_y / kTileSize; ty <= t.max_y / kTileSize; ++ty)
            for (int tx = t.min_x / kTileSize; tx <= t.max_x / kTileSize; ++tx) ++chunk.bin_begin[ty * vp.tiles_x + tx + 1];
    for (int i = 0; i < tiles; ++i) chunk.bin_begin[i + 1] += chunk.bin_begin[i];
    chunk.bin_items.resize(chunk.bin_begin[tiles]);
    std::vector<uint32_t> fill(chunk.bin_begin.begin(), chunk.bin_begin.end() - 1);
    for (uint32_t i = 0; i < chunk.triangles.size(); ++i) {
        const SetupTriangle& t = chunk.triangles[i];
        for (int ty = t.min_y / kTileSize; ty <= t.max_y / kTileSize; ++ty)
            for (int tx = t.min_x / kTileSize; tx <= t.max_x / kTileSize; ++tx) chunk.bin_items[fill[ty * vp.tiles_x + tx]++] = i;
    }
}


// The perspective divide and viewport transform of a clip position inside the guard band.
ScreenVertex project(const float* c, const Viewport& vp) {
    const double inv_w = 1.0 / double(c[3]);
    ScreenVertex s;
    s.x = snap((double(c[0]) * inv_w * 0.5 + 0.5) * vp.width);
    s.y = snap((0.5 - double(c[1]) * inv_w * 0.5) * vp.height);
    s.z = float(double(c[2]) * inv_w);
    s.inv_w = float(inv_w);
    return s;
}

}  // namespace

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
    chunk.planes.reserve((last - first) * 3 * size_t(plane_count(s.stride)));
    const float gx = float(kGuardBandSamples / vp.width), gy = float(kGuardBandSamples / vp.height);
    const int stride = s.stride;
    ClipPolygon poly;
    for (size_t t = first; t < last; ++t) {
        const uint32_t* idx = &s.triangles[3 * t];
        const ScreenVertex* sv[3] = {&s.screen[idx[0]], &s.screen[idx[1]], &s.screen[idx[2]]};
        const uint32_t o0 = sv[0]->outcode, o1 = sv[1]->outcode, o2 = sv[2]->outcode;
        if (o0 & o1 & o2) continue;  // wholly outside one plane
        const int32_t material = s.triangle_material[t];
        if ((o0 | o1 | o2) == 0) {
            PlaneVertex pv[3];
            for (int k = 0; k < 3; ++k)
                pv[k] = {sv[k]->x, sv[k]->y, sv[k]->z, sv[k]->inv_w, &s.attr[size_t(stride) * idx[k]]};
            emit_triangle(pv, stride, vp, cull_back_faces, material, chunk);
            continue;
        }
        // Crosses the near or far plane or the guard band: clip, then fan the polygon.
        poly.count = 3;
        for (int k = 0; k < 3; ++k) {
            const float* c = &s.clip[4 * idx[k]];
            poly.v[k].assign(c, c + 4);
            poly.v[k].insert(poly.v[k].end(), &s.attr[size_t(stride) * idx[k]], &s.attr[size_t(stride) * idx[k]] + stride);
        }
        clip_polygon(poly, stride, int(o0 | o1 | o2), gx, gy);
        if (poly.count < 3) continue;
        PlaneVertex pv[kMaxPolygon + 1];
        for (int k = 0; k < poly.count; ++k) {
            const ScreenVertex p = project(poly.v[k].data(), vp);
            pv[k] = {p.x, p.y, p.z, p.inv_w, poly.v[k].data() + 4};
        }
        for (int k = 1; k + 1 < poly.count; ++k) {
            const PlaneVertex fan[3] = {pv[0], pv[k], pv[k + 1]};
            emit_triangle(fan, stride, vp, cull_back_faces, material, chunk);
        }
    }
    bin_triangles(vp, chunk);
}

}  // namespace phongref
