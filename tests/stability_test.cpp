// The stiff and extreme cases of reference_scenes/stiff/ (docs/stability.md), each rendered by the
// rasteriser and by the analytic mode and held to an evaluation of the same pixels in long
// double written here from docs/shading.md: its own camera rays, ray-sphere, ray-plane and
// ray-triangle intersections and the model's formula. Nothing of phongref's camera, intersection
// or shading code is called for the reference; only the loaded Scene is shared.
//
// Every case checks (a) no NaN or Inf in any image of any pass (colour, ambient, diffuse,
// specular, normal, coverage, per-light terms; depth is +inf exactly where nothing is covered)
// for the analytic mode and the rasteriser in all three shading modes, and (b) each pixel's
// colour and terms against the long-double value, within a tolerance formed per pixel from the
// renderer's error model (error_model below): the change of the reference itself when its
// inputs move by the renderer's position and normal errors, plus float storage and the power's
// conditioning. Near a discontinuity (terminator, cone edge, the r.v = 0 step of pow(x, 0.001))
// that change is the step, so such a pixel is held only to the step's size: that is what
// "meaningful" means for each comparison. The measured errors go into docs/stability.md
// (`bash scripts/stability_table.sh` prints the table from this test's output).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "analytic/raycast.h"
#include "raster/render.h"
#include "scene/load_scene.h"
#include "stability_reference.h"
#include "support.h"

namespace phongref {
namespace {

using namespace stiff;

// Every case: finite everywhere; analytic and rasteriser against the long-double reference.
// `raster` false: the rasteriser is only checked for finiteness here (its comparison is replaced
// by the case's own test below, which says why).
struct Case {
    const char* name;
    bool raster = true;
};
const Case kCases[] = {
    {"shininess_0"}, {"shininess_1e-3"}, {"shininess_1e4"}, {"shininess_1e6"}, {"terminator_1e-7"},
    {"light_near_surface_1e-6"}, {"attenuation_1e-12"}, {"attenuation_1e12"}, {"scale_1e-6"}, {"scale_1e6"},
    {"near_far_1e7"}, {"depth_1e-4_at_1e3", false}, {"far_narrow_camera"}, {"sliver_triangles"},
    {"huge_triangles_near_plane"}, {"cancelling_normals"}, {"ks0_alpha0"}, {"spot_cutoff_90"},
    {"spot_cutoff_1e-3"}, {"spot_exponent_0"}, {"spot_exponent_1e4"}, {"light_on_surface"},
    {"camera_inside_sphere"}, {"known_far_narrow_blinn5000"},
};

TEST(Stability, EveryStiffSceneIsACase) {
    std::set<std::string> files, cases;
    for (const auto& e : std::filesystem::directory_iterator(stiff_dir()))
        if (e.path().extension() == ".json") files.insert(e.path().stem().string());
    for (const Case& c : kCases) cases.insert(c.name);
    EXPECT_EQ(files, cases);
}

class StiffCase : public testing::TestWithParam<Case> {};

TEST_P(StiffCase, FiniteAndWithinToleranceOfLongDouble) {
    const std::string name = GetParam().name;
    const Scene s = load_stiff(name);
    const RefScene rs = ref_scene(s);
    const int silhouette = silhouette_pixels(s, rs);

    // (a) finiteness: the rasteriser in every shading mode, the analytic mode.
    for (ShadingMode mode : {ShadingMode::phong, ShadingMode::gouraud, ShadingMode::flat}) {
        RenderOptions o = all_passes();
        o.shading = mode;
        EXPECT_EQ(non_finite(render(s, o)), 0) << name << " shading mode " << int(mode);
    }
    // (b) the analytic mode against long double.
    if (has_only_spheres_and_planes(s)) {
        auto a = render_analytic(s, all_passes());
        ASSERT_TRUE(a) << a.error().message;
        EXPECT_EQ(non_finite(*a), 0) << name;
        // The analytic mode's own silhouettes are exact: only rounding at a pixel centre on an
        // edge can differ, so one pixel.
        const Measured m = compare(rs, *a, false, 1);
        print_row(name, "analytic", m);
        EXPECT_EQ(m.failures, 0) << name << " analytic: " << m.first_failures;
        EXPECT_GT(m.compared, 0);
    } else {
        EXPECT_FALSE(render_analytic(s, all_passes())) << "meshes have no analytic form";
    }
    // (b) the rasteriser against long double, on the exact surface.
    if (GetParam().raster) {
        const RenderResult r = render(s, all_passes());
        const Measured m = compare(rs, r, true, silhouette);
        print_row(name, "raster", m);
        EXPECT_EQ(m.failures, 0) << name << " raster: " << m.first_failures;
        EXPECT_GT(m.compared, 0);
    }
}

INSTANTIATE_TEST_SUITE_P(Stiff, StiffCase, testing::ValuesIn(kCases), [](const testing::TestParamInfo<Case>& i) {
    std::string n = i.param.name;
    for (char& c : n)
        if (!isalnum(static_cast<unsigned char>(c))) c = '_';
    return n;
});

// ---- Closed forms of single cases --------------------------------------------------------------

// known_far_narrow_blinn5000 (docs/stability.md): at |eye - centre| = 4e4 the textbook discriminant b^2 - c cancelled
// 1.6e9 against 1.6e9 - 0.6 and the analytic mode was off by 7.3e-5 at (row 74, column 46) and by
// 1.1e-3 at its worst pixel (row 73, column 47), measured with that formula in double against this
// file's long double (docs/stability.md). With the discriminant r^2 - |f - (f.d) d|^2 what is left
// is the float image's rounding, 2^-24 of the value: 1e-6 is 16 times that at the peak (~1) and 70
// times below the error before the fix.
TEST(Stability, KnownFarNarrowCaseMatchesLongDouble) {
    const Scene s = load_stiff("known_far_narrow_blinn5000");
    const RefScene rs = ref_scene(s);
    auto a = render_analytic(s);
    ASSERT_TRUE(a) << a.error().message;
    constexpr double kFloatImage = 1e-6;
    const RefPixel px = ref_pixel(rs, 46, 74);
    ASSERT_TRUE(px.hit.hit);
    EXPECT_GT(px.value.specular[0], 0.01) << "the pixel lies on the highlight's flank";
    EXPECT_NEAR(a->color.at(46, 74, 0), double(px.value.color()[0]), kFloatImage);
    double worst = 0;
    for (int y = 0; y < s.camera.height; ++y)
        for (int x = 0; x < s.camera.width; ++x) {
            const RefPixel q = ref_pixel(rs, x, y);
            if (!q.hit.hit) continue;
            worst = std::max(worst, std::abs(a->color.at(x, y, 0) - double(q.value.color()[0])));
        }
    EXPECT_LT(worst, kFloatImage);
    std::printf("known case: |error| at (74, 46) %.3g, worst %.3g\n",
                std::abs(a->color.at(46, 74, 0) - double(px.value.color()[0])), worst);
}

// A ground plane 2e6 across seen from 1 above: both its triangles are clipped. Clipped from
// float clip positions (off by 2e6 * 2^-24 ~ 0.1 at the far corners), the plane was drawn 0.1 off
// near the eye and the image was 1.0e-2 of its peak off; the clipper now works in double from
// the world positions. What is left is the rasteriser's float fragment position near the eye
// (measured 4e-5 of the peak); 1e-3 is 25 times that and 10 times below the float clipper's
// error, so the test fails if clipping goes back to float.
TEST(Stability, HugeTrianglesAreClippedInDouble) {
    const Scene s = load_stiff("huge_triangles_near_plane");
    const RefScene rs = ref_scene(s);
    const Measured m = compare(rs, render(s, all_passes()), true, silhouette_pixels(s, rs));
    ASSERT_GT(m.compared, 1000);  // most of the 64 x 64 image is the plane
    EXPECT_LT(double(m.max_abs / m.peak), 1e-3) << "worst at (" << m.worst_x << ", " << m.worst_y << ")";
}

// Two planes 1e-4 apart at distance 1e3 with near = 1: z_ndc differs between them by about
// 2 near separation / distance^2 = 2e-10, far below float's 6e-8 near z_ndc = 1, so a float depth
// buffer cannot order them (OpenGL's would not either). The analytic mode, in double, must see the
// nearer (red) plane everywhere; the rasteriser must show one plane or the other at each pixel,
// never a blend or a non-finite value, and says how often it picks the nearer one.
TEST(Stability, DepthOrderAt1e3WithSeparation1e4) {
    const Scene s = load_stiff("depth_1e-4_at_1e3");
    auto a = render_analytic(s);
    ASSERT_TRUE(a) << a.error().message;
    const RenderResult r = render(s);
    // kd is pure red or pure green and n.l = 1: a pixel is (1, 0, 0) or (0, 1, 0) up to float
    // rounding of the products (a few ulp); 1e-6 is far above that and far below any blend.
    constexpr double kPure = 1e-6;
    int red = 0, green = 0, other = 0;
    for (int y = 0; y < s.camera.height; ++y)
        for (int x = 0; x < s.camera.width; ++x) {
            EXPECT_NEAR(a->color.at(x, y, 0), 1.0, kPure);
            EXPECT_NEAR(a->color.at(x, y, 1), 0.0, kPure);
            const float R = r.color.at(x, y, 0), G = r.color.at(x, y, 1), B = r.color.at(x, y, 2);
            if (std::abs(R - 1) < kPure && std::abs(G) < kPure && std::abs(B) < kPure) ++red;
            else if (std::abs(G - 1) < kPure && std::abs(R) < kPure && std::abs(B) < kPure) ++green;
            else ++other;
        }
    EXPECT_EQ(other, 0);
    std::printf("rasteriser: nearer plane at %d of %d pixels, farther at %d\n", red, red + green, green);
    Measured m;
    m.compared = red + green;
    m.peak = 1;
    m.max_abs = green > 0 ? 1 : 0;  // a pixel of the wrong plane is off by the whole colour
    print_row("depth_1e-4_at_1e3", "raster", m,
              std::to_string(green) + " of " + std::to_string(red + green) + " pixels show the farther plane (float z_ndc)");
}

// ks = 0 with shininess 0: S = pow(0, 0) = 1 or any S times ks = 0 is 0. The specular passes
// are exactly 0 in both renderers (no 0 * inf, no rounding: the rasteriser drops the term, the
// analytic mode multiplies by 0).
TEST(Stability, KsZeroWithShininessZeroHasNoSpecular) {
    const Scene s = load_stiff("ks0_alpha0");
    auto a = render_analytic(s, all_passes());
    ASSERT_TRUE(a) << a.error().message;
    const RenderResult r = render(s, all_passes());
    const RenderResult* results[] = {&*a, &r};
    for (const RenderResult* res : results) {
        const Image& sp = res->passes.specular;
        EXPECT_TRUE(std::all_of(sp.data(), sp.data() + sp.size(), [](float v) { return v == 0.0f; }));
    }
}

// Everything scaled alike (positions, radii, sizes, near and far by s, attenuation b by 1/s and c
// by 1/s^2) leaves every n, l, v, cosine and att unchanged: the images at s = 1e-6 and s = 1e6 are
// the same image. Each analytic image is within 2^-23 relative of it (float storage of a double
// result), so the two within 4 ulp: 5e-7 relative, with 1e-9 absolute for black.
TEST(Stability, ScaledScenesGiveTheSameImage) {
    auto small = render_analytic(load_stiff("scale_1e-6"));
    auto large = render_analytic(load_stiff("scale_1e6"));
    ASSERT_TRUE(small && large);
    double worst = 0;
    for (size_t i = 0; i < small->color.size(); ++i) {
        const double a = small->color.data()[i], b = large->color.data()[i];
        EXPECT_NEAR(a, b, 5e-7 * std::max(std::abs(a), std::abs(b)) + 1e-9) << i;
        worst = std::max(worst, std::abs(a - b));
    }
    std::printf("largest difference between the two scales: %.3g\n", worst);
}

// The square of six triangles, two of them slivers of aspect 1e6: every sample is covered by
// exactly one triangle (the fixed-point edge functions and the top-left rule make shared edges
// watertight), and the square's interior is covered everywhere.
TEST(Stability, SliverTrianglesAreWatertight) {
    const Scene s = load_stiff("sliver_triangles");
    const RenderResult r = render(s, all_passes());
    const RefScene rs = ref_scene(s);
    int inside = 0;
    for (int y = 0; y < s.camera.height; ++y)
        for (int x = 0; x < s.camera.width; ++x) {
            const float c = r.passes.coverage.at(x, y);
            EXPECT_LE(c, 1.0f) << "sample covered twice at " << x << "," << y;
            bool interior = true;  // the reference sees the square at the pixel and its 8 neighbours
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) interior = interior && ref_pixel(rs, std::clamp(x + dx, 0, 63), std::clamp(y + dy, 0, 63)).hit.hit;
            if (!interior) continue;
            ++inside;
            EXPECT_EQ(c, 1.0f) << "gap at " << x << "," << y;
        }
    EXPECT_GT(inside, 1000);
}

}  // namespace
}  // namespace phongref
