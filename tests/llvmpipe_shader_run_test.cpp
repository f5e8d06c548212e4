// One student's shader pair run contained (src/shader_run/shader_run.h): hostile shaders written
// here end as their outcome with a one-line message and leave no process behind; a correct pair
// renders what phongref-gl renders of the exported folder. Not for: phongref-gl's own checks
// (llvmpipe_gl_host_test) or the export (llvmpipe_gl_export_test).
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>

#include <filesystem>
#include <string>
#include <vector>

#include "crossval/subprocess.h"
#include "image/image.h"
#include "shader_run/shader_run.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

struct ContainedRun : ::testing::Test {
    static std::string dir, exported;
    // One export for the whole suite: spot_light.json, Phong shading (a_position, a_normal).
    static void SetUpTestSuite() {
        dir = test::make_temp_dir("shader_run");
        exported = dir + "/gl";
        auto r = test::run(test::quoted_cli() + " export " + test::quoted(test::source_dir() + "/reference_scenes/spot_light.json") +
                           " --to glsl -o " + test::quoted(exported));
        ASSERT_EQ(r.exit_code, 0) << r.output;
        // phongref-gl under a name of this process's own, so that leftover_children counts only
        // what this test started (ctest runs other tests of this file side by side).
        fs::create_symlink(PHONGREF_GL_HOST, dir + "/phongref-gl");
    }
    static void TearDownTestSuite() { fs::remove_all(dir); }
    static ShaderRunOptions options() {
        ShaderRunOptions o;
        o.gl_host = dir + "/phongref-gl";
#ifdef PHONGREF_GLSLANG_VALIDATOR
        o.validator = PHONGREF_GLSLANG_VALIDATOR;
#endif
        o.passes = {"total", "ambient"};
        // Short limits: the test asserts which limit ended the run, not how long a lab may take.
        // 3 s of CPU is twenty times what drawing this 256^2 scene takes (0.15 s measured).
        o.limits.cpu_seconds = 3;
        o.limits.wall_seconds = 30;
        return o;
    }
    static std::string skeleton(const char* file) { return test::read_text(test::source_dir() + "/examples/shader-assignment/" + file); }
    // The skeleton's fragment shader with `code` put at the start of main().
    static std::string frag_with(const std::string& code) {
        std::string s = skeleton("student.frag");
        const size_t at = s.find("void main() {") + std::string("void main() {").size();
        return s.insert(at, "\n" + code + "\n");
    }
    ShaderRun run(const std::string& vert, const std::string& frag, const std::string& name) {
        const std::string v = dir + "/" + name + ".vert", f = dir + "/" + name + ".frag";
        test::write_text(v, vert);
        test::write_text(f, frag);
        return run_student_shaders(exported, v, f, dir + "/out-" + name, options());
    }
};
std::string ContainedRun::dir, ContainedRun::exported;

void expect_one_line(const ShaderRun& r) {
    EXPECT_FALSE(r.message.empty());
    EXPECT_EQ(r.message.find('\n'), std::string::npos) << r.message;
    for (char c : r.message) EXPECT_TRUE(c >= 0x20 && c <= 0x7e) << int(c) << " in " << r.message;
}

// Processes of this test's phongref-gl (its own symlink: see SetUpTestSuite) still running.
int leftover_children() {
    int n = 0;
    for (const auto& p : test::all_processes())
        if (p.cmdline.find(ContainedRun::dir + "/phongref-gl") != std::string::npos) ++n;
    return n;
}

TEST_F(ContainedRun, SkeletonRendersTheAmbientTerm) {
    const ShaderRun r = run(skeleton("student.vert"), skeleton("student.frag"), "skeleton");
    expect_one_line(r);
    ASSERT_EQ(r.outcome, ShaderOutcome::rendered) << r.message;
    ASSERT_EQ(r.images.size(), 2u);
    // The skeleton draws only ke + ka (La_global + sum La_i): the exporter's own shaders' ambient
    // pass, drawn by phongref-gl directly, is the independent expectation.
    const std::string ref = dir + "/ref-ambient";
    auto g = test::run(test::quoted(PHONGREF_GL_HOST) + " --passes ambient " + test::quoted(exported) + " " + test::quoted(ref));
    ASSERT_EQ(g.exit_code, 0) << g.output;
    auto mine = read_image(dir + "/out-skeleton/total.exr");
    auto theirs = read_image(ref + "/ambient.exr");
    ASSERT_TRUE(mine && theirs);
    ASSERT_EQ(mine->size(), theirs->size());
    double worst = 0;
    for (size_t i = 0; i < mine->size(); ++i) worst = std::max(worst, double(std::abs(mine->data()[i] - theirs->data()[i])));
    // Both form ke + ka * La in float from the same uniforms; 1e-6 allows a different summation order.
    EXPECT_LE(worst, 1e-6);
}

TEST_F(ContainedRun, TheExportersOwnShadersRenderAsPhongrefGlDoes) {
    const ShaderRun r = run(test::read_text(exported + "/scene.vert"), test::read_text(exported + "/scene.frag"), "exported");
    expect_one_line(r);
    ASSERT_EQ(r.outcome, ShaderOutcome::rendered) << r.message;
    const std::string ref = dir + "/ref-total";
    auto g = test::run(test::quoted(PHONGREF_GL_HOST) + " --passes total,ambient " + test::quoted(exported) + " " + test::quoted(ref));
    ASSERT_EQ(g.exit_code, 0) << g.output;
    for (const char* pass : {"total", "ambient"}) {
        auto mine = read_image(dir + "/out-exported/" + std::string(pass) + ".exr");
        auto theirs = read_image(ref + "/" + pass + ".exr");
        ASSERT_TRUE(mine && theirs) << pass;
        ASSERT_EQ(mine->size(), theirs->size()) << pass;
        EXPECT_TRUE(std::equal(mine->data(), mine->data() + mine->size(), theirs->data()))
            << pass << ": the same program on the same driver draws the same floats";
    }
}

// llvmpipe ends a shader's loops after 65535 iterations in all (gallivm's loop limiter; measured:
// a bare endless loop, and two nested ones, render), so the endless loop does 64 sin and cos a
// turn: 65535 x 128 of them for each of 65536 pixels, some 5e11, far beyond 3 s of CPU.
std::string endless_loop_frag() {
    std::string body;
    for (int k = 0; k < 64; ++k) body += "x = sin(x) * 1.0001 + cos(x); ";
    return ContainedRun::frag_with("float x = v_position.x; while (u_pass >= 0) { " + body + "} frag_color = vec4(x); return;");
}

TEST_F(ContainedRun, AnInfiniteLoopIsATimeoutAndLeavesNoProcess) {
    const ShaderRun r = run(skeleton("student.vert"), endless_loop_frag(), "loop");
    expect_one_line(r);
    EXPECT_EQ(r.outcome, ShaderOutcome::timeout) << r.message;
    EXPECT_NE(r.message.find("used its 3 s of CPU time"), std::string::npos) << "RLIMIT_CPU, before the wall clock: " << r.message;
    EXPECT_TRUE(r.images.empty());
    EXPECT_EQ(leftover_children(), 0);
}

// The wall clock is the last resort (a shader that waits in the driver uses no CPU): with the CPU
// limit out of reach, it kills phongref-gl's process group.
TEST_F(ContainedRun, TheWallClockKillsTheGroup) {
    const std::string v = dir + "/wall.vert", f = dir + "/wall.frag";
    test::write_text(v, skeleton("student.vert"));
    test::write_text(f, endless_loop_frag());
    ShaderRunOptions o = options();
    o.limits.cpu_seconds = 600;  // never reached: the 2 s of wall clock come first
    o.limits.wall_seconds = 2;
    const ShaderRun r = run_student_shaders(exported, v, f, dir + "/out-wall", o);
    expect_one_line(r);
    EXPECT_EQ(r.outcome, ShaderOutcome::timeout) << r.message;
    EXPECT_NE(r.message.find("still running after 2 s of wall-clock time"), std::string::npos) << r.message;
    EXPECT_EQ(leftover_children(), 0);
}

// 400 MB of private array per invocation: llvmpipe allocates it and runs out of the address space.
TEST_F(ContainedRun, AHugeArrayRunsOutOfMemory) {
#if defined(__SANITIZE_ADDRESS__)
    // AddressSanitizer's shadow memory is address space RLIMIT_AS counts: an ASan-built
    // phongref-gl runs without that limit (shader_run.cpp), so it cannot run out of it.
    GTEST_SKIP() << "no address-space limit on an AddressSanitizer build's phongref-gl";
#endif
    const std::string v = dir + "/huge.vert", f = dir + "/huge.frag";
    test::write_text(v, skeleton("student.vert"));
    test::write_text(f, frag_with("float a[100000000]; a[int(gl_FragCoord.x)] = 1.0; frag_color = vec4(a[int(gl_FragCoord.y)]); return;"));
    ShaderRunOptions o = options();
    // 1 GiB: this scene draws within it (measured: 512 MiB does not, 1 GiB does), and the array
    // exhausts it after about 1.5 s of CPU (at the default 2 GiB, 7.5 s); 10 s of CPU so that the
    // memory limit, not the CPU limit, is what ends it.
    o.limits.address_space_bytes = int64_t(1) << 30;
    o.limits.cpu_seconds = 10;
    const ShaderRun r = run_student_shaders(exported, v, f, dir + "/out-huge", o);
    expect_one_line(r);
    EXPECT_EQ(r.outcome, ShaderOutcome::memory) << r.message;
    EXPECT_NE(r.message.find("1024 MiB"), std::string::npos) << r.message;
    EXPECT_EQ(leftover_children(), 0);
}

TEST_F(ContainedRun, RecursionIsRefusedByTheStandard) {
    std::string frag = skeleton("student.frag");
    frag.insert(frag.find("void main() {"), "float depth(float x) { return x <= 0.0 ? 0.0 : 1.0 + depth(x - 1.0); }\n");
    frag = frag.replace(frag.find("frag_color = vec4(colour, 1.0);"), 31, "frag_color = vec4(colour * depth(1.0), 1.0);");
    const ShaderRun r = run(skeleton("student.vert"), frag, "recursion");
    expect_one_line(r);
    EXPECT_TRUE(r.outcome == ShaderOutcome::compile_error || r.outcome == ShaderOutcome::nonportable)
        << shader_outcome_name(r.outcome) << ": " << r.message;
    EXPECT_NE(r.message.find("ecursi"), std::string::npos) << "the compiler's log is quoted: " << r.message;
}

// GLSL 3.30 has no double (GLSL 4.00 added it); glslang refuses it, Mesa's GL 4.5 context
// compiles it (measured): what a student who tested only on llvmpipe would hand in.
TEST_F(ContainedRun, WhatOnlyTheDriverAcceptsIsNonportable) {
    const ShaderRun r = run(skeleton("student.vert"), frag_with("double d = double(v_position.x); frag_color = vec4(float(d * d)); return;"), "double");
    expect_one_line(r);
    EXPECT_EQ(r.outcome, ShaderOutcome::nonportable) << r.message;
    // The log names the student's file, not the private folder's copy.
    EXPECT_NE(r.message.find(dir + "/double.frag:"), std::string::npos) << r.message;
    EXPECT_EQ(r.message.find("phongref-shader-"), std::string::npos) << r.message;
    EXPECT_TRUE(r.images.empty());
}

TEST_F(ContainedRun, ASyntaxErrorIsACompileErrorWithTheLog) {
    const ShaderRun r = run(skeleton("student.vert"), frag_with("vec3 q = vec3(1.0) +;"), "syntax");
    expect_one_line(r);
    EXPECT_EQ(r.outcome, ShaderOutcome::compile_error) << r.message;
    EXPECT_NE(r.message.find("syntax error"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find(dir + "/syntax.frag:"), std::string::npos) << "the student's file, not the private copy: " << r.message;
}

// The rule reads the text as the preprocessor does: "#include" inside a comment is no directive,
// and neither is the word alone.
TEST_F(ContainedRun, OnlyTheDirectiveIsRefusedNotTheWord) {
    const ShaderRun r = run(skeleton("student.vert"),
                            frag_with("// no #include here; we include the ambient term\n/* #extension: none */"), "word");
    expect_one_line(r);
    EXPECT_EQ(r.outcome, ShaderOutcome::rendered) << r.message;
}

TEST_F(ContainedRun, IncludeAndExtensionDirectivesAreRefused) {
    // Also as the preprocessor would still see them: behind a comment, or split by a backslash-newline.
    for (const std::string& d : {std::string("#include \"x\""), std::string("  #  extension GL_ARB_gpu_shader5 : enable"),
                                 std::string("# /* hidden */ include \"x\""), std::string("#ext\\\nension GL_ARB_gpu_shader5 : enable")}) {
        std::string frag = skeleton("student.frag");
        frag.insert(frag.find('\n') + 1, d + "\n");
        const ShaderRun r = run(skeleton("student.vert"), frag, "directive");
        expect_one_line(r);
        EXPECT_EQ(r.outcome, ShaderOutcome::refused) << d << ": " << r.message;
        EXPECT_NE(r.message.find("directive.frag:2: #"), std::string::npos) << "file and line: " << r.message;
    }
}

TEST_F(ContainedRun, TenMegabytesOfSourceAreRefused) {
    std::string frag = skeleton("student.frag") + std::string(10 << 20, ' ');
    const ShaderRun r = run(skeleton("student.vert"), frag, "large");
    expect_one_line(r);
    EXPECT_EQ(r.outcome, ShaderOutcome::refused) << r.message;
    EXPECT_NE(r.message.find("above the limit of 1048576 bytes"), std::string::npos) << r.message;
}

TEST_F(ContainedRun, ANulByteIsRefused) {
    std::string vert = skeleton("student.vert");
    vert.insert(20, 1, '\0');
    const ShaderRun r = run(vert, skeleton("student.frag"), "nul");
    expect_one_line(r);
    EXPECT_EQ(r.outcome, ShaderOutcome::refused) << r.message;
    EXPECT_NE(r.message.find("NUL byte at byte 20"), std::string::npos) << r.message;
}

TEST_F(ContainedRun, ASymlinkAFifoAndADeviceAreRefused) {
    const std::string v = dir + "/plain.vert";
    test::write_text(v, skeleton("student.vert"));
    const std::string link = dir + "/link.frag", fifo = dir + "/fifo.frag";
    fs::create_symlink("/etc/passwd", link);
    ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
    for (const std::string& f : {link, fifo, std::string("/dev/zero")}) {
        const ShaderRun r = run_student_shaders(exported, v, f, dir + "/out-special", options());
        expect_one_line(r);
        EXPECT_EQ(r.outcome, ShaderOutcome::refused) << f << ": " << r.message;
        EXPECT_NE(r.message.find(f), std::string::npos) << r.message;
    }
}

// A limit that cannot be set, and the descriptors closed: run_process's limits themselves.
TEST(ProcessLimits, OnlyTheLogAndStdinReachTheChild) {
    const std::string dir = test::make_temp_dir("limits");
    // A descriptor this process holds without O_CLOEXEC: a child running untrusted code must not see it.
    const int leaked = ::open("/etc/hostname", O_RDONLY);
    ASSERT_GE(leaked, 3);
    ProcessOptions p;
    p.label = "ls";
    p.working_dir = dir;
    p.home = dir;
    p.log_path = dir + "/log";
    p.timeout_seconds = 30;
    p.limits.close_other_fds = true;
    p.limits.no_core_dumps = true;
    auto st = run_process({"/bin/ls", "/proc/self/fd"}, p);
    ASSERT_TRUE(st) << st.error().message;
    EXPECT_EQ(*st, 0);
    // 0 stdin, 1 and 2 the log, 3 the folder ls itself opened to list: nothing of this process.
    EXPECT_EQ(test::read_text(p.log_path), "0\n1\n2\n3\n");
    // This process's own core limit raised as far as it may go, so that 0 is the child's doing.
    struct rlimit core {};
    getrlimit(RLIMIT_CORE, &core);
    core.rlim_cur = core.rlim_max;
    setrlimit(RLIMIT_CORE, &core);
    if (core.rlim_max == 0) GTEST_SKIP() << "RLIMIT_CORE's hard limit is 0 here: the check cannot fail";
    st = run_process({"/bin/sh", "-c", "ulimit -c"}, p);
    ::close(leaked);
    ASSERT_TRUE(st) << st.error().message;
    EXPECT_EQ(test::read_text(p.log_path), "0\n") << "RLIMIT_CORE 0";
    fs::remove_all(dir);
}

}  // namespace
}  // namespace phongref
