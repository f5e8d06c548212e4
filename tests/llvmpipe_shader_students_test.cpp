// The independent shader class of tests/llvmpipe/shader_students.h handed in as shader
// submissions (grade_shader_class on llvmpipe): every bug is an edit of the correct pair that
// the reference compiler accepts, and on a small assignment the correct pair loses no point while
// each bug is named rightly or not at all, never as a mistake the student did not make.
// Not for: the full rates (glsl_rates --shaders, docs/grading.md) or hostile shaders
// (llvmpipe_shader_run_test, llvmpipe_shader_grade_test).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "grade/assignment.h"
#include "image/image.h"
#include "llvmpipe/shader_students.h"
#include "llvmpipe/student_mistakes.h"
#include "shader_grade/shader_grade.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

std::string shaders_dir() { return test::source_dir() + "/tests/llvmpipe/student_shaders"; }

// The assignment file's [shaders] table and the example's rubric, as the classes below use them.
constexpr const char* kShaderFiles = "[shaders]\nvertex = \"student.vert\"\nfragment = \"student.frag\"\n";
constexpr const char* kExampleRubric =
    "[rubric]\noverall = { points = 4, tolerance = 0.01 }\nfalloff = 1\nhighlight-position = 1\n"
    "highlight-size = 1\nambient = 1\nspecular-model = 1\nterm-colours = 1\n";

std::string validator() {
#ifdef PHONGREF_GLSLANG_VALIDATOR
    return PHONGREF_GLSLANG_VALIDATOR;
#else
    return "glslangValidator";
#endif
}

// Grading with this build's phongref-gl and the reference compiler, scratch files in `work`.
ShaderGradeOptions grade_options(const std::string& work) {
    ShaderGradeOptions o;
    o.run.gl_host = PHONGREF_GL_HOST;
    o.run.validator = validator();
    o.work_dir = work;
    return o;
}

// Every bug of student_mistakes.h has its shader student, in the same order, after the correct
// one; each writable one differs from the correct pair, and the reference compiler accepts it
// (a bug that does not compile would be a compile-error row, not a measurement of the grader).
TEST(ShaderStudents, EveryBugIsACompilingEditOfTheCorrectPair) {
    const auto& bugs = glsl_render::student_mistakes();
    const auto& students = shader_students();
    ASSERT_EQ(students.size(), bugs.size() + 1);
    EXPECT_EQ(students[0].name, "correct");
    EXPECT_TRUE(students[0].edits.empty() && students[0].pair.empty());
    const std::string dir = test::make_temp_dir("shader_students");
    ASSERT_TRUE(write_shader_student(students[0], shaders_dir(), dir + "/correct"));
    const std::string correct = test::read_text(dir + "/correct/student.vert") + test::read_text(dir + "/correct/student.frag");
    int writable = 0;
    for (size_t i = 0; i < bugs.size(); ++i) {
        const ShaderStudent& s = students[i + 1];
        EXPECT_EQ(s.name, bugs[i].name);
        auto w = write_shader_student(s, shaders_dir(), dir + "/" + s.name);
        if (!s.not_writable.empty()) {
            ASSERT_FALSE(w) << s.name;
            EXPECT_NE(w.error().message.find("cannot be written"), std::string::npos) << w.error().message;
            continue;
        }
        ASSERT_TRUE(w) << w.error().message;
        ++writable;
        const std::string vert = dir + "/" + s.name + "/student.vert", frag = dir + "/" + s.name + "/student.frag";
        EXPECT_NE(test::read_text(vert) + test::read_text(frag), correct) << s.name;
        auto r = test::run(test::quoted(validator()) + " -l " + test::quoted(vert) + " " + test::quoted(frag));
        EXPECT_EQ(r.exit_code, 0) << s.name << ": " << r.output;
    }
    // gamma-missing, normals-model-matrix and power-law-2.2 cannot be written (shader_students.cpp
    // says why); every other bug of the 37 can.
    EXPECT_EQ(writable, int(bugs.size()) - 3);
    auto r = test::run(test::quoted(validator()) + " -l " + test::quoted(dir + "/correct/student.vert") + " " +
                       test::quoted(dir + "/correct/student.frag"));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    fs::remove_all(dir);
}

// An edit whose line is not in the pair is an error naming the student, never a silent copy of
// the correct pair.
TEST(ShaderStudents, AMissingLineIsAnError) {
    ShaderStudent s{"broken", {{false, "no such line\n", "x\n"}}, "", ""};
    const std::string dir = test::make_temp_dir("shader_students_bad");
    auto w = write_shader_student(s, shaders_dir(), dir + "/broken");
    ASSERT_FALSE(w);
    EXPECT_NE(w.error().message.find("broken: the edited line is not once in correct.frag"), std::string::npos) << w.error().message;
    EXPECT_FALSE(fs::exists(dir + "/broken/student.frag"));
    fs::remove_all(dir);
}

// The bugs handed in: catalogue mistakes that the two lab scenes show (each loses points on both,
// measured), and two held-out ones. Each is named rightly or not at all. kd-on-specular at 64 x 64
// on two_lights (kd 0.9 grey, ks 0.5, so kd Ls S is within a tenth of ks-ignored's Ls S) lies
// inside ks-ignored's band everywhere and was named ks-ignored; the grader now finds that the
// image cannot tell kd in place of ks from ks ignored and names neither (docs/grading.md).
const std::vector<std::string>& handed_in_bugs() {
    static const std::vector<std::string> bugs = {"reversed-light", "ks-ignored", "gamma-twice", "diffuse-capped", "kd-on-specular"};
    return bugs;
}

TEST(ShaderStudents, HandedInTheCorrectPairLosesNothingAndNoBugIsMisnamed) {
    const std::string dir = test::make_temp_dir("shader_students_class");
    const std::string cls = dir + "/class";
    ASSERT_TRUE(write_shader_student(*find_shader_student("correct"), shaders_dir(), cls + "/correct"));
    for (const std::string& b : handed_in_bugs()) {
        auto w = write_shader_student(*find_shader_student(b), shaders_dir(), cls + "/" + b);
        ASSERT_TRUE(w) << w.error().message;
    }
    // Two lab scenes and one hidden one at 64 x 64, the example's rubric: every criterion is
    // measurable there (asserted through `possible` below) and the class grades in seconds.
    const std::string scenes = test::source_dir() + "/examples/assignment/scenes/";
    test::write_text(dir + "/a.toml",
                     "title = \"students\"\nsubmit = \"shaders\"\nhidden-scenes = 1\nhidden-seed = 11\n"
                     "encoding = \"srgb-png\"\nwidth = 64\nheight = 64\n" + std::string(kShaderFiles) +
                     "[[scenes]]\nfile = \"" + scenes + "sphere.json\"\nimage = \"sphere.png\"\n"
                     "[[scenes]]\nfile = \"" + scenes + "two_lights.json\"\nimage = \"two_lights.png\"\n" + kExampleRubric);
    auto a = load_assignment(dir + "/a.toml");
    ASSERT_TRUE(a) << a.error().message;
    const ShaderGradeOptions o = grade_options(dir + "/work");
    auto g = grade_shader_class(*a, cls, o);
    ASSERT_TRUE(g) << g.error().message;
    ASSERT_EQ(g->graded.scenes.size(), 3u);
    EXPECT_TRUE(g->problems.empty()) << g->problems[0].student << " " << g->problems[0].message;

    const StudentGrade* correct = find_student(g->grades, "correct");
    ASSERT_NE(correct, nullptr);
    for (const SceneGrade& s : correct->scenes) {
        EXPECT_TRUE(s.graded) << s.scene;
        EXPECT_GT(s.possible, 0) << s.scene;  // a scene that gives no point proves nothing
        EXPECT_EQ(s.score, s.possible) << s.scene;
        for (const CriterionResult& c : s.criteria)
            EXPECT_NE(c.verdict, Verdict::fail) << s.scene << ": " << criterion_name(c.kind) << ": " << c.reason;
    }
    for (const std::string& b : handed_in_bugs()) {
        const StudentGrade* st = find_student(g->grades, b);
        ASSERT_NE(st, nullptr) << b;
        const bool held_out = glsl_render::find_student_mistake(b)->held_out;
        int named_right = 0;
        for (size_t si = 0; si < st->scenes.size(); ++si) {
            const SceneGrade& s = st->scenes[si];
            ASSERT_TRUE(s.graded) << b << " " << s.scene;
            if (si < 2) {
                EXPECT_LT(s.score, s.possible) << b << " " << s.scene << ": the lab scenes show every bug handed in";
            }
            if (!s.diagnosis || !s.diagnosis->diagnosed) continue;
            const Diagnosis& d = *s.diagnosis;
            const bool right = !held_out && (d.best_label == b || std::count(d.equally_labels.begin(), d.equally_labels.end(), b) > 0);
            EXPECT_TRUE(right) << b << " " << s.scene << ": named " << d.best_label;
            named_right += right;
        }
        // A catalogue bug the lab scenes show is named on them (the grader's goal (a)); a
        // held-out one never is.
        if (!held_out) {
            EXPECT_GE(named_right, 2) << b;
        }
    }
    fs::remove_all(dir);
}

// `from` replaced by `to` in `text`, every occurrence; at least one must be there (the pair's
// lines this test edits).
std::string replaced(std::string text, const std::string& from, const std::string& to) {
    EXPECT_NE(text.find(from), std::string::npos) << from;
    for (size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size())) text.replace(at, from.size(), to);
    return text;
}

// A Gouraud lab and a flat lab (hidden-shading): student_shaders/per_vertex, the correct lighting
// per vertex, and the same lit once per triangle at a_centroid with flat varyings, lose no point
// on a lab scene of their mode and on the hidden scenes of hidden-shading, while the correct
// per-pixel pair handed in beside the Gouraud one loses points on its hidden scenes, so the key
// decides what is drawn. Fails before hidden-shading: an unknown key, and every hidden scene was per pixel.
TEST(ShaderStudents, PerVertexPairsPassTheHiddenScenesOfTheirShadingMode) {
    const std::string dir = test::make_temp_dir("shader_students_modes");
    const std::string vert = test::read_text(shaders_dir() + "/per_vertex.vert"), frag = test::read_text(shaders_dir() + "/per_vertex.frag");
    for (const char* d : {"/gouraud/class/mode", "/flat/class/mode"}) fs::create_directories(dir + d);
    test::write_text(dir + "/gouraud/class/mode/student.vert", vert);
    test::write_text(dir + "/gouraud/class/mode/student.frag", frag);
    std::string flat_vert = replaced(vert, "in vec3 a_normal;", "in vec3 a_normal;\nin vec3 a_centroid;");
    flat_vert = replaced(flat_vert, "vec3 position = world.xyz;", "vec3 position = (u_model * vec4(a_centroid, 1.0)).xyz;");
    test::write_text(dir + "/flat/class/mode/student.vert", replaced(flat_vert, "\nout vec3 v_", "\nflat out vec3 v_"));
    test::write_text(dir + "/flat/class/mode/student.frag", replaced(frag, "\nin vec3 v_", "\nflat in vec3 v_"));
    const std::string sphere = test::read_text(test::source_dir() + "/examples/assignment/scenes/sphere.json");
    ASSERT_EQ(sphere.substr(0, 1), "{");  // the scene's own keys follow; "shading" is put first
    for (const std::string mode : {"gouraud", "flat"}) {
        const std::string at = dir + "/" + mode;
        ASSERT_TRUE(write_shader_student(*find_shader_student("correct"), shaders_dir(), at + "/class/correct"));
        test::write_text(at + "/sphere.json", "{\n  \"shading\": \"" + mode + "\"," + sphere.substr(1));
        // One lab scene and three hidden ones at 64 x 64 with the example's rubric, as above.
        test::write_text(at + "/a.toml",
                         "title = \"modes\"\nsubmit = \"shaders\"\nhidden-scenes = 3\nhidden-seed = 11\nhidden-shading = \"" + mode +
                             "\"\nencoding = \"srgb-png\"\nwidth = 64\nheight = 64\n" + kShaderFiles +
                             "[[scenes]]\nfile = \"sphere.json\"\nimage = \"sphere.png\"\n" + kExampleRubric);
        auto a = load_assignment(at + "/a.toml");
        ASSERT_TRUE(a) << a.error().message;
        ShaderGradeOptions o = grade_options(at + "/work");
        o.probes = false;  // the grade is what is asserted
        auto g = grade_shader_class(*a, at + "/class", o);
        ASSERT_TRUE(g) << g.error().message;
        ASSERT_EQ(g->graded.scenes.size(), 4u);
        ASSERT_TRUE(g->problems.empty()) << g->problems[0].message;
        const StudentGrade* pair = find_student(g->grades, "mode");
        const StudentGrade* per_pixel = find_student(g->grades, "correct");
        ASSERT_TRUE(pair && per_pixel);
        for (const SceneGrade& s : pair->scenes) {
            EXPECT_TRUE(s.graded) << mode << " " << s.scene;
            EXPECT_GT(s.possible, 0) << s.scene;  // a scene that gives no point proves nothing
            EXPECT_EQ(s.score, s.possible) << mode << " " << s.scene;
        }
        size_t hidden_lost = 0;
        for (size_t si = 1; si < per_pixel->scenes.size(); ++si) {
            hidden_lost += per_pixel->scenes[si].score < per_pixel->scenes[si].possible;
            std::printf("%s: per-pixel pair on %s: %g of %g\n", mode.c_str(), per_pixel->scenes[si].scene.c_str(),
                        per_pixel->scenes[si].score, per_pixel->scenes[si].possible);
        }
        // Flat scenes give a per-pixel pair the face normals, so it differs from flat shading
        // only in where v and l are taken (the fragment, not the centroid): measured, within the
        // tolerances on these three scenes at 64 x 64, so only the Gouraud run must lose points.
        if (mode == "gouraud") {
            EXPECT_GT(hidden_lost, 0u) << mode << ": the per-pixel pair passes every hidden scene: the key would decide nothing";
        }
    }
    fs::remove_all(dir);
}

// One pair drew every scene, so a mistake named on one scene must hold on the others
// (grade/consistency.h). On the example shader assignment two held-out bugs draw, on one hidden
// scene each, exactly what a catalogue mistake draws (docs/grading.md, "Rates on shader
// submissions"): directional-specular-negated on hidden-2 (its one light is directional, and
// reflecting the light's own direction is reflect-wrong-sign) and attenuation-d-squared on
// hidden-1 (a spot light 5,800 units away: 1/d^2 and a cosine compared with radians both leave
// the ambient alone). Both were named there before the check. The catalogue students of those
// mistakes keep their names on those scenes: their other scenes hold the same render.
TEST(ShaderStudents, ANameTheStudentsOtherScenesContradictIsWithdrawn) {
    const std::string dir = test::make_temp_dir("shader_students_across");
    const std::string cls = dir + "/class";
    const std::vector<std::string> held_out = {"directional-specular-negated", "attenuation-d-squared"};
    const std::vector<std::string> named_as = {"reflect-wrong-sign", "cutoff-as-angle"};
    for (const std::vector<std::string>* list : {&held_out, &named_as})
        for (const std::string& b : *list) {
            auto w = write_shader_student(*find_shader_student(b), shaders_dir(), cls + "/" + b);
            ASSERT_TRUE(w) << w.error().message;
        }
    auto a = load_assignment(test::source_dir() + "/examples/shader-assignment/assignment.toml");
    ASSERT_TRUE(a) << a.error().message;
    ShaderGradeOptions o = grade_options(dir + "/work");
    o.probes = false;  // the names are what is asserted
    auto g = grade_shader_class(*a, cls, o);
    ASSERT_TRUE(g) << g.error().message;
    auto scene_of = [&](const StudentGrade& st, const std::string& name) -> const SceneGrade* {
        for (const SceneGrade& sc : st.scenes)
            if (sc.scene == name) return &sc;
        return nullptr;
    };
    const std::vector<std::string> where = {"hidden-2", "hidden-1"};
    for (size_t i = 0; i < held_out.size(); ++i) {
        const StudentGrade* st = find_student(g->grades, held_out[i]);
        ASSERT_NE(st, nullptr);
        for (const SceneGrade& sc : st->scenes)
            EXPECT_FALSE(sc.diagnosis && sc.diagnosis->diagnosed) << held_out[i] << " on " << sc.scene << " named " << sc.diagnosis->best_label;
        const SceneGrade* there = scene_of(*st, where[i]);
        ASSERT_NE(there, nullptr);
        ASSERT_TRUE(there->diagnosis) << held_out[i] << " on " << where[i] << ": not diagnosed at all";
        const Diagnosis& d = *there->diagnosis;
        // The scene alone still fits the catalogue mistake: the name is withdrawn by another scene.
        EXPECT_EQ(d.best_label, named_as[i]);
        ASSERT_FALSE(d.ruled_out.empty()) << held_out[i] << " on " << where[i];
        const Diagnosis::Contradiction& c = d.ruled_out[0];
        std::printf("%s on %s: %s ruled out by %s, %.3g%% outside (allowed %.3g%%), %lld pixels grossly\n", held_out[i].c_str(),
                    where[i].c_str(), c.label.c_str(), c.scene.c_str(), 100 * c.share_outside, 100 * c.share_tolerance,
                    static_cast<long long>(c.gross_pixels));
        EXPECT_EQ(c.label, named_as[i]);
        EXPECT_NE(c.scene, where[i]);
        // The figure that withdraws it: the other image fails the overall or outliers test.
        EXPECT_TRUE(c.share_outside > c.share_tolerance || c.gross_pixels > 0) << c.share_outside << " " << c.gross_pixels;
        bool said = false;
        for (const std::string& f : there->feedback) said |= f.find("does not account for what your shaders do") != std::string::npos;
        EXPECT_TRUE(said) << held_out[i];

        const StudentGrade* real = find_student(g->grades, named_as[i]);
        ASSERT_NE(real, nullptr);
        const SceneGrade* real_there = scene_of(*real, where[i]);
        ASSERT_NE(real_there, nullptr);
        ASSERT_TRUE(real_there->diagnosis);
        EXPECT_TRUE(real_there->diagnosis->diagnosed) << named_as[i] << " on " << where[i];
        EXPECT_EQ(real_there->diagnosis->best_label, named_as[i]);
        // A catalogue student's name is never withdrawn (a variant the scene could not tell from
        // it may be ruled out, and the name stays).
        for (const SceneGrade& sc : real->scenes) {
            if (!sc.diagnosis || sc.diagnosis->ruled_out.empty()) continue;
            for (const std::string& f : sc.feedback) std::printf("%s on %s: %s\n", named_as[i].c_str(), sc.scene.c_str(), f.c_str());
            EXPECT_TRUE(sc.diagnosis->diagnosed && sc.diagnosis->best_label == named_as[i])
                    << named_as[i] << " on " << sc.scene << ": " << sc.diagnosis->best_label << ", ruled out "
                    << sc.diagnosis->ruled_out[0].label << " by " << sc.diagnosis->ruled_out[0].scene;
        }
    }
    fs::remove_all(dir);
}

// The example shader assignment's hidden-1 (seed 2026, linear EXR): a spot light at d ~ 5,800 and
// a Blinn-Phong material of shininess 413. The unnormalised-half-vector student's
// pow(dot(N, L + V), alpha) passes FLT_MAX and is +inf, which the host writes to the EXR; the
// light-unnormalised student's lit pixels are +inf too (an unnormalised L of length 5,800 times
// kd Ld). Both images are barred (`nonfinite`, "zero") and diagnosed with the infinities kept:
// phongref's variant draws +inf where GLSL's pow overflows, so the first is named; read as 0 the
// second was named as the ambient-only image (attenuated-ambient + cutoff-as-angle) before, and no
// variant draws its +inf. Before the infinities were kept neither image was diagnosed (and the
// rates left unnormalised-half-vector 17 of 18, docs/grading.md "Rates on shader submissions").
TEST(ShaderStudents, AnImageWithInfinitiesIsDiagnosedOnlyByARenderThatDrawsThem) {
    const std::string dir = test::make_temp_dir("shader_students_inf");
    const std::string cls = dir + "/class";
    const std::vector<std::string> names = {"correct", "unnormalised-half-vector", "light-unnormalised"};
    for (const std::string& n : names) {
        auto w = write_shader_student(*find_shader_student(n), shaders_dir(), cls + "/" + n);
        ASSERT_TRUE(w) << w.error().message;
    }
    // 128 x 128, not the example's 256: a quarter of the pixels, and the overflow still covers
    // a disc of the floor (counted below). An assignment has a lab scene: the example's sphere.
    const std::string scenes = test::source_dir() + "/examples/assignment/scenes/";
    test::write_text(dir + "/a.toml", "title = \"inf\"\nsubmit = \"shaders\"\nhidden-scenes = 1\nhidden-seed = 2026\n"
                                      "encoding = \"linear-exr\"\nwidth = 128\nheight = 128\n" + std::string(kShaderFiles) +
                                      "[[scenes]]\nfile = \"" + scenes + "sphere.json\"\nimage = \"sphere.exr\"\n" + kExampleRubric);
    auto a = load_assignment(dir + "/a.toml");
    ASSERT_TRUE(a) << a.error().message;
    ASSERT_EQ(a->rule(ImageProblem::nonfinite), ProblemRule::zero);
    ShaderGradeOptions o = grade_options(dir + "/work");
    o.probes = false;  // the diagnosis is what is asserted
    auto g = grade_shader_class(*a, cls, o);
    ASSERT_TRUE(g) << g.error().message;
    ASSERT_EQ(g->graded.scenes.size(), 2u);
    ASSERT_EQ(g->graded.scenes[1].name, "hidden-1");
    ASSERT_TRUE(g->problems.empty()) << g->problems[0].message;
    // The drawings as staged: the two bugs' hold +inf (not vacuous), the correct one none.
    for (const std::string& n : names) {
        auto im = read_image(o.work_dir + "/class/" + n + "/hidden-1.exr");
        ASSERT_TRUE(im) << im.error().message;
        int64_t infinite = 0;
        for (size_t i = 0; i < im->size(); ++i) infinite += std::isinf(im->data()[i]);
        std::printf("%s: %lld infinite values\n", n.c_str(), static_cast<long long>(infinite));
        if (n == "correct") {
            EXPECT_EQ(infinite, 0);
        } else {
            EXPECT_GT(infinite, 0) << n;
        }
    }
    const SceneGrade& right = find_student(g->grades, "correct")->scenes[1];
    EXPECT_TRUE(right.graded);
    EXPECT_GT(right.possible, 0);  // a scene that gives no point proves nothing
    EXPECT_EQ(right.score, right.possible);
    const SceneGrade& half = find_student(g->grades, "unnormalised-half-vector")->scenes[1];
    EXPECT_FALSE(half.graded);
    EXPECT_EQ(half.score, 0);
    ASSERT_TRUE(half.diagnosis.has_value());
    EXPECT_TRUE(half.diagnosis->diagnosed) << half.diagnosis->best_label << ", " << 100 * half.diagnosis->share_outside << "% outside";
    EXPECT_EQ(half.diagnosis->best_label, "unnormalised-half-vector");
    const SceneGrade& light = find_student(g->grades, "light-unnormalised")->scenes[1];
    EXPECT_FALSE(light.graded);
    ASSERT_TRUE(light.diagnosis.has_value());  // diagnosed, so the test below is not vacuous
    EXPECT_FALSE(light.diagnosis->diagnosed) << "named " << light.diagnosis->best_label;
    EXPECT_FALSE(light.fit && light.fit->named) << "a fit named";
    fs::remove_all(dir);
}

}  // namespace
}  // namespace phongref
