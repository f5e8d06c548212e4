#include "crossval/povray_runner.h"

#include <algorithm>
#include <atomic>
#include <chrono>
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

// POV-Ray reads $HOME/.povray/3.7/povray.conf and warns when it is missing; an empty one is
// enough, and a private HOME keeps the user's own settings out of the comparison.
Expected<bool> prepare_home(const fs::path& home) {
    std::error_code ec;
    fs::create_directories(home / ".povray" / "3.7", ec);
    if (ec || !write_all(home / ".povray" / "3.7" / "povray.conf", ""))
        return Error{"povray: cannot prepare " + home.string()};
    return true;
}

// A fresh folder under the system temp dir (POV-Ray's Debian I/O restrictions allow /tmp), or
// the requested one; either way with a private HOME inside.
Expected<bool> setup_work_dir(WorkDir& w, const PovrayRunOptions& options) {
    if (auto ok = open_work_dir(w, options.work_dir, options.keep_files, "povray"); !ok) return ok.error();
    return prepare_home(fs::path(w.path) / "home");
}

}  // namespace

Expected<std::string> find_povray() {
    std::string found = find_on_path("povray");
    if (!found.empty()) return found;
    return Error{"povray: not found on PATH; install POV-Ray 3.7 as the README's set-up says "
                 "(apt-get install -y --no-install-recommends povray povray-includes)"};
}

namespace {

Expected<PovrayRun> run_in(const std::string& program, const std::string& dir, const std::string& sdl,
                           const std::string& name, int width, int height, double timeout) {
    const fs::path d(dir);
    const std::string pov = name + ".pov", png = name + ".png", log = (d / (name + ".log")).string();
    if (!write_all(d / pov, sdl)) return Error{"povray: cannot write " + (d / pov).string()};
    std::error_code ec;
    fs::remove(d / png, ec);
    const auto start = std::chrono::steady_clock::now();
    // Relative names: POV-Ray resolves them against its cwd, which its I/O restrictions allow.
    std::vector<std::string> argv{program};
    for (std::string& a : povray_arguments(pov, png, width, height)) argv.push_back(std::move(a));
    // 2 ms polls: POV-Ray's start-up is ~0.7 s, so this costs well under 1% of a run.
    const ProcessOptions po{.label = "povray",
                            .working_dir = dir,
                            .home = (d / "home").string(),
                            .log_path = log,
                            .timeout_seconds = timeout,
                            .poll_milliseconds = 2,
                            .signal_as_status = true};
    // POV-Ray 3.7.0.10 now and then fails while starting when many run side by side on a loaded
    // machine: SIGSEGV (seen once in ~2,000 runs), or exit status 1 with "Timed out waiting for
    // worker thread startup" (its own start-up limit). The same file then renders: such a
    // failure is run again, twice at most.
    auto failed_to_start = [&](const Expected<int>& st) {
        if (!st) return false;
        return *st > 128 || (*st == 1 && read_all(log).find("Timed out waiting for worker thread startup") != std::string::npos);
    };
    auto status = run_process(argv, po);
    for (int retry = 0; retry < kCrashRetries && failed_to_start(status); ++retry) status = run_process(argv, po);
    PovrayRun run;
    run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    run.log = read_all(log);
    const std::string where = " (" + (d / pov).string() + "); POV-Ray's output ends:\n" + tail_lines(run.log, kLogTailLines);
    if (!status) return Error{status.error().message + where};
    if (*status > 128) return Error{"povray: killed by signal " + std::to_string(*status - 128) + where};
    if (*status != 0) return Error{"povray: exited with status " + std::to_string(*status) + where};
    if (!fs::exists(d / png)) return Error{"povray: wrote no image" + where};
    auto image = read_rgb_output((d / png).string(), width, height, /*linear_png=*/true, "povray");
    if (!image) return image.error();
    run.image = std::move(*image);
    return run;
}

}  // namespace

Expected<PovrayRun> run_povray(const std::string& sdl, const std::string& name, int width, int height,
                               const PovrayRunOptions& options) {
    auto program = find_povray();
    if (!program) return program.error();
    WorkDir w;
    if (auto ok = setup_work_dir(w, options); !ok) return w.path.empty() ? ok.error() : keep_for_inspection(w, "povray", ok.error());
    auto run = run_in(*program, w.path, sdl, name, width, height, options.timeout_seconds);
    if (!run) return keep_for_inspection(w, "povray", run.error());
    return run;
}

std::vector<Expected<PovrayExportRun>> run_povray_batch(const std::vector<PovrayBatchItem>& items,
                                                        const PovrayRunOptions& options, int jobs) {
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
    struct Job {
        size_t item, pass;
    };
    std::vector<Job> list;
    for (size_t i = 0; i < items.size(); ++i)
        if (!dir_error[dir_of[i]])
            for (size_t p = 0; p < items[i].exported.passes.size(); ++p) list.push_back({i, p});
    struct Done {
        std::optional<Expected<PovrayRun>> run;
        std::chrono::steady_clock::time_point start, end;
    };
    std::vector<Done> results(list.size());
    if (jobs <= 0) jobs = int(std::clamp(4 * std::thread::hardware_concurrency(), 2u, 8u));
    std::atomic<size_t> next{0};
    std::vector<std::thread> workers;
    for (int t = 0; t < std::min<int>(jobs, int(list.size())); ++t)
        workers.emplace_back([&] {
            for (size_t j; (j = next++) < list.size();) {
                const PovrayBatchItem& item = items[list[j].item];
                const PovrayPass& pass = item.exported.passes[list[j].pass];
                results[j].start = std::chrono::steady_clock::now();
                results[j].run = run_in(*program, dirs[dir_of[list[j].item]]->path, pass.sdl, item.name + "." + pass.name,
                                        item.exported.width, item.exported.height, options.timeout_seconds);
                results[j].end = std::chrono::steady_clock::now();
            }
        });
    for (auto& t : workers) t.join();
    std::vector<std::optional<Error>> failed(items.size());
    std::vector<PovrayExportRun> runs(items.size());
    std::vector<std::chrono::steady_clock::time_point> first(items.size(), std::chrono::steady_clock::time_point::max()),
        last(items.size(), std::chrono::steady_clock::time_point::min());
    for (size_t j = 0; j < list.size(); ++j) {
        const size_t i = list[j].item;
        if (failed[i]) continue;
        if (!*results[j].run) {
            failed[i] = keep_for_inspection(*dirs[dir_of[i]], "povray", results[j].run->error());
            continue;
        }
        PovrayExportRun& r = runs[i];
        const PovrayExport& ex = items[i].exported;
        PovrayRun& run = results[j].run->value();
        if (r.image.size() == 0) r.image = Image(ex.width, ex.height, 3);
        const int channel = ex.passes[list[j].pass].channel;
        const float inverse_exposure = float(1.0 / ex.exposure);
        for (int y = 0; y < ex.height; ++y)
            for (int x = 0; x < ex.width; ++x)
                for (int c = 0; c < 3; ++c) {
                    if (channel >= 0 && channel != c) continue;
                    const float v = run.image.at(x, y, c);
                    // 16-bit PNG tops out at 1: a saturated value says the exposure was too high.
                    if (v >= 1.0f) ++r.saturated_samples;
                    r.image.at(x, y, c) += v * inverse_exposure;
                }
        r.process_seconds += run.seconds;
        first[i] = std::min(first[i], results[j].start);
        last[i] = std::max(last[i], results[j].end);
        r.passes.push_back(std::move(run));
    }
    for (size_t i = 0; i < items.size(); ++i) {
        if (dir_error[dir_of[i]]) {
            out.push_back(*dir_error[dir_of[i]]);
        } else if (failed[i]) {
            out.push_back(*failed[i]);
        } else {
            if (runs[i].image.size() == 0) runs[i].image = Image(items[i].exported.width, items[i].exported.height, 3);
            if (!runs[i].passes.empty()) runs[i].wall_seconds = std::chrono::duration<double>(last[i] - first[i]).count();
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
