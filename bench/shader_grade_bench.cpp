// The shader-grading speed goal (issue 24 item 5; bench/README.md, docs/shader-assignments.md):
// `phongref grade` on a class of 300 shader submissions x (10 visible + 20 hidden) scenes at
// 256 x 256 takes at most 3 minutes on this 2-core machine, every pair drawn contained by
// phongref-gl on llvmpipe and graded with every criterion and the diagnosis.
// Not for: image grading's speed (grade_bench.cpp) or what the grades are (tests/llvmpipe_*).
//
// The class: 70% the completed lab shader (tests/llvmpipe/shader_solution.frag), each with a
// comment of its own so that no two students hand in the same text (a shader cache must not make
// the class cheaper than a real one); 20% that shader with one of the catalogue's mistakes
// (docs/mistakes.md) written into it as a student writes it, in turn; 5% a syntax error and 5%
// GLSL that llvmpipe accepts and GLSL 330 core forbids (`double`, nonportable). The visible
// scenes are the generator's scenes of another seed than the hidden ones, written as scene files
// with the hidden scenes' settings (perspective, per-fragment, two-sided). PHONGREF_SHADER_BENCH_STUDENTS
// sets another class size (for profiling a few students).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "grade_run.h"

#include "base/text_file.h"
#include "scene/write_scene.h"
#include "shader_grade/shader_grade.h"

namespace {

namespace fs = std::filesystem;
using namespace phongref;

constexpr int kVisible = 10, kHidden = 20, kSide = 256;

int student_count() {
    const char* n = std::getenv("PHONGREF_SHADER_BENCH_STUDENTS");
    return n && std::atoi(n) > 0 ? std::atoi(n) : 300;
}

std::string read_text(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    if (!in && !in.eof()) {
        std::fprintf(stderr, "shader_grade_bench: cannot read %s\n", path.c_str());
        std::abort();
    }
    return s.str();
}

void write_text(const std::string& path, const std::string& text) {
    if (!(std::ofstream(path, std::ios::binary) << text)) {
        std::fprintf(stderr, "shader_grade_bench: cannot write %s\n", path.c_str());
        std::abort();
    }
}

// A catalogue mistake (docs/mistakes.md) as edits of the completed shader's lines.
struct ShaderMistake {
    const char* name;
    std::vector<std::pair<std::string, std::string>> edits;  // each `from` must occur in the shader
};

const std::vector<ShaderMistake>& shader_mistakes() {
    static const std::vector<ShaderMistake> list = {
        {"unnormalised-normal", {{"vec3 n = normalize(v_normal);", "vec3 n = v_normal;"}}},
        {"swapped-model", {{"u_material.model == 0 ?", "u_material.model != 0 ?"}}},
        {"no-attenuation", {{"factor = 1.0 / (c.x + c.y * d + c.z * d * d);", "factor = 1.0;"}}},
        {"fixed-view-vector", {{"vec3 v = normalize(u_eye - p);", "vec3 v = vec3(0.0, 0.0, 1.0);"}}},
        {"view-from-origin", {{"vec3 v = normalize(u_eye - p);", "vec3 v = normalize(-p);"}}},
        {"ks-ignored", {{"specular += factor * u_material.ks *", "specular += factor *"}}},
        {"ld-ls-swapped", {{"u_lights[i].Ld * nl", "u_lights[i].Ls * nl"}, {"u_lights[i].Ls * S", "u_lights[i].Ld * S"}}},
        {"spot-exponent-ignored", {{", u_lights[i].spot_exponent)", ", 0.0)"}}},
        {"emission-missing", {{"vec3 ambient = u_material.ke + u_material.ka * La;", "vec3 ambient = u_material.ka * La;"}}},
        {"gamma-twice", {{"frag_color = vec4(colour, 1.0);", "frag_color = vec4(pow(colour, vec3(1.0 / 2.2)), 1.0);"}}},
        {"specular-unclamped", {{"pow(max(dot(reflect(-l, n), v), 0.0), ", "pow(abs(dot(reflect(-l, n), v)), "}}},
        {"highlight-behind", {{"if (nl <= 0.0) continue;", "if (nl <= 0.0) nl = 0.0;"}}},
        {"reversed-light", {{"l = to_light / d;", "l = -to_light / d;"}, {"l = -u_lights[i].direction;", "l = u_lights[i].direction;"}}},
    };
    return list;
}

std::string edited(std::string text, const std::vector<std::pair<std::string, std::string>>& edits, const char* what) {
    for (const auto& [from, to] : edits) {
        const size_t at = text.find(from);
        if (at == std::string::npos) {
            std::fprintf(stderr, "shader_grade_bench: %s: the completed shader has no '%s' any more\n", what, from.c_str());
            std::abort();
        }
        text.replace(at, from.size(), to);
    }
    return text;
}

// The assignment (visible scenes as files) and the class, written once per process.
const std::string& class_dir() {
    static const std::string dir = [] {
        const std::string d = (fs::temp_directory_path() / "phongref-shader-grade-bench").string();
        fs::remove_all(d);
        fs::create_directories(d + "/scenes");
        // The visible scenes: the hidden scenes of another seed, so they have the same kinds.
        Assignment lab;
        lab.path = d + "/assignment.toml";
        lab.submit = Submit::shaders;
        lab.hidden_scenes = kVisible;
        lab.hidden_seed = 7;
        lab.width = lab.height = kSide;
        lab.encoding = Encoding::linear_exr;
        auto scenes = hidden_scenes(lab);
        if (!scenes) std::abort();
        std::string toml = "title = \"shader grade benchmark\"\nsubmit = \"shaders\"\nhidden-scenes = " + std::to_string(kHidden) +
                           "\nhidden-seed = 2026\nencoding = \"linear-exr\"\nwidth = " + std::to_string(kSide) +
                           "\nheight = " + std::to_string(kSide) + "\n[shaders]\nvertex = \"student.vert\"\nfragment = \"student.frag\"\n";
        for (int i = 0; i < kVisible; ++i) {
            const std::string name = "lab" + std::to_string(i);
            write_text(d + "/scenes/" + name + ".json", scene_to_json((*scenes)[size_t(i)].scene, d + "/scenes").dump(1) + "\n");
            toml += "[[scenes]]\nfile = \"scenes/" + name + ".json\"\nimage = \"" + name + ".exr\"\n";
        }
        toml += "[rubric]\noverall = { points = 4, tolerance = 0.01 }\nfalloff = 1\nhighlight-position = 1\nhighlight-size = 1\n"
                "ambient = 1\nattenuation = 1\nspecular-model = 1\nterm-colours = 1\n";
        write_text(d + "/assignment.toml", toml);
        const std::string vert = read_text(std::string(PHONGREF_SOURCE_DIR) + "/examples/shader-assignment/student.vert");
        const std::string solution = read_text(std::string(PHONGREF_SOURCE_DIR) + "/tests/llvmpipe/shader_solution.frag");
        const std::vector<std::pair<std::string, std::string>> syntax = {{"vec3 p = v_position;", "vec3 p = v_position"}};
        const std::vector<std::pair<std::string, std::string>> nonportable = {{"vec3 p = v_position;", "dvec3 p = dvec3(v_position);"},
                                                                              {"vec3 v = normalize(u_eye - p);", "vec3 v = normalize(u_eye - vec3(p));"},
                                                                              {"vec3 to_light = u_lights[i].position - p;", "vec3 to_light = u_lights[i].position - vec3(p);"}};
        const int n = student_count();
        for (int k = 0, mistake = 0; k < n; ++k) {
            const std::string who = d + "/class/student" + std::to_string(1000 + k);
            fs::create_directories(who);
            const int r = k % 20;
            std::string frag = r < 14 ? solution
                               : r < 18 ? edited(solution, shader_mistakes()[size_t(mistake++) % shader_mistakes().size()].edits, "mistake")
                               : r == 18 ? edited(solution, syntax, "syntax error")
                                         : edited(solution, nonportable, "nonportable");
            frag += "// student " + std::to_string(1000 + k) + "\n";
            write_text(who + "/student.vert", vert);
            write_text(who + "/student.frag", frag);
        }
        return d;
    }();
    return dir;
}

void BM_GradeShaderClass(benchmark::State& state) {
    const std::string d = class_dir();
    for (auto _ : state) {
        const bench::GradeRun run = bench::run_grade(PHONGREF_CLI, d);
        if (!run.ok) {
            state.SkipWithError("phongref grade failed; see grade.log in the benchmark folder");
            return;
        }
        state.SetIterationTime(run.seconds);
        state.counters["students"] = student_count();
        state.counters["images"] = student_count() * (kVisible + kHidden);
        state.counters["cpu_s"] = run.cpu_seconds;
    }
}
BENCHMARK(BM_GradeShaderClass)->UseManualTime()->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
