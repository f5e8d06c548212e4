// The continuous fits (grade/fit.h) on generated student images whose truth is known by
// construction: phongref's render of the example assignment's scenes with one number changed
// (shininess, a power-law output curve, kd, attenuation, a light's position), handed in as 8-bit
// PNG. The fit must find the number within its own uncertainty, name nothing for a correct
// render or an image no parameter explains, and say "not determined" where the scene cannot
// show the value. Not for: the discrete diagnosis (diagnose_open_set_test.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>

#include "grade/fit.h"
#include "grade/grade.h"
#include "raster/render.h"
#include "grade/grade_report.h"
#include "support.h"

namespace phongref {
namespace {

const Assignment& example() {
    static const Assignment a = [] {
        auto r = load_assignment(test::source_dir() + "/examples/assignment/assignment.toml");
        EXPECT_TRUE(r) << r.error().message;
        return std::move(*r);
    }();
    return a;
}

const AssignmentScene& scene_named(const std::string& name) {
    for (const AssignmentScene& s : example().scenes)
        if (s.name == name) return s;
    ADD_FAILURE() << "no scene " << name;
    return example().scenes[0];
}

// The reference of a scene, as grade_class forms it.
const SceneReference& reference(const AssignmentScene& s) {
    static std::map<std::string, SceneReference> cache;
    auto it = cache.find(s.name);
    if (it == cache.end()) it = cache.emplace(s.name, make_reference(s, example().encoding, example().rubric)).first;
    return it->second;
}

// What a student hands in of `scene` rendered at 1 sample: the 8-bit PNG read back.
Image student_of(const Scene& scene, const Mistakes& m = {}) {
    RenderOptions o;
    o.mistakes = m;
    return handed_in(render(scene, o).color, Encoding::srgb_png);
}

FitReport fit(const AssignmentScene& s, const Image& student, const Diagnosis* d = nullptr) {
    const FitReport r = fit_image(s, reference(s), student, d, overall_tolerance(example().rubric));
    std::printf("fit of %s: %d renders, %.3f s\n", s.name.c_str(), r.renders, r.seconds);
    for (const FitResult& f : r.tried) {
        std::printf("  %-14s light %d from %-14s conv %d det %d it %2d rms %.3g -> %.3g share %.4f %s:", fit_group_name(f.group), f.light,
                    f.start.c_str(), f.converged, f.determined, f.iterations, f.rms_start, f.rms, f.share_outside, f.note.c_str());
        for (const FitParameter& p : f.parameters) std::printf(" %s=%.5g+-%.2g", p.name.c_str(), p.value, p.sigma);
        std::printf("\n");
    }
    for (const std::string& line : fit_sentences(r, s.scene)) std::printf("  > %s\n", line.c_str());
    // Whatever the image, a named fit converged, determined its values and passed the absolute test.
    if (r.named) {
        const FitResult& f = r.tried[*r.named];
        EXPECT_TRUE(f.converged && f.determined && f.explains) << fit_group_name(f.group);
        EXPECT_LE(f.share_outside, f.share_tolerance);
    }
    return r;
}

const FitResult& named(const FitReport& r) {
    static const FitResult none;
    if (!r.named) {
        ADD_FAILURE() << "no fit named";
        return none;
    }
    return r.tried[*r.named];
}

// The truth within 3 sigma of the fitted value (3 sigma: a normal error lies outside 0.3% of the
// time), and the uncertainty useful: under `rel` of the value (what a sentence to a student needs).
void expect_recovered(const FitParameter& p, double truth, double rel) {
    EXPECT_TRUE(p.determined) << p.name;
    EXPECT_LE(std::abs(p.value - truth), 3 * p.sigma) << p.name << " = " << p.value << " +- " << p.sigma << ", truth " << truth;
    EXPECT_LT(p.sigma, rel * std::abs(truth)) << p.name;
}

TEST(GradeFit, ShininessFactorIsRecovered) {
    const AssignmentScene& s = scene_named("sphere");
    Mistakes m;
    m.add(Mistake::shininess_scaled);
    m.shininess_factor = 0.47;  // between the diagnosis's discrete factors 0.25 and 0.5
    const FitReport r = fit(s, student_of(s.scene, m));
    const FitResult& f = named(r);
    EXPECT_EQ(f.group, FitGroup::shininess);
    // 2%: the highlight of shininess ~19 at 256^2 covers hundreds of pixels of 8-bit steps.
    if (f.group == FitGroup::shininess) expect_recovered(f.parameters[0], 0.47, 0.02);
    ASSERT_EQ(fit_sentences(r, s.scene).size(), 1u);
    EXPECT_NE(fit_sentences(r, s.scene)[0].find("where the scene asks for 40"), std::string::npos);
}

TEST(GradeFit, PowerLawInPlaceOfSrgbIsRecovered) {
    const AssignmentScene& s = scene_named("two_lights");
    // The student writes c^(1/2.2) as the 8-bit code where sRGB's curve is asked.
    Image img = render(s.scene).color;
    for (size_t i = 0; i < img.size(); ++i)
        img.data()[i] = srgb_decode_8bit(int(std::lround(255 * std::pow(std::clamp(img.data()[i], 0.0f, 1.0f), 1 / 2.2))));
    const FitReport r = fit(s, img);
    const FitResult& f = named(r);
    EXPECT_EQ(f.group, FitGroup::transfer);
    // 1%: thousands of pixels over the whole tonal range each pin the exponent.
    if (f.group == FitGroup::transfer) expect_recovered(f.parameters[0], 2.2, 0.01);
}

TEST(GradeFit, ScaledKdIsRecoveredAsTheDiffuseProduct) {
    const AssignmentScene& s = scene_named("two_lights");
    Scene sc = s.scene;
    sc.materials[0].kd.r *= 0.6;
    const FitReport r = fit(s, student_of(sc));
    const FitResult& f = named(r);
    EXPECT_EQ(f.group, FitGroup::colours);
    if (f.group == FitGroup::colours) {
        expect_recovered(f.parameters[3], 0.6, 0.02);  // 2%: the diffuse term fills the sphere
        expect_recovered(f.parameters[4], 1.0, 0.02);
        const auto lines = fit_sentences(r, s.scene);
        ASSERT_EQ(lines.size(), 1u);  // the diffuse term only: ambient and specular are as asked
        EXPECT_NE(lines[0].find("kd, Ld and a nearly constant attenuation scale it alike"), std::string::npos);
    }
}

TEST(GradeFit, ChangedAttenuationIsRecovered) {
    const AssignmentScene& s = scene_named("floor");
    Scene sc = s.scene;
    auto& att = std::get<PointLight>(sc.lights[0].kind).attenuation;
    att.c = 1.2;  // the scene asks for 0.6
    const FitReport r = fit(s, student_of(sc));
    const FitResult& f = named(r);
    EXPECT_EQ(f.group, FitGroup::attenuation);
    if (f.group == FitGroup::attenuation) {
        // 20% for a, 2% for c: a, b and c are correlated over the floor's range of distances
        // (1 / (a + b d + c d^2) is nearly a power of d there), and the constant a is the
        // least pinned; c, which the test changed, is what the sentence must get right.
        expect_recovered(f.parameters[0], att.a, 0.2);
        expect_recovered(f.parameters[2], att.c, 0.02);
    }
}

TEST(GradeFit, MovedLightIsRecovered) {
    const AssignmentScene& s = scene_named("sphere");
    Scene sc = s.scene;
    auto& pos = std::get<PointLight>(sc.lights[0].kind).position;
    const Vec3d truth = pos + Vec3d{0.4, -0.3, 0.0};
    pos = truth;
    const FitReport r = fit(s, student_of(sc));
    const FitResult& f = named(r);
    EXPECT_EQ(f.group, FitGroup::light_position);
    if (f.group == FitGroup::light_position)
        for (int k = 0; k < 2; ++k) expect_recovered(f.parameters[size_t(k)], truth[k], 0.05);  // 5%: of 2.5 units, 0.1
}

TEST(GradeFit, FormulaMistakePlusWrongNumberStartsFromTheVariant) {
    const AssignmentScene& s = scene_named("floor");
    Mistakes m;
    m.add(Mistake::swapped_model).add(Mistake::shininess_scaled);
    m.shininess_factor = 0.6;
    Diagnosis d;  // as the diagnosis leaves it when swapped-model is nearest but does not explain
    d.best = {Mistake::swapped_model};
    d.best_mistakes.add(Mistake::swapped_model);
    d.best_label = "swapped-model";
    const FitReport r = fit(s, student_of(s.scene, m), &d);
    const FitResult& f = named(r);
    EXPECT_EQ(f.start, "swapped-model");
    EXPECT_EQ(f.group, FitGroup::shininess);
    if (f.group == FitGroup::shininess) expect_recovered(f.parameters[0], 0.6, 0.05);
}

TEST(GradeFit, CorrectRenderGetsNoFit) {
    for (const AssignmentScene& s : example().scenes) {
        const FitReport r = fit(s, student_of(s.scene));
        EXPECT_FALSE(r.named) << s.name;
    }
}

TEST(GradeFit, NoiseIsExplainedByNoParameter) {
    const AssignmentScene& s = scene_named("sphere");
    Image img = render(s.scene).color;
    std::mt19937 rng(7);
    // +-0.1 in linear light per channel: ten times the overall band's width nearly everywhere.
    std::uniform_real_distribution<float> u(-0.1f, 0.1f);
    for (size_t i = 0; i < img.size(); ++i) img.data()[i] += u(rng);
    const FitReport r = fit(s, handed_in(img, Encoding::srgb_png));
    EXPECT_FALSE(r.named);
    // The feedback says that nothing explains the image, and counts the fits by outcome.
    const auto lines = fit_sentences(r, s.scene);
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_EQ(lines[0].rfind("Fit: no fitted value explains your image. Of " + std::to_string(r.tried.size()) + " fits", 0), 0u) << lines[0];
}

TEST(GradeFit, DiffuseClampedAtHalfIsExplainedByNoParameter) {
    // A held-out bug: min(kd Ld max(n.l, 0), 0.5) per channel, ambient and specular as asked.
    for (const char* name : {"sphere", "floor"}) {
        const AssignmentScene& s = scene_named(name);
        RenderOptions o;
        o.passes = true;
        const RenderResult rr = render(s.scene, o);
        Image img = rr.color;
        for (size_t i = 0; i < img.size(); ++i)
            img.data()[i] = rr.passes.ambient.data()[i] + std::min(rr.passes.diffuse.data()[i], 0.5f) + rr.passes.specular.data()[i];
        const FitReport r = fit(s, handed_in(img, Encoding::srgb_png));
        EXPECT_FALSE(r.named) << name;
    }
}

TEST(GradeFit, ScaledKdWithAHeldOutClampIsNotNamed) {
    // kd x 0.6 and then the diffuse term clamped at 0.2 (a held-out bug): the colour fit takes
    // most of the difference (more than halves the residual, so the relative margin holds), but
    // the clamp leaves the lit side outside every fitted band: the absolute test must refuse it.
    const AssignmentScene& s = scene_named("sphere");
    RenderOptions o;
    o.passes = true;
    const RenderResult rr = render(s.scene, o);
    Image img = rr.color;
    for (size_t i = 0; i < img.size(); ++i)
        img.data()[i] = rr.passes.ambient.data()[i] + std::min(0.6f * rr.passes.diffuse.data()[i], 0.2f) + rr.passes.specular.data()[i];
    const FitReport r = fit(s, handed_in(img, Encoding::srgb_png));
    EXPECT_FALSE(r.named);
    bool halved = false;  // the case is the one meant: some fit passes the relative margin
    for (const FitResult& f : r.tried) halved = halved || (f.converged && f.determined && 2 * f.rms < f.rms_start);
    EXPECT_TRUE(halved);
}

TEST(GradeFit, AttenuationOverASmallRangeOfDistancesIsNotDetermined) {
    // The sphere's points lie 3.2 to 5.5 units from its light: over that range 1 / (a + b d + c d^2)
    // is nearly one power of d, so a, b and c cannot be told apart (the normalised J^T J has an
    // eigenvalue below kMinEigenvalue) and the fit reports not determined.
    const AssignmentScene& s = scene_named("sphere");
    Scene sc = s.scene;
    std::get<PointLight>(sc.lights[0].kind).attenuation.c *= 1.5;
    const FitReport r = fit(s, student_of(sc));
    bool seen = false;
    for (const FitResult& f : r.tried)
        if (f.group == FitGroup::attenuation && f.start == "correct") {
            seen = true;
            EXPECT_FALSE(f.determined) << f.note;
        }
    EXPECT_TRUE(seen);
    if (r.named) {
        EXPECT_NE(r.tried[*r.named].group, FitGroup::attenuation);
    }
}

TEST(GradeFit, ShininessWithoutAVisibleHighlightIsNotDetermined) {
    // The sphere lit from straight behind: no lit point faces both the light and the eye, so no
    // highlight shows. The student's kd is off so that the image fails and is fitted.
    const AssignmentScene& base = scene_named("sphere");
    AssignmentScene s = base;
    std::get<PointLight>(s.scene.lights[0].kind).position = {0, 0, -6};
    s.scene.materials[0].kd = {0.8, 0.3, 0.2};
    Scene student = s.scene;
    student.materials[0].kd.r *= 0.5;
    const SceneReference ref = make_reference(s, Encoding::srgb_png, example().rubric);
    const FitReport r = fit_image(s, ref, student_of(student), nullptr, overall_tolerance(example().rubric));
    bool seen = false;
    for (const FitResult& f : r.tried)
        if (f.group == FitGroup::shininess && f.start == "correct") {
            seen = true;
            EXPECT_FALSE(f.determined);
            EXPECT_FALSE(f.parameters[0].determined);
        }
    EXPECT_TRUE(seen);
    if (r.named) {
        EXPECT_NE(r.tried[*r.named].group, FitGroup::shininess);
    }
}

// Through grade_class: a student whose output curve is a 2.2 power law fails, no discrete
// mistake explains the image (the catalogue has none), and the feedback and the JSON carry the
// fit; a correct student gets none.
TEST(GradeFit, GradeClassReportsTheFitOfAFailingImage) {
    namespace fs = std::filesystem;
    const fs::path dir = fs::temp_directory_path() / "phongref-grade-fit-test";
    fs::remove_all(dir);
    const AssignmentScene& s = scene_named("two_lights");
    Assignment a = example();
    a.scenes = {s};
    Image gamma = render(s.scene).color;
    for (size_t i = 0; i < gamma.size(); ++i)
        gamma.data()[i] = srgb_decode_8bit(int(std::lround(255 * std::pow(std::clamp(gamma.data()[i], 0.0f, 1.0f), 1 / 2.2))));
    for (const auto& [who, image] : std::map<std::string, Image>{{"correct", render(s.scene).color}, {"gamma", gamma}}) {
        fs::create_directories(dir / who);
        ASSERT_TRUE(write_image((dir / who / s.image).string(), image));
    }
    auto c = grade_class(a, dir.string());
    ASSERT_TRUE(c) << c.error().message;
    const StudentGrade* g = find_student(*c, "gamma");
    const StudentGrade* ok = find_student(*c, "correct");
    ASSERT_TRUE(g && ok);
    EXPECT_FALSE(ok->scenes[0].fit);
    ASSERT_TRUE(g->scenes[0].diagnosis);
    EXPECT_FALSE(g->scenes[0].diagnosis->diagnosed);
    ASSERT_TRUE(g->scenes[0].fit);
    ASSERT_TRUE(g->scenes[0].fit->named);
    std::string said;
    for (const std::string& line : g->scenes[0].feedback) said += line + "\n";
    EXPECT_NE(said.find("power law c^(1/gamma) as its output curve, not the sRGB curve"), std::string::npos) << said;
    const nlohmann::json doc = class_doc(a, *c, 0, 1);
    for (const nlohmann::json& st : doc["students"]) {
        const nlohmann::json& sc = st["scenes"][0];
        if (st["id"] == "correct") {
            EXPECT_FALSE(sc.contains("fit"));
            continue;
        }
        ASSERT_TRUE(sc.contains("fit"));
        const nlohmann::json& named = sc["fit"]["tried"][sc["fit"]["named"].get<size_t>()];
        EXPECT_EQ(named["group"], "transfer");
        EXPECT_EQ(named["explains"], true);
        EXPECT_NEAR(named["parameters"][0]["value"].get<double>(), 2.2, 0.01);  // 1%: as PowerLawInPlaceOfSrgbIsRecovered
    }
    fs::remove_all(dir);
}

// glsl_pow_log_error against pow emulated with every error GLSL 4.60 (4.7.1) allows taken to
// its limit, each sign tried: log2 off by 2^-21 in [0.5, 2] (3 ULP of log2 x outside), the
// product off by half an ULP, exp2 off by (3 + 2|t|) ULP. The bound must hold for every choice
// and, near the highlight's peak (c in [0.9, 1)), be reached within a factor 2 (a bound that
// loose would hide the floor). Written from the standard's table, not from fit.cpp's sum.
TEST(GlslPowFloor, BoundsAPowWithTheLargestAllowedErrors) {
    const double ulp = std::ldexp(1.0, -23);
    for (double alpha : {1.0, 8.0, 32.0, 100.0}) {
        const PowLogError e = glsl_pow_log_error(alpha);
        for (double c : {0.02, 0.3, 0.49, 0.5, 0.7, 0.9, 0.95, 0.99, 0.999}) {
            const double L = std::log2(c), lnS = alpha * L * std::log(2.0);
            double worst = 0;
            for (int sl : {-1, 1})
                for (int sm : {-1, 1})
                    for (int se : {-1, 1}) {
                        const double log_error = c >= 0.5 ? std::ldexp(1.0, -21) : 3 * ulp * std::abs(L);
                        const double t = alpha * (L + sl * log_error) * (1 + sm * ulp / 2);
                        const double lnS_drawn = t * std::log(2.0) + std::log1p(se * (3 + 2 * std::abs(t)) * ulp);
                        worst = std::max(worst, std::abs(lnS_drawn - lnS));
                    }
            const double bound = e.uniform + e.exponent * std::abs(lnS);
            EXPECT_LE(worst, bound * (1 + 1e-9)) << "alpha " << alpha << " c " << c;  // 1e-9: double rounding of the emulation
            if (c >= 0.9) {
                EXPECT_GE(worst, 0.5 * bound) << "alpha " << alpha << " c " << c;
            }
        }
    }
}

// shininess_pow_floor against its closed form: samples S = c^(f alpha0) of one c, linear, so
// J = dS/df = S alpha0 ln c and the uniform error's dI = uniform S; least squares reads that as
// a factor change of uniform / (alpha0 |ln c|) (ln S = f alpha0 ln c), and the exponent part adds
// f x exponent.
TEST(GlslPowFloor, FloorIsTheClosedFormOnOneCosine) {
    const double f = 4, alpha0 = 8, c = 0.97, uniform = 1.1e-5, exponent = 7.6e-7;
    std::vector<double> J, dI;
    for (int i = 0; i < 50; ++i) {
        const double S = std::pow(c, f * alpha0) * (1 + 0.01 * i);  // brightness varies, c does not
        J.push_back(S * alpha0 * std::log(c));
        dI.push_back(uniform * S);
    }
    const double expected = f * exponent + uniform / (alpha0 * std::abs(std::log(c)));
    EXPECT_NEAR(shininess_pow_floor(f, exponent, J, dI), expected, 1e-12 * expected);  // 1e-12: double sums of 50 terms
    EXPECT_EQ(shininess_pow_floor(f, exponent, std::vector<double>(3, 0.0), dI), f * exponent);  // no J: the exponent part alone
}

// The shininess-scaled student of the shader rates (docs/grading.md, "Rates on shader
// submissions"): shininess x 4 on each scene of the shader example (linear EXR, 256^2), drawn
// with a pow whose error is as large as GLSL allows in the direction that moves the fit most
// (every specular scaled by e^uniform at the fitted alpha and the exponent by 1 - exponent: both
// read as a smaller factor), handed in as float EXR as phongref-gl writes it. The fit must hold
// 4 within 3 sigma. Without the floor, measured: sphere (alpha 4 x 40) 3.99978 +- 0.000028 and
// floor (4 x 20) 3.99989 +- 0.000030 missed it (7.9 and 3.7 sigma); two_lights (4 x 8) held it,
// 3.999952 +- 0.000033, its statistical sigma already above what pow may move it there.
TEST(GlslPowFloor, ShininessFourDrawnWithAnAllowedPowErrorFitsFourWithin3Sigma) {
    auto a = load_assignment(test::source_dir() + "/examples/shader-assignment/assignment.toml");
    ASSERT_TRUE(a) << a.error().message;
    ASSERT_EQ(a->encoding, Encoding::linear_exr);
    for (const AssignmentScene& s : a->scenes) {
        double alpha = 0;  // the scene's one specular shininess, times 4
        for (const Material& m : s.scene.materials) alpha = std::max(alpha, 4 * m.shininess);
        const PowLogError e = glsl_pow_log_error(alpha);
        Scene drawn = s.scene;
        for (Material& m : drawn.materials) m.ks = m.ks * std::exp(glsl_pow_log_error(4 * m.shininess).uniform);
        RenderOptions o;
        o.mistakes.add(Mistake::shininess_scaled);
        o.mistakes.shininess_factor = 4 * (1 - e.exponent);
        const Image student = render(drawn, o).color;  // float, as the host's EXR
        const SceneReference ref = make_reference(s, a->encoding, a->rubric);
        Diagnosis d;  // as the diagnosis names it: the discrete factor 4, from which the fit starts
        d.best_mistakes.add(Mistake::shininess_scaled);
        d.best_mistakes.shininess_factor = 4;
        d.best = {Mistake::shininess_scaled};
        d.best_label = "shininess-scaled";
        const FitReport r = fit_image(s, ref, student, &d, overall_tolerance(a->rubric));
        const FitResult* fitted = nullptr;
        for (const FitResult& f : r.tried)
            if (f.group == FitGroup::shininess && f.start != "correct") fitted = &f;
        ASSERT_NE(fitted, nullptr) << s.name;
        const FitParameter& p = fitted->parameters[0];
        std::printf("%s: fitted %.7f +- %.3g (alpha %g, uniform %.3g, exponent %.3g)\n", s.name.c_str(), p.value, p.sigma, alpha,
                    e.uniform, e.exponent);
        ASSERT_TRUE(p.determined) << s.name;
        EXPECT_LE(std::abs(p.value - 4), 3 * p.sigma) << s.name << ": " << p.value << " +- " << p.sigma;
        // Still a measurement: a sigma of a thousandth would let any factor near 4 pass.
        EXPECT_LT(p.sigma, 1e-3) << s.name;
    }
}

}  // namespace
}  // namespace phongref
