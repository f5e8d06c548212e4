// The grader against a student whose renderer is not phongref: the example assignment drawn by
// tests/llvmpipe/glsl_render (phongref's tessellation, GLSL 3.30 on Mesa's llvmpipe through
// headless EGL, 8-bit sRGB PNG). A correct GLSL render must lose no points on any criterion,
// while being a different rasteriser's image (pixels differ from phongref's own render); and
// the classic mistakes, made in the GLSL itself, are diagnosed as phongref's injected ones.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "compare/compare.h"
#include "grade/grade.h"
#include "raster/render.h"
#include "scene/import_scene.h"
#include "scene/load_scene.h"
#include "llvmpipe/student_mistakes.h"
#include "scenegen/random_scene.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

std::string glsl_render() { return PHONGREF_GLSL_RENDER; }
std::string example() { return test::source_dir() + "/examples/assignment/assignment.toml"; }

// Renders one scene of the assignment, at the assignment's size, into `out`.
test::CommandResult render_glsl(const Assignment& a, const AssignmentScene& s, const std::string& out,
                                const std::vector<std::string>& extra = {}) {
    fs::create_directories(fs::path(out).parent_path());
    std::string cmd = test::quoted(glsl_render()) + " " + test::quoted(s.file) + " " + test::quoted(out) + " --size " +
                      std::to_string(a.width) + "x" + std::to_string(a.height);
    for (const std::string& e : extra) cmd += " " + e;
    return test::run(cmd);
}

const StudentGrade& student(const ClassGrade& c, const std::string& id) {
    if (const StudentGrade* s = find_student(c, id)) return *s;
    ADD_FAILURE() << "no student " << id;
    static StudentGrade none;
    return none;
}

// A mistake made in the student's GLSL (glsl_render --mistake), what phongref calls it, and a
// scene of the example that shows it clearly enough to cost points.
struct GlslMistake {
    std::string flag;
    Mistake as;
    std::string shown_in;
};
const std::vector<GlslMistake> kMistakes = {
    {"no-normalize", Mistake::unnormalised_normal, "low_poly"},
    {"swapped-model", Mistake::swapped_model, "sphere"},
    {"unnormalised-half-vector", Mistake::unnormalised_half_vector, "sphere"},
    {"no-attenuation", Mistake::no_attenuation, "floor"},
};

std::string scene_key(const AssignmentScene& s) { return fs::path(s.file).stem().string(); }

// A correct GLSL render: every criterion passes or cannot be measured, full marks, no diagnosis;
// and the image differs from phongref's own render (PNGs in phongref_dir) somewhere. Prints each
// criterion's figure and the image's distance from phongref's.
void expect_full_marks_from_another_rasteriser(const Assignment& a, const ClassGrade& c, const std::string& id,
                                               const std::string& phongref_dir) {
    const StudentGrade& ok = student(c, id);
    ASSERT_EQ(ok.scenes.size(), a.scenes.size());
    int64_t differing_total = 0;
    for (size_t si = 0; si < a.scenes.size(); ++si) {
        const SceneGrade& g = ok.scenes[si];
        EXPECT_TRUE(g.graded) << g.scene;
        for (const CriterionResult& r : g.criteria) {
            EXPECT_NE(r.verdict, Verdict::fail) << id << " " << g.scene << " " << criterion_name(r.kind) << ": " << r.detail << " "
                                                << r.reason;
            std::printf("  %s %-12s %-19s %-15s figure %-12.6g tolerance %-10.6g %s\n", id.c_str(), g.scene.c_str(),
                        criterion_name(r.kind), to_string(r.verdict), r.figure, r.tolerance, r.detail.c_str());
        }
        EXPECT_DOUBLE_EQ(g.score, g.possible) << id << " " << g.scene;
        EXPECT_FALSE(g.diagnosis.has_value()) << id << " " << g.scene << ": diagnosed as " << g.diagnosis->best_label;

        // A different rasteriser's image, not a copy of phongref's: compared as both PNGs read.
        auto mine = read_image(g.image_path);
        auto theirs = read_image(phongref_dir + "/" + a.scenes[si].image);
        ASSERT_TRUE(mine && theirs);
        ASSERT_TRUE(same_shape(*mine, *theirs));
        int64_t differing = 0;
        for (int y = 0; y < mine->height(); ++y)
            for (int x = 0; x < mine->width(); ++x) {
                bool d = false;
                for (int ch = 0; ch < 3; ++ch) d = d || mine->at(x, y, ch) != theirs->at(x, y, ch);
                differing += d;
            }
        differing_total += differing;
        auto m = compare_images(*theirs, *mine, 0.02);
        ASSERT_TRUE(m) << m.error().message;
        std::printf("%s vs phongref, %s: rmse %.3g (linear, all pixels), max |difference| %.3g at (%d, %d), %lld of %lld "
                    "pixels differ in 8 bits, %.4g%% by more than 0.02; grader's rmse over compared pixels %.3g\n",
                    id.c_str(), g.scene.c_str(), m->rmse, m->max_abs, m->worst_x, m->worst_y, (long long)differing,
                    (long long)m->pixels_compared, 100 * m->share_over_threshold, g.metrics.rmse);
        ::testing::Test::RecordProperty(id + "_rmse_" + g.scene, std::to_string(m->rmse));
        ::testing::Test::RecordProperty(id + "_differing_pixels_" + g.scene, std::to_string(differing));
    }
    EXPECT_GT(differing_total, 0) << id << ": glsl_render's images equal phongref's bit for bit: not another rasteriser";
}

TEST(LlvmpipeGrade, RendererRunsOnLlvmpipe) {
    const std::string dir = test::make_temp_dir("llvmpipe-info");
    auto a = load_assignment(example());
    ASSERT_TRUE(a) << a.error().message;
    const auto r = render_glsl(*a, a->scenes[0], dir + "/x.png", {"--verbose"});
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("llvmpipe"), std::string::npos) << r.output;
    std::printf("%s", r.output.c_str());
}

TEST(LlvmpipeGrade, CorrectGlslRenderLosesNoPointsAndMistakesAreDiagnosed) {
    auto loaded = load_assignment(example());
    ASSERT_TRUE(loaded) << loaded.error().message;
    const Assignment& a = *loaded;
    const std::string dir = test::make_temp_dir("llvmpipe-grade");
    const std::string root = dir + "/class";
    for (const AssignmentScene& s : a.scenes) {
        const auto r = render_glsl(a, s, root + "/llvmpipe/" + s.image);
        ASSERT_EQ(r.exit_code, 0) << s.name << ": " << r.output;
        // The same with 4x MSAA (llvmpipe's sample pattern, not phongref's ordered grid): its
        // silhouettes are blended with the background as a student's multisampled window's are.
        const auto r4 = render_glsl(a, s, root + "/llvmpipe-msaa4/" + s.image, {"--samples 4"});
        ASSERT_EQ(r4.exit_code, 0) << s.name << ": " << r4.output;
        for (const GlslMistake& m : kMistakes) {
            const auto rm = render_glsl(a, s, root + "/glsl-" + m.flag + "/" + s.image, {"--mistake " + m.flag});
            ASSERT_EQ(rm.exit_code, 0) << s.name << " " << m.flag << ": " << rm.output;
        }
        // phongref's own render, as a PNG, kept outside the class folder.
        fs::create_directories(dir + "/phongref");
        const auto w = write_image(dir + "/phongref/" + s.image, render(s.scene).color);
        ASSERT_TRUE(w) << w.error().message;
    }

    auto c = grade_class(a, root);
    ASSERT_TRUE(c) << c.error().message;
    ASSERT_EQ(c->students.size(), 2 + kMistakes.size());

    // The correct GLSL renders, with and without MSAA.
    expect_full_marks_from_another_rasteriser(a, *c, "llvmpipe", dir + "/phongref");
    expect_full_marks_from_another_rasteriser(a, *c, "llvmpipe-msaa4", dir + "/phongref");

    // The mistakes made in GLSL: wherever one costs points, the diagnosis names phongref's mistake
    // of the same name; and it does cost points in the scene chosen to show it.
    for (const GlslMistake& m : kMistakes) {
        const StudentGrade& s = student(*c, "glsl-" + m.flag);
        ASSERT_EQ(s.scenes.size(), a.scenes.size());
        bool shown = false;
        for (size_t si = 0; si < a.scenes.size(); ++si) {
            const SceneGrade& g = s.scenes[si];
            const bool lost = g.score < g.possible;
            if (scene_key(a.scenes[si]) == m.shown_in) {
                shown = true;
                EXPECT_TRUE(lost) << m.flag << " " << g.scene << ": no points lost";
            }
            if (!lost) continue;
            std::string failed;
            for (const CriterionResult& r : g.criteria)
                if (r.verdict == Verdict::fail) failed += std::string(" ") + criterion_name(r.kind);
            ASSERT_TRUE(g.diagnosis.has_value()) << m.flag << " " << g.scene << ": not diagnosed";
            const Diagnosis& d = *g.diagnosis;
            std::printf("glsl %s, %s: %g of %g, failed%s; diagnosed as %s, margin %.3g\n", m.flag.c_str(), g.scene.c_str(),
                        g.score, g.possible, failed.c_str(), d.best_label.c_str(), d.margin);
            EXPECT_TRUE(d.diagnosed) << m.flag << " " << g.scene << " margin " << d.margin;
            EXPECT_NE(std::find(d.best.begin(), d.best.end(), m.as), d.best.end())
                << m.flag << " " << g.scene << ": diagnosed as " << d.best_label;
            EXPECT_FALSE(d.pair) << m.flag << " " << g.scene << ": a single mistake diagnosed as the pair " << d.best_label;
        }
        EXPECT_TRUE(shown) << m.flag << ": no scene " << m.shown_in << " in the example";
    }
}

// specular-unclamped in both forms students write a spot light's loop in, on the example's
// `floor`, whose spot light leaves lit floor outside its cone where r.v < 0: glsl_render's
// `if (outside) continue;` (the light skipped there, so those pixels are lit as in the correct
// image) and, with --spot-factor, `spot * (diffuse + specular)` (the NaN times the spot factor 0
// is NaN, black). Either is named specular-unclamped; the correct render and every held-out
// bug drawn on the same scene are named nothing. Before phongref drew the first form, the grader
// left it unnamed (docs/grading.md, "Why the independent images differed from the variants").
TEST(LlvmpipeGrade, SpecularUnclampedIsNamedInBothFormsOfTheSpotLoop) {
    auto loaded = load_assignment(example());
    ASSERT_TRUE(loaded) << loaded.error().message;
    Assignment a = *loaded;
    std::erase_if(a.scenes, [](const AssignmentScene& s) { return scene_key(s) != "floor"; });
    ASSERT_EQ(a.scenes.size(), 1u) << "the example has no scene floor";
    const AssignmentScene& floor = a.scenes[0];
    const std::string dir = test::make_temp_dir("llvmpipe-spot-forms");
    const std::string root = dir + "/class";
    std::vector<std::pair<std::string, std::string>> students = {
        {"correct", ""},
        {"correct-spot-factor", "--spot-factor"},
        {"skips-light", "--mistake specular-unclamped"},
        {"spot-factor", "--mistake specular-unclamped --spot-factor"},
    };
    for (const glsl_render::StudentMistake& m : glsl_render::student_mistakes())
        if (m.held_out) students.push_back({"held-out-" + m.name, "--mistake " + m.name});
    for (const auto& [id, extra] : students) {
        const auto r = render_glsl(a, floor, root + "/" + id + "/" + floor.image, {extra});
        ASSERT_EQ(r.exit_code, 0) << id << ": " << r.output;
    }
    // The scene shows the difference between the two forms: pixels black in one, lit in the
    // other. Without such pixels the two students below would be one student drawn twice.
    auto image = [&](const std::string& id) {
        auto im = read_image(root + "/" + id + "/" + floor.image);
        EXPECT_TRUE(im) << id << ": " << im.error().message;
        return im ? *im : Image();
    };
    const Image skips = image("skips-light"), factor = image("spot-factor");
    const Image correct = image("correct"), correct_factor = image("correct-spot-factor");
    ASSERT_TRUE(same_shape(skips, factor) && same_shape(correct, correct_factor) && same_shape(skips, correct));
    int64_t black_in_factor_only = 0, factor_differs_from_correct = 0;
    auto black = [](const Image& im, int x, int y) { return im.at(x, y, 0) == 0 && im.at(x, y, 1) == 0 && im.at(x, y, 2) == 0; };
    for (int y = 0; y < skips.height(); ++y)
        for (int x = 0; x < skips.width(); ++x) {
            black_in_factor_only += black(factor, x, y) && !black(skips, x, y);
            for (int ch = 0; ch < 3; ++ch)
                factor_differs_from_correct += correct_factor.at(x, y, ch) != correct.at(x, y, ch);
        }
    std::printf("floor: %lld pixels black in the spot-factor form and lit in the skipping one\n", (long long)black_in_factor_only);
    // 1% of the floor's 256 x 256 pixels: well above the one pixel the naming share allows
    // either form's band to leave outside (the independent class measured 3,574, 5.5%).
    EXPECT_GT(black_in_factor_only, 655);
    // Both ways of writing the cone are correct code: without the mistake they draw one image,
    // bit for bit (0 x a finite term is 0), so only the NaN tells the forms apart.
    EXPECT_EQ(factor_differs_from_correct, 0);

    auto c = grade_class(a, root);
    ASSERT_TRUE(c) << c.error().message;
    ASSERT_EQ(c->students.size(), students.size());
    for (const char* id : {"correct", "correct-spot-factor"}) {
        const SceneGrade& g = student(*c, id).scenes.at(0);
        EXPECT_DOUBLE_EQ(g.score, g.possible) << id;
        EXPECT_FALSE(g.diagnosis && g.diagnosis->diagnosed) << id << ": named " << g.diagnosis->best_label;
    }
    for (const char* id : {"skips-light", "spot-factor"}) {
        const SceneGrade& g = student(*c, id).scenes.at(0);
        EXPECT_LT(g.score, g.possible) << id << ": no points lost";
        ASSERT_TRUE(g.diagnosis.has_value()) << id << ": not diagnosed";
        const Diagnosis& d = *g.diagnosis;
        std::printf("%s: %g of %g; nearest %s, %.4g%% outside its band (naming share %.4g%%), margin %.3g, named %d\n", id,
                    g.score, g.possible, d.best_label.c_str(), 100 * d.share_outside, 100 * d.share_tolerance, d.margin,
                    int(d.diagnosed));
        EXPECT_TRUE(d.diagnosed) << id << ": nearest " << d.best_label << ", " << 100 * d.share_outside << "% outside its band";
        EXPECT_EQ(d.best, std::vector<Mistake>{Mistake::specular_unclamped}) << id << ": " << d.best_label;
    }
    for (const auto& [id, extra] : students) {
        if (id.rfind("held-out-", 0) != 0) continue;
        const SceneGrade& g = student(*c, id).scenes.at(0);
        EXPECT_FALSE(g.diagnosis && g.diagnosis->diagnosed) << id << ": named " << g.diagnosis->best_label;
    }
}

// Beyond the example: the reference scenes and generated scenes (the grader test's seed), graded
// at 192 x 192 with every criterion, drawn by llvmpipe with and without MSAA. They hold what the
// example does not: spot and directional lights, orthographic cameras, one-sided shading, OBJ
// meshes, several materials, and Gouraud and flat shading modes, each drawn by its own shaders.
TEST(LlvmpipeGrade, ReferenceAndGeneratedScenesLoseNoPoints) {
    const std::string dir = test::make_temp_dir("llvmpipe-scenes");
    Assignment a = every_criterion_assignment(dir + "/scenes.json", 192, 192);
    auto add = [&](const std::string& name, const std::string& file, Scene scene) {
        scene.camera.width = a.width;
        scene.camera.height = a.height;
        a.scenes.push_back({name, file, name + ".png", std::move(scene)});
    };
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(test::source_dir() + "/reference_scenes"))
        if (e.path().extension() == ".json") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
        auto scene = import_scene(f.string());
        ASSERT_TRUE(scene) << scene.error().message;
        add(f.stem().string(), f.string(), scene->scene);
    }
    RandomSceneOptions ro;
    ro.mesh_dir = test::source_dir() + "/reference_scenes/meshes";
    for (uint64_t i = 0; i < 6; ++i) {
        // (name built by appending: GCC 12's -Wrestrict misfires on "g" + std::to_string(i))
        std::string name = "g";
        name += std::to_string(i);
        const std::string text = random_scene_json(20261221, i, ro), file = dir + "/" + name + ".json";
        test::write_text(file, text);
        LoadOptions lo;
        lo.allow_outside = true;  // the generator names the repository's meshes by absolute path
        auto scene = load_scene_text(text, file, dir, lo);
        ASSERT_TRUE(scene) << scene.error().message;
        add(name, file, *scene);
    }
    const std::string root = dir + "/class";
    for (const AssignmentScene& s : a.scenes) {
        const std::vector<std::pair<std::string, std::string>> students = {{"llvmpipe", ""}, {"llvmpipe-msaa4", "--samples 4"}};
        for (const auto& [id, extra] : students) {
            const auto r = render_glsl(a, s, root + "/" + id + "/" + s.image, {"--allow-outside", extra});
            ASSERT_EQ(r.exit_code, 0) << s.name << ": " << r.output;
        }
    }
    auto c = grade_class(a, root);
    ASSERT_TRUE(c) << c.error().message;
    for (const char* id : {"llvmpipe", "llvmpipe-msaa4"}) {
        const StudentGrade& st = student(*c, id);
        ASSERT_EQ(st.scenes.size(), a.scenes.size());
        // Per criterion, the measured figure that came nearest its tolerance (falloff: the
        // exponent's distance from 1), for the record.
        std::map<CriterionKind, std::pair<double, std::string>> nearest;
        for (const SceneGrade& g : st.scenes) {
            EXPECT_TRUE(g.graded) << id << " " << g.scene;
            for (const CriterionResult& r : g.criteria) {
                EXPECT_NE(r.verdict, Verdict::fail) << id << " " << g.scene << " " << criterion_name(r.kind) << ": " << r.detail << " "
                                                    << r.reason;
                if (r.verdict != Verdict::pass || r.tolerance <= 0) continue;
                const double share = std::abs(r.kind == CriterionKind::falloff ? r.figure - 1 : r.figure) / r.tolerance;
                auto& n = nearest[r.kind];
                if (share >= n.first) n = {share, g.scene + ": " + r.detail};
            }
            EXPECT_DOUBLE_EQ(g.score, g.possible) << id << " " << g.scene;
            std::printf("%s %-24s %g of %g, rmse over compared pixels %.3g\n", id, g.scene.c_str(), g.score, g.possible, g.metrics.rmse);
        }
        for (const auto& [kind, n] : nearest)
            std::printf("%s nearest its tolerance, %s: %.0f%% of it, %s\n", id, criterion_name(kind), 100 * n.first, n.second.c_str());
    }
}

// Gouraud and flat shading are drawn too (a vertex shader, a geometry shader): against phongref's
// render in the same mode they differ only where the two rasterisers cover a pixel differently.
TEST(LlvmpipeGrade, GouraudAndFlatMatchPhongrefInTheSameMode) {
    auto a = load_assignment(example());
    ASSERT_TRUE(a) << a.error().message;
    const std::string dir = test::make_temp_dir("llvmpipe-modes");
    for (const AssignmentScene& s : a->scenes)
        for (ShadingMode mode : {ShadingMode::gouraud, ShadingMode::flat}) {
            const std::string name = mode == ShadingMode::gouraud ? "gouraud" : "flat";
            const std::string out = dir + "/" + name + "-" + s.image;
            const auto r = render_glsl(*a, s, out, {"--shading " + name});
            ASSERT_EQ(r.exit_code, 0) << r.output;
            RenderOptions o;
            o.shading = mode;
            const Image ref = displayable(render(s.scene, o).color, Encoding::srgb_png);
            auto mine = read_image(out);
            ASSERT_TRUE(mine) << mine.error().message;
            auto m = compare_images(ref, *mine, 0.02);
            ASSERT_TRUE(m) << m.error().message;
            std::printf("%s %s: rmse %.3g, %.4g%% of pixels over 0.02\n", s.name.c_str(), name.c_str(), m->rmse,
                        100 * m->share_over_threshold);
            EXPECT_LT(m->rmse, 5e-3) << s.name << " " << name;
            EXPECT_LT(m->share_over_threshold, 1e-3) << s.name << " " << name;
        }
}

// Every failure is one line on stderr and a non-zero exit.
TEST(LlvmpipeGrade, FailuresAreOneLine) {
    const std::string dir = test::make_temp_dir("llvmpipe-errors");
    const std::string scene = test::source_dir() + "/examples/assignment/scenes/sphere.json";
    // glsl_render's own output is one line, its last; Mesa may warn on lines of its own before it.
    auto one_line = [](const test::CommandResult& r, int code) {
        EXPECT_EQ(r.exit_code, code) << r.output;
        ASSERT_FALSE(r.output.empty());
        ASSERT_EQ(r.output.back(), '\n') << r.output;
        const size_t last = r.output.rfind('\n', r.output.size() - 2);
        const size_t start = last == std::string::npos ? 0 : last + 1;
        EXPECT_EQ(r.output.compare(start, 13, "glsl_render: "), 0) << r.output;
        EXPECT_EQ(r.output.find("glsl_render: "), start) << r.output;
    };
    one_line(test::run(test::quoted(glsl_render()) + " " + test::quoted(dir + "/none.json") + " " + test::quoted(dir + "/o.png")), 3);
    one_line(test::run(test::quoted(glsl_render()) + " " + test::quoted(scene) + " " + test::quoted(dir + "/o.png") + " --mistake nonsense"), 2);
    one_line(test::run(test::quoted(glsl_render()) + " " + test::quoted(scene)), 2);
    one_line(test::run(test::quoted(glsl_render()) + " " + test::quoted(scene) + " " + test::quoted(dir + "/o.png") + " --size 0x5"), 2);
    one_line(test::run(test::quoted(glsl_render()) + " " + test::quoted(scene) + " " + test::quoted(dir + "/o.png") + " --samples 64"), 4);
    one_line(test::run(test::quoted(glsl_render()) + " " + test::quoted(scene) + " " + test::quoted(dir + "/no/such/dir/o.png")), 4);
    // No llvmpipe: another Gallium driver is refused rather than graded as if it were llvmpipe.
    one_line(test::run("GALLIUM_DRIVER=softpipe " + test::quoted(glsl_render()) + " " + test::quoted(scene) + " " + test::quoted(dir + "/o.png")), 4);
}

}  // namespace
}  // namespace phongref
