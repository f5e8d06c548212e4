// The diagnosis on the open set: images made by bugs that are not in phongref's mistake catalogue
// must not be named as one of its mistakes, since the student did not make it. The wrong images
// are shaded here, independently of phongref's --mistake machinery: the model of docs/shading.md written
// out per pixel in double on phongref's geometry passes (normal, depth, object
// id), with one held-out bug each. The evaluation without a bug must itself score full marks,
// which holds it to phongref's render. Also: how a diagnosis is worded (one description per
// mistake, the share left different) and the absolute test's rule. Not for: the catalogue's
// own mistakes (tests/grade_test.cpp, tests/mistakes_test.cpp).
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "masks/masks.h"
#include "raster/render.h"
#include "grade/grade.h"
#include "scene/load_scene.h"
#include "scenegen/random_scene.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

// One bug a student writes that phongref's catalogue (docs/mistakes.md) does not hold.
struct HeldOut {
    std::string id;
    bool light_unnormalised = false;   // l = position - p, never normalised (point and spot lights)
    bool diffuse_capped = false;       // clamp(n.l, 0, 0.5) for the diffuse cosine
    bool kd_on_specular = false;       // kd Ls S instead of ks Ls S
    bool ambient_doubled = false;      // ka La added twice
    bool attenuation_swapped = false;  // 1 / (a + b d^2 + c d): b and c on the wrong powers
};

const std::vector<HeldOut>& held_out() {
    static const std::vector<HeldOut> bugs = [] {
        std::vector<HeldOut> v(5);
        v[0].id = "light-unnormalised", v[0].light_unnormalised = true;
        v[1].id = "diffuse-capped", v[1].diffuse_capped = true;
        v[2].id = "kd-on-specular", v[2].kd_on_specular = true;
        v[3].id = "ambient-doubled", v[3].ambient_doubled = true;
        v[4].id = "attenuation-swapped", v[4].attenuation_swapped = true;
        return v;
    }();
    return bugs;
}

double power(double x, double e) { return x == 0 && e == 0 ? 1.0 : std::pow(x, e); }  // 0^0 = 1, as docs/shading.md

// The scene shaded per pixel centre from phongref's 1-sample geometry, in double, with `bug`.
Image shade_independently(const Scene& scene, const HeldOut& bug) {
    RenderOptions o;
    o.passes = true;
    const RenderResult r = render(scene, o);
    const Image positions = world_positions(scene.camera, r.passes.depth);
    const Image ids = object_id_image(scene, 0);
    const int w = scene.camera.width, h = scene.camera.height;
    const bool ortho = std::holds_alternative<OrthographicCamera>(scene.camera.projection);
    Image out(w, h, 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int id = int(ids.at(x, y));
            if (id == 0 || !std::isfinite(r.passes.depth.at(x, y))) continue;
            const Material& m = scene.materials[size_t(scene.objects[size_t(id - 1)].material)];
            const Vec3d p{positions.at(x, y, 0), positions.at(x, y, 1), positions.at(x, y, 2)};
            const Vec3d n{r.passes.normal.at(x, y, 0), r.passes.normal.at(x, y, 1), r.passes.normal.at(x, y, 2)};
            const Vec3d v = ortho ? normalize(scene.camera.eye - scene.camera.target) : normalize(scene.camera.eye - p);
            Rgbd la = scene.ambient;
            for (const Light& l : scene.lights) la += l.colours.La;
            Rgbd c = m.ke + m.ka * la * (bug.ambient_doubled ? 2.0 : 1.0);
            for (const Light& light : scene.lights) {
                Vec3d l{};
                double att = 1, spot = 1;
                auto attenuate = [&](const Vec3d& position, const Attenuation& a) {
                    const Vec3d to = position - p;
                    const double d = length(to);
                    if (d == 0) return;  // no direction to light from: no diffuse or specular
                    l = bug.light_unnormalised ? to : to / d;
                    const double den = bug.attenuation_swapped ? a.a + a.b * d * d + a.c * d : a.a + a.b * d + a.c * d * d;
                    att = 1 / den;
                };
                if (const auto* pl = std::get_if<PointLight>(&light.kind)) attenuate(pl->position, pl->attenuation);
                if (const auto* dl = std::get_if<DirectionalLight>(&light.kind)) l = -dl->direction;
                if (const auto* sl = std::get_if<SpotLight>(&light.kind)) {
                    attenuate(sl->position, sl->attenuation);
                    const Vec3d unit = length(l) > 0 ? normalize(l) : l;
                    const double cs = -dot(unit, sl->direction);
                    spot = cs >= std::cos(sl->cutoff * M_PI / 180) ? power(std::max(cs, 0.0), sl->exponent) : 0;
                }
                const double ndl = dot(n, l);
                if (!(ndl > 0)) continue;  // the lit test: no diffuse, no specular
                const double cosine = bug.diffuse_capped ? std::min(ndl, 0.5) : ndl;
                double base = 0;
                if (m.model == SpecularModel::phong) {
                    base = dot(2 * ndl * n - l, v);
                } else {
                    const Vec3d hv = l + v;
                    base = length(hv) > 0 ? dot(n, normalize(hv)) : 0;
                }
                const double s = power(std::clamp(base, 0.0, 1.0), m.shininess);
                const Rgbd specular = (bug.kd_on_specular ? m.kd : m.ks) * light.colours.Ls * s;
                c += (m.kd * light.colours.Ld * cosine + specular) * (att * spot);
            }
            for (int ch = 0; ch < 3; ++ch) out.at(x, y, ch) = float(c[ch]);
        }
    return out;
}

void write_png(const std::string& path, const Image& image) {
    fs::create_directories(fs::path(path).parent_path());
    auto w = write_image(path, image);
    ASSERT_TRUE(w) << w.error().message;
}

const StudentGrade& student(const ClassGrade& c, const std::string& id) {
    if (const StudentGrade* s = find_student(c, id)) return *s;
    ADD_FAILURE() << "no student " << id;
    static StudentGrade none;
    return none;
}

bool has_digit(const std::string& s) {
    for (char ch : s)
        if (std::isdigit(static_cast<unsigned char>(ch))) return true;
    return false;
}

// Criterion and diagnosis lines state measurements: each has a figure, none asks the student a
// question or tells them what to check (a guessed cause).
void expect_measured_wording(const SceneGrade& g, const std::string& who) {
    for (const std::string& line : g.feedback) {
        EXPECT_EQ(line.find('?'), std::string::npos) << who << " " << g.scene << ": " << line;
        EXPECT_EQ(line.find("check "), std::string::npos) << who << " " << g.scene << ": " << line;
        EXPECT_EQ(line.find(". and "), std::string::npos) << who << " " << g.scene << ": " << line;
        bool criterion_line = false;
        for (CriterionKind k : kAllCriteria) criterion_line = criterion_line || line.rfind(std::string(criterion_name(k)) + ": ", 0) == 0;
        if (criterion_line || line.rfind("Diagnosis", 0) == 0 || line.rfind("Measured", 0) == 0) {
            EXPECT_TRUE(has_digit(line)) << who << " " << g.scene << ": " << line;
        }
    }
}

struct OpenSetCount {
    int failing = 0;           // (bug, scene) images that failed a criterion
    int relative_only = 0;     // of them, those the relative margin alone would have named
};

// Grades the independent correct shading and every held-out bug on the assignment's scenes: the
// correct one loses nothing; no held-out image is named as a mistake.
OpenSetCount grade_open_set(const Assignment& a, const std::string& dir) {
    for (const AssignmentScene& s : a.scenes) {
        write_png(dir + "/independent/" + s.image, shade_independently(s.scene, HeldOut{}));
        for (const HeldOut& b : held_out()) write_png(dir + "/" + b.id + "/" + s.image, shade_independently(s.scene, b));
    }
    auto c = grade_class(a, dir);
    EXPECT_TRUE(c) << c.error().message;
    OpenSetCount count;
    if (!c) return count;
    // The independent evaluation without a bug is a correct render: full marks, no diagnosis.
    for (const SceneGrade& g : student(*c, "independent").scenes) {
        for (const CriterionResult& r : g.criteria)
            EXPECT_NE(r.verdict, Verdict::fail) << "independent " << g.scene << " " << criterion_name(r.kind) << ": " << r.reason;
        EXPECT_DOUBLE_EQ(g.score, g.possible) << g.scene;
        EXPECT_FALSE(g.diagnosis.has_value()) << g.scene;
    }
    for (const HeldOut& b : held_out())
        for (const SceneGrade& g : student(*c, b.id).scenes) {
            expect_measured_wording(g, b.id);
            if (!g.diagnosis) continue;
            ++count.failing;
            const Diagnosis& d = *g.diagnosis;
            count.relative_only += d.margin >= kClearMargin;
            EXPECT_FALSE(d.diagnosed) << b.id << " " << g.scene << ": named as " << d.best_label << " (margin " << d.margin
                                      << ", " << 100 * d.share_outside << "% of the compared surface outside its band)";
            bool said = false;
            for (const std::string& line : g.feedback) {
                said = said || line.find("no known mistake explains your image") != std::string::npos;
                // A margin below the named one is stated with the bound it misses, whole.
                if (line.rfind("Diagnosis", 0) == 0 && d.margin < kClearMargin) {
                    EXPECT_NE(line.find("nearer than the correct render (named from 2x)."), std::string::npos) << line;
                }
                if (line.rfind("Diagnosis", 0) == 0 || line.rfind("Measured", 0) == 0) std::printf("  %s %s: %s\n", b.id.c_str(), g.scene.c_str(), line.c_str());
            }
            EXPECT_TRUE(said) << b.id << " " << g.scene;
        }
    return count;
}

TEST(DiagnoseOpenSet, HeldOutBugsOnTheExampleAreNotNamed) {
    auto a = load_assignment(test::source_dir() + "/examples/assignment/assignment.toml");
    ASSERT_TRUE(a) << a.error().message;
    const OpenSetCount n = grade_open_set(*a, test::make_temp_dir("open-set-example"));
    std::printf("example: %d held-out images failed a criterion, %d of them within the relative margin of a variant\n", n.failing,
                n.relative_only);
    // 5 bugs x 4 scenes: most bugs show in most of the example's scenes; fewer than 10 failing
    // images would leave the check nearly empty.
    EXPECT_GE(n.failing, 10);
    // The relative margin alone names some of them (docs/grading.md, "Diagnosis"): without any, this test
    // could not tell the absolute test from none.
    EXPECT_GE(n.relative_only, 1);
}

TEST(DiagnoseOpenSet, HeldOutBugsOnGeneratedScenesAreNotNamed) {
    const std::string dir = test::make_temp_dir("open-set-generated");
    Assignment a = every_criterion_assignment(dir + "/generated.json", 192, 192);
    RandomSceneOptions ro;
    ro.mesh_dir = test::source_dir() + "/reference_scenes/meshes";
    for (uint64_t i = 0; i < 6; ++i) {
        const std::string text = random_scene_json(20261223, i, ro);
        LoadOptions lo;
        lo.allow_outside = true;  // the generator names the repository's meshes by absolute path
        auto scene = load_scene_text(text, "generated " + std::to_string(i), dir, lo);
        ASSERT_TRUE(scene) << scene.error().message;
        AssignmentScene s{"g" + std::to_string(i), "", "g" + std::to_string(i) + ".png", *scene, {}};
        s.scene.camera.width = a.width;
        s.scene.camera.height = a.height;
        // The independent evaluation shades per pixel: the assignment asks for Phong shading.
        s.scene.shading = ShadingMode::phong;
        a.scenes.push_back(s);
    }
    const OpenSetCount n = grade_open_set(a, dir + "/class");
    std::printf("generated: %d held-out images failed a criterion, %d of them within the relative margin of a variant\n",
                n.failing, n.relative_only);
    // 5 bugs x 6 scenes; a random scene shows fewer of them than the example's built ones.
    EXPECT_GE(n.failing, 8);
}

// Two catalogue mistakes at once: named as the pair, with the share left different, and one
// description per mistake as its own item, not two sentences glued with "and".
TEST(DiagnoseOpenSet, APairIsNamedWithOneDescriptionPerMistake) {
    auto a = load_assignment(test::source_dir() + "/examples/assignment/assignment.toml");
    ASSERT_TRUE(a) << a.error().message;
    const std::string dir = test::make_temp_dir("open-set-pair");
    const AssignmentScene& sphere = a->scenes[0];
    ASSERT_EQ(sphere.name, "sphere");
    RenderOptions o;
    o.mistakes.add(Mistake::ld_ls_swapped).add(Mistake::no_attenuation);
    for (const AssignmentScene& s : a->scenes) write_png(dir + "/pair/" + s.image, render(s.scene, o).color);
    auto c = grade_class(*a, dir);
    ASSERT_TRUE(c) << c.error().message;
    const SceneGrade& g = student(*c, "pair").scenes[0];
    ASSERT_TRUE(g.diagnosis.has_value());
    const Diagnosis& d = *g.diagnosis;
    ASSERT_TRUE(d.diagnosed) << d.best_label << " margin " << d.margin << " share " << d.share_outside;
    ASSERT_TRUE(d.pair) << d.best_label;
    // phongref's own render of the pair is inside that pair's band everywhere.
    EXPECT_EQ(d.share_outside, 0.0);
    std::vector<std::string> items;
    bool share_said = false;
    for (const std::string& line : g.feedback) {
        if (line.rfind("1. ", 0) == 0 || line.rfind("2. ", 0) == 0) items.push_back(line);
        share_said = share_said || (line.rfind("Diagnosis", 0) == 0 && line.find("on all but 0% of the compared surface") != std::string::npos);
    }
    EXPECT_TRUE(share_said);
    ASSERT_EQ(items.size(), 2u);
    for (Mistake m : {Mistake::ld_ls_swapped, Mistake::no_attenuation}) {
        int in = 0;
        for (const std::string& line : items) in += line.find(std::string(mistake_description(m))) != std::string::npos;
        EXPECT_EQ(in, 1) << mistake_name(m);
    }
    expect_measured_wording(g, "pair");
}

// kd in place of ks (a held-out bug) on the lab scene two_lights at 64 x 64: kd 0.9 grey against
// ks-ignored's 1 puts the specular within a tenth of ks-ignored's, and the one-pixel neighbourhood
// of the band holds the difference on all 416 pixels where the two renders differ (docs/grading.md,
// "Rates on shader submissions"). The image is drawn here by the bug's definition: phongref's
// correct render of the scene with each material's ks replaced by its kd. The data cannot
// determine whether ks was ignored or replaced, so nothing may be named; the feedback says why.
// The rule is not a blanket refusal: the true ks-ignored image of the same scene lies outside the
// band of kd in place of ks (its highlight saturates where 0.9 Ls S does not), so the data do
// determine it and it is named, as on the sphere scene (kd (0.8, 0.3, 0.2), far from 1).
TEST(DiagnoseOpenSet, AnImageTheDataCannotTellFromAnotherCoefficientIsNotNamed) {
    auto a = load_assignment(test::source_dir() + "/examples/assignment/assignment.toml");
    ASSERT_TRUE(a) << a.error().message;
    a->width = a->height = 64;
    std::vector<AssignmentScene> kept;
    for (AssignmentScene& s : a->scenes) {
        if (s.name != "two_lights" && s.name != "sphere") continue;
        s.scene.camera.width = s.scene.camera.height = 64;
        for (Scene& alt : s.alternatives) alt.camera.width = alt.camera.height = 64;
        kept.push_back(s);
    }
    ASSERT_EQ(kept.size(), 2u);
    a->scenes = kept;
    const std::string dir = test::make_temp_dir("open-set-coefficient");
    for (const AssignmentScene& s : a->scenes) {
        Scene kd_spec = s.scene;
        for (Material& m : kd_spec.materials) m.ks = m.kd;
        write_png(dir + "/kd-on-specular/" + s.image, render(kd_spec, RenderOptions{}).color);
        RenderOptions o;
        o.mistakes.add(Mistake::ks_ignored);
        write_png(dir + "/ks-ignored/" + s.image, render(s.scene, o).color);
    }
    auto c = grade_class(*a, dir);
    ASSERT_TRUE(c) << c.error().message;
    auto scene_of = [&](const std::string& who, const std::string& name) -> const SceneGrade& {
        for (const SceneGrade& g : student(*c, who).scenes)
            if (g.scene == name) return g;
        ADD_FAILURE() << name;
        return student(*c, who).scenes[0];
    };
    for (const char* who : {"kd-on-specular"}) {
        const SceneGrade& g = scene_of(who, "two_lights");
        ASSERT_TRUE(g.diagnosis.has_value()) << who;
        const Diagnosis& d = *g.diagnosis;
        EXPECT_FALSE(d.diagnosed) << who << ": named as " << d.best_label;
        EXPECT_EQ(d.undetermined_by, "the material's kd in place of ks") << who;
        bool said = false;
        for (const std::string& line : g.feedback) said = said || line.find("the image cannot determine which") != std::string::npos;
        EXPECT_TRUE(said) << who;
        expect_measured_wording(g, who);
    }
    for (const char* name : {"two_lights", "sphere"}) {
        const SceneGrade& g = scene_of("ks-ignored", name);
        ASSERT_TRUE(g.diagnosis.has_value()) << name;
        EXPECT_TRUE(g.diagnosis->diagnosed && g.diagnosis->best_label == "ks-ignored") << name << ": " << g.diagnosis->best_label;
        EXPECT_EQ(g.diagnosis->undetermined_by, "") << name;
    }
    fs::remove_all(dir);
}

// The rule itself: the relative margin is not enough, the overall tolerance bounds the share,
// and no pixel may be a gross outlier of the variant's band.
TEST(DiagnoseOpenSet, ExplainNeedsTheBandNoGrossPixelAndTheMargin) {
    Diagnosis d;
    d.best = {Mistake::swapped_model};
    d.margin = 100;
    explain(d, 0.02, 0.01, GrossCount{}, 4);  // twice the share overall allows: not explained, however near
    EXPECT_FALSE(d.diagnosed);
    explain(d, 0.01, 0.01, GrossCount{}, 4);  // overall passes at its tolerance (within_overall is <=)
    EXPECT_TRUE(d.diagnosed);
    explain(d, 0.001, 0.01, GrossCount{1, 4.5}, 4);  // one pixel 4.5 widths out: a correct render has none
    EXPECT_FALSE(d.diagnosed);
    EXPECT_EQ(d.gross_pixels, 1);
    d.margin = 1.5;          // inside the band but not clearly nearer than the correct render
    explain(d, 0.0, 0.01, GrossCount{}, 4);
    EXPECT_FALSE(d.diagnosed);
    EXPECT_FALSE(Diagnosis{}.diagnosed);  // nothing is named before the absolute test
}

}  // namespace
}  // namespace phongref
