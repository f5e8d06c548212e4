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

struct ScreenVertex {
    double sx, sy, z, inv_w;
    uint32_t ref;
};

void emit_triangle(const ScreenVertex* in, const Viewport& vp, bool cull_back_faces, int32_t material,
                   SetupChunk& chunk) {
    int32_t x[3], y[3];
    // Round to the nearest 1/256 (floor(v + 1/2), inline: llround is a libm call per vertex).
    for (int k = 0; k < 3; ++k) {
        x[k] = int32_t(std::floor(in[k].sx * double(kSubpixelOne) + 0.5));
        y[k] = int32_t(std::floor(in[k].sy * double(kSubpixelOne) + 0.5));
    }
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
    for (int k = 0; k < 3; ++k) {
        t.x[k] = x[order[k]];
        t.y[k] = y[order[k]];
        t.inv_w[k] = float(in[order[k]].inv_w);
        t.v[k] = in[order[k]].ref;
    }
    t.area2 = area2;
    const double inv_area2 = 1.0 / double(area2);
    t.inv_area2 = float(inv_area2);
    for (int k = 0; k < 3; ++k) {
        const int j = (k + 1) % 3;
        t.bias[k] = is_top_left(t.x[k], t.y[k], t.x[j], t.y[j]) ? 0 : -1;
    }
    const double z0 = in[order[0]].z, z1 = in[order[1]].z, z2 = in[order[2]].z;
    t.z0 = float(z0);
    t.dz1 = float((z1 - z0) * inv_area2);  // lambda_1 = E_2 / area2
    t.dz2 = float((z2 - z0) * inv_area2);  // lambda_2 = E_0 / area2
    t.material = material;
    t.min_x = min_x;
    t.min_y = min_y;
    t.max_x = max_x;
    t.max_y = max_y;
}

ScreenVertex to_screen(const float* c, const Viewport& vp, uint32_t ref) {
    const double inv_w = 1.0 / double(c[3]);
    return {(double(c[0]) * inv_w * 0.5 + 0.5) * vp.width, (0.5 - double(c[1]) * inv_w * 0.5) * vp.height,
            double(c[2]) * inv_w, inv_w, ref};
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

}  // namespace

void setup_chunk(const VertexStream& s, const Viewport& vp, bool cull_back_faces, size_t first, size_t last,
                 SetupChunk& chunk) {
    chunk.triangles.clear();
    chunk.extra_clip.clear();
    chunk.extra_attr.clear();
    chunk.triangles.reserve(last - first);
    // Guard band in NDC units: |x/w| <= gx keeps sample coordinates within +-kGuardBandSamples.
    const float gx = float(kGuardBandSamples / vp.width), gy = float(kGuardBandSamples / vp.height);
    ClipPolygon poly;
    for (size_t t = first; t < last; ++t) {
        const uint32_t* idx = &s.triangles[3 * t];
        const float* c[3] = {&s.clip[4 * idx[0]], &s.clip[4 * idx[1]], &s.clip[4 * idx[2]]};
        const int o0 = outcode(c[0], gx, gy), o1 = outcode(c[1], gx, gy), o2 = outcode(c[2], gx, gy);
        if (o0 & o1 & o2) continue;  // wholly outside one plane
        const int32_t material = s.triangle_material[t];
        if ((o0 | o1 | o2) == 0) {
            const ScreenVertex sv[3] = {to_screen(c[0], vp, idx[0]), to_screen(c[1], vp, idx[1]),
                                        to_screen(c[2], vp, idx[2])};
            emit_triangle(sv, vp, cull_back_faces, material, chunk);
            continue;
        }
        // Crosses the near or far plane or the guard band: clip, then fan the polygon.
        poly.count = 3;
        for (int k = 0; k < 3; ++k) {
            poly.v[k].assign(c[k], c[k] + 4);
            poly.v[k].insert(poly.v[k].end(), &s.attr[size_t(s.stride) * idx[k]],
                             &s.attr[size_t(s.stride) * idx[k]] + s.stride);
        }
        clip_polygon(poly, s.stride, o0 | o1 | o2, gx, gy);
        if (poly.count < 3) continue;
        ScreenVertex sv[kMaxPolygon + 1];
        for (int k = 0; k < poly.count; ++k) {
            const uint32_t ref = uint32_t(chunk.extra_clip.size() / 4) | kExtraVertexBit;
            chunk.extra_clip.insert(chunk.extra_clip.end(), poly.v[k].begin(), poly.v[k].begin() + 4);
            chunk.extra_attr.insert(chunk.extra_attr.end(), poly.v[k].begin() + 4, poly.v[k].end());
            sv[k] = to_screen(poly.v[k].data(), vp, ref);
        }
        for (int k = 1; k + 1 < poly.count; ++k) {
            const ScreenVertex fan[3] = {sv[0], sv[k], sv[k + 1]};
            emit_triangle(fan, vp, cull_back_faces, material, chunk);
        }
    }
    bin_triangles(vp, chunk);
}

}  // namespace phongref
