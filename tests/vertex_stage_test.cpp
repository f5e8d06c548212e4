// The vertex stage's transform, 16 vertices at a time (raster/vertex_stage.h), against the scalar
// form it replaced: per vertex, the float clip position as the row-by-row sum and setup.h's
// screen_vertex of it, on counts that leave a partial last vector.
// Not for: whole images (render_test.cpp holds them for any thread count).
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "raster/vertex_stage.h"

namespace phongref {
namespace {

// A perspective projection (fov ~80 degrees, near 0.1, far 100) after a small rotation and shift,
// row-major world to clip: positions spread over [-60, 60]^3 land inside the view, behind the
// eye, past the far plane and beyond the guard band.
constexpr float kViewProjection[16] = {1.19f, 0.02f, -0.1f, 0.3f,  0.01f, 1.19f, 0.05f, -0.2f,
                                       0.1f,  -0.05f, -1.002f, -0.2002f, 0.1f, -0.05f, -0.999f, 0.0f};

ScreenVertex scalar_screen(const Vec3& p, const Viewport& vp) {
    const float* m = kViewProjection;
    float c[4];
    for (int r = 0; r < 4; ++r) c[r] = m[4 * r] * p.x + m[4 * r + 1] * p.y + m[4 * r + 2] * p.z + m[4 * r + 3];
    return screen_vertex(c, vp);
}

TEST(VertexStage, VectorTransformMatchesTheScalarOneOnCountsThatLeaveATail) {
    Viewport vp;
    vp.width = 1920;
    vp.height = 1080;
    std::mt19937 rng(25);
    std::uniform_real_distribution<float> coordinate(-60.0f, 60.0f);
    // 1 and 15: a tail only; 17, 33: whole vectors and a tail; 1024 + 5: as the stage's blocks.
    for (size_t n : {size_t(1), size_t(15), size_t(16), size_t(17), size_t(33), size_t(1029)}) {
        std::vector<Vec3> positions(n);
        for (Vec3& p : positions) p = {coordinate(rng), coordinate(rng), coordinate(rng)};
        positions[0] = {0.0f, 0.0f, 0.0f};  // clip w = 0: outside the near plane, divides by zero in the lanes
        // 16 more entries than n, holding a pattern the transform must leave alone.
        constexpr float kUntouched = -12345.0f;
        std::vector<float> world(3 * (n + 16), kUntouched);
        const ScreenVertex sentinel{7, 7, 7.0f, 7.0f, 77};
        std::vector<ScreenVertex> screen(n + 16, sentinel);
        transform_vertices(kViewProjection, positions.data(), n, vp, world.data(), screen.data());
        int inside = 0;
        for (size_t i = 0; i < n; ++i) {
            const Vec3& p = positions[i];
            EXPECT_EQ(world[3 * i], p.x);
            EXPECT_EQ(world[3 * i + 1], p.y);
            EXPECT_EQ(world[3 * i + 2], p.z);
            const ScreenVertex want = scalar_screen(p, vp), got = screen[i];
            EXPECT_EQ(got.outcode, want.outcode) << "n " << n << ", vertex " << i;
            EXPECT_EQ(got.x, want.x) << "n " << n << ", vertex " << i;
            EXPECT_EQ(got.y, want.y) << "n " << n << ", vertex " << i;
            // Bitwise: the rasteriser's images are bit-identical for any blocking of the vertices.
            EXPECT_EQ(std::memcmp(&got.z, &want.z, sizeof got.z), 0) << "n " << n << ", vertex " << i;
            EXPECT_EQ(std::memcmp(&got.inv_w, &want.inv_w, sizeof got.inv_w), 0) << "n " << n << ", vertex " << i;
            inside += want.outcode == 0;
        }
        for (size_t i = 3 * n; i < world.size(); ++i) EXPECT_EQ(world[i], kUntouched) << "n " << n;
        for (size_t i = n; i < screen.size(); ++i) EXPECT_EQ(screen[i].outcode, sentinel.outcode) << "n " << n;
        // The positions must exercise both kinds of vertex, or the test says nothing about one.
        if (n >= 1029) {
            EXPECT_GT(inside, 0);
            EXPECT_LT(inside, int(n));
        }
    }
}

}  // namespace
}  // namespace phongref
