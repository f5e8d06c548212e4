// The batch run as its users meet it (issue: reference-comparison runs people can live with):
// the HTML page in a real headless Chromium, shards merged into the same run, and faults
// (a scene that does not load, a renderer missing, hung or killed, an output folder that cannot
// be written, Ctrl-C), each of which must reach the table and the page as that scene's failure
// while the other scenes still run, with exit code 4 and no half-written file in the folder.
// POV-Ray and Blender really run; a fault is made by a wrapper script on PATH in front of the
// real renderer, which hangs or kills itself only for a scene named for it.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "crossval/subprocess.h"
#include "image/image.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string reference(const std::string& name) { return test::source_dir() + "/reference_scenes/" + name; }

// A copy of a reference scene under another name (the name is what the wrappers look for); its
// mesh paths, if any, are made absolute so that the copy loads from anywhere.
std::string scene_named(const std::string& dir, const std::string& from, const std::string& stem) {
    json j = json::parse(test::read_text(reference(from)));
    const std::string path = dir + "/" + stem + ".json";
    test::write_text(path, j.dump(2));
    return path;
}

json run_doc(const std::string& dir) { return json::parse(test::read_text(dir + "/crossval.json")); }

const json* report_of(const json& doc, const std::string& stem, const std::string& renderer) {
    for (const json& r : doc["reports"])
        if (r["name"] == stem && r["renderer"] == renderer) return &r;
    return nullptr;
}

// Only complete files: nothing under a temporary name is left in the folder.
void expect_no_temporaries(const std::string& dir) {
    for (const auto& e : fs::recursive_directory_iterator(dir, fs::directory_options::skip_permission_denied))
        EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
}

// A folder holding `name`, a shell script in front of the real renderer: `body` runs first
// (with "$*" the arguments), then the real one.
std::string wrapper_dir(const std::string& tag, const std::string& name, const std::string& body) {
    const std::string real = find_on_path(name);
    const std::string dir = test::make_temp_dir(tag);
    const std::string path = dir + "/" + name;
    test::write_text(path, "#!/bin/sh\n" + body + "\nexec '" + real + "' \"$@\"\n");
    chmod(path.c_str(), 0755);
    return dir;
}

std::string with_path(const std::string& dir) { return "PATH='" + dir + "':\"$PATH\" "; }

// ---- The page -----------------------------------------------------------------------------

// One run of two scenes against both renderers, and a scene file that does not load. The
// page opens offline in headless Chromium with no console message, every scene x renderer has
// its section, every image loads, and the screenshot is not blank.
TEST(BatchRun, PageOpensInChromiumWithEverySceneAndNoBrokenImage) {
    const std::string chromium = find_on_path("chromium");
    ASSERT_FALSE(chromium.empty()) << "chromium is installed by `bash scripts/bootstrap.sh test`";
    const std::string dir = test::make_temp_dir("batch-page");
    const std::string bad = dir + "/broken.json";
    test::write_text(bad, "{\"camera\": [1, 2");
    const std::string out = dir + "/run";
    const auto r = test::run(test::quoted_cli() + " crossval " + reference("two_lights.json") + " " + reference("lambert_sphere.json") + " " + bad +
                             " --with povray,blender --out " + out);
    // The scene that does not load is a failed scene of the run, not the end of it.
    EXPECT_EQ(r.exit_code, 4) << r.output;
    EXPECT_NE(r.output.find("broken.json"), std::string::npos) << r.output;
    const json doc = run_doc(out);
    ASSERT_EQ(doc["reports"].size(), 6u);
    for (const char* stem : {"two_lights", "lambert_sphere"})
        for (const char* renderer : {"povray", "blender"}) {
            const json* rep = report_of(doc, stem, renderer);
            ASSERT_NE(rep, nullptr) << stem << " " << renderer;
            EXPECT_TRUE((*rep)["passed"].get<bool>()) << rep->dump(2);
        }
    const json* broken = report_of(doc, "broken", "povray");
    ASSERT_NE(broken, nullptr);
    EXPECT_NE((*broken)["error"].get<std::string>().find("broken.json"), std::string::npos);
    // The table: a row per scene x renderer, the failing ones first.
    const size_t table = r.output.find("scene ");
    ASSERT_NE(table, std::string::npos) << r.output;
    const size_t first_row = r.output.find('\n', table) + 1;
    EXPECT_NE(r.output.substr(first_row, r.output.find('\n', first_row) - first_row).find("ERROR"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("total: 4 passed, 0 failed, 2 errors of 6"), std::string::npos) << r.output;
    expect_no_temporaries(out);

    const std::string page = test::read_text(out + "/index.html");
    EXPECT_EQ(page.find("http://"), std::string::npos) << "the page must work offline";
    EXPECT_EQ(page.find("https://"), std::string::npos) << "the page must work offline";
    for (const char* id : {"r-two_lights-povray", "r-two_lights-blender", "r-lambert_sphere-povray", "r-lambert_sphere-blender",
                           "r-broken-povray", "r-broken-blender"})
        EXPECT_NE(page.find(std::string("id='") + id + "'"), std::string::npos) << id;
    EXPECT_NE(page.find("I_external / I_phongref against n·l"), std::string::npos);  // the falloff plot
    EXPECT_NE(page.find("phongref's centre"), std::string::npos);                     // a highlight crop

    const std::string profile = test::make_temp_dir("batch-chromium");
    const std::string base = test::headless_chromium(chromium, profile);
    const auto dom = test::run(base + "--dump-dom 'file://" + out + "/index.html'");
    ASSERT_EQ(dom.exit_code, 0) << dom.output;
    EXPECT_EQ(dom.output.find(":CONSOLE"), std::string::npos) << "console messages:\n" << dom.output;
    // The page's own script counts the images that did not load (0) once they all settled.
    EXPECT_NE(dom.output.find("data-broken-images=\"0\""), std::string::npos) << dom.output.substr(0, 4000);
    const std::string shot = out + "/screenshot.png";
    const auto s = test::run(base + "--window-size=1200,1600 --screenshot='" + shot + "' 'file://" + out + "/index.html'");
    ASSERT_EQ(s.exit_code, 0) << s.output;
    auto image = read_image(shot);
    ASSERT_TRUE(image) << image.error().message;
    // Not blank: the rendered previews give the screenshot a spread of values well beyond the
    // few grey levels of text on white.
    double lo = 1, hi = 0;
    int dark = 0;
    for (int y = 0; y < image->height(); ++y)
        for (int x = 0; x < image->width(); ++x) {
            const float v = image->at(x, y, 0);
            lo = std::min<double>(lo, v), hi = std::max<double>(hi, v);
            dark += v < 0.05f;
        }
    EXPECT_GT(hi - lo, 0.5);
    EXPECT_GT(dark, image->width() * image->height() / 50) << "no preview (black background) on the first screen";
}

// ---- Shards -------------------------------------------------------------------------------

// Everything but wall times (tests/support.h; tests/slurm_recipe_test.cpp compares the same way).
json without_times(const json& j) { return test::crossval_doc_without_times(j); }
std::string page_without_times(const std::string& page) { return test::crossval_page_without_times(page); }

TEST(BatchRun, ShardsMergeIntoTheUnshardedRun) {
    const std::string dir = test::make_temp_dir("batch-shards");
    const std::string scenes = reference("lambert_sphere.json") + " " + reference("two_lights.json") + " " +
                               reference("spot_light.json") + " " + reference("phong_vs_blinn.json") + " " + reference("obj_mesh.json");
    const std::string common = test::quoted_cli() + " crossval " + scenes + " --with povray --quiet";
    ASSERT_EQ(test::run(common + " --out " + dir + "/full").exit_code, 0);
    for (const char* s : {"1/3", "2/3", "3/3"}) {
        const std::string out = dir + "/shard" + std::string(1, s[0]);
        const auto r = test::run(common + " --shard " + s + " --out " + out);
        ASSERT_EQ(r.exit_code, 0) << r.output;
    }
    // Shard 1/3 holds scenes 0 and 3.
    const json first = run_doc(dir + "/shard1");
    ASSERT_EQ(first["reports"].size(), 2u);
    EXPECT_EQ(first["reports"][0]["index"], 0);
    EXPECT_EQ(first["reports"][1]["index"], 3);
    const auto m = test::run(test::quoted_cli() + " crossval merge " + dir + "/shard3 " + dir + "/shard1 " + dir + "/shard2 --out " + dir + "/merged");
    ASSERT_EQ(m.exit_code, 0) << m.output;
    EXPECT_EQ(without_times(run_doc(dir + "/merged")).dump(2), without_times(run_doc(dir + "/full")).dump(2));
    EXPECT_EQ(page_without_times(test::read_text(dir + "/merged/index.html")), page_without_times(test::read_text(dir + "/full/index.html")));
    for (const char* f : {"/merged/obj_mesh/povray/report.json", "/merged/lambert_sphere/povray/phongref_total.png"})
        EXPECT_TRUE(fs::exists(dir + f)) << f;
    expect_no_temporaries(dir + "/merged");

    // Refused, in one line saying what differs: a missing shard, a shard twice, other options,
    // another scene set.
    auto refused = [&](const std::string& args, const std::string& says) {
        const auto r = test::run(test::quoted_cli() + " crossval merge " + args + " --out " + dir + "/refused");
        EXPECT_EQ(r.exit_code, 3) << args << "\n" << r.output;
        EXPECT_NE(r.output.find(says), std::string::npos) << args << "\n" << r.output;
        EXPECT_FALSE(fs::exists(dir + "/refused/crossval.json")) << args;
    };
    refused(dir + "/shard1 " + dir + "/shard2", "shard 3/3 is missing");
    refused(dir + "/shard1 " + dir + "/shard1 " + dir + "/shard2 " + dir + "/shard3", "the same shard 1/3");
    ASSERT_EQ(test::run(common + " --timeout 60 --shard 3/3 --out " + dir + "/other_options").exit_code, 0);
    refused(dir + "/shard1 " + dir + "/shard2 " + dir + "/other_options", "differ in their options");
    ASSERT_EQ(test::run(test::quoted_cli() + " crossval " + reference("lambert_sphere.json") + " --with povray --quiet --shard 1/3 --out " + dir + "/other_scenes").exit_code, 0);
    refused(dir + "/other_scenes " + dir + "/shard2 " + dir + "/shard3", "differ in their scene sets");
}

// ---- Faults -------------------------------------------------------------------------------

// POV-Ray missing from PATH, hung past --timeout, killed by a signal: each fails that scene
// (or every scene, for a renderer that is missing) with the reason, in the table and the page.
TEST(BatchRun, PovrayFaultsFailTheirSceneAndTheRestRuns) {
    const std::string dir = test::make_temp_dir("batch-faults");
    const std::string good = reference("lambert_sphere.json");
    const std::string hang = scene_named(dir, "two_lights.json", "hangme");
    const std::string crash = scene_named(dir, "two_lights.json", "crashme");
    const std::string wrappers = wrapper_dir("povray-wrapper", "povray",
                                             "case \"$*\" in *hangme*) exec sleep 600;; *crashme*) kill -SEGV $$;; esac");
    const std::string out = dir + "/run";
    // A normal scene takes POV-Ray ~1-3 s here; 20 s leaves room for a loaded machine and stops
    // the hang long before it ends by itself.
    const auto r = test::run(with_path(wrappers) + test::quoted_cli() + " crossval " + good + " " + hang + " " + crash +
                             " --with povray --timeout 20 --out " + out);
    EXPECT_EQ(r.exit_code, 4) << r.output;
    const json doc = run_doc(out);
    ASSERT_NE(report_of(doc, "lambert_sphere", "povray"), nullptr);
    EXPECT_TRUE((*report_of(doc, "lambert_sphere", "povray"))["passed"].get<bool>());
    const std::string hung = (*report_of(doc, "hangme", "povray")).value("error", "");
    const std::string killed = (*report_of(doc, "crashme", "povray")).value("error", "");
    EXPECT_NE(hung.find("timed out after 20 s"), std::string::npos) << hung;
    EXPECT_NE(killed.find("killed by signal 11"), std::string::npos) << killed;
    const std::string page = test::read_text(out + "/index.html");
    EXPECT_NE(page.find("timed out after 20 s"), std::string::npos);
    EXPECT_NE(page.find("killed by signal 11"), std::string::npos);
    EXPECT_NE(r.output.find("timed out after 20 s"), std::string::npos) << "the table quotes the reason\n" << r.output;
    expect_no_temporaries(out);

    // Missing from PATH: every scene fails saying so; the run still writes its table and page.
    const std::string empty = test::make_temp_dir("empty-path");
    const auto missing = test::run("PATH='" + empty + "' " + test::quoted_cli() + " crossval " + good + " --with povray --out " + dir + "/missing");
    EXPECT_EQ(missing.exit_code, 4) << missing.output;
    EXPECT_NE(missing.output.find("not found on PATH"), std::string::npos) << missing.output;
    EXPECT_NE(test::read_text(dir + "/missing/index.html").find("not found on PATH"), std::string::npos);
}

// Blender keeps one process for the batch: when it hangs in one scene or is killed in another,
// those scenes fail and a new process renders the scenes after them.
TEST(BatchRun, BlenderFaultsFailTheirSceneAndTheRestRuns) {
    const std::string dir = test::make_temp_dir("batch-blender-faults");
    const std::string hang = scene_named(dir, "lambert_sphere.json", "hangme");
    const std::string crash = scene_named(dir, "lambert_sphere.json", "crashme");
    // The wrapper edits the driver (the last argument) so that a job of a scene named hangme
    // sleeps and one of crashme kills Blender, at the start of the job.
    const std::string wrappers = wrapper_dir(
        "blender-wrapper", "blender",
        "for last; do :; done\n"
        "sed -i \"s/^    print('PHONGREF_START %d' % i, flush=True)$/&\\n    if 'hangme' in script: time.sleep(600)\\n"
        "    if 'crashme' in script: import os; os.kill(os.getpid(), 9)/\" \"$last\"");
    const std::string out = dir + "/run";
    // Blender's start-up is ~2-6 s and a scene's jobs ~1 s here; 30 s tells a hang apart.
    const auto r = test::run(with_path(wrappers) + test::quoted_cli() + " crossval " + reference("two_lights.json") + " " + hang + " " + crash + " " +
                             reference("lambert_sphere.json") + " --with blender --timeout 30 --out " + out);
    EXPECT_EQ(r.exit_code, 4) << r.output;
    const json doc = run_doc(out);
    for (const char* stem : {"two_lights", "lambert_sphere"}) {
        ASSERT_NE(report_of(doc, stem, "blender"), nullptr) << stem;
        EXPECT_TRUE((*report_of(doc, stem, "blender"))["passed"].get<bool>()) << stem << "\n" << r.output;
    }
    const std::string hung = (*report_of(doc, "hangme", "blender")).value("error", "");
    const std::string killed = (*report_of(doc, "crashme", "blender")).value("error", "");
    EXPECT_NE(hung.find("timed out after 30 s"), std::string::npos) << hung;
    EXPECT_NE(killed.find("killed by signal 9"), std::string::npos) << killed;
    expect_no_temporaries(out);
}

// A scene whose output folder is read-only or full: that scene fails with the file system's
// reason, the others pass. As root (CI), permissions do not stop writes, so the folder is a
// small tmpfs mounted read-only or 8 KiB large.
TEST(BatchRun, UnwritableOutputFolderFailsThatScene) {
    for (const char* kind : {"read-only", "full"}) {
        const std::string dir = test::make_temp_dir("batch-unwritable");
        const std::string out = dir + "/run";
        const std::string victim = out + "/two_lights";
        fs::create_directories(victim);
        bool mounted = false;
        if (geteuid() == 0) {
            const std::string opts = std::string(kind) == "full" ? "size=8k" : "size=1m";
            mounted = mount("tmpfs", victim.c_str(), "tmpfs", std::string(kind) == "full" ? 0 : MS_RDONLY, opts.c_str()) == 0;
            if (!mounted) GTEST_SKIP() << "running as root without the right to mount a tmpfs: " << std::strerror(errno);
        } else if (std::string(kind) == "read-only") {
            chmod(victim.c_str(), 0555);
        } else {
            GTEST_SKIP() << "a full folder needs a small tmpfs, which only root can mount";
        }
        const auto r = test::run(test::quoted_cli() + " crossval " + reference("lambert_sphere.json") + " " + reference("two_lights.json") +
                                 " --with povray --out " + out);
        const json doc = run_doc(out);
        if (mounted) umount(victim.c_str());
        else chmod(victim.c_str(), 0755);
        EXPECT_EQ(r.exit_code, 4) << kind << "\n" << r.output;
        EXPECT_TRUE((*report_of(doc, "lambert_sphere", "povray"))["passed"].get<bool>()) << kind;
        const std::string error = (*report_of(doc, "two_lights", "povray")).value("error", "");
        EXPECT_NE(error.find(std::string(kind) == "full" ? "space" : "ead-only"), std::string::npos) << kind << ": " << error;
        EXPECT_NE(test::read_text(out + "/index.html").find("two_lights"), std::string::npos);
        expect_no_temporaries(out);
    }
}

// Ctrl-C in the middle of a run: the scene being rendered fails as interrupted, the finished one
// keeps its result, and the table, crossval.json and the page are still written, complete.
TEST(BatchRun, CtrlCStopsTheRunAndStillWritesTheReport) {
    const std::string dir = test::make_temp_dir("batch-interrupt");
    const std::string hang = scene_named(dir, "two_lights.json", "hangme");
    const std::string wrappers = wrapper_dir("povray-hang", "povray", "case \"$*\" in *hangme*) exec sleep 600;; esac");
    const std::string out = dir + "/run";
    const std::string log = dir + "/out.txt";
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        const std::string cmd = with_path(wrappers) + "exec " + test::quoted_cli() + " crossval " + reference("lambert_sphere.json") + " " + hang +
                                " --with povray --timeout 600 --out " + out + " > '" + log + "' 2>&1";
        execl("/bin/sh", "sh", "-c", cmd.c_str(), (char*)nullptr);
        _exit(127);
    }
    // Ctrl-C once the good scene's POV-Ray is done, whatever the machine's speed: the event is
    // its images written (lambert_sphere1.png, the first of its passes, exists) and its process
    // gone (no child of phongref renders lambert_sphere.pov, not even as a zombie: until
    // phongref has reaped it, its runner still counts it as running, and a Ctrl-C then interrupts
    // it, as a loaded machine showed). Its report is made after the batch's last POV-Ray, so no
    // progress line can say so.
    const std::string first_image = out + "/lambert_sphere/povray/files/lambert_sphere1.png";
    auto good_done = [&] {
        if (!fs::exists(first_image)) return false;
        for (const test::ProcessInfo& p : test::all_processes())
            if (p.ppid == pid && (p.state == 'Z' || p.cmdline.find("lambert_sphere.pov") != std::string::npos)) return false;
        return true;
    };
    int status = 0;
    bool exited = false;
    while (!exited && !good_done()) {
        exited = waitpid(pid, &status, WNOHANG) == pid;  // it ended by itself: the checks below say how
        if (!exited) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (!exited) {
        kill(pid, SIGINT);
        waitpid(pid, &status, 0);
    }
    const std::string output = test::read_text(log);
    ASSERT_TRUE(WIFEXITED(status)) << output;
    EXPECT_EQ(WEXITSTATUS(status), 4) << output;
    const json doc = run_doc(out);
    EXPECT_TRUE((*report_of(doc, "lambert_sphere", "povray"))["passed"].get<bool>()) << output;
    const std::string error = (*report_of(doc, "hangme", "povray")).value("error", "");
    EXPECT_NE(error.find("interrupted (Ctrl-C)"), std::string::npos) << error;
    EXPECT_NE(test::read_text(out + "/index.html").find("interrupted (Ctrl-C)"), std::string::npos);
    EXPECT_NE(output.find("total: 1 passed, 0 failed, 1 errors"), std::string::npos) << output;
    expect_no_temporaries(out);
}

}  // namespace
}  // namespace phongref
