// Issue 13 ("Faults and bad input"), the commands' side: crossval's time limit, set-up's fixed
// point at the coordinate bound, outputs that appear whole or not at all (also under SIGTERM),
// the memory of a large POV-Ray export, file names that are not UTF-8, the Blender export's
// size, and `render -o` naming its input. The loader's items are in faults_load_test.cpp.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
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

std::string q(const std::string& s) { return "'" + s + "'"; }
std::string cli() { return q(test::cli_path()); }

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

// ---- items 1 and 2: crossval's time limit ----

TEST(FaultsOutput, PovrayTimeoutIsReportedKilledAndCleanedUp) {
    const std::string tmp = test::make_temp_dir("faults_timeout_tmp");
    const auto r = test::run("TMPDIR=" + q(tmp) + " " + cli() + " crossval " +
                             q(test::source_dir() + "/reference_scenes/three_lights.json") + " --timeout 0.001");
    // Exit 4 (a failing external renderer), not 134 (the SIGABRT of tail_lines("")).
    EXPECT_EQ(r.exit_code, 4) << r.output;
    EXPECT_NE(r.output.find("timed out after 0.001 s"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("basic_string"), std::string::npos) << r.output;
    // Its work folder (TMPDIR/phongref-povray-*) is gone, and no POV-Ray is left running in it.
    EXPECT_TRUE(fs::is_empty(tmp)) << fs::directory_iterator(tmp)->path();
    // No process is left whose command line names that folder (an orphaned POV-Ray would).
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
        EXPECT_EQ(cmdline.find(tmp), std::string::npos) << "process " << pid << " still runs in " << tmp;
    }
}

TEST(FaultsOutput, TimeoutNanIsAUsageErrorWithAReadableRange) {
    const auto r = test::run(cli() + " crossval " + q(test::source_dir() + "/reference_scenes/three_lights.json") +
                             " --timeout nan");
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("[0.001, 86400]"), std::string::npos) << r.output;
    // The old message printed DBL_MAX in full, ~310 digits; a readable line is far shorter.
    EXPECT_LT(r.output.size(), 300u) << r.output;
}

// ---- item 5: fixed point at the coordinate bound ----

TEST(FaultsOutput, VerticesAtTheCoordinateBoundRender) {
    // Each loads (every number within 1e12) and must render; under the debug-asan preset UBSan
    // aborts on the signed overflow set-up had here (issue 13), in the normal build the image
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
            const auto r = test::run(cli() + " render " + q(file) + " -o " + q(file + ".exr") + " -q");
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
    const auto r = test::run(cli() + " render " + q(dir + "/s.json") + " -o " + q(dir + "/out.exr") + " --passes " +
                             q(dir + "/passes"));
    EXPECT_EQ(r.exit_code, 4) << r.output;
    EXPECT_FALSE(fs::exists(dir + "/out.exr")) << "the colour image outlived the failing passes";
    EXPECT_EQ(temporaries_in(dir), 0);
    // A pass whose name is taken by a folder: refused before any file is renamed into place.
    fs::remove(dir + "/passes");
    fs::create_directories(dir + "/passes/depth.exr");
    const auto r2 = test::run(cli() + " render " + q(dir + "/s.json") + " -o " + q(dir + "/out.exr") + " --passes " +
                              q(dir + "/passes"));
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
    const auto ok = test::run(cli() + " export " + q(dir + "/s.json") + " --to povray -o " + q(dir + "/probe.pov"));
    ASSERT_EQ(ok.exit_code, 0) << ok.output;
    ASSERT_TRUE(fs::exists(dir + "/probe.ambient.pov")) << ok.output;
    fs::create_directories(dir + "/out.ambient.pov");  // the second pass cannot take its name
    const auto r = test::run(cli() + " export " + q(dir + "/s.json") + " --to povray -o " + q(dir + "/out.pov"));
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
    // 60 s: the render and write of this image take a few seconds on two shared cores.
    while (!seen && std::chrono::steady_clock::now() - start < std::chrono::seconds(60)) {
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
    const std::string dir = test::make_temp_dir("faults_stream");
    json s = base_scene();
    s["objects"][0]["segments"] = 1024;
    s["objects"][0]["rings"] = 1024;  // 2.1M triangles, a ~140 MB file
    test::write_text(dir + "/s.json", s.dump());
    const auto r = test::run("/usr/bin/time -f 'maxrss_kb %M' " + cli() + " export " + q(dir + "/s.json") +
                             " --to povray -o " + q(dir + "/s.pov"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const size_t at = r.output.find("maxrss_kb ");
    ASSERT_NE(at, std::string::npos) << r.output;
    const double rss = std::stod(r.output.substr(at + 10)) * 1024;
    const double file = double(fs::file_size(dir + "/s.pov"));
    // Built in memory, the SDL was held twice, once by the export that checked the scene and
    // once by the one written (7.9 GB for a 2.4 GB file, issue 13): a peak of at least twice the
    // file. Streamed, the process holds the tessellation, about as many bytes a triangle as the
    // SDL takes, so 1.5 times the file separates the two.
    EXPECT_LT(rss, 1.5 * file) << "peak " << rss / 1e6 << " MB for a " << file / 1e6 << " MB file";
}

// ---- item 11: file names that are not UTF-8 ----

TEST(FaultsOutput, CrossvalWritesItsReportForANonUtf8FileName) {
    const std::string dir = test::make_temp_dir("faults_utf8");
    const std::string name = dir + "/caf\xe9.json";  // Latin-1 e-acute: not UTF-8
    test::write_text(name, base_scene().dump());
    const auto r = test::run(cli() + " crossval " + q(name) + " --with povray --out " + q(dir + "/cv"));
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
        const auto r = test::run(cli() + " export " + q(dir + "/" + f + ".json") + " --to blender -o " + q(dir + "/" + f + ".py"));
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
    auto r = test::run(cli() + " render " + q(scene) + " -o " + q(scene));
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("names the scene file itself"), std::string::npos) << r.output;
    EXPECT_EQ(test::read_text(scene), text);
    // Through a symlink and through another spelling of the same path.
    fs::create_symlink(scene, dir + "/link.exr");
    r = test::run(cli() + " render " + q(scene) + " -o " + q(dir + "/link.exr"));
    EXPECT_EQ(r.exit_code, 2) << r.output;
    r = test::run(cli() + " render " + q(scene) + " -o " + q(dir + "/./s.png"));
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_EQ(test::read_text(scene), text);
}

}  // namespace
}  // namespace phongref
