// The scene-level rules of src/shading/phong.h that the exporters, cross-validation, grading and
// mistakes take from there instead of writing their own: the attenuation of a light at a distance
// (guarded at d = 0), its log-derivative, the ambient sum with lights left out, the scene's terms,
// and a light's attenuation and position. Each against values worked out by hand.
// Not for: the per-point model (tests/conformance_test.cpp holds the renderers to it).
#include <gtest/gtest.h>

#include <cmath>

#include "shading/phong.h"

namespace phongref {
namespace {

Light point_light(Vec3d position, Attenuation k) {
    Light l;
    l.kind = PointLight{position, k};
    return l;
}

// A light at the surface point has no direction: 0, where 1 / (0 + 0 d + 1 d^2) would be 1/0
// (the double-level attenuation_factor phong.h had before had no such guard and gave inf).
TEST(ShadingModel, AttenuationAtADistanceIsZeroAtTheLight) {
    const Attenuation quadratic{0, 0, 1};
    EXPECT_EQ(light_attenuation(quadratic, 0.0), 0.0);
    EXPECT_EQ(light_attenuation(quadratic, 2.0), 0.25);                 // 1 / 2^2, exact in binary
    EXPECT_EQ(light_attenuation(Attenuation{1, 0.5, 0.25}, 2.0), 1.0 / 3);  // 1 + 1 + 1
    EXPECT_EQ(attenuation_denominator(Attenuation{1, 0.5, 0.25}, 4.0), 7.0);  // 1 + 2 + 4
}

// d ln(a + b d + c d^2) / d ln d against a central difference in ln d: 1e-6 steps leave a
// truncation error ~1e-12 and rounding ~1e-10 relative, so 1e-8 separates a right formula
// from a wrong one (a missing factor 2 on c d^2 is off by tens of percent here).
TEST(ShadingModel, AttenuationLogSlopeIsTheDerivativeOfTheDenominatorsLogarithm) {
    for (const Attenuation k : {Attenuation{1, 0, 0}, Attenuation{1, 0.3, 0}, Attenuation{0.2, 0, 0.7}, Attenuation{1, 2, 3}})
        for (double d : {0.1, 1.0, 7.5}) {
            const double h = 1e-6;
            auto ln_a = [&](double ln_d) { return std::log(k.a + k.b * std::exp(ln_d) + k.c * std::exp(2 * ln_d)); };
            const double numeric = (ln_a(std::log(d) + h) - ln_a(std::log(d) - h)) / (2 * h);
            EXPECT_NEAR(attenuation_log_slope(k, d), numeric, 1e-8) << k.a << " " << k.b << " " << k.c << " d " << d;
        }
    EXPECT_EQ(attenuation_log_slope(Attenuation{0, 0, 1}, 3.0), 2.0);  // pure d^2: slope 2 everywhere
}

// La_global + the La_i of the lights keep accepts, in light order.
TEST(ShadingModel, AmbientSumLeavesOutTheLightsTheFilterRejects) {
    Scene s;
    s.ambient = {0.125, 0, 0};
    for (double r : {0.25, 0.5}) {
        Light l = point_light({0, 0, 0}, {});
        l.colours.La = {r, 1, 0};
        s.lights.push_back(l);
    }
    EXPECT_EQ(la_total(s), (Rgbd{0.875, 2, 0}));
    EXPECT_EQ(la_total(s.ambient, s.lights, [](size_t i) { return i != 0; }), (Rgbd{0.625, 1, 0}));
    EXPECT_EQ(la_total(Rgbd{0, 0, 0}, s.lights, [](size_t) { return false; }), (Rgbd{0, 0, 0}));
}

// Only used materials count, and per light only a non-black row.
TEST(ShadingModel, SceneTermsCountOnlyUsedMaterialsAndNonBlackRows) {
    Scene s;
    Material dull, shiny;
    dull.kd = {0.5, 0.5, 0.5}, dull.ks = {0, 0, 0};
    shiny.kd = {0, 0, 0}, shiny.ks = {1, 1, 1};
    s.materials = {dull, shiny};
    Light white = point_light({0, 0, 0}, {}), dark = point_light({0, 0, 0}, {});
    white.colours.Ld = white.colours.Ls = {1, 1, 1};
    dark.colours.Ld = dark.colours.Ls = {0, 0, 0};
    s.lights = {white, dark};
    Object o;
    o.material = 0;  // only the dull material is used: no specular anywhere
    s.objects = {o};
    const SceneTerms t = scene_terms(s);
    EXPECT_EQ(t.diffuse, (std::vector<bool>{true, false}));
    EXPECT_EQ(t.specular, (std::vector<bool>{false, false}));
    EXPECT_TRUE(t.any_diffuse());
    EXPECT_FALSE(t.any_specular());
    s.objects[0].material = 1;
    EXPECT_EQ(scene_terms(s).specular, (std::vector<bool>{true, false}));
    EXPECT_FALSE(scene_terms(s).any_diffuse());
}

TEST(ShadingModel, AttenuationAndPositionOfEachLightKind) {
    Light point = point_light({1, 2, 3}, {1, 0.5, 0}), sun, spot;
    sun.kind = DirectionalLight{};
    SpotLight sp;
    sp.position = {4, 5, 6};
    spot.kind = sp;
    EXPECT_EQ(attenuation_of(sun), nullptr);
    EXPECT_EQ(position_of(sun), nullptr);
    EXPECT_FALSE(is_attenuated(sun));
    ASSERT_NE(attenuation_of(point), nullptr);
    EXPECT_EQ(attenuation_of(point)->b, 0.5);
    EXPECT_TRUE(is_attenuated(point));
    EXPECT_EQ(*position_of(point), (Vec3d{1, 2, 3}));
    EXPECT_FALSE(is_attenuated(spot));  // the default 1 + 0 d + 0 d^2
    EXPECT_EQ(*position_of(spot), (Vec3d{4, 5, 6}));
    attenuation_of(spot)->c = 2;  // the mutable overload writes the light's own attenuation
    EXPECT_TRUE(is_attenuated(spot));
}

}  // namespace
}  // namespace phongref
