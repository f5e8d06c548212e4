// The work-precision study (src/study, docs/study.md): its error figures and fits on known data,
// the convergence order of the rasteriser's tessellation knob held to theory, the reference
// checked against the long-double yardstick of tests/stability_reference.h, the memory refusal,
// the meshes-only exit, and the files a `phongref study --quick` run writes.
#include <gtest/gtest.h>

#include <cstdio>

#include <cmath>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "analytic/raycast.h"
#include "scene/load_scene.h"
#include "stability_reference.h"
#include "study/study_output.h"
#include "study/study_run.h"
#include "support.h"

namespace phongref {
namespace {

std::string scene_path(const std::string& name) { return test::source_dir() + "/reference_scenes/" + name; }

Scene load(const std::string& name) {
    auto s = load_scene_file(scene_path(name));
    EXPECT_TRUE(s) << (s ? "" : s.error().message);
    return s ? *s : Scene{};
}

// phongref's points and fitted orders on shading_phong.json for a range of its knobs.
std::pair<std::vector<StudyPoint>, std::vector<OrderFit>> study_shading_phong(const KnobRange& range) {
    const Scene scene = load("shading_phong.json");
    StudyOptions o;
    o.range = range;
    auto refs = make_references(scene, o.range, 0);
    EXPECT_TRUE(refs) << refs.error().message;
    if (!refs) return {};
    std::vector<StudyPoint> points = study_phongref("shading_phong", scene, *refs, o);
    std::vector<OrderFit> fits = fit_orders(points, *refs);
    return {std::move(points), std::move(fits)};
}

TEST(Study, ErrorStatsOnKnownImages) {
    Image a(10, 10, 3), b(10, 10, 3);
    // One channel of one pixel off by 1, everything else equal: rmse = sqrt(1 / 300), max 1, and
    // the 99th percentile (rank 297 of 300) still 0.
    b.at(3, 4, 1) = 1;
    ErrorStats s = error_stats(b, a);
    EXPECT_NEAR(s.rmse, std::sqrt(1.0 / 300), 1e-12);
    EXPECT_EQ(s.max_abs, 1);
    EXPECT_EQ(s.p99_abs, 0);
    EXPECT_EQ(s.pixels, 100);
    // Four pixels x all channels off by 0.5: 12 of 300 values, so the 99th percentile is 0.5.
    for (int i = 0; i < 4; ++i)
        for (int c = 0; c < 3; ++c) b.at(i, 0, c) = 0.5f;
    s = error_stats(b, a);
    EXPECT_EQ(s.p99_abs, 0.5);
    // The mask leaves the first row out: only the pixel at (3, 4) counts.
    Image mask(10, 10, 1, 1.0f);
    for (int x = 0; x < 10; ++x) mask.at(x, 0) = 0;
    s = error_stats(b, a, &mask);
    EXPECT_EQ(s.pixels, 90);
    EXPECT_EQ(s.max_abs, 1);
}

TEST(Study, FitRecoversAKnownOrderAndLeavesOutTheFloor) {
    // rmse = 3 v^-1.5 flattening onto a floor of 1e-4 from 1024 on: the fit must give -1.5 from
    // the last 5 points above 3x the floor (16..256; 512's 2.6e-4 is within it) and leave out the
    // flattened ones, which would drag the slope towards 0.
    std::vector<double> v, e;
    for (double x = 8; x <= 4096; x *= 2) v.push_back(x), e.push_back(std::max(3 * std::pow(x, -1.5), 1e-4));
    const OrderFit f = fit_order(v, e, 1e-4, 5);
    ASSERT_EQ(f.points, 5);
    EXPECT_NEAR(f.order, -1.5, 1e-9);
    EXPECT_NEAR(f.r2, 1.0, 1e-9);
    EXPECT_FALSE(f.why.empty());  // it says what it left out
    // Two points are not a fit.
    EXPECT_EQ(fit_order({1, 2}, {1, 0.5}, 0).points, 0);
}

TEST(Study, InteriorMaskLeavesOutSilhouettes) {
    const Scene s = load("lambert_sphere.json");
    RenderOptions o;
    o.passes = true;
    auto r = render_analytic(s, o);
    ASSERT_TRUE(r);
    const Image m = interior_mask(r->passes.coverage, r->passes.depth);
    // The centre of the sphere is interior, a corner (background) and a pixel right at the
    // silhouette are not. The sphere of radius 1 at distance 4 under fov 45 spans
    // 128 +- 128 tan(asin(1/4)) / tan(22.5 deg) = 128 +- 79.9 px.
    EXPECT_EQ(m.at(128, 128), 1.0f);
    EXPECT_EQ(m.at(0, 0), 0.0f);
    int edge_interior = 0;
    for (int x = 0; x < 256; ++x)
        if (r->passes.coverage.at(x, 128) > 0 && (x == 0 || r->passes.coverage.at(x - 1, 128) == 0)) edge_interior += m.at(x, 128) > 0;
    EXPECT_EQ(edge_interior, 0);
}

// The study's 1-sample reference is the analytic mode; it is itself held to the long-double
// evaluation, on every 7th pixel of a scene with a highlight: within 1e-6, ten times float
// storage of the brightest value (~0.9 x 2^-24 = 5e-8) plus the analytic mode's double
// arithmetic (1e-15): the reference's own error is negligible beside the 1e-5 of the
// rasteriser's finest tessellation it is used to measure.
TEST(Study, ReferenceAgreesWithLongDouble) {
    const Scene s = load("shading_phong.json");
    auto refs = make_references(s, quick_range(), 0);
    ASSERT_TRUE(refs) << refs.error().message;
    const stiff::RefScene rs = stiff::ref_scene(s);
    double worst = 0;
    int compared = 0;
    for (int y = 0; y < s.camera.height; y += 7)
        for (int x = 0; x < s.camera.width; x += 7) {
            const stiff::RefPixel px = stiff::ref_pixel(rs, x, y);
            const auto c = px.value.color();
            for (int k = 0; k < 3; ++k) worst = std::max(worst, double(std::abs(refs->centres.at(x, y, k) - c[k])));
            ++compared;
        }
    EXPECT_GT(compared, 1000);
    EXPECT_LT(worst, 1e-6);
}

// The rasteriser's tessellation knob: a UV sphere's chord error (sagitta r h^2 / 8) and its
// interpolated normals' error both fall as h^2, h = 2 pi / segments, so the covered rmse should
// fall as segments^-2 (measured 2.4e-3, 6.1e-4, 1.5e-4, 4.0e-5, 1.5e-5 at 64..1024).
// +-0.3 is the tolerance docs/study.md states: wide enough for the pre-asymptotic bend at 64 and the
// rasteriser's float floor starting to show at 1024 (the issue's own last step is -1.4), narrow
// enough to tell -2 from the -1 of flat shading (face normals: error h) and from -3.
TEST(Study, RasteriserRmseFallsAsSegmentsToTheMinus2) {
    KnobRange range = quick_range();
    range.segments = {64, 128, 256, 512, 1024};
    range.aa = {};
    const auto [points, fits] = study_shading_phong(range);
    const OrderFit* phong = nullptr;
    const OrderFit* flat = nullptr;
    for (const OrderFit& f : fits) {
        if (f.error != "covered rmse") continue;
        if (f.renderer == "phongref-raster" && f.knob == "segments" && f.variant == "phong") phong = &f;
        if (f.renderer == "phongref-raster" && f.knob == "segments" && f.variant == "flat") flat = &f;
    }
    ASSERT_TRUE(phong && flat);
    for (const StudyPoint& p : points)
        if (p.variant == "phong" && p.knob == "segments") std::printf("segments %4g: covered rmse %.3g\n", p.value, p.covered.rmse);
    ASSERT_GE(phong->points, 3) << phong->why;
    EXPECT_NEAR(phong->order, -2.0, 0.3);
    // The test can tell: flat shading's order is -1 (a face normal is off by h / 2 at most), far
    // outside the band the Phong-shaded one is held to.
    ASSERT_GE(flat->points, 3) << flat->why;
    EXPECT_NEAR(flat->order, -1.0, 0.3);
    EXPECT_GT(std::abs(flat->order - -2.0), 0.3);
}

// Supersampling an N x N ordered grid per pixel, box-filtered, measured against a finer grid of
// the same filter. Inside the surfaces the integrand is smooth and the N x N midpoint rule is
// O(1/N^2): order -2 over the covered pixels. Over the whole image the error is the silhouette
// pixels' coverage, which theory brackets: each of a pixel's N sample rows misses at most one
// sample (1/N^2) of the true coverage; along an edge aligned with the grid those misses add up
// coherently (N/N^2: order -1), at a generic slope they add like independent ones
// (sqrt(N)/N^2: order -1.5). A sphere's outline takes every slope, so its order lies in
// [-1.5, -1] (measured here -1.53; on the benchmark, whose horizon is a horizontal edge, -1.05).
// The analytic mode is used, so that tessellation adds no floor. The reference is 32 x 32: its
// own error is below a sixth of the 5 x 5 image's, which biases a slope by less than 0.1. Each
// bound is widened by 0.3, as for the segments knob (a fit over five points on one scene).
TEST(Study, SupersamplingOrderInsideAndAtTheSilhouettes) {
    KnobRange range = quick_range();
    range.segments = {};
    range.aa = {1, 2, 3, 4, 5};
    range.reference_aa = 32;
    const auto fits = study_shading_phong(range).second;
    const OrderFit* whole = nullptr;
    const OrderFit* covered = nullptr;
    for (const OrderFit& f : fits)
        if (f.renderer == "phongref-analytic" && f.knob == "aa") (f.error == "whole rmse" ? whole : covered) = &f;
    ASSERT_TRUE(whole && covered);
    ASSERT_GE(whole->points, 3) << whole->why;
    ASSERT_GE(covered->points, 3) << covered->why;
    std::printf("aa order: whole %.2f, covered %.2f\n", whole->order, covered->order);
    EXPECT_NEAR(covered->order, -2.0, 0.3);
    EXPECT_GE(whole->order, -1.5 - 0.3);
    EXPECT_LE(whole->order, -1.0 + 0.3);
}

TEST(Study, RefusesARangeBeyondMemoryBeforeRunning) {
    const Scene bench = load("bench/sphere.json");
    KnobRange r = quick_range();
    EXPECT_TRUE(check_memory(bench, r, int64_t(16) << 30));
    // 1920 x 1080 at 8 x 8 is 133M samples: above the loader's 2^26 whatever the memory.
    r.aa = {8};
    auto refused = check_memory(bench, r, int64_t(1) << 40);
    ASSERT_FALSE(refused);
    EXPECT_NE(refused.error().message.find("--aa"), std::string::npos);
    // 4096 segments: 16.8M triangles, ~1.7 GB at 100 B each, refused under a 1 GiB limit.
    r = quick_range();
    r.segments = {4096};
    refused = check_memory(bench, r, int64_t(1) << 30);
    ASSERT_FALSE(refused);
    EXPECT_NE(refused.error().message.find("memory limit"), std::string::npos);
}

TEST(StudyCli, MeshesOnlyExitsThreeInOneLine) {
    const auto r = test::run(test::cli_path() + " study " + scene_path("obj_mesh.json") + " --out " +
                             test::make_temp_dir("study-mesh") + "/out 2>&1");
    EXPECT_EQ(r.exit_code, 3) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_NE(r.output.find("no scene has an analytic reference"), std::string::npos) << r.output;
}

TEST(StudyCli, QuickRunWritesCsvJsonAndAnEscapedSvg) {
    const std::string dir = test::make_temp_dir("study-quick");
    // A scene whose description would break the SVG if written unescaped.
    std::string text = test::read_text(scene_path("shading_phong.json"));
    const std::string from = "The same coarse";
    text.replace(text.find(from), from.size(), "<script>alert(1)</script> & \\\"quoted\\\"");
    test::write_text(dir + "/evil.json", text);
    const auto r = test::run(test::cli_path() + " study " + dir + "/evil.json --quick --out " + dir + "/out 2>&1");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const std::string svg = test::read_text(dir + "/out/evil.svg");
    EXPECT_EQ(svg.find("<script>"), std::string::npos);
    EXPECT_NE(svg.find("&lt;script&gt;"), std::string::npos);
    EXPECT_NE(svg.find("wall time per image [s]"), std::string::npos);
    EXPECT_NE(svg.find("rmse over covered pixels"), std::string::npos);
    const auto j = nlohmann::json::parse(test::read_text(dir + "/out/study.json"));
    ASSERT_EQ(j["scenes"].size(), 1u);
    // quick: 4 segments x 3 modes + 3 aa (raster) + 3 aa (analytic).
    EXPECT_EQ(j["scenes"][0]["points"].size(), 18u);
    const std::string csv = test::read_text(dir + "/out/study.csv");
    EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 19);
    EXPECT_NE(csv.find("seconds_excluding_startup"), std::string::npos);
    // With no cross-validation run in the folder, index.html is the study's own page, escaped too.
    const std::string html = test::read_text(dir + "/out/index.html");
    EXPECT_NE(html.find("<h1>phongref study</h1>"), std::string::npos);
    EXPECT_EQ(html.find("<script>alert"), std::string::npos);
    EXPECT_NE(html.find("&lt;script&gt;alert(1)&lt;/script&gt;"), std::string::npos);
    EXPECT_NE(html.find("<img src='evil.svg'"), std::string::npos);
}

// The study's section in the batch report: a study written into a cross-validation run's folder
// adds its section to that run's index.html, and a run written into a study's folder keeps it,
// whichever comes first. Each scene's plot is linked and every fitted order is on the page.
TEST(StudyCli, StudySectionJoinsTheBatchReportInEitherOrder) {
    const std::string scene = scene_path("lambert_sphere.json");
    for (const bool study_first : {false, true}) {
        const std::string dir = test::make_temp_dir(study_first ? "study-report-b" : "study-report-a") + "/run";
        const std::string crossval = test::cli_path() + " crossval " + scene + " --with povray --quiet --out " + dir + " 2>&1";
        const std::string study = test::cli_path() + " study " + scene + " --quick --quiet --out " + dir + " 2>&1";
        for (const std::string& command : study_first ? std::vector<std::string>{study, crossval}
                                                       : std::vector<std::string>{crossval, study}) {
            const auto r = test::run(command);
            ASSERT_EQ(r.exit_code, 0) << command << "\n" << r.output;
        }
        const std::string html = test::read_text(dir + "/index.html");
        EXPECT_NE(html.find("<title>phongref crossval: 1 passed"), std::string::npos) << study_first;
        EXPECT_NE(html.find("<section id=study><h2>Work-precision study</h2>"), std::string::npos) << study_first;
        EXPECT_NE(html.find("<a href='#study'>"), std::string::npos);
        EXPECT_NE(html.find("<img src='lambert_sphere.svg'"), std::string::npos);
        const auto j = nlohmann::json::parse(test::read_text(dir + "/study.json"));
        int fitted = 0;
        for (const auto& f : j["scenes"][0]["orders"])
            if (f.contains("order")) {
                char b[32];
                std::snprintf(b, sizeof b, "<td>%.2f</td>", f["order"].get<double>());
                EXPECT_NE(html.find(b), std::string::npos) << b;
                ++fitted;
            }
        EXPECT_GT(fitted, 3);  // quick: the rasteriser's three shading modes alone give six fits
    }
    // A study.json that is not a study's stops index.html from being written without it, in one line.
    const std::string dir = test::make_temp_dir("study-report-c");
    test::write_text(dir + "/study.json", "{\"format\": \"something else\"}");
    const auto r = test::run(test::cli_path() + " crossval " + scene + " --with povray --quiet --out " + dir + " 2>&1");
    EXPECT_EQ(r.exit_code, 4) << r.output;
    EXPECT_NE(r.output.find("study.json: not a phongref-study-1 document"), std::string::npos) << r.output;
    // One of the right format but edited by hand, a field of another type: one line, no crash.
    test::write_text(dir + "/study.json", R"({"format": "phongref-study-1", "repeats": "three", "scenes": [1]})");
    const auto e = test::run(test::cli_path() + " crossval " + scene + " --with povray --quiet --out " + dir + " 2>&1");
    EXPECT_EQ(e.exit_code, 4) << e.output;
    EXPECT_NE(e.output.find("study.json: repeats: expected a number, not a string; index.html not written"), std::string::npos)
        << e.output;  // the field named
    // crossval's table is printed first (--quiet leaves out only the progress); the error is one line.
    const size_t at = e.output.find("phongref: ");
    ASSERT_NE(at, std::string::npos) << e.output;
    EXPECT_EQ(e.output.find('\n', at) + 1, e.output.size()) << e.output;
}

}  // namespace
}  // namespace phongref
