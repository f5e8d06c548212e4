// The probes of a shader submission (src/shader_grade/probes.h) on llvmpipe: buggy student
// shaders made by one-line edits of the test class's correct shader each get the probe that
// names their term, with its figures; the correct shader gets no finding; a scene that cannot
// show a probe says so; and grade_shader_class puts the probes into grades.json and the feedback.
// Not for: the criteria (llvmpipe_shader_grade_test) or one contained run (llvmpipe_shader_run_test).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "grade/assignment.h"
#include "grade/grade_report.h"
#include "shader_grade/probes.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

// Scene A shows every probe: two point lights with La rows and coloured Ld and Ls, the first
// attenuated, broad highlights (shininess 4) on a sphere that fills most of the 64^2 frame,
// nothing near the 8-bit ceiling. Scene B cannot show the specular probes: its one light has
// Ls = 0, so ks, Ls and the shininess change nothing phongref draws, though ks is not 0.
const char* kSceneA = R"({
  "image": {"width": 64, "height": 64},
  "camera": {"type": "perspective", "eye": [0, 0, 4], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 40},
  "ambient": [0.04, 0.04, 0.04],
  "lights": [
    {"name": "key", "type": "point", "position": [2.5, 2, 3], "La": [0.05, 0.05, 0.05], "Ld": [0.8, 0.6, 0.4],
     "Ls": [0.6, 0.55, 0.5], "attenuation": [0.5, 0.05, 0.02]},
    {"name": "fill", "type": "point", "position": [-3, -1, 2.5], "La": [0.03, 0.04, 0.05], "Ld": [0.3, 0.4, 0.6],
     "Ls": [0.5, 0.6, 0.8]}
  ],
  "materials": {"m": {"ka": [0.5, 0.5, 0.5], "kd": [0.6, 0.6, 0.6], "ks": [0.4, 0.4, 0.4], "shininess": 4, "model": "phong"}},
  "objects": [{"type": "sphere", "material": "m", "center": [0, 0, 0], "radius": 1.2, "segments": 48, "rings": 24}]
})";
const char* kSceneB = R"({
  "image": {"width": 64, "height": 64},
  "camera": {"type": "perspective", "eye": [0, 0, 4], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 40},
  "ambient": [0.05, 0.05, 0.05],
  "lights": [{"name": "matte", "type": "point", "position": [2, 2, 3], "Ld": [0.9, 0.8, 0.7], "Ls": [0, 0, 0]}],
  "materials": {"m": {"ka": [0.5, 0.5, 0.5], "kd": [0.6, 0.6, 0.6], "ks": [0.5, 0.5, 0.5], "shininess": 10, "model": "phong"}},
  "objects": [{"type": "sphere", "material": "m", "center": [0, 0, 0], "radius": 1.2, "segments": 48, "rings": 24}]
})";

// The correct shader with one textual edit; the edit's text must be there, so a change of the
// solution breaks the test loudly instead of leaving a student correct.
std::string edited(const std::string& from, const std::string& to) {
    std::string s = test::read_text(test::source_dir() + "/tests/llvmpipe/shader_solution.frag");
    const size_t at = s.find(from);
    if (at == std::string::npos) throw std::runtime_error("shader_solution.frag has no '" + from + "'");
    for (size_t k = at; k != std::string::npos; k = s.find(from, k + to.size())) s.replace(k, from.size(), to);
    return s;
}

struct Student {
    std::string name, fragment;
    int scene;                         // the assignment's scene: 0 B, 1 A
    std::vector<std::string> probes;   // the probes run (all when empty), to keep the test short
    int64_t cpu_seconds = 20;          // ShaderRunLimits' default
};

// A loop doing work each turn (llvmpipe's loop limiter ends a bare one: llvmpipe_shader_run_test)
// wherever kd is 0: only the kd = 0 drawing loops.
std::string loops_without_kd() {
    std::string body;
    for (int k = 0; k < 64; ++k) body += "x = sin(x) * 1.0001 + cos(x); ";
    return edited("frag_color = vec4(colour, 1.0);", "if (u_material.kd.r == 0.0) { float x = p.x; while (u_pass >= 0) { " + body +
                                                         "} frag_color = vec4(x); return; } frag_color = vec4(colour, 1.0);");
}

const std::vector<Student>& students() {
    static const std::vector<Student> s = {
        {"correct", edited("void main() {", "void main() {"), 1, {}},
        {"kd-specular", edited("specular += factor * u_material.ks", "specular += factor * u_material.kd"), 1, {"ks = 0", "kd = 0"}},
        {"no-Ld", edited("u_material.kd * u_lights[i].Ld * nl", "u_material.kd * nl"), 1, {"Ld = 0"}},
        {"light-0-only", edited("i < u_light_count && i < MAX_LIGHTS", "i < 1"), 1, {"light 1 off", "light 2 off"}},
        {"half-shininess", edited("u_material.shininess)", "0.5 * u_material.shininess)"), 1, {"shininess x 2"}},
        // NaN (the square root of -1, at run time) wherever kd is 0: only the kd = 0 drawing has it.
        {"nan-without-kd", edited("frag_color = vec4(colour, 1.0);",
                                  "frag_color = vec4(u_material.kd.r == 0.0 ? vec3(sqrt(-1.0 - p.x * p.x)) : colour, 1.0);"),
         1, {"kd = 0"}},
        // 1 s of CPU (as llvmpipe_shader_grade_test's looping student): the drawings after the
        // looping kd = 0 must count as skipped.
        {"loops-without-kd", loops_without_kd(), 1, {"kd = 0", "ks = 0", "Ld = 0"}, 1},
        {"kd-specular-on-B", edited("specular += factor * u_material.ks", "specular += factor * u_material.kd"), 0,
         {"ks = 0", "Ls = 0", "shininess x 2"}},
    };
    return s;
}

ShaderRunOptions run_options() {
    ShaderRunOptions o;
    o.gl_host = PHONGREF_GL_HOST;
#ifdef PHONGREF_GLSLANG_VALIDATOR
    o.validator = PHONGREF_GLSLANG_VALIDATOR;
#endif
    return o;
}

void write_student(const std::string& folder, const std::string& fragment) {
    fs::create_directories(folder);
    test::write_text(folder + "/student.vert", test::read_text(test::source_dir() + "/examples/shader-assignment/student.vert"));
    test::write_text(folder + "/student.frag", fragment);
}

// ctest runs each test in a process of its own, so each draws only what it reads: a student's
// probes, and the graded class, are made on first use and kept for the other tests of the process.
struct Probes : ::testing::Test {
    static std::string dir;
    static std::optional<Assignment> assignment;
    static void SetUpTestSuite() {
        dir = test::make_temp_dir("shader_probe");
        test::write_text(dir + "/a.json", kSceneA);
        test::write_text(dir + "/b.json", kSceneB);
        test::write_text(dir + "/a.toml", "title = \"probes\"\nsubmit = \"shaders\"\nencoding = \"srgb-png\"\nwidth = 64\nheight = 64\n"
                                          "[shaders]\nvertex = \"student.vert\"\nfragment = \"student.frag\"\n"
                                          "[[scenes]]\nfile = \"b.json\"\nimage = \"b.png\"\n"
                                          "[[scenes]]\nfile = \"a.json\"\nimage = \"a.png\"\n"
                                          "[rubric]\noverall = { points = 4, tolerance = 0.01 }\n");
        auto a = load_assignment(dir + "/a.toml");
        ASSERT_TRUE(a) << a.error().message;
        assignment = std::move(*a);
    }
    static void TearDownTestSuite() { fs::remove_all(dir); }

    // The student's probes, printed for the docs' examples (docs/shader-assignments.md, "Probes").
    static const std::vector<ProbeResult>& results(const std::string& name) {
        static std::map<std::string, std::vector<ProbeResult>> done;
        static std::map<int, ProbeScene> scenes;
        if (auto it = done.find(name); it != done.end()) return it->second;
        const Student& st = *std::find_if(students().begin(), students().end(), [&](const Student& s) { return s.name == name; });
        if (!scenes.count(st.scene))
            scenes[st.scene] = prepare_probe_scene(assignment->scenes[size_t(st.scene)], assignment->encoding, 0.01,
                                                   dir + "/ref" + std::to_string(st.scene), 0);
        ProbeScene ps = scenes[st.scene];
        if (!st.probes.empty())
            std::erase_if(ps.probes, [&](const ProbeRender& pr) {
                return std::find(st.probes.begin(), st.probes.end(), probe_name(pr.probe)) == st.probes.end();
            });
        const std::string folder = dir + "/class/" + st.name;
        write_student(folder, st.fragment);
        ShaderRunOptions run = run_options();
        run.limits.cpu_seconds = st.cpu_seconds;
        std::vector<ProbeResult>& got = done[name] = probe_student(ps, folder + "/student.vert", folder + "/student.frag", run, folder + "-work");
        for (const ProbeResult& r : got) std::printf("%s: %s\n", name.c_str(), r.message.c_str());
        return got;
    }

    // The class as phongref grade runs it: the correct student and the one whose diffuse has no
    // Ld, which fails both scenes; B is first, and has one light, so its probes are the fewer.
    static const ShaderClassGrade& graded() {
        static std::optional<ShaderClassGrade> g;
        if (g) return *g;
        for (const char* name : {"correct", "no-Ld"})
            write_student(dir + "/graded/" + name,
                          std::find_if(students().begin(), students().end(), [&](const Student& s) { return s.name == name; })->fragment);
        ShaderGradeOptions o;
        o.run = run_options();
        o.work_dir = dir + "/work";
        auto r = grade_shader_class(*assignment, dir + "/graded", o);
        if (!r) throw std::runtime_error(r.error().message);
        g = std::move(*r);
        return *g;
    }
};
std::string Probes::dir;
std::optional<Assignment> Probes::assignment;

const ProbeResult& probe(const std::string& student, const std::string& name) {
    for (const ProbeResult& r : Probes::results(student))
        if (r.probe == name) return r;
    throw std::runtime_error(student + " has no probe " + name);
}

// Every switch of scene A shows, and the correct shader follows each: no finding. Each drawing
// may leave 1% of the surface outside its band and stay correct, so "agrees" allows 2%.
TEST_F(Probes, TheCorrectShaderAgreesWithEveryProbe) {
    const auto& all = results("correct");
    ASSERT_EQ(all.size(), 9u) << "7 switches and 2 lights off";
    for (const ProbeResult& r : all) {
        EXPECT_EQ(r.verdict, "agrees") << r.message;
        EXPECT_LE(r.share, 0.02) << r.message;
        EXPECT_GT(r.shows, 0.02) << r.message;  // the scene can show the switch (else "cannot-show")
        EXPECT_NE(r.message.find("changes as phongref's does"), std::string::npos) << r.message;
    }
}

// Specular with kd: ks = 0 leaves the specular term as it was. The student's change is 0 where
// phongref's is -ks Ls S, so the fit's weight on what ks = 0 changes of a specular term is -1
// (within 0.1: clipped and band-edge pixels are the only departures from an exact -1).
TEST_F(Probes, SpecularWithKdStillHasASpecularTermWithKsZero) {
    const ProbeResult& r = probe("kd-specular", "ks = 0");
    ASSERT_EQ(r.verdict, "differs") << r.message;
    EXPECT_GT(r.share, 0.02) << r.message;    // beyond the 2% two correct drawings may leave
    EXPECT_GT(r.largest, 0.02) << r.message;  // 0.4 x Ls x S: tenths at the highlights
    ASSERT_FALSE(r.terms.empty()) << r.message;
    EXPECT_TRUE(r.terms[0].changed) << r.message;
    EXPECT_NE(r.terms[0].term.find("specular"), std::string::npos) << r.message;
    for (double k : r.terms[0].coefficient) EXPECT_NEAR(k, -1.0, 0.1) << r.message;
    EXPECT_GT(r.explained, 0.9) << r.message;  // kFitExplains: the difference is that term and nothing else
    EXPECT_NE(r.message.find("still has"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("specular term"), std::string::npos) << r.message;
    // And kd = 0 takes the specular term away too: the student's change holds kd/ks = 0.6/0.4 =
    // 1.5 x phongref's specular term, which kd = 0 keeps (within 0.15, 10%: as above).
    const ProbeResult& k = probe("kd-specular", "kd = 0");
    ASSERT_EQ(k.verdict, "differs") << k.message;
    ASSERT_FALSE(k.terms.empty()) << k.message;
    EXPECT_FALSE(k.terms[0].changed) << k.message;
    EXPECT_NE(k.terms[0].term.find("specular"), std::string::npos) << k.message;
    for (double c : k.terms[0].coefficient) EXPECT_NEAR(c, 1.5, 0.15) << k.message;
    EXPECT_NE(k.message.find("also loses"), std::string::npos) << k.message;
}

// Diffuse without Ld: Ld = 0 changes nothing of the student's diffuse term, where phongref's
// loses all of it: weight -1 on what Ld = 0 changes of a diffuse term (within 0.1, as above).
TEST_F(Probes, DiffuseWithoutLdStillHasADiffuseTermWithLdZero) {
    const ProbeResult& r = probe("no-Ld", "Ld = 0");
    ASSERT_EQ(r.verdict, "differs") << r.message;
    ASSERT_FALSE(r.terms.empty()) << r.message;
    for (const ProbeTerm& t : r.terms) {
        EXPECT_TRUE(t.changed) << r.message;
        EXPECT_NE(t.term.find("diffuse"), std::string::npos) << r.message;
        for (double k : t.coefficient) EXPECT_NEAR(k, -1.0, 0.1) << r.message;
    }
    EXPECT_GT(r.explained, 0.9) << r.message;  // kFitExplains
    EXPECT_NE(r.message.find("still has"), std::string::npos) << r.message;
}

// A loop over light 0 only: switching light 1 off changes the drawing as phongref's; switching
// light 2 off changes nothing, where phongref loses light 2's terms (weight -1 on each, within 0.1).
TEST_F(Probes, ALoopOverLightZeroIsFoundByLightTwoOff) {
    const ProbeResult& one = probe("light-0-only", "light 1 off");
    EXPECT_EQ(one.verdict, "agrees") << one.message;
    const ProbeResult& r = probe("light-0-only", "light 2 off");
    ASSERT_EQ(r.verdict, "differs") << r.message;
    ASSERT_FALSE(r.terms.empty()) << r.message;
    bool light_2 = false;
    for (const ProbeTerm& t : r.terms) {
        EXPECT_TRUE(t.changed) << r.message;
        EXPECT_NE(t.light, 0) << r.message;  // light 2's terms or the ambient (its La), never light 1's
        for (double k : t.coefficient) EXPECT_NEAR(k, -1.0, 0.1) << r.message;
        light_2 = light_2 || t.light == 1;
    }
    EXPECT_TRUE(light_2) << r.message;
    EXPECT_NE(r.message.find("(light 2 'fill')"), std::string::npos) << r.message;
}

// Half the shininess: with the shininess doubled the student draws phongref's render of the
// scene itself (inside its band on all but the 1% overall tolerance), which the sentence says.
TEST_F(Probes, HalfTheShininessDrawsTheDoubledOneAsTheAskedOne) {
    const ProbeResult& r = probe("half-shininess", "shininess x 2");
    ASSERT_EQ(r.verdict, "differs") << r.message;
    EXPECT_LE(r.unswitched_share, 0.01) << r.message;
    EXPECT_GT(r.switched_share, 0.01) << r.message;  // its own image is not phongref's at twice the shininess
    EXPECT_NE(r.message.find("half the shininess"), std::string::npos) << r.message;
}

// A drawing with NaN in it is measured, not a crash: every surface pixel differs, infinitely far,
// and no term is named (the fit leaves non-finite pixels out and explains nothing).
TEST_F(Probes, NotANumberInADrawingIsAnInfiniteDifference) {
    const ProbeResult& r = probe("nan-without-kd", "kd = 0");
    ASSERT_EQ(r.verdict, "differs") << r.message;
    EXPECT_GT(r.share, 0.99) << r.message;  // NaN on every pixel of the sphere
    EXPECT_TRUE(std::isinf(r.largest)) << r.message;
    EXPECT_TRUE(r.terms.empty()) << r.message;
    EXPECT_NE(r.message.find("by up to inf"), std::string::npos) << r.message;
}

// A pair that loops on a switched scene is that probe's timeout, and no drawing is started
// after it: the probes cost the CPU limit once per drawing in flight, not once per probe. The
// probes after it are skipped even when drawn beside it, so the report does not depend on timing.
TEST_F(Probes, AfterADrawingFailsNoOtherIsStarted) {
    const ProbeResult& kd = probe("loops-without-kd", "kd = 0");
    EXPECT_EQ(kd.verdict, "not-drawn") << kd.message;
    EXPECT_NE(kd.message.find("not drawn: your shaders: timeout"), std::string::npos) << kd.message;
    for (const char* name : {"ks = 0", "Ld = 0"}) {
        const ProbeResult& r = probe("loops-without-kd", name);
        EXPECT_EQ(r.verdict, "not-drawn") << r.message;
        EXPECT_NE(r.message.find("not drawn: skipped after an earlier drawing failed"), std::string::npos) << r.message;
    }
}

// On scene B the specular probes cannot tell a specular with kd from a correct one: Ls = 0 is
// the scene as it is, and ks = 0 and the doubled shininess change no pixel phongref draws.
TEST_F(Probes, ASceneThatCannotShowAProbeSaysSo) {
    for (const char* name : {"ks = 0", "Ls = 0", "shininess x 2"}) {
        const ProbeResult& r = probe("kd-specular-on-B", name);
        EXPECT_EQ(r.verdict, "cannot-show") << r.message;
        EXPECT_NE(r.message.find("the scene cannot show it"), std::string::npos) << r.message;
        EXPECT_TRUE(r.terms.empty()) << r.message;
    }
    EXPECT_NE(probe("kd-specular-on-B", "Ls = 0").message.find("every light's Ls is 0 already"), std::string::npos);
    // Measured, not structural (ks is 0.5 there): phongref's change shows on no more than the 2%
    // two correct drawings may leave outside their bands.
    EXPECT_LE(probe("kd-specular-on-B", "ks = 0").shows, 0.02);
}

// grade_shader_class probes the student who lost points, on the first scene lost only (the
// cost bound), and reports it: SceneGrade::probes, the feedback, grades.json and the text file.
TEST_F(Probes, GradingProbesTheFailingStudentAndReportsIt) {
    const ShaderClassGrade& c = graded();
    const StudentGrade* ok = find_student(c.grades, "correct");
    const StudentGrade* bad = find_student(c.grades, "no-Ld");
    ASSERT_TRUE(ok && bad);
    for (const SceneGrade& g : ok->scenes) EXPECT_TRUE(g.probes.empty()) << g.scene << ": a passing scene is not probed";
    ASSERT_EQ(bad->scenes.size(), 2u);
    for (const SceneGrade& g : bad->scenes) EXPECT_LT(g.score, g.possible) << g.scene;
    EXPECT_TRUE(bad->scenes[1].probes.empty()) << "one scene per student";
    const SceneGrade& b = bad->scenes[0];
    ASSERT_EQ(b.probes.size(), 7u) << "one light: the 7 switches, no light off";
    const ProbeResult* ld = nullptr;
    for (const ProbeResult& r : b.probes) {
        if (r.probe == "Ld = 0") ld = &r;
        EXPECT_NE(std::find(b.feedback.begin(), b.feedback.end(), r.message), b.feedback.end()) << r.message;
    }
    ASSERT_TRUE(ld);
    EXPECT_EQ(ld->verdict, "differs") << ld->message;
    const nlohmann::json doc = class_doc(c.graded, c.grades, 0, 1);
    bool found = false;
    for (const auto& st : doc["students"])
        if (st["id"] == "no-Ld")
            for (const auto& p : st["scenes"][0]["probes"])
                found = found || (p["probe"] == "Ld = 0" && p["verdict"] == "differs" && p["terms"][0]["coefficient"].size() == 3);
    EXPECT_TRUE(found) << doc.dump(1);
    ASSERT_TRUE(write_class_outputs(doc, dir + "/out"));
    EXPECT_NE(test::read_text(dir + "/out/students/" + bad->slug + ".txt").find("Probe Ld = 0: with Ld = 0 your image still has"),
              std::string::npos);
}

}  // namespace
}  // namespace phongref
