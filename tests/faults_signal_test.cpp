// Signals and children: SIGTERM and SIGHUP stop `crossval` and
// `study` as Ctrl-C does (the renderers' process groups killed and waited for, the temporary work
// folders removed, what is complete written, exit 4), and a SIGTERM at any moment of a `convert`
// leaves all of its files or none. POV-Ray and Blender really run; the signal is sent on an event
// (the renderer's process exists), never after a guessed delay. Not for: Ctrl-C (batch_run_test).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "scene/import_scene.h"
#include "base/text_file.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

// ---- Processes, as /proc shows them (proc(5): /proc/PID/stat, /proc/PID/cmdline) -------------

using ProcInfo = test::ProcessInfo;
using test::all_processes;

// Whether any process of group `pgrp` still runs (a zombie has ended: it only waits to be reaped).
bool group_alive(pid_t pgrp) {
    for (const ProcInfo& p : all_processes())
        if (p.pgrp == pgrp && p.state != 'Z') return true;
    return false;
}

// Starts `command_line` in a shell (its output to `log`); the shell execs the command, so the
// pid returned is phongref's.
pid_t spawn(const std::string& command_line, const std::string& log) {
    const pid_t pid = fork();
    if (pid == 0) {
        const std::string cmd = "exec " + command_line + " > '" + log + "' 2>&1";
        execl("/bin/sh", "sh", "-c", cmd.c_str(), (char*)nullptr);
        _exit(127);
    }
    return pid;
}

// Watches the children of `pid` until `ready` (given every child seen so far, by pid, and the
// ones alive now) says so: true; or until `pid` ends by itself: false, with its wait status.
template <class Ready>
bool wait_for_children(pid_t pid, std::map<pid_t, ProcInfo>& seen, int& status, Ready ready) {
    for (;;) {
        std::vector<ProcInfo> alive;
        for (const ProcInfo& p : all_processes())
            if (p.ppid == pid && p.state != 'Z') {
                // The first look may be the instant between fork and exec (still phongref's name):
                // the latest look names it.
                seen[p.pid] = p;
                alive.push_back(p);
            }
        if (ready(seen, alive)) return true;
        if (waitpid(pid, &status, WNOHANG) == pid) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
}

// After the signal: what of the run still runs, killed here so that a failing test leaves no
// renderer running. The run's processes are the process groups of every child seen (each leads
// its own: run_process's setpgid) and any process working in the test's folder `dir` (every
// renderer's working folder is in it, under --out or TMPDIR: this finds a child started after
// the last look, too).
std::vector<std::string> survivors(const std::map<pid_t, ProcInfo>& seen, const std::string& dir) {
    std::set<pid_t> groups;
    for (const auto& [pid, p] : seen)
        if (group_alive(pid)) groups.insert(pid);
    const std::string root = fs::weakly_canonical(dir).string() + "/";  // /proc shows resolved paths
    for (const ProcInfo& p : all_processes()) {
        std::error_code ec;
        const std::string cwd = fs::read_symlink("/proc/" + std::to_string(p.pid) + "/cwd", ec).string();
        if (!ec && p.state != 'Z' && cwd.rfind(root, 0) == 0 && p.pgrp != getpgrp()) groups.insert(p.pgrp);
    }
    std::vector<std::string> out;
    for (pid_t g : groups) {
        for (const ProcInfo& p : all_processes())
            if (p.pgrp == g && p.state != 'Z') out.push_back(p.comm + " " + std::to_string(p.pid));
        kill(-g, SIGKILL);
    }
    return out;
}

std::vector<std::string> entries(const std::string& dir) {
    std::vector<std::string> out;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) out.push_back(e.path().filename().string());
    return out;
}

std::string joined(const std::vector<std::string>& v) {
    std::string s;
    for (const std::string& x : v) s += (s.empty() ? "" : ", ") + x;
    return s;
}

void expect_no_temporaries(const std::string& dir) {
    for (const auto& e : fs::recursive_directory_iterator(dir, fs::directory_options::skip_permission_denied))
        EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
}

std::string reference(const std::string& name) { return test::source_dir() + "/reference_scenes/" + name; }

// A reference scene at side x side pixels under another name: POV-Ray's time grows with the
// pixels, so that it is still rendering when Blender (seconds to start) is.
std::string scene_at(const std::string& dir, const std::string& from, const std::string& stem, int side) {
    json j = json::parse(test::read_text(reference(from)));
    j["image"] = {{"width", side}, {"height", side}};
    const std::string path = dir + "/" + stem + ".json";
    test::write_text(path, j.dump(2));
    return path;
}

const char* signal_name(int sig) { return sig == SIGTERM ? "SIGTERM" : sig == SIGHUP ? "SIGHUP" : "SIGINT"; }

// Runs `phongref <args>` with TMPDIR at dir/tmp, sends `sig` once `ready(seen, alive)` holds,
// and checks what every interrupted run owes: no renderer it started outlives it, TMPDIR is
// left empty, and phongref ends by itself with exit code 4. `output`: what it printed.
// `too_soon`: the failure message when the run ends before `ready` holds.
template <class Ready>
void expect_stopped_cleanly(int sig, const std::string& dir, const std::string& args, Ready ready, const std::string& too_soon,
                            std::string& output) {
    const std::string tag = signal_name(sig);
    const std::string tmp = dir + "/tmp", log = dir + "/out.txt";
    fs::create_directories(tmp);
    const pid_t pid = spawn("env TMPDIR='" + tmp + "' " + test::quoted_cli() + " " + args, log);
    ASSERT_GT(pid, 0);
    std::map<pid_t, ProcInfo> seen;
    int status = 0;
    ASSERT_TRUE(wait_for_children(pid, seen, status, ready)) << too_soon << "\n" << test::read_text(log);
    kill(pid, sig);
    waitpid(pid, &status, 0);
    output = test::read_text(log);
    EXPECT_EQ(joined(survivors(seen, dir)), "") << tag << ": these renderers outlived phongref\n" << output;
    EXPECT_EQ(joined(entries(tmp)), "") << tag << ": work folders left in TMPDIR\n" << output;
    ASSERT_TRUE(WIFEXITED(status)) << tag << ": phongref died of signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0) << "\n"
                                   << output;
    EXPECT_EQ(WEXITSTATUS(status), 4) << output;
}

// ---- crossval ---------------------------------------------------------------------------------

// POV-Ray and Blender both rendering, then `sig`: neither survives, no work folder is left in
// TMPDIR, the table, crossval.json and index.html are written with the unfinished scenes as
// interrupted by that signal, and the exit code is 4.
void expect_crossval_stopped_by(int sig) {
    const std::string tag = signal_name(sig);
    const std::string dir = test::make_temp_dir("signal-crossval-" + tag);
    const std::string out = dir + "/run";
    // 768 x 768: 9 times the reference's pixels, so that POV-Ray's passes take seconds.
    const std::string scenes = scene_at(dir, "two_lights.json", "slow_a", 768) + " " + scene_at(dir, "three_lights.json", "slow_b", 768);
    auto both = [](const auto&, const std::vector<ProcInfo>& alive) {
        bool povray = false, blender = false;
        for (const ProcInfo& p : alive) povray |= p.comm == "povray", blender |= p.comm == "blender";
        return povray && blender;
    };
    std::string output;
    expect_stopped_cleanly(sig, dir, "crossval " + scenes + " --with povray,blender --out " + out, both,
                           "the run ended before POV-Ray and Blender rendered side by side (make the scenes larger):", output);
    if (::testing::Test::HasFatalFailure()) return;
    EXPECT_NE(output.find("total: "), std::string::npos) << "the table:\n" << output;
    ASSERT_TRUE(fs::exists(out + "/crossval.json")) << output;
    const json doc = json::parse(test::read_text(out + "/crossval.json"));
    const std::string cause = std::string("interrupted (") + tag + ")";
    int interrupted = 0;
    ASSERT_EQ(doc["reports"].size(), 4u) << "2 scenes x 2 renderers";
    for (const json& r : doc["reports"]) {
        const std::string error = r.value("error", "");
        // A scene either finished before the signal (a verdict, no error) or is interrupted.
        if (!error.empty()) {
            EXPECT_NE(error.find(cause), std::string::npos) << error;
            ++interrupted;
        }
    }
    // Blender was rendering when the signal came, so its scenes at least are unfinished.
    EXPECT_GE(interrupted, 1) << doc.dump(2);
    EXPECT_NE(test::read_text(out + "/index.html").find(cause), std::string::npos);
    expect_no_temporaries(out);
}

TEST(FaultsSignal, SigtermToCrossvalKillsTheRenderersAndStillWritesTheReport) { expect_crossval_stopped_by(SIGTERM); }
TEST(FaultsSignal, SighupToCrossvalKillsTheRenderersAndStillWritesTheReport) { expect_crossval_stopped_by(SIGHUP); }

// ---- study ------------------------------------------------------------------------------------

// `study` with phongref and `renderer`, signalled once `ready` sees the renderer's process it
// waits for: the renderer does not survive, TMPDIR is left empty, study.json is written with
// phongref's points measured and the renderer's points failed as interrupted, exit 4.
template <class Ready>
void expect_study_stopped_by(int sig, const std::string& renderer, Ready ready) {
    const std::string tag = signal_name(sig);
    const std::string dir = test::make_temp_dir("signal-study-" + tag);
    const std::string out = dir + "/study";
    std::string output;
    expect_stopped_cleanly(sig, dir, "study " + reference("lambert_sphere.json") + " --quick --with phongref," + renderer + " --out " + out,
                           ready, "the study ended first:", output);
    if (::testing::Test::HasFatalFailure()) return;
    ASSERT_TRUE(fs::exists(out + "/study.json")) << output;
    const json doc = json::parse(test::read_text(out + "/study.json"));
    ASSERT_EQ(doc["scenes"].size(), 1u) << doc.dump(2);
    const std::string cause = std::string("interrupted (") + tag + ")";
    int measured = 0, interrupted = 0;
    for (const json& p : doc["scenes"][0]["points"]) {
        const std::string note = p.value("note", "");
        if (p["renderer"].get<std::string>().rfind("phongref", 0) == 0 && note.rfind("failed", 0) != 0) ++measured;
        if (note.find(cause) != std::string::npos) ++interrupted;
    }
    // The renderer runs after every phongref point of the scene: those are complete.
    EXPECT_GT(measured, 0) << doc.dump(2);
    EXPECT_GT(interrupted, 0) << doc.dump(2);
    expect_no_temporaries(out);
}

TEST(FaultsSignal, SigtermToStudyKillsPovrayAndWritesWhatIsComplete) {
    // The first measured point's POV-Ray (p0.pov), after the start-up runs and phongref's points.
    expect_study_stopped_by(SIGTERM, "povray", [](const auto&, const std::vector<ProcInfo>& alive) {
        for (const ProcInfo& p : alive)
            if (p.comm == "povray" && p.cmdline.find("+Ip0.pov") != std::string::npos) return true;
        return false;
    });
}

TEST(FaultsSignal, SighupToStudyKillsBlenderAndWritesWhatIsComplete) {
    // The second Blender process: the first one times Blender's start-up, the second renders the
    // scene's points, after phongref's.
    expect_study_stopped_by(SIGHUP, "blender", [](const std::map<pid_t, ProcInfo>& seen, const std::vector<ProcInfo>& alive) {
        std::set<pid_t> blenders;
        for (const auto& [pid, p] : seen)
            if (p.comm == "blender") blenders.insert(pid);
        if (blenders.size() < 2) return false;
        for (const ProcInfo& p : alive)
            if (p.pid == *blenders.rbegin() && p.comm == "blender") return true;
        return false;
    });
}

// ---- convert: all of the files or none ----------------------------------------------------------

struct Shot {
    int status = 0;
    std::vector<std::string> present;  // of the expected files
};

// Runs `phongref convert in dir/name` and sends SIGTERM after `delay`, or (delay < 0) the moment
// `trigger` appears in dir; returns the wait status and which of `files` exist.
Shot convert_shot(const std::string& in, const std::string& dir, const std::string& name, const std::vector<std::string>& files,
                  double delay, const std::string& trigger) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    const std::string out = dir + "/" + name;
    const pid_t pid = fork();
    if (pid == 0) {
        const int null_fd = open("/dev/null", O_WRONLY);
        dup2(null_fd, 1);
        dup2(null_fd, 2);
        execl(test::cli_path().c_str(), "phongref", "convert", in.c_str(), out.c_str(), (char*)nullptr);
        _exit(127);
    }
    Shot s;
    if (delay >= 0) {
        std::this_thread::sleep_for(std::chrono::duration<double>(delay));
        kill(pid, SIGTERM);
    } else {
        // Looks every 0.2 ms: a spinning loop would take the CPU from the run it watches. With
        // the defect, the file after the trigger took ~10 ms to write, 50 looks.
        while (!fs::exists(dir + "/" + trigger)) {
            if (waitpid(pid, &s.status, WNOHANG) == pid) break;  // ended without it: seen below
            std::this_thread::sleep_for(std::chrono::microseconds(200));
        }
        kill(pid, SIGTERM);  // harmless if it has already ended (it is not reaped yet)
    }
    waitpid(pid, &s.status, 0);
    for (const std::string& f : files)
        if (fs::exists(dir + "/" + f)) s.present.push_back(f);
    return s;
}

// A whole file in one read (test::read_text's stream copy takes ~0.1 s for the 10 MB OBJ).
std::string bytes_of(const std::string& path) {
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    if (ec) return {};
    std::string bytes(size_t(size), '\0');
    std::ifstream f(path, std::ios::binary);
    f.read(bytes.data(), std::streamsize(bytes.size()));
    return f ? bytes : std::string();
}

// A scene whose OBJ is ~11 MB (2 spheres of 256 x 128: 130,048 triangles), so that the run and
// its writes last long enough for the signal to land in each of their phases.
std::string big_scene(const std::string& dir) {
    json j = json::parse(test::read_text(reference("two_lights.json")));
    j["objects"] = json::array({{{"type", "sphere"}, {"center", {-1, 0, 0}}, {"radius", 0.9}, {"segments", 256}, {"rings", 128}},
                                {{"type", "sphere"}, {"center", {1, 0, 0}}, {"radius", 0.9}, {"segments", 256}, {"rings", 128}}});
    for (json& o : j["objects"]) o["material"] = "grey";
    const std::string path = dir + "/big.json";
    test::write_text(path, j.dump(2));
    return path;
}

// Sweeps SIGTERM over a convert's run: after each shot either every file exists, byte for byte
// the one an undisturbed run writes (so complete), or none does, and no temporary is left.
// `writes_begin`: the first file the export renames (the sweep is dense over the writes, and
// extra shots are sent the moment it appears, where a sequence of renames would be cut).
void sweep_convert(const std::string& tag, const std::string& name, const std::vector<std::string>& files,
                   const std::string& writes_begin) {
    const std::string dir = test::make_temp_dir("signal-convert-" + tag);
    const std::string in = big_scene(dir);
    // Calibration: an undisturbed run, timed, and the moments its first and last files appear.
    const std::string ref_dir = dir + "/reference";
    fs::create_directories(ref_dir);
    const auto start = Clock::now();
    const pid_t pid = fork();
    if (pid == 0) {
        const int null_fd = open("/dev/null", O_WRONLY);
        dup2(null_fd, 1);
        dup2(null_fd, 2);
        execl(test::cli_path().c_str(), "phongref", "convert", in.c_str(), (ref_dir + "/" + name).c_str(), (char*)nullptr);
        _exit(127);
    }
    double first = -1, last = -1;
    int status = 0;
    for (;;) {
        const double t = std::chrono::duration<double>(Clock::now() - start).count();
        if (first < 0 && fs::exists(ref_dir + "/" + writes_begin)) first = t;
        if (last < 0 && fs::exists(ref_dir + "/" + files.back())) last = t;
        if (waitpid(pid, &status, WNOHANG) == pid) break;
        std::this_thread::sleep_for(std::chrono::microseconds(200));  // leaves the CPU to the run
    }
    const double total = std::chrono::duration<double>(Clock::now() - start).count();
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "the calibration run failed";
    if (first < 0) first = total;
    if (last < 0) last = total;
    std::map<std::string, std::string> expected;
    for (const std::string& f : files) expected[f] = bytes_of(ref_dir + "/" + f);
    auto loaded = import_scene(ref_dir + "/" + name);
    ASSERT_TRUE(loaded) << loaded.error().message;  // what "complete" means: it loads

    // 16 shots over the whole run (and a tenth beyond), 12 over the writes (from a tenth of the
    // run before the first file appears to a twentieth after the last), 6 at the first rename:
    // with the defect, every one of those 6 and some of the 12 land between two renames.
    std::vector<double> delays;
    for (int k = 0; k < 16; ++k) delays.push_back(total * 1.1 * k / 15.0);
    const double from = std::max(0.0, first - 0.1 * total), to = last + 0.05 * total;
    for (int k = 0; k < 12; ++k) delays.push_back(from + (to - from) * k / 11.0);
    for (int k = 0; k < 6; ++k) delays.push_back(-1);
    int all = 0, none = 0;
    for (size_t k = 0; k < delays.size(); ++k) {
        const Shot s = convert_shot(in, dir + "/shot", name, files, delays[k], writes_begin);
        const std::string what = tag + " shot " + std::to_string(k) + " (delay " + std::to_string(delays[k]) + " s)";
        // Either it finished before the signal (exit 0) or it died of it, as without a handler.
        EXPECT_TRUE((WIFEXITED(s.status) && WEXITSTATUS(s.status) == 0) || (WIFSIGNALED(s.status) && WTERMSIG(s.status) == SIGTERM))
            << what << ": status " << s.status;
        EXPECT_TRUE(s.present.empty() || s.present.size() == files.size()) << what << ": only " << joined(s.present);
        if (s.present.size() == files.size()) {
            ++all;
            for (const std::string& f : files) EXPECT_TRUE(bytes_of(dir + "/shot/" + f) == expected[f]) << what << ": " << f << " differs";
        } else if (s.present.empty()) {
            ++none;
        }
        if (WIFEXITED(s.status) && WEXITSTATUS(s.status) == 0) {
            EXPECT_EQ(s.present.size(), files.size()) << what;
        }
        expect_no_temporaries(dir + "/shot");
    }
    // The sweep reached both ends of the run: some shots before the writes, some after.
    EXPECT_GT(none, 0);
    EXPECT_GT(all, 0);
    if (!::testing::Test::HasFailure()) fs::remove_all(dir);  // ~10 MB a file set
}

// The mechanism itself, in a child process: a SIGTERM raised inside a SignalDeferral waits for
// the guard's end (the step after it still happens), then ends the process as SIGTERM does, and
// the temporary being written is removed. Without the guard the step would never run.
TEST(FaultsSignal, SigtermInsideASignalDeferralWaitsForItsEnd) {
    const std::string dir = test::make_temp_dir("signal-deferral");
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        // A temporary left waiting for its batch: the handler is installed, and must remove it.
        OutputBatch batch;
        if (!write_text_file_atomically(dir + "/pending.txt", "x")) _exit(10);
        {
            SignalDeferral guard;
            raise(SIGTERM);
            test::write_text(dir + "/after-raise", "reached");  // the guarded step after the signal
        }
        test::write_text(dir + "/after-guard", "reached");  // must not happen: the signal ends it first
        _exit(0);
    }
    int status = 0;
    waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM) << "status " << status;
    EXPECT_TRUE(fs::exists(dir + "/after-raise"));
    EXPECT_FALSE(fs::exists(dir + "/after-guard"));
    EXPECT_FALSE(fs::exists(dir + "/pending.txt"));
    expect_no_temporaries(dir);
}

TEST(FaultsSignal, SigtermDuringConvertToObjLeavesAllThreeFilesOrNone) {
    // The export renames the MTL first and the OBJ last (obj_export.cpp).
    sweep_convert("obj", "y.obj", {"y.mtl", "y.scene.json", "y.obj"}, "y.mtl");
}

TEST(FaultsSignal, SigtermDuringConvertToGltfLeavesBothFilesOrNeither) {
    sweep_convert("gltf", "y.gltf", {"y.bin", "y.gltf"}, "y.bin");
}

}  // namespace
}  // namespace phongref
