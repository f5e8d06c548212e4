// Grading a shader class at scale (docs/shader-assignments.md, "Speed"): one contained phongref-gl
// child per student draws all of that student's scenes, `grade --shard I/N` draws only its own
// students, shards merged give the grades of one run, grades.json carries each student's summary,
// and a program kept from one job to the next shows the next job its uniforms as linked.
// Not for: the containment of one run (llvmpipe_shader_run_test) or the grades themselves
// (llvmpipe_shader_grade_test).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>

#include "image/image.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string example(const char* file) { return test::read_text(test::source_dir() + "/examples/shader-assignment/" + file); }

// One lab scene and one hidden one at 32x32: the test is about which children run and what
// the documents hold, not about the grades, and so is kept to seconds.
std::string assignment_text() {
    return "title = \"shader scale\"\nsubmit = \"shaders\"\nhidden-scenes = 1\nhidden-seed = 3\n"
           "encoding = \"srgb-png\"\nwidth = 32\nheight = 32\n"
           "[shaders]\nvertex = \"student.vert\"\nfragment = \"student.frag\"\n"
           "[[scenes]]\nfile = \"" + test::source_dir() + "/examples/assignment/scenes/sphere.json\"\nimage = \"sphere.png\"\n"
           "[rubric]\noverall = { points = 4, tolerance = 0.01 }\nambient = 1\nterm-colours = 1\n";
}

struct ShaderScale : ::testing::Test {
    static std::string dir;
    static std::vector<std::string> whole_children, shard_children[2];
    // The students, each fragment shader marked with "// marker-NAME" for the wrapper's log.
    static void SetUpTestSuite() {
        dir = test::make_temp_dir("shader_scale");
        const std::string solution = test::read_text(test::source_dir() + "/tests/llvmpipe/shader_solution.frag");
        const std::map<std::string, std::string> frags = {
            {"alice", solution},                                             // correct
            {"bob", example("student.frag")},                                // the skeleton: ambient only
            {"carol", "#version 330 core\nout vec4 frag_color;\nvoid main() { x }\n"},  // a syntax error
            {"dave", solution},                                              // correct
        };
        for (const auto& [name, frag] : frags) {
            fs::create_directories(dir + "/class/" + name);
            test::write_text(dir + "/class/" + name + "/student.vert", example("student.vert"));
            test::write_text(dir + "/class/" + name + "/student.frag", frag + "\n// marker-" + name + "\n");
        }
        test::write_text(dir + "/a.toml", assignment_text());
        // phongref-gl behind a script that logs, per child, whose shaders it was given (the
        // marker in the private copy it reads, in/scene.frag) and how many scenes (its e/K
        // arguments), then runs the real one.
        test::write_text(dir + "/gl-wrapper",
                         "#!/bin/sh\nn=0\nfor a in \"$@\"; do case \"$a\" in e/*) n=$((n+1));; esac; done\n"
                         "echo \"$(grep -o 'marker-[a-z]*' in/scene.frag) $n\" >> " + test::quoted(dir + "/children.log") +
                         "\nexec " + test::quoted(PHONGREF_GL_HOST) + " \"$@\"\n");
        fs::permissions(dir + "/gl-wrapper", fs::perms::owner_all);
        // The runs the tests read: the class whole and in two shards.
        whole_children = grade(dir + "/whole", "");
        shard_children[0] = grade(dir + "/s1", "--shard 1/2");
        shard_children[1] = grade(dir + "/s2", "--shard 2/2");
    }
    static void TearDownTestSuite() { fs::remove_all(dir); }

    // `phongref grade` with the wrapper; the children it started, "marker-NAME SCENES" each.
    static std::vector<std::string> grade(const std::string& out, const std::string& extra) {
        fs::remove(dir + "/children.log");
        auto r = test::run("PHONGREF_GL=" + test::quoted(dir + "/gl-wrapper") + " " + test::quoted_cli() + " grade " +
                           test::quoted(dir + "/a.toml") + " " + test::quoted(dir + "/class") + " --out " + test::quoted(out) +
                           " --quiet " + extra);
        EXPECT_EQ(r.exit_code, 0) << r.output;
        std::vector<std::string> lines;
        std::istringstream log(test::read_text(dir + "/children.log"));
        for (std::string line; std::getline(log, line);) lines.push_back(line);
        std::sort(lines.begin(), lines.end());
        return lines;
    }
    static json doc(const std::string& out) { return json::parse(test::read_text(out + "/grades.json")); }
};
std::string ShaderScale::dir;
std::vector<std::string> ShaderScale::whole_children, ShaderScale::shard_children[2];

// The children's lines without bob's probes: bob's skeleton draws and loses points, so it is
// probed (docs/shader-assignments.md, "Probes"), and its probes must be one more child, with all
// of them (the scene as it is and at least kd = 0 and ks = 0: more than the 2 grading scenes).
std::vector<std::string> without_probes(std::vector<std::string> lines) {
    int probe_children = 0;
    std::erase_if(lines, [&](const std::string& l) {
        const bool probes = l.rfind("marker-bob ", 0) == 0 && std::stoi(l.substr(11)) > 2;
        probe_children += probes ? 1 : 0;
        return probes;
    });
    EXPECT_EQ(probe_children, 1) << "bob's probes: one child for all of them";
    return lines;
}

// Before: one child per (student, scene), and every shard drew every student.
TEST_F(ShaderScale, OneChildPerStudentAndAShardDrawsOnlyItsOwn) {
    // alice, bob and dave draw both scenes in one child; carol's pair, which glslangValidator
    // refuses, is shown to the driver once, on the first scene (nonportable or compile-error).
    EXPECT_EQ(without_probes(whole_children),
              (std::vector<std::string>{"marker-alice 2", "marker-bob 2", "marker-carol 1", "marker-dave 2"}));
    // In name order alice, bob, carol, dave: shard 1/2 is alice and carol, 2/2 bob and dave.
    EXPECT_EQ(shard_children[0], (std::vector<std::string>{"marker-alice 2", "marker-carol 1"}));
    EXPECT_EQ(without_probes(shard_children[1]), (std::vector<std::string>{"marker-bob 2", "marker-dave 2"}));
}

TEST_F(ShaderScale, ShardsMergedGradeAsOneRun) {
    auto r = test::run(test::quoted_cli() + " grade merge " + test::quoted(dir + "/s1") + " " + test::quoted(dir + "/s2") +
                       " --out " + test::quoted(dir + "/merged"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    // Every student's entry as one run wrote it: scores, criteria, problems, the summary.
    const json whole = doc(dir + "/whole"), merged = doc(dir + "/merged");
    ASSERT_EQ(merged["students"].size(), 4u);
    EXPECT_EQ(merged["students"], whole["students"]);
    EXPECT_EQ(merged["scenes"], whole["scenes"]);
    // The merge prints the summary lines too.
    EXPECT_NE(r.output.find("alice: your shaders pass 1 of 1 lab scenes and 1 of 1 hidden scenes"), std::string::npos) << r.output;
}

TEST_F(ShaderScale, GradesJsonHasEachStudentsSummary) {
    const json d = doc(dir + "/whole");
    std::map<std::string, json> by_id;
    for (const json& st : d["students"]) by_id[st["id"]] = st["shaders"];
    ASSERT_EQ(by_id.size(), 4u);
    // The completed shader scores every point on both scenes (llvmpipe_shader_grade_test holds
    // it on more); a pair that does not compile draws nothing and passes none.
    EXPECT_EQ(by_id["alice"]["summary"], "your shaders pass 1 of 1 lab scenes and 1 of 1 hidden scenes");
    EXPECT_EQ(by_id["carol"]["summary"], "your shaders pass 0 of 1 lab scenes and 0 of 1 hidden scenes");
    EXPECT_EQ(by_id["carol"]["lab_passed"], 0);
    EXPECT_EQ(by_id["carol"]["hidden_passed"], 0);
    EXPECT_EQ(by_id["alice"]["lab_scenes"], 1);
    EXPECT_EQ(by_id["alice"]["hidden_scenes"], 1);
    EXPECT_EQ(by_id["alice"]["lab_passed"], 1);
    EXPECT_EQ(by_id["alice"]["hidden_passed"], 1);
    // The skeleton draws the ambient term only: the overall criterion fails on the lit sphere.
    EXPECT_EQ(by_id["bob"]["lab_passed"], 0);
    // students/SLUG.json is the student's entry, so it has the summary too.
    const json alice = json::parse(test::read_text(dir + "/whole/students/alice.json"));
    EXPECT_EQ(alice["shaders"]["summary"], by_id["alice"]["summary"]);
}

// phongref-gl keeps a program for the next job of the same shaders: that job must see every
// uniform as linked, not as the job before left it. Folder B is folder A without u_ambient, so
// the skeleton (ke + ka (La_global + sum La)) draws B darker than A unless A's value stays set.
TEST_F(ShaderScale, AKeptProgramShowsTheNextJobItsUniformsAsLinked) {
    const std::string a = dir + "/gl-a", b = dir + "/gl-b", shaders = dir + "/gl-shaders";
    auto e = test::run(test::quoted_cli() + " export " + test::quoted(test::source_dir() + "/examples/assignment/scenes/sphere.json") +
                       " --to glsl --passes total -o " + test::quoted(a));
    ASSERT_EQ(e.exit_code, 0) << e.output;
    fs::create_directories(b);
    fs::create_directories(shaders);
    fs::copy_file(a + "/geometry.bin", b + "/geometry.bin");
    json gl = json::parse(test::read_text(a + "/scene.gl.json"));
    json kept = json::array();
    for (const json& u : gl["uniforms"])
        if (u["name"] != "u_ambient") kept.push_back(u);
    ASSERT_EQ(kept.size() + 1, gl["uniforms"].size()) << "the export sets u_ambient";
    gl["uniforms"] = kept;
    test::write_text(b + "/scene.gl.json", gl.dump());
    test::write_text(shaders + "/scene.vert", example("student.vert"));
    test::write_text(shaders + "/scene.frag", example("student.frag"));
    const std::string gl_host = test::quoted(PHONGREF_GL_HOST) + " --shaders " + test::quoted(shaders) + " ";
    auto alone = test::run(gl_host + test::quoted(b) + " " + test::quoted(dir + "/b-alone"));
    ASSERT_EQ(alone.exit_code, 0) << alone.output;
    auto after = test::run(gl_host + test::quoted(a) + " " + test::quoted(dir + "/a-first") + " " + test::quoted(b) + " " +
                           test::quoted(dir + "/b-after"));
    ASSERT_EQ(after.exit_code, 0) << after.output;
    auto first = read_image(dir + "/a-first/total.exr"), x = read_image(dir + "/b-alone/total.exr"), y = read_image(dir + "/b-after/total.exr");
    ASSERT_TRUE(first && x && y);
    ASSERT_EQ(x->size(), y->size());
    EXPECT_FALSE(std::equal(first->data(), first->data() + first->size(), x->data())) << "u_ambient changes the skeleton's image";
    EXPECT_TRUE(std::equal(x->data(), x->data() + x->size(), y->data())) << "B after A is drawn as B alone";
}

}  // namespace
}  // namespace phongref
