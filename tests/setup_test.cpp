// Set-up and binning (raster/setup.cpp) held to definitions written out here from
// docs/rasteriser.md: which triangles are kept (the exact test of small triangles) and which tiles'
// bins list them (the one-tile fast path and the rectangle path), on generated triangles around
// tile borders.
// Not for: what the tiles draw from the records (tests/render_test.cpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include "raster/setup.h"

namespace phongref {
namespace {

struct Tri {
    int32_t x[3], y[3];
};

// A stream of snapped screen triangles, every vertex inside the clip volume (outcode 0), so set-up
// takes the unclipped path; plane values are arbitrary finite numbers.
VertexStream stream_of(const std::vector<Tri>& tris) {
    VertexStream s;
    s.stride = 3;
    const size_t nv = size_t(kPlaneGroup) * plane_groups(s.stride);
    for (const Tri& t : tris)
        for (int k = 0; k < 3; ++k) {
            ScreenVertex v;
            v.x = t.x[k];
            v.y = t.y[k];
            v.z = 0.5f;
            v.inv_w = 1.0f;
            s.triangles.push_back(uint32_t(s.screen.size()));
            s.screen.push_back(v);
            for (size_t i = 0; i < nv; ++i) s.plane_values.push_back(float(i) * 0.25f);
            for (int i = 0; i < 3; ++i) s.world.push_back(0.0f), s.attr.push_back(0.0f);
        }
    s.triangle_material.assign(tris.size(), 0);
    return s;
}

// docs/rasteriser.md, "Fill rule": sample (i, j) is covered when E_k + bias_k >= 0 for the three
// edges of the clockwise (area2 > 0) order, bias 0 on top and left edges and -1 on the others.
bool covers_sample(const Tri& in, int64_t i, int64_t j) {
    int64_t x[3] = {in.x[0], in.x[1], in.x[2]}, y[3] = {in.y[0], in.y[1], in.y[2]};
    const int64_t area2 = (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0]);
    if (area2 < 0) std::swap(x[1], x[2]), std::swap(y[1], y[2]);
    const int64_t X = i * 256 + 128, Y = j * 256 + 128;
    for (int k = 0; k < 3; ++k) {
        const int n = (k + 1) % 3;
        const bool top = y[n] == y[k] && x[n] > x[k], left = y[n] < y[k];
        const int64_t e = (x[n] - x[k]) * (Y - y[k]) - (y[n] - y[k]) * (X - x[k]);
        if (e + (top || left ? 0 : -1) < 0) return false;
    }
    return true;
}

// The samples whose centres lie in the triangle's snapped bounding box, clamped to the image.
struct Box {
    int64_t x0, y0, x1, y1;
};
Box sample_box(const Tri& t, int width, int height) {
    const int64_t lo_x = std::min({t.x[0], t.x[1], t.x[2]}), hi_x = std::max({t.x[0], t.x[1], t.x[2]});
    const int64_t lo_y = std::min({t.y[0], t.y[1], t.y[2]}), hi_y = std::max({t.y[0], t.y[1], t.y[2]});
    // Centre i + 1/2 inside [lo, hi] / 256: i >= (lo - 128) / 256 rounded up, i <= (hi - 128) / 256 rounded down.
    auto up = [](int64_t a) { int64_t q = a / 256; return q * 256 < a ? q + 1 : q; };
    auto down = [](int64_t a) { int64_t q = a / 256; return q * 256 > a ? q - 1 : q; };
    return {std::max<int64_t>(0, up(lo_x - 128)), std::max<int64_t>(0, up(lo_y - 128)),
            std::min<int64_t>(width - 1, down(hi_x - 128)), std::min<int64_t>(height - 1, down(hi_y - 128))};
}

// Triangles of a few samples' size placed around tile corners and edges (multiples of the tile
// side), with vertices on and beside sample centres, so that boxes land in one tile, straddle a
// border by one sample, or cover none; plus some larger ones over several tiles.
std::vector<Tri> triangles_around_borders(int tile, int tiles_x, int tiles_y, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> border_x(0, tiles_x), border_y(0, tiles_y), offset(-3 * 256, 3 * 256),
        snap(0, 3), size(1, 3 * 256), big(1, 3 * tile * 256);
    std::vector<Tri> out;
    for (int n = 0; n < 6000; ++n) {
        // Vertices snapped to a sample centre, an edge between samples, or anywhere in between.
        auto coordinate = [&](int base) {
            int v = base + offset(rng);
            const int s = snap(rng);
            if (s == 0) v = (v & ~255) + 128;
            if (s == 1) v = v & ~255;
            return v;
        };
        Tri t;
        t.x[0] = coordinate(border_x(rng) * tile * 256);
        t.y[0] = coordinate(border_y(rng) * tile * 256);
        const int extent = n % 10 == 0 ? big(rng) : size(rng);
        for (int k = 1; k < 3; ++k) {
            t.x[k] = t.x[0] + std::uniform_int_distribution<int>(-extent, extent)(rng);
            t.y[k] = t.y[0] + std::uniform_int_distribution<int>(-extent, extent)(rng);
        }
        out.push_back(t);
    }
    return out;
}

// What set-up is given besides the triangles: back faces culled, a range of the stream that
// starts and ends off the multiples of 8 (set-up tests eight triangles at a time, the rest one by
// one), and every `outside_every`-th triangle wholly outside one clip plane (all three outcodes
// share a bit; 0: none).
struct SetupCase {
    bool cull_back_faces = false;
    size_t skip_first = 0, skip_last = 0;
    size_t outside_every = 0;
};

void expect_bins_follow_boxes(const Viewport& vp, unsigned seed, const SetupCase& sc = {}) {
    std::vector<Tri> all = triangles_around_borders(vp.tile, vp.tiles_x, vp.tiles_y, seed);
    // Where back faces are culled, the last eight (some of them tested one by one, after the
    // last whole group of eight) are large triangles of alternating orientation: each is kept
    // exactly when it is a front face.
    for (int j = 0; sc.cull_back_faces && j < 8; ++j) {
        const int32_t b = (10 + 3 * j) * 256, e = b + 20 * 256;
        all.push_back(j % 2 ? Tri{{b, e, b}, {b, b, e}} : Tri{{b, b, e}, {b, e, b}});
    }
    VertexStream s = stream_of(all);
    for (size_t i = 0; sc.outside_every && i < all.size(); i += sc.outside_every)
        for (int k = 0; k < 3; ++k) s.screen[3 * i + k].outcode = (1u << 3) | (k == 1 ? 1u << 4 : 0u);
    SetupChunk chunk;
    setup_chunk(s, vp, sc.cull_back_faces, sc.skip_first, all.size() - sc.skip_last, chunk);
    const std::vector<Tri> tris(all.begin() + sc.skip_first, all.end() - sc.skip_last);

    // Which triangles are kept, in input order: a nonzero snapped area and a non-empty box, and,
    // for a box of at most 2 x 2 samples, a covered sample (a larger box is kept untested); where
    // back faces are culled, only front faces (counter-clockwise in NDC, y up: area2 < 0 in y-down
    // samples); never one wholly outside a clip plane.
    std::vector<size_t> kept;
    for (size_t i = 0; i < tris.size(); ++i) {
        const Tri& t = tris[i];
        const int64_t area2 = int64_t(t.x[1] - t.x[0]) * (t.y[2] - t.y[0]) - int64_t(t.y[1] - t.y[0]) * (t.x[2] - t.x[0]);
        const Box b = sample_box(t, vp.width, vp.height);
        if (area2 == 0 || b.x0 > b.x1 || b.y0 > b.y1) continue;
        if (sc.cull_back_faces && area2 > 0) continue;
        if (sc.outside_every && (i + sc.skip_first) % sc.outside_every == 0) continue;
        bool keep = b.x1 - b.x0 > 1 || b.y1 - b.y0 > 1;
        for (int64_t j = b.y0; j <= b.y1 && !keep; ++j)
            for (int64_t i2 = b.x0; i2 <= b.x1 && !keep; ++i2) keep = covers_sample(t, i2, j);
        if (keep) kept.push_back(i);
    }
    ASSERT_EQ(chunk.triangles.size(), kept.size());
    size_t one_tile = 0, many_tiles = 0;
    for (size_t r = 0; r < kept.size(); ++r) {
        const Box b = sample_box(tris[kept[r]], vp.width, vp.height);
        const SetupTriangle& st = chunk.triangles[r];
        EXPECT_EQ(st.min_x, b.x0);
        EXPECT_EQ(st.min_y, b.y0);
        EXPECT_EQ(st.max_x, b.x1);
        EXPECT_EQ(st.max_y, b.y1);
        (b.x0 / vp.tile == b.x1 / vp.tile && b.y0 / vp.tile == b.y1 / vp.tile ? one_tile : many_tiles) += 1;
    }
    // Both binning paths are exercised: most boxes lie in one tile, a good number cross a border
    // (a fifth of the small triangles start within 3 samples of one, a tenth are up to 3 tiles big).
    EXPECT_GT(one_tile, kept.size() / 4);
    EXPECT_GT(many_tiles, kept.size() / 10);

    // Each tile's bin: exactly the kept triangles whose box overlaps the tile, in input order.
    const int tiles = vp.tiles_x * vp.tiles_y;
    ASSERT_EQ(chunk.bin_begin.size(), size_t(tiles + 1));
    for (int tile = 0; tile < tiles; ++tile) {
        const int64_t tx0 = int64_t(tile % vp.tiles_x) * vp.tile, ty0 = int64_t(tile / vp.tiles_x) * vp.tile;
        std::vector<uint32_t> expected;
        for (uint32_t r = 0; r < kept.size(); ++r) {
            const Box b = sample_box(tris[kept[r]], vp.width, vp.height);
            if (b.x0 < tx0 + vp.tile && b.x1 >= tx0 && b.y0 < ty0 + vp.tile && b.y1 >= ty0) expected.push_back(r);
        }
        const std::vector<uint32_t> got(chunk.bin_items.begin() + chunk.bin_begin[tile],
                                        chunk.bin_items.begin() + chunk.bin_begin[tile + 1]);
        EXPECT_EQ(got, expected) << "tile " << tile;
    }
}

Viewport viewport(int width, int height, int tile) {
    Viewport vp;
    vp.width = width;
    vp.height = height;
    vp.tile = tile;
    vp.tiles_x = (width + tile - 1) / tile;
    vp.tiles_y = (height + tile - 1) / tile;
    return vp;
}

// 64-sample tiles (one sample per pixel, or any power-of-two --aa): tile indices by shift.
TEST(Setup, BinsOfTrianglesAtTileBordersAreTheTilesTheirBoxesOverlap) {
    expect_bins_follow_boxes(viewport(300, 200, kTileSize), 1);
    expect_bins_follow_boxes(viewport(256, 256, kTileSize), 2);
}

// 63-sample tiles (--aa 3): tile indices by division.
TEST(Setup, BinsFollowBoxesWithTilesOfSixtyThreeSamples) { expect_bins_follow_boxes(viewport(315, 190, 63), 3); }

// The same rules with back faces culled, on ranges of over 4096 triangles whose ends fall
// everywhere in a group of eight (so the triangles tested one by one after the last whole group are some of each kind),
// and with triangles wholly outside a clip plane among the others.
TEST(Setup, CullingRangesAndOutsideTrianglesKeepTheSameRules) {
    for (size_t skip_last = 0; skip_last < 8; ++skip_last) {
        SetupCase sc;
        sc.cull_back_faces = skip_last % 2 == 0;
        sc.skip_first = 3;
        sc.skip_last = skip_last;
        sc.outside_every = 5 + skip_last % 3;
        SCOPED_TRACE(testing::Message() << "skip_last " << skip_last);
        expect_bins_follow_boxes(viewport(300, 200, kTileSize), unsigned(4 + skip_last), sc);
    }
    // A range of under 4096 triangles, which set-up tests one by one in a single pass (setup.cpp,
    // kFirstPassTriangles), with and without culling.
    for (bool cull : {true, false}) {
        SetupCase sc;
        sc.cull_back_faces = cull;
        sc.skip_first = 3;
        sc.skip_last = 3000;
        sc.outside_every = 6;
        SCOPED_TRACE(testing::Message() << "single pass, cull " << cull);
        expect_bins_follow_boxes(viewport(300, 200, kTileSize), 12, sc);
    }
}

// A chunk of the single pass whose clipped triangles make more records than it has input
// triangles (setup.cpp sizes a chunk's records to its input count and grows them from there).
// Each triangle encloses the guard-band square in clip space (view_projection the identity, w 1),
// so the clipper cuts it to that square, at least two fan triangles, each over the whole image;
// N copies (material i for copy i) must give N times one copy's records, in input order.
TEST(Setup, ClippedFansBeyondTheInputCountKeepEveryRecordInOrder) {
    const Viewport vp = viewport(128, 128, kTileSize);
    const float G = float(kGuardBandSamples / vp.width);  // the guard band's half width in NDC
    auto stream_of_copies = [&](int copies) {
        VertexStream s;
        s.stride = 3;
        for (int r = 0; r < 4; ++r) s.view_projection[5 * r] = 1.0;
        const size_t nv = size_t(kPlaneGroup) * plane_groups(s.stride);
        // Outcode bits (setup.cpp, plane_distance): 4 x < -G w, 8 x > G w, 16 y < -G w, 32 y > G w.
        const float xy[3][2] = {{-10 * G, -10 * G}, {10 * G, -10 * G}, {0, 10 * G}};
        const uint32_t code[3] = {4 | 16, 8 | 16, 32};
        for (int c = 0; c < copies; ++c) {
            for (int k = 0; k < 3; ++k) {
                ScreenVertex v{};
                v.outcode = code[k];
                s.triangles.push_back(uint32_t(s.screen.size()));
                s.screen.push_back(v);
                for (size_t i = 0; i < nv; ++i) s.plane_values.push_back(0.0f);
                for (float w : {xy[k][0], xy[k][1], 0.0f}) s.world.push_back(w);
                for (int i = 0; i < 3; ++i) s.attr.push_back(float(k));
            }
            s.triangle_material.push_back(c);
        }
        return s;
    };
    SetupChunk one;
    setup_chunk(stream_of_copies(1), vp, false, 0, 1, one);
    // A square is not one triangle: the fan has two or more, so the copies outgrow their count.
    ASSERT_GE(one.triangles.size(), 2u);
    constexpr int kCopies = 300;  // under 4096: the single pass; more than the 64 records it starts with
    SetupChunk many;
    setup_chunk(stream_of_copies(kCopies), vp, false, 0, kCopies, many);
    const size_t per = one.triangles.size();
    ASSERT_EQ(many.triangles.size(), kCopies * per);
    ASSERT_EQ(many.planes.size(), many.triangles.size() * size_t(plane_floats(3)));
    for (size_t r = 0; r < many.triangles.size(); ++r) {
        const SetupTriangle& got = many.triangles[r];
        const SetupTriangle& want = one.triangles[r % per];
        EXPECT_EQ(got.material, int32_t(r / per)) << "record " << r;
        EXPECT_EQ(std::vector<int32_t>(got.x, got.x + 3), std::vector<int32_t>(want.x, want.x + 3)) << "record " << r;
        EXPECT_EQ(std::vector<int32_t>(got.y, got.y + 3), std::vector<int32_t>(want.y, want.y + 3)) << "record " << r;
        EXPECT_EQ(got.min_x, 0);  // each fan triangle spans the image
        EXPECT_EQ(got.max_y, vp.height - 1);
    }
    for (size_t i = 0; i < many.planes.size(); ++i)
        ASSERT_EQ(many.planes[i], one.planes[i % one.planes.size()]) << "plane float " << i;
}

}  // namespace
}  // namespace phongref
