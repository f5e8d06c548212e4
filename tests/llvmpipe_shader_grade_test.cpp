// A class handing in shaders (src/shader_grade/shader_grade.h), graded end to end on llvmpipe:
// a correct pair loses no point on the lab or the hidden scenes, the skeleton (ambient only)
// fails the criteria that look at the diffuse and specular terms, hostile pairs and folder names
// are their students' rows; and the assignment keys hidden-scenes and hidden-seed are checked.
// Not for: one contained run (llvmpipe_shader_run_test) or image classes (grade_test).
#include <gtest/gtest.h>

#include <pty.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "grade/assignment.h"
#include "scene/text_sanitize.h"
#include "shader_grade/shader_grade.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

std::string example(const char* file) { return test::read_text(test::source_dir() + "/examples/shader-assignment/" + file); }

// Two lab scenes and two hidden ones at 64x64: small enough to grade in seconds; every
// criterion of the example's rubric is measurable on them (asserted below through `possible`).
std::string assignment_text(const std::string& extra) {
    const std::string scenes = test::source_dir() + "/examples/assignment/scenes/";
    return "title = \"shader class\"\nsubmit = \"shaders\"\n" + extra +
           "encoding = \"srgb-png\"\nwidth = 64\nheight = 64\n"
           "[shaders]\nvertex = \"student.vert\"\nfragment = \"student.frag\"\n"
           "[[scenes]]\nfile = \"" + scenes + "sphere.json\"\nimage = \"sphere.png\"\n"
           "[[scenes]]\nfile = \"" + scenes + "two_lights.json\"\nimage = \"two_lights.png\"\n"
           "[rubric]\noverall = { points = 4, tolerance = 0.01 }\nfalloff = 1\nhighlight-position = 1\n"
           "highlight-size = 1\nambient = 1\nspecular-model = 1\nterm-colours = 1\n";
}

void write_student(const std::string& dir, const std::string& vert, const std::string& frag) {
    fs::create_directories(dir);
    test::write_text(dir + "/student.vert", vert);
    test::write_text(dir + "/student.frag", frag);
}

const StudentGrade& student(const ClassGrade& c, const std::string& id) {
    const StudentGrade* s = find_student(c, id);
    if (!s) throw std::runtime_error("no student " + id);
    return *s;
}

// The class of five, graded once: ctest runs each test of a binary in a process of its own, so a
// fixture shared by five tests graded it five times (about 16 s each on the loaded machine).
void grade_the_class(const std::string& dir, std::optional<ShaderClassGrade>& graded) {
    const std::string cls = dir + "/class";
    const std::string vert = example("student.vert");
    write_student(cls + "/correct", vert, test::read_text(test::source_dir() + "/tests/llvmpipe/shader_solution.frag"));
    write_student(cls + "/skeleton", vert, example("student.frag"));
    // An endless loop doing work each turn (llvmpipe's loop limiter ends a bare one: see
    // llvmpipe_shader_run_test), and a syntax error.
    std::string loop = example("student.frag"), body;
    for (int k = 0; k < 64; ++k) body += "x = sin(x) * 1.0001 + cos(x); ";
    loop.insert(loop.find("void main() {") + 13, "\nfloat x = v_position.x; while (u_pass >= 0) { " + body + "} frag_color = vec4(x); return;\n");
    write_student(cls + "/loops", vert, loop);
    // Hostile folder names, as grade_class reads them: a blank, a newline, a byte not UTF-8.
    write_student(cls + "/bad name\n\xff", vert, "#version 330 core\nvoid main() { x }\n");
    // The exporter's own pair of the first lab scene: specialised to that scene's lights.
    auto e = test::run(test::quoted_cli() + " export " + test::quoted(test::source_dir() + "/examples/assignment/scenes/sphere.json") +
                       " --to glsl -o " + test::quoted(dir + "/gl"));
    ASSERT_EQ(e.exit_code, 0) << e.output;
    write_student(cls + "/exporter", test::read_text(dir + "/gl/scene.vert"), test::read_text(dir + "/gl/scene.frag"));
    test::write_text(dir + "/a.toml", assignment_text("hidden-scenes = 2\nhidden-seed = 11\n"));
    auto a = load_assignment(dir + "/a.toml");
    ASSERT_TRUE(a) << a.error().message;
    ShaderGradeOptions o;
    o.run.gl_host = PHONGREF_GL_HOST;
#ifdef PHONGREF_GLSLANG_VALIDATOR
    o.run.validator = PHONGREF_GLSLANG_VALIDATOR;
#endif
    // 1 s of CPU is over six times what one 256^2 scene takes (0.15 s measured,
    // docs/shader-assignments.md), and keeps the looping student's 4 scenes to seconds.
    o.run.limits.cpu_seconds = 1;
    o.work_dir = dir + "/work";
    auto g = grade_shader_class(*a, cls, o);
    ASSERT_TRUE(g) << g.error().message;
    graded = std::move(*g);
}

void grades_the_lab_scenes_then_the_hidden_ones(const std::optional<ShaderClassGrade>& graded) {
    ASSERT_TRUE(graded);
    ASSERT_EQ(graded->visible, 2u);
    ASSERT_EQ(graded->graded.scenes.size(), 4u);
    EXPECT_EQ(graded->graded.scenes[2].name, "hidden-1");
    EXPECT_EQ(graded->graded.scenes[3].name, "hidden-2");
    EXPECT_EQ(graded->grades.students.size(), 5u);
}

void correct_shaders_lose_no_point_on_lab_or_hidden_scenes(const std::optional<ShaderClassGrade>& graded) {
    ASSERT_TRUE(graded);
    const StudentGrade& s = student(graded->grades, "correct");
    for (const SceneGrade& g : s.scenes) {
        EXPECT_TRUE(g.graded) << g.scene;
        EXPECT_GT(g.possible, 0) << g.scene;  // a scene that can give no point proves nothing
        EXPECT_EQ(g.score, g.possible) << g.scene;
        for (const CriterionResult& c : g.criteria)
            EXPECT_NE(c.verdict, Verdict::fail) << g.scene << ": " << criterion_name(c.kind) << ": " << c.reason;
    }
    const size_t k = size_t(&s - graded->grades.students.data());
    EXPECT_EQ(graded->summaries[k], "your shaders pass 2 of 2 lab scenes and 2 of 2 hidden scenes");
}

void the_exporters_pair_passes_the_scene_it_was_exported_from(const std::optional<ShaderClassGrade>& graded) {
    ASSERT_TRUE(graded);
    const SceneGrade& g = student(graded->grades, "exporter").scenes[0];
    EXPECT_TRUE(g.graded);
    EXPECT_EQ(g.score, g.possible);
}

void the_skeleton_fails_the_shading_criteria(const std::optional<ShaderClassGrade>& graded) {
    ASSERT_TRUE(graded);
    const StudentGrade& s = student(graded->grades, "skeleton");
    for (const SceneGrade& g : s.scenes) {
        ASSERT_TRUE(g.graded) << g.scene;  // it draws: an image graded, not a problem row
        EXPECT_LT(g.score, g.possible) << g.scene;
        bool overall_failed = false;
        for (const CriterionResult& c : g.criteria)
            if (c.kind == CriterionKind::overall) overall_failed = c.verdict == Verdict::fail;
        EXPECT_TRUE(overall_failed) << g.scene << ": ambient alone is far outside the band";
        EXPECT_TRUE(g.diagnosis.has_value() || g.fit.has_value()) << g.scene << ": a failed scene is diagnosed";
    }
    const size_t k = size_t(&s - graded->grades.students.data());
    EXPECT_EQ(graded->summaries[k], "your shaders pass 0 of 2 lab scenes and 0 of 2 hidden scenes");
}

void failed_shaders_are_their_students_problem_rows(const std::optional<ShaderClassGrade>& graded) {
    ASSERT_TRUE(graded);
    for (const auto& [id, outcome] : {std::pair<std::string, ShaderOutcome>{"loops", ShaderOutcome::timeout},
                                      {printable_text("bad name\n\xff"), ShaderOutcome::compile_error}}) {
        const StudentGrade& s = student(graded->grades, id);
        EXPECT_EQ(s.score, 0) << id;
        for (const SceneGrade& g : s.scenes) {
            EXPECT_FALSE(g.graded) << id << " " << g.scene;
            ASSERT_EQ(g.problems.size(), 1u) << id << " " << g.scene;
            EXPECT_EQ(g.problems[0].problem, ImageProblem::missing);
            EXPECT_EQ(g.problems[0].message.find(std::string("not drawn: your shaders: ") + shader_outcome_name(outcome)), 0u)
                << g.problems[0].message;
            EXPECT_EQ(g.problems[0].message.find('\n'), std::string::npos);
        }
        size_t rows = 0;
        for (const ShaderProblem& p : graded->problems) rows += p.student == id && p.outcome == outcome ? 1 : 0;
        EXPECT_EQ(rows, 4u) << id << ": one problem row per scene, 2 lab and 2 hidden";
    }
}

// Each check of the class as it was a test of its own before, on the one grading.
TEST(ShaderClass, GradedOnceEachCheckHolds) {
    const std::string dir = test::make_temp_dir("shader_grade");
    std::optional<ShaderClassGrade> graded;
    grade_the_class(dir, graded);
    ASSERT_TRUE(graded);
    {
        SCOPED_TRACE("GradesTheLabScenesThenTheHiddenOnes");
        grades_the_lab_scenes_then_the_hidden_ones(graded);
    }
    {
        SCOPED_TRACE("CorrectShadersLoseNoPointOnLabOrHiddenScenes");
        correct_shaders_lose_no_point_on_lab_or_hidden_scenes(graded);
    }
    {
        SCOPED_TRACE("TheExportersPairPassesTheSceneItWasExportedFrom");
        the_exporters_pair_passes_the_scene_it_was_exported_from(graded);
    }
    {
        SCOPED_TRACE("TheSkeletonFailsTheShadingCriteria");
        the_skeleton_fails_the_shading_criteria(graded);
    }
    {
        SCOPED_TRACE("FailedShadersAreTheirStudentsProblemRows");
        failed_shaders_are_their_students_problem_rows(graded);
    }
    fs::remove_all(dir);
}

// `phongref grade` on a shader assignment grades it (it refused with exit 3 before) and prints
// each student's line of lab and hidden scenes passed.
TEST(ShaderGradeCommand, GradesAShaderClass) {
    const std::string dir = test::make_temp_dir("shader_grade_cli");
    write_student(dir + "/class/correct", example("student.vert"), test::read_text(test::source_dir() + "/tests/llvmpipe/shader_solution.frag"));
    test::write_text(dir + "/a.toml", assignment_text("hidden-scenes = 1\nhidden-seed = 5\n"));
    auto r = test::run("PHONGREF_GL=" + test::quoted(PHONGREF_GL_HOST) + " " + test::quoted_cli() + " grade " + test::quoted(dir + "/a.toml") +
                       " " + test::quoted(dir + "/class") + " --out " + test::quoted(dir + "/out") + " --quiet");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("correct: your shaders pass 2 of 2 lab scenes and 1 of 1 hidden scenes"), std::string::npos) << r.output;
    EXPECT_TRUE(fs::exists(dir + "/out/grades.json"));
    fs::remove_all(dir);
}

// A shell command line run with stdin, stdout and stderr a pseudo-terminal (forkpty(3)), as
// `phongref grade` runs at a staff member's terminal: what it wrote there, and its exit status.
test::CommandResult run_on_terminal(const std::string& command_line) {
    test::CommandResult out;
    int master = -1;
    const pid_t pid = forkpty(&master, nullptr, nullptr, nullptr);
    if (pid < 0) return out;
    if (pid == 0) {
        execl("/bin/sh", "sh", "-c", command_line.c_str(), static_cast<char*>(nullptr));
        _exit(127);
    }
    char buffer[4096];
    for (;;) {
        const ssize_t n = read(master, buffer, sizeof buffer);
        if (n > 0) out.output.append(buffer, size_t(n));
        else if (n < 0 && errno == EINTR) continue;
        else break;  // EIO: the child side closed
    }
    close(master);
    int status = 0;
    waitpid(pid, &status, 0);
    out.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return out;
}

// The progress bar (src/cli/progress.h) counts (student, scene) units: on a terminal its counts
// never pass students x scenes and never fall, its last drawing is that total with the bar full,
// and it is cleared before the table; with stderr not a terminal (stdout one or not) nothing is
// drawn (no carriage return, no escape sequence), only one line per student, the last at the total. A class of two
// correct students (no probes) on the 2 lab scenes and 1 hidden scene at 64 x 64: 6 units.
TEST(ShaderGradeCommand, ProgressCountsEachStudentsScenes) {
    const std::string dir = test::make_temp_dir("shader_grade_progress");
    const std::string frag = test::read_text(test::source_dir() + "/tests/llvmpipe/shader_solution.frag");
    write_student(dir + "/class/ann", example("student.vert"), frag);
    write_student(dir + "/class/bob", example("student.vert"), frag);
    test::write_text(dir + "/a.toml", assignment_text("hidden-scenes = 1\nhidden-seed = 5\n"));
    const std::string command = "PHONGREF_GL=" + test::quoted(PHONGREF_GL_HOST) + " " + test::quoted_cli() + " grade " +
                                test::quoted(dir + "/a.toml") + " " + test::quoted(dir + "/class") + " --out ";
    const size_t total = 2 * 3;

    auto tty = run_on_terminal(command + test::quoted(dir + "/tty"));
    ASSERT_EQ(tty.exit_code, 0) << tty.output;
    // Each drawing is "\r\033[K[bar] N/T done  ...": read N, T and the bar off each.
    std::vector<size_t> counts;
    std::string last_bar;
    for (size_t at = tty.output.find("\r\033[K["); at != std::string::npos; at = tty.output.find("\r\033[K[", at + 1)) {
        const size_t open = at + 4, close = tty.output.find(']', open);
        ASSERT_NE(close, std::string::npos);
        size_t n = 0, t = 0;
        ASSERT_EQ(std::sscanf(tty.output.c_str() + close + 1, " %zu/%zu done", &n, &t), 2) << tty.output.substr(at, 80);
        EXPECT_EQ(t, total);
        if (!counts.empty()) {
            EXPECT_GE(n, counts.back()) << "the count fell";
        }
        counts.push_back(n);
        last_bar = tty.output.substr(open + 1, close - open - 1);
    }
    ASSERT_FALSE(counts.empty()) << "no bar drawn on a terminal:\n" << tty.output;
    EXPECT_EQ(counts.back(), total);
    EXPECT_EQ(last_bar, std::string(30, '#'));  // 30: Progress's bar width; full when every unit is drawn and graded
    // Cleared after the last drawing, before the table and the students' lines.
    const size_t cleared = tty.output.find("\r\033[K", tty.output.rfind("\r\033[K[") + 1);
    ASSERT_NE(cleared, std::string::npos);
    EXPECT_NE(tty.output.find("ann: your shaders pass", cleared), std::string::npos) << tty.output;

    // stdout a terminal, stderr (where the bar goes) a file: the bar is not drawn on either.
    auto half = run_on_terminal(command + test::quoted(dir + "/half") + " 2>" + test::quoted(dir + "/stderr.txt"));
    ASSERT_EQ(half.exit_code, 0) << half.output;
    const std::string half_err = test::read_text(dir + "/stderr.txt");
    EXPECT_EQ(half_err.find('\r'), std::string::npos) << half_err;
    EXPECT_EQ(half_err.find('\033'), std::string::npos) << half_err;
    EXPECT_EQ(half.output.find('\033'), std::string::npos) << half.output;
    EXPECT_NE(half_err.find("[6/6] "), std::string::npos) << half_err;  // the lines instead, the last at the total

    // stderr and stdout not a terminal: test::run reads both through a pipe.
    auto piped = test::run(command + test::quoted(dir + "/piped"));
    ASSERT_EQ(piped.exit_code, 0) << piped.output;
    EXPECT_EQ(piped.output.find('\r'), std::string::npos) << piped.output;
    EXPECT_EQ(piped.output.find('\033'), std::string::npos) << piped.output;
    std::vector<size_t> lines;
    for (size_t at = 0; at < piped.output.size();) {
        const size_t end = std::min(piped.output.find('\n', at), piped.output.size());
        size_t n = 0, t = 0;
        if (std::sscanf(piped.output.substr(at, end - at).c_str(), "[%zu/%zu]", &n, &t) == 2) {
            EXPECT_EQ(t, total);
            lines.push_back(n);
        }
        at = end + 1;
    }
    ASSERT_EQ(lines.size(), 2u) << piped.output;  // one per student, when its last scene is graded
    EXPECT_EQ(lines.back(), total);
    fs::remove_all(dir);
}

// The keys' bad values: one line naming the key.
TEST(ShaderAssignmentKeys, BadValuesNameTheKey) {
    const std::string dir = test::make_temp_dir("shader_keys");
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"hidden-scenes = -1\nhidden-seed = 1\n", "hidden-scenes"},
        {"hidden-scenes = 101\nhidden-seed = 1\n", "hidden-scenes"},
        {"hidden-scenes = \"4\"\nhidden-seed = 1\n", "hidden-scenes"},
        {"hidden-scenes = 2\n", "hidden-seed"},
        {"hidden-scenes = 2\nhidden-seed = -3\n", "hidden-seed"},
        {"hidden-scenes = 2\nhidden-seed = 1.5\n", "hidden-seed"},
    };
    for (const auto& [extra, key] : cases) {
        test::write_text(dir + "/a.toml", assignment_text(extra));
        auto a = load_assignment(dir + "/a.toml");
        ASSERT_FALSE(a) << extra;
        EXPECT_NE(a.error().message.find(": " + key + ": "), std::string::npos) << a.error().message;
        EXPECT_EQ(a.error().message.find('\n'), std::string::npos) << a.error().message;
    }
    // Not with image submissions.
    std::string images = assignment_text("hidden-scenes = 2\nhidden-seed = 1\n");
    images.replace(images.find("submit = \"shaders\""), 18, "submit = \"images\"");
    images.erase(images.find("[shaders]"), images.find("[[scenes]]") - images.find("[shaders]"));
    test::write_text(dir + "/b.toml", images);
    auto b = load_assignment(dir + "/b.toml");
    ASSERT_FALSE(b);
    EXPECT_NE(b.error().message.find(": hidden-scenes: only with submit"), std::string::npos) << b.error().message;
    // Good values are read.
    test::write_text(dir + "/c.toml", assignment_text("hidden-scenes = 3\nhidden-seed = 42\n"));
    auto c = load_assignment(dir + "/c.toml");
    ASSERT_TRUE(c) << c.error().message;
    EXPECT_EQ(c->hidden_scenes, 3);
    EXPECT_EQ(c->hidden_seed, 42u);
    fs::remove_all(dir);
}

}  // namespace
}  // namespace phongref
