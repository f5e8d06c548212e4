// The work-precision study's external renderers (docs/study.md): POV-Ray's mesh2 at the
// rasteriser's tessellations converges at the same order, and Cycles' physical-mode noise falls
// as samples^-0.5; POV-Ray's exact sphere is studied in any scene. They run the real programs, so this file carries the ctest label
// `study_external` (about 20 s here; `ctest -LE study_external` leaves it out).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "scene/load_scene.h"
#include "study/study_run.h"
#include "support.h"

namespace phongref {
namespace {

Scene small_scene() {
    auto s = load_scene_file(test::source_dir() + "/reference_scenes/shading_phong.json");
    EXPECT_TRUE(s);
    // 128 x 128: a quarter of the pixels, so that 256 samples of Cycles take seconds.
    Scene scene = s ? *s : Scene{};
    scene.camera.width = scene.camera.height = 128;
    return scene;
}

const OrderFit* find_fit(const std::vector<OrderFit>& fits, const std::string& renderer, const std::string& knob,
                         const std::string& error) {
    for (const OrderFit& f : fits)
        if (f.renderer == renderer && f.knob == knob && f.error == error) return &f;
    return nullptr;
}

// POV-Ray renders phongref's own triangles (mesh2, smooth normals) per pixel: its error against
// the exact sphere must fall as the rasteriser's, segments^-2, within the same +-0.3 (the
// tolerance of Study.RasteriserRmseFallsAsSegmentsToTheMinus2, for the same reasons). Its 16-bit
// PNG puts a floor of ~9e-6 under it, which fit_order leaves out.
TEST(StudyExternal, PovrayMeshConvergesAsTheRasteriser) {
    const Scene scene = small_scene();
    StudyOptions o;
    o.range = quick_range();
    o.range.segments = {16, 32, 64, 128};
    o.range.povray_method1 = {};
    o.range.povray_method2 = {};
    auto refs = make_references(scene, o.range, 0);
    ASSERT_TRUE(refs) << refs.error().message;
    auto startup = povray_startup_seconds(1, 120);
    ASSERT_TRUE(startup) << startup.error().message;
    auto points = study_povray("small", scene, *refs, o, *startup);
    ASSERT_TRUE(points) << points.error().message;
    const auto fits = fit_orders(*points, *refs);
    const OrderFit* f = find_fit(fits, "povray", "segments", "covered rmse");
    ASSERT_TRUE(f);
    ASSERT_GE(f->points, 3) << f->why;
    EXPECT_NEAR(f->order, -2.0, 0.3);
}

// POV-Ray's exact sphere is the reference's own model (Phong shading), so it must be studied in a
// scene that asks for flat shading too, and come as close to the reference as it does in a Phong
// scene (the 16-bit PNG's floor, ~1e-5 of full scale; 1e-4 leaves room for the exposure's
// rounding and still tells it from the 2e-2 of flat shading at 64 segments). The export refused it
// before ("analytic mode needs phong shading"), and the point failed.
TEST(StudyExternal, PovrayExactSphereInAFlatScene) {
    Scene scene = small_scene();
    scene.shading = ShadingMode::flat;
    StudyOptions o;
    o.range = quick_range();
    o.range.segments = {};
    o.range.povray_method1 = {2};
    o.range.povray_method2 = {};
    auto refs = make_references(scene, o.range, 0);
    ASSERT_TRUE(refs) << refs.error().message;
    auto points = study_povray("flat", scene, *refs, o, 0.0);
    ASSERT_TRUE(points) << points.error().message;
    ASSERT_EQ(points->size(), 2u);  // the exact sphere, and +AM1 at depth 2
    for (const StudyPoint& p : *points) {
        EXPECT_EQ(p.note, "") << p.knob;
        EXPECT_LT(p.covered.rmse, 1e-4) << p.knob;
    }
}

// Cycles' physical mode: a sample mean's noise falls as n^-0.5. Measured against the 256-sample
// image, whose own noise inflates the 64-sample figure by sqrt(1 + 64/256) = 1.12 and so biases
// the slope by about +0.05; +-0.15 holds that bias plus the spread of three noise figures, each
// over ~5000 pixels x 3 channels (relative standard error ~1%), and still tells -0.5 from a
// noise-free renderer (0) or a stratified pattern's -1.
TEST(StudyExternal, CyclesPhysicalNoiseFallsAsSamplesToTheMinusHalf) {
    const Scene scene = small_scene();
    StudyOptions o;
    o.range = quick_range();
    o.range.cycles_segments = {};
    o.range.aa_segments = 256;
    o.range.cycles_samples = {1, 4, 16, 64, 256};
    auto refs = make_references(scene, o.range, 0);
    ASSERT_TRUE(refs) << refs.error().message;
    auto points = study_cycles("small", scene, *refs, o, 0);
    ASSERT_TRUE(points) << points.error().message;
    for (const StudyPoint& p : *points) {
        std::printf("samples %4g: diffuse rmse %.3g, noise %.3g\n", p.value, p.covered.rmse, p.noise);
        // The mapped diffuse term is the model's: 1e-3 is ten times the worst seen (1e-4 at 4 samples).
        EXPECT_LT(p.covered.rmse, 1e-3) << p.note;
    }
    const auto fits = fit_orders(*points, *refs);
    const OrderFit* f = find_fit(fits, "cycles", "samples", "noise");
    ASSERT_TRUE(f);
    ASSERT_GE(f->points, 3) << f->why;
    EXPECT_NEAR(f->order, -0.5, 0.15);
}

}  // namespace
}  // namespace phongref
