// Faults and bad input, the commands' side: crossval's time limit, set-up's fixed
// point at the coordinate bound, outputs that appear whole or not at all (also under SIGTERM),
// the memory of a large POV-Ray export, file names that are not UTF-8, the Blender export's
// size, and `render -o` naming its input. The loader's items are in faults_load_test.cpp.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "support.h"

extern char** environ;

namespace phongref {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;


json base_scene(int width = 32, int height = 24) {
    json s = json::parse(R"({"camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 40},
        "lights": [{"type": "point", "position": [3, 4, 5]}],
        "materials": {"m": {"kd": [0.5, 0.5, 0.5], "ks": 0.3, "shininess": 20}},
        "objects": [{"type": "sphere", "material": "m"}]})");
    s["image"] = {{"width", width}, {"height", height}};
    return s;
}

// Files in dir whose name holds ".tmp-" (write_file_atomically's temporaries).
int temporaries_in(const std::string& dir) {
    int n = 0;
    for (const auto& e : fs::recursive_directory_iterator(dir))
        if (e.path().filename().string().find(".tmp-") != std::string::npos) ++n;
    return n;
}

// No process is left whose command line names dir (an orphaned renderer working in it would).
void expect_no_process_in(const std::string& dir) {
    for (const auto& e : fs::directory_iterator("/proc")) {
        const std::string pid = e.path().filename().string();
        if (pid.find_first_not_of("0123456789") != std::string::npos || pid == std::to_string(getpid())) continue;
        std::error_code ec;
        if (!fs::exists(e.path() / "cmdline", ec)) continue;
        std::string cmdline;
        try {
            cmdline = test::read_text((e.path() / "cmdline").string());
        } catch (...) {
            continue;  // the process ended meanwhile
        }
        EXPECT_EQ(cmdline.find(dir), std::string::npos) << "process " << pid << " still runs in " << dir;
    }
}

// How many lines of text contain what.
int lines_of(const std::string& text, const std::string& what) {
    int n = 0;
    size_t start = 0;
    while (start < text.size()) {
        size_t end = text.find('\n', start);
        if (end == std::string::npos) end = text.size();
        if (text.substr(start, end - start).find(what) != std::string::npos) ++n;
        start = end + 1;
    }
    return n;
}

// ---- items 1 and 2: crossval's time limit ----

TEST(FaultsOutput, PovrayTimeoutIsReportedKilledAndCleanedUp) {
    const std::string tmp = test::make_temp_dir("faults_timeout_tmp");
    const auto r = test::run("TMPDIR=" + test::quoted(tmp) + " " + test::quoted_cli() + " crossval " +
                             test::quoted(test::source_dir() + "/reference_scenes/three_lights.json") + " --timeout 0.001");
    // Exit 4 (a failing external renderer), not 134 (the SIGABRT of tail_lines("")).
    EXPECT_EQ(r.exit_code, 4) << r.output;
    EXPECT_NE(r.output.find("timed out after 0.001 s"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("basic_string"), std::string::npos) << r.output;
    // Its work folder (TMPDIR/phongref-povray-*) is gone, and no POV-Ray is left running in it.
    EXPECT_TRUE(fs::is_empty(tmp)) << fs::directory_iterator(tmp)->path();
    expect_no_process_in(tmp);
    EXPECT_EQ(lines_of(r.output, "timed out"), 2) << r.output;  // the progress line and the table's, no log lines
}

// The same for Blender: its first job starts after Blender's start-up (seconds; the start-up has
// a limit of its own, 120 s), and is killed 0.001 s into it, with Blender's whole group.
TEST(FaultsOutput, BlenderTimeoutIsReportedKilledAndCleanedUp) {
    // The set-up installs Blender (scripts/bootstrap.sh): missing, this test fails rather than skips.
    ASSERT_EQ(test::run("command -v blender").exit_code, 0) << "no blender on PATH";
    const std::string tmp = test::make_temp_dir("faults_timeout_blender_tmp");
    const auto r = test::run("TMPDIR=" + test::quoted(tmp) + " " + test::quoted_cli() + " crossval " +
                             test::quoted(test::source_dir() + "/reference_scenes/three_lights.json") + " --with blender --timeout 0.001");
    EXPECT_EQ(r.exit_code, 4) << r.output;
    EXPECT_NE(r.output.find("timed out after 0.001 s"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("basic_string"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("Blender's output"), std::string::npos) << r.output;
    EXPECT_TRUE(fs::is_empty(tmp)) << fs::directory_iterator(tmp)->path();
    expect_no_process_in(tmp);
}

// Under --out a timed-out run's files stay there (nothing in TMPDIR), and the one-line error says
// where its log is.
TEST(FaultsOutput, PovrayTimeoutUnderOutKeepsTheLogThere) {
    const std::string tmp = test::make_temp_dir("faults_timeout_out_tmp"), out = test::make_temp_dir("faults_timeout_out");
    const auto r = test::run("TMPDIR=" + test::quoted(tmp) + " " + test::quoted_cli() + " crossval " +
                             test::quoted(test::source_dir() + "/reference_scenes/three_lights.json") + " --timeout 0.001 --out " +
                             test::quoted(out + "/cv"));
    EXPECT_EQ(r.exit_code, 4) << r.output;
    EXPECT_TRUE(fs::is_empty(tmp)) << fs::directory_iterator(tmp)->path();
    const std::string log = out + "/cv/three_lights/povray/files/three_lights.log";
    EXPECT_TRUE(fs::exists(log)) << r.output;
    EXPECT_NE(r.output.find("its log: " + log), std::string::npos) << r.output;
}

// ---- item 7: a failing renderer's log tail goes to the report, not into the one-line error ----

// A stand-in renderer on PATH that prints 50 numbered lines and exits 3: its log is known, so the
// report must hold exactly its last lines and the terminal none of them.
std::string fake_renderer_dir(const std::string& name) {
    const std::string dir = test::make_temp_dir("faults_fake_" + name);
    const std::string script = dir + "/" + name;
    test::write_text(script, "#!/bin/sh\ni=1\nwhile [ $i -le 50 ]; do echo \"fake " + name +
                                 " line $i\"; i=$((i+1)); done\nexit 3\n");
    fs::permissions(script, fs::perms::owner_all);
    return dir;
}

TEST(FaultsOutput, CrossvalErrorIsOneLineAndTheLogTailIsInTheReport) {
    struct Case {
        const char* renderer;
        int tail;  // the runner's tail length: 30 lines for POV-Ray, 40 for Blender (its tracebacks)
    };
    for (const Case c : {Case{"povray", 30}, Case{"blender", 40}}) {
        const std::string bin = fake_renderer_dir(c.renderer), out = test::make_temp_dir("faults_tail_out");
        const auto r = test::run("PATH=" + test::quoted(bin) + ":\"$PATH\" " + test::quoted_cli() + " crossval " +
                                 test::quoted(test::source_dir() + "/reference_scenes/three_lights.json") + " --with " + c.renderer +
                                 " --out " + test::quoted(out + "/cv"));
        EXPECT_EQ(r.exit_code, 4) << r.output;
        // Not one of the renderer's lines reaches the terminal; the error line names the cause and the log.
        EXPECT_EQ(r.output.find("fake " + std::string(c.renderer) + " line"), std::string::npos) << r.output;
        EXPECT_NE(r.output.find("exited with status 3"), std::string::npos) << r.output;
        // The log it names is there (POV-Ray works in --out; Blender's batch in a kept temporary folder).
        const size_t at = r.output.find("its log: ");
        ASSERT_NE(at, std::string::npos) << r.output;
        const std::string log = r.output.substr(at + 9, r.output.find('\n', at) - at - 9);
        EXPECT_TRUE(fs::is_regular_file(log)) << log;
        if (std::string(c.renderer) == "povray") EXPECT_EQ(log.rfind(out + "/cv/three_lights/povray/files/", 0), 0u) << log;
        ASSERT_TRUE(fs::exists(out + "/cv/crossval.json")) << r.output;
        const json doc = json::parse(test::read_text(out + "/cv/crossval.json"));
        ASSERT_EQ(doc["reports"].size(), 1u) << doc.dump(1);
        const json& rep = doc["reports"][0];
        EXPECT_EQ(rep["error"].get<std::string>().find('\n'), std::string::npos) << rep["error"];
        const std::string tail = rep.value("error_log", "");
        const std::string name = std::string("fake ") + c.renderer + " line ";
        EXPECT_NE(tail.find(name + "50"), std::string::npos) << tail;
        EXPECT_NE(tail.find(name + std::to_string(51 - c.tail) + "\n"), std::string::npos) << tail;
        EXPECT_EQ(tail.find(name + std::to_string(50 - c.tail) + "\n"), std::string::npos) << tail;
    }
}

TEST(FaultsOutput, TimeoutNanIsAUsageErrorWithAReadableRange) {
    const auto r = test::run(test::quoted_cli() + " crossval " + test::quoted(test::source_dir() + "/reference_scenes/three_lights.json") +
                             " --timeout nan");
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("[0.001, 86400]"), std::string::npos) << r.output;
    // The old message printed DBL_MAX in full, ~310 digits; a readable line is far shorter.
    EXPECT_LT(r.output.size(), 300u) << r.output;
}

// ---- item 5: fixed point at the coordinate bound ----

TEST(FaultsOutput, VerticesAtTheCoordinateBoundRender) {
    // Each loads (every number within 1e12) and must render; under the debug-asan preset UBSan
    // aborts on the signed overflow set-up had here, in the normal build the image
    // must still be written and the run succeed.
    const std::string dir = test::make_temp_dir("faults_bound");
    std::vector<json> objects = {
        {{"type", "mesh"}, {"material", "m"}, {"positions", {{0, 0, 0}, {1, 0, 0}, {0, 1e12, 0}}}, {"triangles", {{0, 1, 2}}}},
        {{"type", "mesh"}, {"material", "m"}, {"positions", {{-1e12, -1e12, 0}, {1e12, -1e12, 0}, {0, 1e12, -1}}}, {"triangles", {{0, 1, 2}}}},
        {{"type", "box"}, {"material", "m"}, {"min", {-1e12, -1e12, -1}}, {"max", {1e12, 1e12, 1}}},
        {{"type", "sphere"}, {"material", "m"}, {"transform", {{{"scale", 1e12}}}}},
        {{"type", "sphere"}, {"material", "m"}, {"radius", 1}, {"transform", {{{"scale", {1e12, 1, 1}}}}}},
        {{"type", "plane"}, {"material", "m"}, {"normal", {0, 0, 1}}, {"size", {1e12, 1e12}}, {"center", {0, 0, -4}}},
        {{"type", "box"}, {"material", "m"}, {"min", {-0.5, -0.5, -0.5}}, {"max", {0.5, 0.5, 0.5}}, {"transform", {{{"matrix", {1e12, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}}}}}},
    };
    int k = 0;
    for (const json& o : objects) {
        for (const char* camera : {"perspective", "orthographic"}) {
            json s = base_scene(640, 480);
            s["objects"] = json::array({o});
            if (std::string(camera) == "orthographic") s["camera"] = {{"type", "orthographic"}, {"eye", {0, 0, 5}}, {"target", {0, 0, 0}}, {"height", 4}};
            const std::string file = dir + "/b" + std::to_string(k++) + ".json";
            test::write_text(file, s.dump());
            const auto r = test::run(test::quoted_cli() + " render " + test::quoted(file) + " -o " + test::quoted(file + ".exr") + " -q");
            EXPECT_EQ(r.exit_code, 0) << s.dump() << "\n" << r.output;
            EXPECT_TRUE(fs::exists(file + ".exr")) << s.dump();
        }
    }
}

// ---- item 8: all outputs or none ----

TEST(FaultsOutput, FailingPassesLeaveNoColourImage) {
    const std::string dir = test::make_temp_dir("faults_passes");
    test::write_text(dir + "/s.json", base_scene().dump());
    test::write_text(dir + "/passes", "a file where the passes folder should be");
    const auto r = test::run(test::quoted_cli() + " render " + test::quoted(dir + "/s.json") + " -o " + test::quoted(dir + "/out.exr") + " --passes " +
                             test::quoted(dir + "/passes"));
    EXPECT_EQ(r.exit_code, 4) << r.output;
    EXPECT_FALSE(fs::exists(dir + "/out.exr")) << "the colour image outlived the failing passes";
    EXPECT_EQ(temporaries_in(dir), 0);
    // A pass whose name is taken by a folder: refused before any file is renamed into place.
    fs::remove(dir + "/passes");
    fs::create_directories(dir + "/passes/depth.exr");
    const auto r2 = test::run(test::quoted_cli() + " render " + test::quoted(dir + "/s.json") + " -o " + test::quoted(dir + "/out.exr") + " --passes " +
                              test::quoted(dir + "/passes"));
    EXPECT_EQ(r2.exit_code, 4) << r2.output;
    EXPECT_FALSE(fs::exists(dir + "/out.exr"));
    EXPECT_FALSE(fs::exists(dir + "/passes/ambient.exr"));
    EXPECT_EQ(temporaries_in(dir), 0);
}

TEST(FaultsOutput, FailingLaterPovrayPassLeavesNoFirstFile) {
    const std::string dir = test::make_temp_dir("faults_povpass");
    json s = base_scene();
    // kd channel 0 is 0 where ka La is not: the ambient term needs a pass of its own (docs/povray.md).
    s["ambient"] = 0.2;
    s["materials"]["m"] = {{"ka", 1}, {"kd", {0, 0.5, 0.5}}};
    test::write_text(dir + "/s.json", s.dump());
    const auto ok = test::run(test::quoted_cli() + " export " + test::quoted(dir + "/s.json") + " --to povray -o " + test::quoted(dir + "/probe.pov"));
    ASSERT_EQ(ok.exit_code, 0) << ok.output;
    ASSERT_TRUE(fs::exists(dir + "/probe.ambient.pov")) << ok.output;
    fs::create_directories(dir + "/out.ambient.pov");  // the second pass cannot take its name
    const auto r = test::run(test::quoted_cli() + " export " + test::quoted(dir + "/s.json") + " --to povray -o " + test::quoted(dir + "/out.pov"));
    EXPECT_EQ(r.exit_code, 4) << r.output;
    EXPECT_FALSE(fs::exists(dir + "/out.pov"));
    EXPECT_EQ(temporaries_in(dir), 0);
}

TEST(FaultsOutput, SigtermDuringAWriteLeavesNoTemporary) {
    const std::string dir = test::make_temp_dir("faults_sigterm");
    // The largest image the loader allows (2^26 pixels): its PNG takes long enough to write
    // that the poll below sees the temporary appear.
    test::write_text(dir + "/s.json", base_scene(8192, 8192).dump());
    const std::string exe = test::cli_path(), scene = dir + "/s.json", out = dir + "/big.png";
    const char* argv[] = {exe.c_str(), "render", scene.c_str(), "-o", out.c_str(), "-q", nullptr};
    pid_t pid = 0;
    ASSERT_EQ(posix_spawn(&pid, exe.c_str(), nullptr, nullptr, const_cast<char**>(argv), environ), 0);
    bool seen = false;
    const auto start = std::chrono::steady_clock::now();
    // The render and write of this image take a few seconds on two shared cores, and minutes
    // in the ASan build: 400 s stays within the test's 600 s limit. The loop ends when the
    // temporary appears.
    while (!seen && std::chrono::steady_clock::now() - start < std::chrono::seconds(400)) {
        if (temporaries_in(dir) > 0) seen = true;
        else if (waitpid(pid, nullptr, WNOHANG) == pid) break;
        else std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    ASSERT_TRUE(seen) << "the temporary was never seen: the write was too fast to interrupt";
    kill(pid, SIGTERM);
    int status = 0;
    waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM) << status;
    EXPECT_EQ(temporaries_in(dir), 0);
    EXPECT_FALSE(fs::exists(out));
}

// ---- item 10: the POV-Ray export streams ----

TEST(FaultsOutput, PovrayExportMemoryStaysBelowItsFileSize) {
#if defined(__SANITIZE_ADDRESS__)
    // ASan's shadow memory and its quarantine of freed blocks (about 3x the heap here) are
    // not the export's: the peak is measured in the optimised build.
    GTEST_SKIP() << "peak memory is not the program's own under AddressSanitizer";
#endif
    const std::string dir = test::make_temp_dir("faults_stream");
    json s = base_scene();
    s["objects"][0]["segments"] = 1024;
    s["objects"][0]["rings"] = 1024;  // 2.1M triangles, a ~140 MB file
    test::write_text(dir + "/s.json", s.dump());
    const auto r = test::run("/usr/bin/time -f 'maxrss_kb %M' " + test::quoted_cli() + " export " + test::quoted(dir + "/s.json") +
                             " --to povray -o " + test::quoted(dir + "/s.pov"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const size_t at = r.output.find("maxrss_kb ");
    ASSERT_NE(at, std::string::npos) << r.output;
    const double rss = std::stod(r.output.substr(at + 10)) * 1024;
    const double file = double(fs::file_size(dir + "/s.pov"));
    // Built in memory, the SDL was held twice, once by the export that checked the scene and
    // once by the one written (7.9 GB for a 2.4 GB file): a peak of at least twice the
    // file. Streamed, the process holds the tessellation, about as many bytes a triangle as the
    // SDL takes, so 1.5 times the file separates the two.
    EXPECT_LT(rss, 1.5 * file) << "peak " << rss / 1e6 << " MB for a " << file / 1e6 << " MB file";
}

// ---- item 7: a failing PNG write is one line with its cause ----

// A file-size limit (RLIMIT_FSIZE, with SIGXFSZ ignored so that write() fails with EFBIG instead
// of killing the process) stands in for a full disk: both fail libpng's writes part-way with an
// errno. libpng's own handlers would print "libpng error: Write Error" as a second line and lose
// the errno; the one line must carry strerror(EFBIG) and nothing from libpng.
TEST(FaultsOutput, PngWriteFailureIsOneLineWithItsCause) {
    const std::string dir = test::make_temp_dir("faults_png_full");
    test::write_text(dir + "/s.json", base_scene(256, 256).dump());
    // 2 blocks of 512 bytes (sh's ulimit -f unit): the 256 x 256 sphere's PNG is tens of KB,
    // so the limit is hit inside libpng's row writes, not at its header.
    const auto r = test::run("trap '' XFSZ; ulimit -f 2; " + test::quoted_cli() + " render " + test::quoted(dir + "/s.json") + " -o " +
                             test::quoted(dir + "/out.png") + " -q");
    EXPECT_EQ(r.exit_code, 4) << r.output;
    EXPECT_NE(r.output.find(std::strerror(EFBIG)), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("libpng"), std::string::npos) << r.output;
    std::string out = r.output;
    while (!out.empty() && out.back() == '\n') out.pop_back();
    EXPECT_EQ(out.find('\n'), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir + "/out.png"));
    EXPECT_EQ(temporaries_in(dir), 0);
}

// ---- item 11: file names that are not UTF-8 ----

TEST(FaultsOutput, CrossvalWritesItsReportForANonUtf8FileName) {
    const std::string dir = test::make_temp_dir("faults_utf8");
    const std::string name = dir + "/caf\xe9.json";  // Latin-1 e-acute: not UTF-8
    test::write_text(name, base_scene().dump());
    const auto r = test::run(test::quoted_cli() + " crossval " + test::quoted(name) + " --with povray --out " + test::quoted(dir + "/cv"));
    EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.output;
    EXPECT_EQ(r.output.find("type_error"), std::string::npos) << r.output;
    ASSERT_TRUE(fs::exists(dir + "/cv/crossval.json")) << r.output;
    const json doc = json::parse(test::read_text(dir + "/cv/crossval.json"));  // valid UTF-8 JSON
    EXPECT_NE(doc.dump().find("caf\xef\xbf\xbd"), std::string::npos);  // the bad byte as U+FFFD
}

// ---- item 12: the Blender export's size; render -o naming its input ----

TEST(FaultsOutput, BlenderExportWritesOnlyUsedMaterials) {
    const std::string dir = test::make_temp_dir("faults_blender");
    json s = base_scene();
    s["lights"] = json::array();
    for (int i = 0; i < 100; ++i) s["lights"].push_back({{"type", "point"}, {"position", {3, 4, 5 + i}}});
    test::write_text(dir + "/one.json", s.dump());
    for (int i = 0; i < 500; ++i) s["materials"]["unused" + std::to_string(i)] = {{"kd", 0.3}};
    test::write_text(dir + "/many.json", s.dump());
    for (const char* f : {"one", "many"}) {
        const auto r = test::run(test::quoted_cli() + " export " + test::quoted(dir + "/" + f + ".json") + " --to blender -o " + test::quoted(dir + "/" + f + ".py"));
        ASSERT_EQ(r.exit_code, 0) << r.output;
    }
    // 500 unused materials x 100 lights were ~2 MB of per-light lists (two colours of ~20
    // bytes per material and light); unwritten, the scripts differ by at most a header line's
    // worth, far below one unused material's 4 KB.
    const auto many = fs::file_size(dir + "/many.py"), one = fs::file_size(dir + "/one.py");
    EXPECT_LT(many, one + 1000) << many << " vs " << one;
}

TEST(FaultsOutput, RenderRefusesToOverwriteItsInput) {
    const std::string dir = test::make_temp_dir("faults_self");
    const std::string scene = dir + "/s.png";  // any name is read as a native scene
    const std::string text = base_scene().dump();
    test::write_text(scene, text);
    auto r = test::run(test::quoted_cli() + " render " + test::quoted(scene) + " -o " + test::quoted(scene));
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("names the scene file itself"), std::string::npos) << r.output;
    EXPECT_EQ(test::read_text(scene), text);
    // Through a symlink and through another spelling of the same path.
    fs::create_symlink(scene, dir + "/link.exr");
    r = test::run(test::quoted_cli() + " render " + test::quoted(scene) + " -o " + test::quoted(dir + "/link.exr"));
    EXPECT_EQ(r.exit_code, 2) << r.output;
    r = test::run(test::quoted_cli() + " render " + test::quoted(scene) + " -o " + test::quoted(dir + "/./s.png"));
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_EQ(test::read_text(scene), text);
}

}  // namespace
}  // namespace phongref
