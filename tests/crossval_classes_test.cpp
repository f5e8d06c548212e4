// The five classes of false failures the cross-validation once had, each as a scene of its kind
// (tests/scenes/classes/), against POV-Ray and Blender, both really running: every scene passes,
// and each figure that used to be taken for a measurement now says it is not one.
//   1. a highlight fit on a lobe cut by a spot cone's edge (once "FWHM differs by inf");
//   2. the falloff under a directional light on a plane, where n.l is constant (once "scale
//      0.1455 exponent 0"), and a directional light with Ls = 0 on a sphere;
//   3. two coloured point lights with Ld != Ls (Cycles once sampled one light per pixel);
//   4. attenuations POV-Ray's fade approximates (once failed on the declared approximation);
//   5. three spheres, a ground plane and three lights in Blender's exact mode.
#include <gtest/gtest.h>

#include <cmath>

#include "crossval/blender_adapter.h"
#include "crossval/blender_runner.h"
#include "crossval/core.h"
#include "crossval/povray_adapter.h"
#include "crossval/povray_runner.h"
#include "scene/load_scene.h"
#include "support.h"

namespace phongref {
namespace {

const char* const kScenes[] = {"plane_directional_spot", "sphere_directional_no_specular", "two_coloured_points",
                               "attenuation_complex_roots", "large_ground_attenuation", "three_spheres_three_lights"};

std::vector<Report> run(const Adapter& adapter) {
    std::vector<CrossvalCase> cases;
    for (const char* name : kScenes) {
        auto s = load_scene_file(test::source_dir() + "/tests/scenes/classes/" + name + ".json");
        if (!s) ADD_FAILURE() << s.error().message;
        else cases.push_back({std::move(*s), std::nullopt, name, name, ""});
    }
    std::vector<Report> reports = crossval(adapter, cases);
    for (const Report& r : reports) {
        EXPECT_TRUE(r.error.empty()) << r.scene_label << ": " << r.error;
        EXPECT_TRUE(r.passed) << report_summary(r);
    }
    return reports;
}

const Report& by_name(const std::vector<Report>& reports, const std::string& name) {
    for (const Report& r : reports)
        if (r.scene_label == name) return r;
    static const Report none;
    ADD_FAILURE() << "no report for " << name;
    return none;
}

// Class 2: the directional light's falloff on the plane is a ratio check. n.l is constant to
// float rounding, so the exponent cannot be told from the scale: it must say so, and the ratio
// itself (scale 1 within the threshold) is what is checked.
void expect_directional_plane_is_a_ratio_check(const Report& r) {
    const CheckResult* c = r.find(CheckKind::falloff, 0);
    ASSERT_TRUE(c);
    ASSERT_EQ(c->status, Status::pass) << report_summary(r);
    const FalloffFigures& f = std::get<FalloffFigures>(c->figures);
    EXPECT_FALSE(f.law.exponent_determined);
    EXPECT_NE(f.law.exponent_reason.find("varies too little"), std::string::npos) << f.law.exponent_reason;
    // Float normals on a plane vary by ~1e-7: the spread of ln n.l is far below anything a fit
    // could use (1e-4 is a thousand times that and still useless to it).
    EXPECT_LT(f.law.ln_cos_spread, 1e-4);
    EXPECT_NEAR(f.law.scale, 1, r.thresholds.falloff_fit_rel);
}

// Class 1: the spot light's highlight on the plane lies against the cone's edge, so its fit is
// not a measurement: the check must say so (once it reported FWHM -1393 px and a "peak" of 3.9
// from samples no brighter than 0.05). Every figure a highlight check does report is finite and
// positive.
void expect_highlights_are_measurements(const Report& r) {
    const CheckResult* spot = r.find(CheckKind::highlights, 1);
    ASSERT_TRUE(spot);
    EXPECT_EQ(spot->status, Status::not_measurable) << report_summary(r);
    EXPECT_NE(spot->reason.find("edge of the compared region"), std::string::npos) << spot->reason;
    for (const CheckResult& c : r.checks) {
        if (c.spec.kind != CheckKind::highlights) continue;
        EXPECT_NE(c.status, Status::fail) << report_summary(r);
        for (const HighlightPair& p : std::get<HighlightFigures>(c.figures).pairs) {
            if (p.phongref.width_determined) {
                EXPECT_GT(p.phongref.fwhm, 0);
                EXPECT_TRUE(std::isfinite(p.phongref.fwhm));
            }
            if (p.external) {
                EXPECT_TRUE(std::isfinite(p.distance_px));
            }
        }
    }
}

TEST(CrossvalClasses, PovrayPassesEveryClass) {
    ASSERT_TRUE(find_povray()) << "POV-Ray 3.7 is needed: run the README's set-up";
    const std::vector<Report> reports = run(povray_adapter());
    expect_directional_plane_is_a_ratio_check(by_name(reports, "plane_directional_spot"));
    expect_highlights_are_measurements(by_name(reports, "plane_directional_spot"));
    // Class 4: the fitted attenuation is compared as what POV-Ray was given; its distance from the
    // exact model is reported apart. The fits state 1e-4..1e-3 relative over the scene's distances,
    // so over an image of values below 1 the distance stays under 1e-2 and is not zero.
    for (const char* name : {"attenuation_complex_roots", "large_ground_attenuation"}) {
        const Report& r = by_name(reports, name);
        ASSERT_EQ(r.approximations.size(), 1u) << name;
        EXPECT_GT(r.approximations[0].distance.max_abs, 0) << name;
        EXPECT_LT(r.approximations[0].distance.max_abs, 1e-2) << name;
        EXPECT_NE(r.approximations[0].what.find("complex roots"), std::string::npos);
    }
}

TEST(CrossvalClasses, BlenderPassesEveryClass) {
    ASSERT_TRUE(find_blender()) << "Blender 3.4 is needed: run the README's set-up";
    const std::vector<Report> reports = run(blender_adapter());
    expect_directional_plane_is_a_ratio_check(by_name(reports, "plane_directional_spot"));
    expect_highlights_are_measurements(by_name(reports, "plane_directional_spot"));
    // Class 3: each light's highlight measured on that light's own Cycles render.
    const Report& two = by_name(reports, "two_coloured_points");
    for (int light : {0, 1}) {
        const CheckResult* c = two.find(CheckKind::highlights, light);
        ASSERT_TRUE(c);
        EXPECT_EQ(c->status, Status::pass) << report_summary(two);
        EXPECT_EQ(std::get<HighlightFigures>(c->figures).pairs.size(), 1u) << "one highlight per light on the sphere";
    }
    // Class 5: the larger scene in exact mode agrees as the small ones do (rmse within the
    // threshold; the isolated pixels that were off by 0.048 are gone).
    const Report& three = by_name(reports, "three_spheres_three_lights");
    const CheckResult* exact = three.find(CheckKind::image, -1, Term::total);
    ASSERT_TRUE(exact);
    EXPECT_EQ(exact->status, Status::pass) << report_summary(three);
    EXPECT_LT(std::get<ImageFigures>(exact->figures).masked.max_abs, three.thresholds.max_abs);
}

}  // namespace
}  // namespace phongref
