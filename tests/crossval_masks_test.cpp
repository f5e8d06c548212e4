// The cross-validation's cone-edge mask (crossval/masks.h light_continuity) against a cone whose
// edge is worked out by hand: it must flag the edge the kernels draw, which test the cone on the
// chord |l + s|^2 (shading/phong.h), not on the cosine -l.s.
// Not for: the other masks (exercised through the crossval tests) or rendering.
#include <gtest/gtest.h>

#include <cmath>

#include "masks/masks.h"

namespace phongref {
namespace {

// A spot 1 above the plane y = 0, pointing down, with a cutoff of 1e-7 degrees: its lit disc has
// radius tan(1.745e-9 rad) = 1.745e-9, here 10 pixels of a synthetic 64 x 64 grid of positions.
// In double, cos(1e-7 degrees) = 1 - 1.5e-18 is 1.0, and so is -l.s for every point of the grid:
// the cosine test put the whole grid inside the cone and flagged no edge at all.
TEST(CrossvalMasks, TinyConeEdgeIsFlaggedWhereTheKernelsDrawIt) {
    const double deg = 3.14159265358979323846 / 180;
    const double radius = std::tan(1e-7 * deg), pixel = radius / 10;
    Image positions(64, 64, 3, 0.0f), normals(64, 64, 3, 0.0f);
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) {
            positions.at(x, y, 0) = float((x + 0.5 - 32) * pixel);
            positions.at(x, y, 2) = float((y + 0.5 - 32) * pixel);
            normals.at(x, y, 1) = 1;
        }
    Light light;
    SpotLight s;
    s.position = {0, 1, 0};
    s.direction = {0, -1, 0};
    s.cutoff = 1e-7;
    light.kind = s;
    const Image cone = light_continuity(light, positions, normals).cone;
    int flagged = 0, misplaced = 0;
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) {
            const double r = std::hypot(x + 0.5 - 32, y + 0.5 - 32);
            // The flag covers the pixels on both sides of a step and their 3 x 3 neighbourhood:
            // within sqrt(2) px of the edge on either side, plus rounding of the float positions.
            const bool near_edge = std::abs(r - 10) < 2.5;
            if (cone.at(x, y) == 0) ++flagged, misplaced += !near_edge;
        }
    // The ring of radius 10 has ~2 pi 10 = 63 pixels on each side: at least that many flagged.
    EXPECT_GE(flagged, 63);
    EXPECT_EQ(misplaced, 0);
}

}  // namespace
}  // namespace phongref
