#include "crossval/povray_runner.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <thread>

#include "crossval/subprocess.h"

namespace phongref {

namespace fs = std::filesystem;

namespace {

constexpr int kLogTailLines = 30;  // enough for a POV-Ray parse error with its context lines
constexpr int kCrashRetries = 2;

// A fresh folder under the system temp dir (POV-Ray's Debian I/O restrictions allow /tmp), or
// the requested one; either way with a private HOME inside.
Expected<bool> setup_work_dir(WorkDir& w, const PovrayRunOptions& options) {
    if (auto ok = open_work_dir(w, options.work_dir, options.keep_files, "povray"); !ok) return ok.error();
    return prepare_povray_dir(w.path);
}

// POV-Ray 3.7.0.10 now and then fails while starting when many run side by side on a loaded
// machine: SIGSEGV (seen once in ~2,000 runs), or exit status 1 with "Timed out waiting for
// worker thread startup" (its own start-up limit). The same file then renders: such a failure
// is run again, twice at most. Runs `pov` in `dir` (prepare_povray_dir) to `png`, with `extra`
// switches after povray_arguments' own, POV-Ray's output in `log`; the exit status, a signal
// as 128 + its number.
Expected<int> run_povray_process(const std::string& program, const std::string& dir, const std::string& pov,
                                 const std::string& png, int width, int height, const std::vector<std::string>& extra,
                                 double timeout, const std::string& log) {
    // Relative names: POV-Ray resolves them against its cwd, which its I/O restrictions allow.
    std::vector<std::string> argv{program};
    for (std::string& a : povray_arguments(pov, png, width, height)) argv.push_back(std::move(a));
    // After povray_arguments' switches, so that they take precedence (POV-Ray reads them in order).
    argv.insert(argv.end(), extra.begin(), extra.end());
    // 2 ms polls: POV-Ray's start-up is ~0.7 s, so this costs well under 1% of a run.
    const ProcessOptions po{.label = "povray",
                            .working_dir = dir,
                            .home = (fs::path(dir) / "home").string(),
                            .log_path = log,
                            .timeout_seconds = timeout,
                            .poll_milliseconds = 2,
                            .signal_as_status = true};
    auto failed_to_start = [&](const Expected<int>& st) {
        if (!st) return false;
        return *st > 128 || (*st == 1 && read_all(log).find("Timed out waiting for worker thread startup") != std::string::npos);
    };
    auto status = run_process(argv, po);
    for (int retry = 0; retry < kCrashRetries && failed_to_start(status); ++retry) status = run_process(argv, po);
    return status;
}

}  // namespace

// POV-Ray reads $HOME/.povray/3.7/povray.conf and warns when it is missing; an empty one is
// enough, and a private HOME keeps the user's own settings out of the comparison.
Expected<bool> prepare_povray_dir(const std::string& dir) {
    const fs::path home = fs::path(dir) / "home";
    std::error_code ec;
    fs::create_directories(home / ".povray" / "3.7", ec);
    if (ec || !write_all(home / ".povray" / "3.7" / "povray.conf", ""))
        return Error{"povray: cannot prepare " + home.string()};
    return true;
}

Expected<double> run_povray_file(const std::string& program, const std::string& dir, const std::string& pov,
                                 const std::string& png, int width, int height, const std::vector<std::string>& extra,
                                 double timeout_seconds) {
    const std::string log = (fs::path(dir) / (png + ".log")).string();
    const auto start = std::chrono::steady_clock::now();
    auto st = run_povray_process(program, dir, pov, png, width, height, extra, timeout_seconds, log);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!st) return Error{st.error().message + "; POV-Ray's output ends:\n" + tail_lines(read_all(log), 10)};
    if (*st > 128) return Error{"povray: killed by signal " + std::to_string(*st - 128) + "; output ends:\n" + tail_lines(read_all(log), 10)};
    if (*st != 0) return Error{"povray: exited with status " + std::to_string(*st) + "; output ends:\n" + tail_lines(read_all(log), 10)};
    return seconds;
}

Expected<std::string> find_povray() {
    std::string found = find_on_path("povray");
    if (!found.empty()) return found;
    return Error{"povray: not found on PATH; install POV-Ray 3.7 as the README's set-up says "
                 "(apt-get install -y --no-install-recommends povray povray-includes)"};
}

namespace {

struct ProcessRun {
    std::vector<Image> frames;  // one per pass of the file, in frame order
    double seconds = 0;
    std::string log;
    std::string log_path;
    // Non-empty: POV-Ray failed (timed out, exited non-zero, wrote no image); one line, for
    // runner_failure, which adds where the log is and whether the work folder stays.
    std::string failure;
};

// The image POV-Ray writes for `frame` of `frames` when rendering to `png`: the name itself for
// one frame; otherwise the stem followed by the frame number padded with zeros to the width of
// the last one (POV-Ray 3.7 reference, "Output File Name": name01.png ... name12.png).
std::string frame_file(const std::string& png, int frame, int frames) {
    if (frames == 1) return png;
    const std::string stem = png.substr(0, png.size() - 4), number = std::to_string(frame);
    return stem + std::string(std::to_string(frames).size() - number.size(), '0') + number + ".png";
}

// Several passes as one file: frame k of the animation loop parses only pass k (POV-Ray 3.7
// reference, "The #switch, #case, #range and #break Directives" and "frame_number"). Each pass
// keeps its own #version, globals and declarations, parsed afresh for its frame.
// `names` label each frame in a comment (a file name stem: nothing that could end the comment).
std::string animation_sdl(const std::vector<const std::string*>& passes, const std::vector<std::string>& names) {
    if (passes.size() == 1) return *passes.front();
    std::string s = "#version 3.7;\n// Frame k renders pass k (phongref: one POV-Ray process per scene).\n#switch (frame_number)\n";
    for (size_t k = 0; k < passes.size(); ++k) {
        s += "#case (" + std::to_string(k + 1) + ")  // pass " + names[k] + "\n";
        s += *passes[k];
        if (!s.empty() && s.back() != '\n') s += '\n';
        s += "#break\n";
    }
    return s + "#end\n";
}

// Renders `frames` frames of one file (1: no animation loop) in one process.
Expected<ProcessRun> run_in(const std::string& program, const std::string& dir, const std::string& sdl,
                            const std::string& name, int width, int height, double timeout, int frames) {
    const fs::path d(dir);
    const std::string pov = name + ".pov", png = name + ".png", log = (d / (name + ".log")).string();
    if (!write_all(d / pov, sdl)) return Error{"povray: cannot write " + (d / pov).string() + ": " + std::strerror(errno)};
    std::error_code ec;
    for (int f = 1; f <= frames; ++f) fs::remove(d / frame_file(png, f, frames), ec);
    const auto start = std::chrono::steady_clock::now();
    std::vector<std::string> frame_range;
    if (frames > 1) frame_range = {"+KFI1", "+KFF" + std::to_string(frames)};
    const auto status = run_povray_process(program, dir, pov, png, width, height, frame_range, timeout, log);
    ProcessRun run;
    run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    run.log = read_all(log);
    run.log_path = log;
    const std::string on = " on " + (d / pov).string();
    if (!status) run.failure = status.error().message + on;
    else if (*status > 128) run.failure = "povray: killed by signal " + std::to_string(*status - 128) + on;
    else if (*status != 0) run.failure = "povray: exited with status " + std::to_string(*status) + on;
    if (!run.failure.empty()) return run;
    for (int f = 1; f <= frames; ++f) {
        const std::string file = frame_file(png, f, frames);
        if (!fs::exists(d / file)) {
            run.failure = "povray: wrote no image" + (frames > 1 ? " for frame " + std::to_string(f) + " (" + file + ")" : "") + on;
            return run;
        }
        auto image = read_rgb_output((d / file).string(), width, height, /*linear_png=*/true, "povray");
        if (!image) return image.error();
        run.frames.push_back(std::move(*image));
    }
    return run;
}

}  // namespace

Expected<PovrayRun> run_povray(const std::string& sdl, const std::string& name, int width, int height,
                               const PovrayRunOptions& options) {
    auto program = find_povray();
    if (!program) return program.error();
    WorkDir w;
    if (auto ok = setup_work_dir(w, options); !ok) return w.path.empty() ? ok.error() : keep_for_inspection(w, "povray", ok.error());
    auto run = run_in(*program, w.path, sdl, name, width, height, options.timeout_seconds, 1);
    if (!run) return keep_for_inspection(w, "povray", run.error());
    if (!run->failure.empty()) return runner_failure(w, "povray", run->failure, run->log_path, run->log, kLogTailLines);
    return PovrayRun{std::move(run->frames.front()), run->seconds, std::move(run->log)};
}

std::vector<Expected<PovrayExportRun>> run_povray_batch(const std::vector<PovrayBatchItem>& items,
                                                        const PovrayRunOptions& options, int jobs,
                                                        const std::function<void(const std::string&)>& on_process_done) {
    std::vector<Expected<PovrayExportRun>> out;
    auto program = find_povray();
    if (!program) {
        for (size_t i = 0; i < items.size(); ++i) out.push_back(program.error());
        return out;
    }
    // One work folder per distinct work_dir (the batch's temporary one for items without).
    std::vector<std::unique_ptr<WorkDir>> dirs;
    std::vector<std::string> dir_names;
    std::vector<size_t> dir_of(items.size());
    std::vector<std::optional<Error>> dir_error;
    for (size_t i = 0; i < items.size(); ++i) {
        const std::string want = items[i].work_dir.empty() ? options.work_dir : items[i].work_dir;
        size_t d = 0;
        while (d < dir_names.size() && dir_names[d] != want) ++d;
        if (d == dir_names.size()) {
            dir_names.push_back(want);
            dirs.push_back(std::make_unique<WorkDir>());
            PovrayRunOptions o = options;
            o.work_dir = want;
            auto ok = setup_work_dir(*dirs.back(), o);
            dir_error.push_back(ok ? std::nullopt : std::optional<Error>(ok.error()));
        }
        dir_of[i] = d;
    }
    // The processes: each a list of (item, pass), its frames in that order.
    struct Frame {
        size_t item, pass;
    };
    struct Process {
        std::string name;
        size_t dir;
        std::vector<Frame> frames;
        std::optional<Expected<ProcessRun>> run;
    };
    std::vector<Process> processes;
    for (size_t i = 0; i < items.size(); ++i) {
        if (dir_error[dir_of[i]] || items[i].exported.passes.empty()) continue;
        const std::string name = items[i].process.empty() ? items[i].name : items[i].process;
        size_t p = 0;
        while (p < processes.size() && !(processes[p].name == name && processes[p].dir == dir_of[i])) ++p;
        if (p == processes.size()) processes.push_back({name, dir_of[i], {}, std::nullopt});
        for (size_t k = 0; k < items[i].exported.passes.size(); ++k) processes[p].frames.push_back({i, k});
    }
    if (jobs <= 0) jobs = int(std::clamp(4 * std::thread::hardware_concurrency(), 2u, 8u));
    std::atomic<size_t> next{0};
    std::vector<std::thread> workers;
    for (int t = 0; t < std::min<int>(jobs, int(processes.size())); ++t)
        workers.emplace_back([&] {
            for (size_t j; (j = next++) < processes.size();) {
                Process& p = processes[j];
                std::vector<const std::string*> sdl;
                std::vector<std::string> names;
                for (const Frame& f : p.frames) {
                    const PovrayPass& pass = items[f.item].exported.passes[f.pass];
                    sdl.push_back(&pass.sdl);
                    names.push_back(items[f.item].name + "." + pass.name);
                }
                // Every item of one process has the same size: they are passes of one scene.
                const PovrayExport& first = items[p.frames.front().item].exported;
                p.run = run_in(*program, dirs[p.dir]->path, animation_sdl(sdl, names), p.name, first.width, first.height,
                               options.timeout_seconds, int(p.frames.size()));
                if (on_process_done) on_process_done(p.name);
            }
        });
    for (auto& t : workers) t.join();

    std::vector<std::optional<Error>> failed(items.size());
    std::vector<PovrayExportRun> runs(items.size());
    // A folder that one process's failure keeps is kept for all: decided before any message says
    // whether its folder stays. A time limit alone leaves a temporary folder to be removed.
    for (Process& p : processes)
        if (!*p.run || (!(*p.run)->failure.empty() && !stopped_by_limit((*p.run)->failure))) dirs[p.dir]->remove = false;
    for (Process& p : processes) {
        if (!*p.run || !(*p.run)->failure.empty()) {
            const Error e = !*p.run ? keep_for_inspection(*dirs[p.dir], "povray", p.run->error())
                                    : runner_failure(*dirs[p.dir], "povray", (*p.run)->failure, (*p.run)->log_path,
                                                     (*p.run)->log, kLogTailLines);
            for (const Frame& f : p.frames) failed[f.item] = e;
            continue;
        }
        ProcessRun& run = p.run->value();
        const double frame_seconds = run.seconds / double(p.frames.size());
        for (size_t k = 0; k < p.frames.size(); ++k) {
            const size_t i = p.frames[k].item;
            PovrayExportRun& r = runs[i];
            const PovrayExport& ex = items[i].exported;
            Image& frame = run.frames[k];
            if (r.image.size() == 0) r.image = Image(ex.width, ex.height, 3);
            const int channel = ex.passes[p.frames[k].pass].channel;
            const float inverse_exposure = float(1.0 / ex.exposure);
            for (int y = 0; y < ex.height; ++y)
                for (int x = 0; x < ex.width; ++x)
                    for (int c = 0; c < 3; ++c) {
                        if (channel >= 0 && channel != c) continue;
                        const float v = frame.at(x, y, c);
                        // 16-bit PNG tops out at 1: a saturated value says the exposure was too high.
                        if (v >= 1.0f) ++r.saturated_samples;
                        r.image.at(x, y, c) += v * inverse_exposure;
                    }
            r.process_seconds += frame_seconds;
            r.wall_seconds = run.seconds;
            r.passes.push_back({std::move(frame), frame_seconds, k == 0 ? run.log : std::string()});
        }
    }
    for (size_t i = 0; i < items.size(); ++i) {
        if (dir_error[dir_of[i]]) {
            out.push_back(*dir_error[dir_of[i]]);
        } else if (failed[i]) {
            out.push_back(*failed[i]);
        } else {
            if (runs[i].image.size() == 0) runs[i].image = Image(items[i].exported.width, items[i].exported.height, 3);
            out.push_back(std::move(runs[i]));
        }
    }
    return out;
}

Expected<PovrayExportRun> run_povray_export(const PovrayExport& exported, const std::string& name_prefix,
                                            const PovrayRunOptions& options) {
    auto r = run_povray_batch({{exported, name_prefix, ""}}, options);
    return std::move(r.front());
}

}  // namespace phongref
