// phongref against POV-Ray 3.7, POV-Ray really running (never mocked): every reference scene
// agrees under the thresholds of crossval.h (or the scene's own), the checks fail when phongref
// is deliberately wrong, and a scene that needs every decomposition still agrees.
// If POV-Ray is missing these tests FAIL: run the README's set-up (apt-get install povray).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>

#include "crossval/crossval.h"
#include "crossval/povray_runner.h"
#include "scene/load_scene.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

constexpr const char* kSetUp = "POV-Ray 3.7 is needed: run the README's set-up "
                               "(apt-get install -y --no-install-recommends povray povray-includes)";

Scene load_reference(const std::string& name) {
    auto s = load_scene_file(test::source_dir() + "/reference_scenes/" + name);
    if (!s) ADD_FAILURE() << s.error().message;
    return s ? *s : Scene{};
}

// Runs the cross-validation; a runtime error (POV-Ray missing or failing) fails the test.
std::optional<CrossvalReport> crossval(const Scene& pov_scene, CrossvalOptions o = {}) {
    if (!find_povray()) {
        ADD_FAILURE() << kSetUp;
        return std::nullopt;
    }
    auto r = crossval_povray(pov_scene, o);
    if (!r) {
        ADD_FAILURE() << r.error().message;
        return std::nullopt;
    }
    return *r;
}

TEST(PovrayCrossval, PovrayIsInstalled) {
    auto p = find_povray();
    ASSERT_TRUE(p) << kSetUp << "\n" << p.error().message;
    const auto version = test::run("HOME=" + test::make_temp_dir("povray-home") + " " + *p + " --version");
    EXPECT_NE(version.output.find("POV-Ray 3.7"), std::string::npos) << version.output;
}

// ---- Every reference scene --------------------------------------------------------------------

std::vector<std::string> reference_scene_names() {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(std::string(PHONGREF_SOURCE_DIR) + "/reference_scenes"))
        if (e.path().extension() == ".json") names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

// A missing or renamed folder would leave the parameterised suite below empty (and passing):
// reference_scenes/ holds 28 scenes (docs/crossval-report.md's table), so fewer means some were lost.
TEST(PovrayCrossval, ReferenceScenesAreAllThere) { ASSERT_GE(reference_scene_names().size(), 28u); }

// The scene has a diffuse term and a light with Ld: an object whose material has kd and a light with Ld.
bool has_diffuse_light(const Scene& s) {
    bool kd = false, ld = false;
    for (const Object& o : s.objects) kd |= !is_black(s.materials[o.material].kd);
    for (const Light& l : s.lights) ld |= !is_black(l.colours.Ld);
    return kd && ld;
}

// Scenes with a diffuse term that no light lights at a usable angle (crossval's falloff check
// needs cos > kFalloffCosFloor = 0.05), by design: their falloff checks are not applicable.
bool falloff_not_applicable_by_design(const std::string& name) {
    return name == "grazing_light.json"  // n.l = 0.0499 everywhere, just under the floor
           || name == "light_behind.json";  // n.l < 0 everywhere
}

class ReferenceScene : public testing::TestWithParam<std::string> {};

TEST_P(ReferenceScene, AgreesWithPovray) {
    const Scene s = load_reference(GetParam());
    CrossvalOptions o;
    o.scene_label = GetParam();
    auto r = crossval(s, o);
    ASSERT_TRUE(r);
    // Measured figures in the test log (and, through RecordProperty, in the XML output).
    std::cout << report_summary(*r);
    RecordProperty("total_rmse", std::to_string(r->terms[0].masked.rmse));
    RecordProperty("total_max_abs", std::to_string(r->terms[0].masked.max_abs));
    EXPECT_TRUE(r->whole_image_passed);
    EXPECT_TRUE(r->falloff_passed);
    EXPECT_TRUE(r->highlights_passed);
    for (const std::string& f : r->failures) ADD_FAILURE() << GetParam() << ": " << f;
    // The mask must leave most of the covered image to compare (it is not what makes scenes pass).
    EXPECT_LE(r->coverage_disagreements, r->width + r->height) << "more than a silhouette's worth of coverage differs";
    // Something was compared: pixels inside the mask, and the falloff law for at least one light.
    EXPECT_GT(r->masked_pixels, 0);
    if (has_diffuse_light(s)) {
        size_t applicable = 0;
        for (const FalloffCheck& f : r->falloff) {
            applicable += f.applicable;
            if (!f.applicable) {
                EXPECT_FALSE(f.reason.empty()) << "light " << f.light;
            }
        }
        EXPECT_FALSE(r->falloff.empty()) << "the scene has a diffuse term and a light but no falloff entry";
        if (falloff_not_applicable_by_design(GetParam())) {
            EXPECT_EQ(applicable, 0u) << "no longer a scene the falloff check cannot use: update the list";
        } else {
            EXPECT_GT(applicable, 0u) << "the scene has a lit diffuse term but no light's falloff was checked";
        }
    }
}

INSTANTIATE_TEST_SUITE_P(All, ReferenceScene, testing::ValuesIn(reference_scene_names()),
                         [](const testing::TestParamInfo<std::string>& i) {
                             std::string n = fs::path(i.param).stem().string();
                             for (char& c : n)
                                 if (!isalnum(static_cast<unsigned char>(c))) c = '_';
                             return n;
                         });

// The analytic reference (exact spheres and quads in both renderers).
TEST(PovrayCrossval, AnalyticModeAgrees) {
    for (const char* name : {"lambert_sphere.json", "directional_light.json", "shininess_blinn_100.json"}) {
        CrossvalOptions o;
        o.analytic = true;
        o.scene_label = name;
        auto r = crossval(load_reference(name), o);
        ASSERT_TRUE(r);
        std::cout << report_summary(*r);
        EXPECT_TRUE(r->passed) << report_summary(*r);
    }
}

// ---- The checks can fail ------------------------------------------------------------------------
// POV-Ray renders the scene file; phongref renders a deliberately wrong variant.

CrossvalReport mutated(const std::string& name, const std::function<void(Scene&)>& change) {
    const Scene s = load_reference(name);
    CrossvalOptions o;
    o.scene_label = name + " (mutated)";
    o.phongref_scene = s;
    change(*o.phongref_scene);
    auto r = crossval(s, o);
    if (!r) return {};
    std::cout << report_summary(*r);
    return *r;
}

TEST(PovrayCrossvalFails, PhongWhereTheSceneSaysBlinnPhong) {
    // Same shininess on r.v instead of n.h: a narrower lobe (about half the width at alpha 100).
    const CrossvalReport r = mutated("shininess_blinn_100.json", [](Scene& s) {
        for (Material& m : s.materials) m.model = SpecularModel::phong;
    });
    EXPECT_FALSE(r.highlights_passed);
    EXPECT_GT(r.highlights.max_width_rel, 0.2);
    EXPECT_FALSE(r.passed);
}

TEST(PovrayCrossvalFails, LightMirrored) {
    // The light at -x instead of +x: the highlight and the lit side move across the sphere.
    const CrossvalReport r = mutated("shading_phong.json", [](Scene& s) {
        std::get<PointLight>(s.lights[0].kind).position.x *= -1;
    });
    EXPECT_FALSE(r.highlights_passed);
    // Mirroring the light moves the highlight across the sphere, tens of pixels; 10 px is 50 times
    // the highlight_px threshold (0.2) and far above any measured agreement (<= 0.12 px), so this
    // shows the check sees a gross error, not that it barely trips.
    EXPECT_GT(r.highlights.max_distance_px, 10);
    EXPECT_FALSE(r.whole_image_passed);
    EXPECT_FALSE(r.passed);
}

TEST(PovrayCrossvalFails, AttenuationOff) {
    // phongref drops 1/(a + c d^2): POV-Ray / phongref = att, so the cosine law's scale and exponent are off.
    const CrossvalReport r = mutated("attenuation_quadratic.json", [](Scene& s) {
        std::get<PointLight>(s.lights[0].kind).attenuation = Attenuation{};
    });
    EXPECT_FALSE(r.falloff_passed);
    ASSERT_FALSE(r.falloff.empty());
    EXPECT_GT(std::abs(r.falloff[0].fit.scale - 1), 0.1);
    EXPECT_FALSE(r.passed);
}

TEST(PovrayCrossvalFails, ShininessHalved) {
    // FWHM ~ 1/sqrt(alpha): halving alpha widens phongref's highlight by ~40%; the peak stays put.
    const CrossvalReport r = mutated("shininess_phong_100.json", [](Scene& s) {
        for (Material& m : s.materials) m.shininess *= 0.5;
    });
    EXPECT_FALSE(r.highlights_passed);
    EXPECT_GT(r.highlights.max_width_rel, 0.2);
    EXPECT_LT(r.highlights.max_distance_px, 1.0);
    EXPECT_FALSE(r.passed);
}

TEST(PovrayCrossval, SceneThresholdsOverrideTheDefaults) {
    // lambert_sphere agrees to rmse ~9e-6: a scene asking for 1e-9 must fail on it, and only there.
    Scene s = load_reference("lambert_sphere.json");
    s.crossval.rmse = 1e-9;
    auto r = crossval(s);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->thresholds.rmse, 1e-9);
    EXPECT_EQ(r->thresholds.max_abs, ResolvedThresholds{}.max_abs);
    EXPECT_FALSE(r->whole_image_passed);
    EXPECT_TRUE(r->falloff_passed);
    EXPECT_FALSE(r->passed);
}

// ---- Every decomposition, rendered --------------------------------------------------------------

// Non-grey ks (per-channel specular passes), Ls != Ld (specular pass), ambient and emission where kd
// has a zero channel (ambient pass), attenuation with complex roots (approximated, error stated)
// and with real roots (two lights, one negative), a spot light, a = 0 attenuation.
// The scene is tests/scenes/decompositions.json, shared with povray_export_test.
std::string decompositions_scene() { return test::read_text(test::source_dir() + "/tests/scenes/decompositions.json"); }

TEST(PovrayCrossval, EveryDecompositionAgrees) {
    auto s = load_scene_text(decompositions_scene(), "decompositions.json", test::source_dir());
    ASSERT_TRUE(s) << s.error().message;
    const std::string dir = test::make_temp_dir("povray-crossval");
    CrossvalOptions o;
    o.out_dir = dir;
    o.scene_label = "decompositions";
    auto r = crossval(*s, o);
    ASSERT_TRUE(r);
    std::cout << report_summary(*r);
    EXPECT_TRUE(r->passed) << report_summary(*r);
    // The total is the exported file plus its extra passes (ambient, specular_r/g/b), summed.
    int full_passes = 0;
    for (const std::string& p : r->povray_passes) full_passes += p.rfind("full.", 0) == 0;
    EXPECT_EQ(full_passes, 5);
    EXPECT_GT(r->export_max_relative_error, 0);  // the complex-root attenuation is approximated
    EXPECT_LT(r->export_max_relative_error, 1e-3);
    // Files: the report parses and holds the figures; heat maps and the SDL are there.
    const auto j = nlohmann::json::parse(test::read_text(dir + "/report.json"));
    EXPECT_EQ(j["format"], "phongref-crossval-1");
    EXPECT_EQ(j["passed"], r->passed);
    EXPECT_EQ(j["terms"].size(), 4u);
    EXPECT_TRUE(j["seconds"].contains("povray_wall"));
    EXPECT_TRUE(j["seconds"].contains("phongref"));
    for (const char* f : {"heat_total.png", "heat_specular.png", "scene.pov", "scene.specular_g.pov", "report.json"})
        EXPECT_TRUE(fs::exists(dir + "/" + f)) << f;
}

// ---- Failures of the tool itself ---------------------------------------------------------------

TEST(PovrayCrossval, MissingPovrayIsAClearError) {
    const char* old = std::getenv("PATH");
    const std::string saved = old ? old : "";
    setenv("PATH", "/nonexistent-phongref", 1);
    auto r = crossval_povray(load_reference("lambert_sphere.json"));
    setenv("PATH", saved.c_str(), 1);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("README"), std::string::npos) << r.error().message;
}

TEST(PovrayCrossval, BadInputIsRefusedBeforeRunning) {
    CrossvalOptions o;
    o.analytic = true;
    EXPECT_FALSE(check_crossval_input(load_reference("obj_mesh.json"), o));
}

TEST(PovrayRunner, ParseErrorShowsPovraysOutput) {
    if (!find_povray()) FAIL() << kSetUp;
    auto r = run_povray("#version 3.7;\nsphere { <0,0,0> oops }\n", "broken", 16, 16);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("broken.pov"), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find("Parse Error"), std::string::npos) << r.error().message;
}

TEST(PovrayRunner, TimeoutKillsPovray) {
    if (!find_povray()) FAIL() << kSetUp;
    PovrayRunOptions o;
    o.timeout_seconds = 0.3;  // below POV-Ray's ~0.7 s start-up
    auto r = run_povray("#version 3.7;\ncamera { location <0,0,-3> look_at 0 }\n", "slow", 64, 64, o);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("timed out"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace phongref
