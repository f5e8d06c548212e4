// phongref against Blender 3.4 / Cycles, Blender really running (never mocked). Each test renders
// all its scenes in ONE Blender process (start-up ~2 s), 1 sample per pixel at the pixel centre:
//   exact mode (the model as shader nodes) against phongref's whole image on every reference scene;
//   physical mode (BSDFs and mapped lights): Lambert falloff and highlight placement;
//   deliberately wrong variants (power mapping, mirrored camera, shifted light) fail the checks.
// Thresholds: crossval/blender_crossval.h and docs/blender.md. If Blender is missing these tests
// FAIL with a message to run `bash scripts/bootstrap.sh test`.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "crossval/blender_crossval.h"
#include "crossval/blender_runner.h"
#include "scene/load_scene.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

constexpr const char* kSetUp = "Blender 3.4 is needed for these tests: run `bash scripts/bootstrap.sh test`";
constexpr double kPi = 3.14159265358979323846;

Scene load_reference(const std::string& name) {
    auto s = load_scene_file(test::source_dir() + "/reference_scenes/" + name);
    if (!s) ADD_FAILURE() << s.error().message;
    return s ? *s : Scene{};
}

// Every reference scene (the flat and Gouraud ones are exported with Phong shading and compared
// with phongref's Phong shading: an export note says so).
std::vector<std::string> reference_scene_names() {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(test::source_dir() + "/reference_scenes"))
        if (e.path().extension() == ".json") names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

std::vector<BlenderCrossvalReport> run_cases(const std::vector<BlenderCrossvalCase>& cases, BlenderCrossvalOptions o) {
    if (!find_blender()) {
        ADD_FAILURE() << kSetUp;
        return {};
    }
    auto r = crossval_blender(cases, o);
    if (!r) {
        ADD_FAILURE() << r.error().message;
        return {};
    }
    return *r;
}

const BlenderCrossvalReport* find(const std::vector<BlenderCrossvalReport>& reports, const std::string& label) {
    for (const auto& r : reports)
        if (r.scene_label == label) return &r;
    ADD_FAILURE() << "no report for " << label;
    return nullptr;
}

TEST(BlenderCrossval, ExactModeMatchesEveryReferenceScene) {
    // reference_scenes/ holds 28 scene files (*.json): a missing folder or a lost file must not
    // shrink the loop silently.
    const std::vector<std::string> names = reference_scene_names();
    ASSERT_GE(names.size(), 28u);
    std::vector<BlenderCrossvalCase> cases;
    for (const std::string& n : names) cases.push_back({load_reference(n), std::nullopt, n});
    BlenderCrossvalOptions o;
    o.physical = false;
    const auto reports = run_cases(cases, o);
    ASSERT_EQ(reports.size(), cases.size());
    double worst_rmse = 0, worst_max = 0;
    for (const auto& r : reports) {
        EXPECT_TRUE(r.exact_run) << r.scene_label;
        EXPECT_TRUE(r.exact_passed) << blender_report_summary(r);
        // Same triangles, same camera, same pixel centres: silhouettes agree pixel for pixel
        // except where a centre lies within float rounding of an edge. Measured: 0 on 27 scenes,
        // 1 on obj_mesh; 8 leaves room for a few more such centres, a wrong camera moves thousands.
        EXPECT_LE(r.coverage_disagreements, 8) << r.scene_label;
        worst_rmse = std::max(worst_rmse, r.exact_masked.rmse);
        worst_max = std::max(worst_max, r.exact_masked.max_abs);
        std::printf("%s", blender_report_summary(r).c_str());
    }
    std::printf("exact mode: worst rmse %.3g, worst max %.3g over %zu scenes, Blender process %.2f s\n", worst_rmse,
                worst_max, reports.size(), reports.empty() ? 0.0 : reports[0].blender_wall_seconds);
}

TEST(BlenderCrossval, PhysicalFalloffAndHighlights) {
    // reference_scenes/ holds 28 scene files (*.json): a missing folder or a lost file must not
    // shrink the loop silently.
    const std::vector<std::string> names = reference_scene_names();
    ASSERT_GE(names.size(), 28u);
    std::vector<BlenderCrossvalCase> cases;
    for (const std::string& n : names) cases.push_back({load_reference(n), std::nullopt, n});
    BlenderCrossvalOptions o;
    o.exact = false;
    const auto reports = run_cases(cases, o);
    ASSERT_EQ(reports.size(), cases.size());
    int falloff_checks = 0, highlight_checks = 0, ambient_checks = 0, nothing_to_compare = 0;
    for (const auto& r : reports) {
        // Without exact mode some scenes have nothing physical to check (measured 6: grazing_light,
        // n.l ~ 0.05 below the cosine floor; phong_vs_blinn, shininess_{blinn,phong}_{1,10}, specular
        // only with Glossy roughness > kMaxHighlightRoughness): they fail with "nothing to compare".
        const bool nothing = r.failures.size() == 1 && r.failures[0].rfind("nothing to compare", 0) == 0;
        nothing_to_compare += nothing;
        if (!nothing) {
            EXPECT_TRUE(r.passed) << blender_report_summary(r);
        }
        EXPECT_TRUE(r.ambient_passed) << blender_report_summary(r);
        ambient_checks += r.ambient_run;
        std::printf("%s", blender_report_summary(r).c_str());
        EXPECT_TRUE(r.falloff_passed) << blender_report_summary(r);
        EXPECT_TRUE(r.highlights_passed) << blender_report_summary(r);
        for (const BlenderFalloffCheck& f : r.falloff) falloff_checks += f.applicable;
        highlight_checks += r.highlights.applicable;
    }
    std::printf("physical mode: %d ambient, %d falloff, %d highlight checks, %d with nothing to compare\n",
                ambient_checks, falloff_checks, highlight_checks, nothing_to_compare);
    // What the reference scenes exercise, each bound the measured count (a scene change that drops
    // a check shows up here): ambient 3 (ambient_only, coloured_lights, light_behind); falloff 20
    // applicable of 22 lit-diffuse lights (grazing_light and light_behind have no lit pixel above
    // the cosine floor); highlights 4 (shininess_{blinn,phong}_{100,500}, roughness <= 0.4).
    EXPECT_GE(ambient_checks, 3);
    EXPECT_GE(falloff_checks, 20);
    EXPECT_GE(highlight_checks, 4);
    EXPECT_LE(nothing_to_compare, 6);
}

// The world mirrored in x: rendered from the mirrored camera, its image is the original's mirror
// image, as an exporter with the camera's right vector negated would produce.
Scene mirrored(Scene s) {
    const Mat4 mirror = scale({-1, 1, 1});
    auto flip = [](Vec3d v) { return Vec3d{-v.x, v.y, v.z}; };
    s.camera.eye = flip(s.camera.eye);
    s.camera.target = flip(s.camera.target);
    s.camera.up = flip(s.camera.up);
    for (Object& o : s.objects) o.transform = mirror * o.transform;
    for (Light& l : s.lights)
        std::visit(
            [&](auto& k) {
                using K = std::decay_t<decltype(k)>;
                if constexpr (!std::is_same_v<K, DirectionalLight>) k.position = flip(k.position);
                if constexpr (!std::is_same_v<K, PointLight>) k.direction = flip(k.direction);
            },
            l.kind);
    return s;
}

Scene shifted_light(Scene s, Vec3d by) {
    std::visit(
        [&](auto& k) {
            if constexpr (!std::is_same_v<std::decay_t<decltype(k)>, DirectionalLight>) k.position = k.position + by;
        },
        s.lights.at(0).kind);
    return s;
}

// Blender renders the scene file, phongref a deliberately wrong variant: each check must fail,
// and by the amount the error predicts. All cases share one Blender process.
TEST(BlenderCrossval, ChecksFailForDeliberatelyWrongScenes) {
    const Scene lambert = load_reference("attenuation_quadratic.json");
    const Scene shiny = load_reference("shininess_blinn_500.json");
    // The power mapping without Cycles' 1/pi of the Lambert BSDF (P = 4 pi Ld instead of 4 pi^2 Ld)
    // makes Cycles' diffuse 1/pi of phongref's: the same as phongref with Ld times pi.
    Scene wrong_power = lambert;
    wrong_power.lights[0].colours.Ld = wrong_power.lights[0].colours.Ld * kPi;
    // A second, mirrored light ([-3, 3, 5]) gives Blender a second highlight of the same height;
    // phongref's copy of that light has no specular colour, so phongref has one highlight.
    Scene two_highlights = shiny;
    two_highlights.lights.push_back(shiny.lights.at(0));
    std::get<PointLight>(two_highlights.lights[1].kind).position = {-3, 3, 5};
    // The scene's own thresholds reach the Blender checks: rmse 0 and max_abs 0 cannot be met
    // by two renderers in float (measured here: rmse 4e-8, max 2e-7).
    Scene tight = lambert;
    tight.crossval.rmse = 0;
    tight.crossval.max_abs = 0;
    Scene one_highlight = two_highlights;
    one_highlight.lights[1].colours.Ls = {0, 0, 0};
    std::vector<BlenderCrossvalCase> cases{
        {lambert, wrong_power, "wrong_power"},
        {two_highlights, one_highlight, "surplus_blender_highlight"},
        {shiny, mirrored(shiny), "mirrored_camera"},
        {shiny, shifted_light(shiny, {0.25, 0, 0}), "shifted_light_highlight"},
        {lambert, shifted_light(lambert, {0.25, 0, 0}), "shifted_light_falloff"},
        {tight, std::nullopt, "scene_thresholds"},
    };
    const auto reports = run_cases(cases, {});
    ASSERT_EQ(reports.size(), cases.size());
    for (const auto& r : reports) std::printf("%s", blender_report_summary(r).c_str());

    const BlenderCrossvalReport* power = find(reports, "wrong_power");
    ASSERT_TRUE(power && power->falloff.size() == 1);
    EXPECT_FALSE(power->falloff_passed);
    EXPECT_FALSE(power->exact_passed);  // the exact image is the model's: Ld times pi is visible there too
    // 1e-3 = falloff_fit_rel: the correct mapping fits within 1.5e-4 of 1 (measured here: scale
    // 0.318309, exponent 1.000034).
    EXPECT_NEAR(power->falloff[0].fit.scale, 1 / kPi, 1e-3) << "a pure scale error shows as scale 1/pi";
    EXPECT_NEAR(power->falloff[0].fit.exponent, 1, 1e-3) << "and leaves the cosine law alone";

    const BlenderCrossvalReport* mirror = find(reports, "mirrored_camera");
    ASSERT_TRUE(mirror);
    EXPECT_FALSE(mirror->exact_passed);
    EXPECT_FALSE(mirror->highlights_passed);
    // The highlight sits ~23 px right of the centre column (x ~ 151 of 256): mirrored, it moves by
    // ~2 x 23 (measured 46.5 px); 20 is well below that and 40 times highlight_px.
    EXPECT_GT(mirror->highlights.max_distance_px, 20);

    const BlenderCrossvalReport* hl = find(reports, "shifted_light_highlight");
    ASSERT_TRUE(hl);
    EXPECT_FALSE(hl->highlights_passed);
    EXPECT_FALSE(hl->exact_passed);
    // Measured 1.57 px for the 0.25 shift: over twice the threshold, so not a near miss.
    EXPECT_GT(hl->highlights.max_distance_px, 2 * BlenderThresholds{}.highlight_px);

    // phongref's one highlight is paired with Blender's right-hand one; the left one is caught only
    // by the counts. (The pair itself is off too, measured 1.1 px and FWHM 3.8 against 8.1, so the
    // count line is what this case checks, not the pair's figures.)
    const BlenderCrossvalReport* surplus = find(reports, "surplus_blender_highlight");
    ASSERT_TRUE(surplus);
    EXPECT_TRUE(surplus->highlights.applicable);
    EXPECT_FALSE(surplus->highlights_passed);
    EXPECT_FALSE(surplus->passed);
    EXPECT_EQ(surplus->highlights.phongref.size(), 1u);
    EXPECT_EQ(surplus->highlights.blender.size(), 2u);
    EXPECT_NE(std::find(surplus->failures.begin(), surplus->failures.end(), "highlights: phongref has 1, Blender 2"),
              surplus->failures.end())
        << blender_report_summary(*surplus);

    const BlenderCrossvalReport* own = find(reports, "scene_thresholds");
    ASSERT_TRUE(own);
    EXPECT_EQ(own->thresholds.exact_rmse, 0);
    EXPECT_EQ(own->thresholds.exact_max_abs, 0);
    EXPECT_EQ(own->thresholds.highlight_px, BlenderThresholds{}.highlight_px);  // unset: the default
    EXPECT_TRUE(own->exact_run);
    EXPECT_FALSE(own->exact_passed);
    EXPECT_TRUE(own->falloff_passed);  // the physical checks keep their defaults and pass

    const BlenderCrossvalReport* fo = find(reports, "shifted_light_falloff");
    ASSERT_TRUE(fo && fo->falloff.size() == 1);
    EXPECT_FALSE(fo->falloff_passed);
    // Measured 0.194 (19%) for the 0.25 shift: well over twice the threshold.
    EXPECT_GT(fo->falloff[0].max_rel_deviation, 2 * BlenderThresholds{}.falloff_rel);
}

// Physical mode alone on a scene with nothing to check (every material black: no ambient term,
// no diffuse, no specular): the report must fail rather than pass having compared nothing.
TEST(BlenderCrossval, NothingToCompareFails) {
    Scene s = load_reference("directional_light.json");
    for (Material& m : s.materials) m.ka = m.kd = m.ks = m.ke = {0, 0, 0};
    BlenderCrossvalOptions o;
    o.exact = false;
    const auto reports = run_cases({{s, std::nullopt, "black_materials"}}, o);
    ASSERT_EQ(reports.size(), 1u);
    const BlenderCrossvalReport& r = reports[0];
    std::printf("%s", blender_report_summary(r).c_str());
    EXPECT_FALSE(r.exact_run);
    EXPECT_FALSE(r.ambient_run);
    EXPECT_FALSE(r.highlights.applicable);
    EXPECT_FALSE(r.passed);
    ASSERT_FALSE(r.failures.empty());
    EXPECT_EQ(r.failures.back().rfind("nothing to compare", 0), 0u) << blender_report_summary(r);
}

// One-sided shading: phongref culls back faces, the export makes them a Transparent BSDF. From
// below the ground plane (its back face) the sphere above shows through it.
TEST(BlenderCrossval, OneSidedSceneSeesThroughBackFaces) {
    Scene s = load_reference("directional_light.json");
    s.two_sided = false;
    s.camera.eye = {0, -2, 5};
    s.camera.target = {0, 0.5, 0};
    BlenderCrossvalOptions o;
    o.physical = false;
    const auto reports = run_cases({{s, std::nullopt, "one_sided"}}, o);
    ASSERT_EQ(reports.size(), 1u);
    EXPECT_TRUE(reports[0].exact_passed) << blender_report_summary(reports[0]);
    // 8 as in ExactModeMatchesEveryReferenceScene (measured 0 here).
    EXPECT_LE(reports[0].coverage_disagreements, 8) << blender_report_summary(reports[0]);
    EXPECT_GT(reports[0].masked_pixels, 5000);  // the sphere is there to compare (measured 8728)
    // Two-sided, the plane seen from below would cover most of the 256x256 image (measured 8.7k
    // masked pixels one-sided: the sphere alone).
    EXPECT_LT(reports[0].masked_pixels, 20000);
    std::printf("%s", blender_report_summary(reports[0]).c_str());
}

// The report carries every figure, and the per-scene Blender time is inside the process time.
TEST(BlenderCrossval, ReportJsonHasTheFigures) {
    BlenderCrossvalOptions o;
    auto r = [&] {
        if (!find_blender()) ADD_FAILURE() << kSetUp;
        return crossval_blender(load_reference("two_lights.json"), "two_lights.json", o);
    }();
    ASSERT_TRUE(r) << r.error().message;
    const nlohmann::json j = nlohmann::json::parse(blender_report_json(*r));
    EXPECT_EQ(j["scene"], "two_lights.json");
    EXPECT_TRUE(j["passed"].get<bool>()) << blender_report_summary(*r);
    EXPECT_EQ(j["falloff"].size(), 2u);  // one entry per light with a diffuse colour: two_lights has two
    EXPECT_TRUE(j.contains("exact"));
    EXPECT_GT(j["seconds"]["blender_process_wall"].get<double>(), j["seconds"]["blender_jobs"].get<double>());
    EXPECT_GT(j["seconds"]["blender_jobs"].get<double>(), 0);
}

}  // namespace
}  // namespace phongref
