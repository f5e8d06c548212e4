// glsl_rates: the rates run of rates.h from the command line; writes the Markdown tables that
// docs/grading.md ("Rates on an independent class") holds. Not for: asserting the goals
// (tests/llvmpipe_rates_test.cpp does).
//
//   glsl_rates [--shaders] [--generated N] [--seed S] [--size PX] [--no-example] [--held-out-only]
//              [--jobs J] [--work DIR] [--out FILE.md]
//
// --shaders: the shader run (docs/grading.md, "Rates on shader submissions"): the students of
// shader_students.h handed in to grade_shader_class on examples/shader-assignment and, with
// --generated N, N hidden scenes of the seed at --size.
//
// Exit 0 when measured (whatever the numbers), 2 for a bad command line, 4 when a render, the
// grading or the output fails (one line on stderr).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "rates.h"

int main(int argc, char** argv) {
    using namespace phongref;
    RatesOptions o;
    o.glsl_render = PHONGREF_GLSL_RENDER;
    o.source_dir = PHONGREF_SOURCE_DIR;
    o.work_dir = (std::filesystem::temp_directory_path() / "glsl_rates").string();
    o.gl_host = PHONGREF_GL_HOST;
#ifdef PHONGREF_GLSLANG_VALIDATOR
    o.validator = PHONGREF_GLSLANG_VALIDATOR;
#endif
    o.shaders_dir = o.source_dir + "/tests/llvmpipe/student_shaders";
    std::string out;
    const char* usage =
        "usage: glsl_rates [--shaders] [--generated N] [--seed S] [--size PX] [--no-example] [--held-out-only] [--jobs J] [--work DIR] "
        "[--out FILE.md]";
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "glsl_rates: %s needs a value; %s\n", a.c_str(), usage);
                std::exit(2);
            }
            return argv[++i];
        };
        auto number = [&](long lo, long hi) {
            const std::string v = value();
            char* end = nullptr;
            const long n = std::strtol(v.c_str(), &end, 10);
            if (v.empty() || *end || n < lo || n > hi) {
                std::fprintf(stderr, "glsl_rates: %s %s: expected a whole number from %ld to %ld\n", a.c_str(), v.c_str(), lo, hi);
                std::exit(2);
            }
            return n;
        };
        if (a == "--generated") o.generated = int(number(0, 100));
        else if (a == "--seed") o.seed = uint64_t(number(0, 2147483647));
        else if (a == "--size") o.size = int(number(16, 1024));
        else if (a == "--jobs") o.jobs = int(number(1, 64));
        else if (a == "--no-example") o.example = false;
        else if (a == "--shaders") o.shaders = true;
        else if (a == "--held-out-only") o.catalogue = false;
        else if (a == "--work") o.work_dir = value();
        else if (a == "--out") out = value();
        else {
            std::fprintf(stderr, "glsl_rates: unknown argument %s; %s\n", a.c_str(), usage);
            return 2;
        }
    }
    auto r = measure_rates(o);
    if (!r) {
        std::fprintf(stderr, "glsl_rates: %s\n", r.error().message.c_str());
        return 4;
    }
    const std::string md = rates_markdown(*r) + "\n" + std::to_string(r->scenes) + " scenes, seed " + std::to_string(o.seed) +
                           ", " + std::to_string(int(r->seconds + 0.5)) + " s.\n";
    if (out.empty()) {
        std::fputs(md.c_str(), stdout);
    } else {
        std::ofstream f(out);
        f << md;
        if (!f) {
            std::fprintf(stderr, "glsl_rates: %s: cannot write\n", out.c_str());
            return 4;
        }
    }
    return 0;
}
