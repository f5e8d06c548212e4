#include "crossval/povray_runner.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <optional>
#include <thread>

#include "crossval/subprocess.h"

namespace phongref {

namespace fs = std::filesystem;

namespace {

constexpr int kLogTailLines = 30;  // enough for a POV-Ray parse error with its context lines

// POV-Ray reads $HOME/.povray/3.7/povray.conf and warns when it is missing; an empty one is
// enough, and a private HOME keeps the user's own settings out of the comparison.
Expected<bool> prepare_home(const fs::path& home) {
    std::error_code ec;
    fs::create_directories(home / ".povray" / "3.7", ec);
    if (ec || !write_all(home / ".povray" / "3.7" / "povray.conf", ""))
        return Error{"povray: cannot prepare " + home.string()};
    return true;
}

// An error message cites files in the work folder: keep it (a temp one would be removed) and say so.
Error keep_for_error(WorkDir& w, const Error& e) {
    w.remove = false;
    std::string m = e.message;
    if (!m.empty() && m.back() != '\n') m += "\n";
    return Error{m + "povray: the work folder " + w.path + " was kept for inspection"};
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
    auto status = run_process(argv, {.label = "povray",
                                     .working_dir = dir,
                                     .home = (d / "home").string(),
                                     .log_path = log,
                                     .timeout_seconds = timeout,
                                     .poll_milliseconds = 2});
    PovrayRun run;
    run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    run.log = read_all(log);
    const std::string where = " (" + (d / pov).string() + "); POV-Ray's output ends:\n" + tail_lines(run.log, kLogTailLines);
    if (!status) return Error{status.error().message + where};
    if (*status != 0) return Error{"povray: exited with status " + std::to_string(*status) + where};
    if (!fs::exists(d / png)) return Error{"povray: wrote no image" + where};
    auto image = read_image((d / png).string(), /*linear_png=*/true);
    if (!image) return Error{"povray: cannot read its image: " + image.error().message};
    if (image->width() != width || image->height() != height || image->channels() < 3)
        return Error{"povray: image is " + std::to_string(image->width()) + "x" + std::to_string(image->height()) +
                     "x" + std::to_string(image->channels()) + ", expected " + std::to_string(width) + "x" +
                     std::to_string(height) + "x3"};
    if (image->channels() == 3) {
        run.image = std::move(*image);
    } else {  // drop an alpha channel
        run.image = Image(width, height, 3);
        for (int y = 0; y < height; ++y)
            for (int x = 0; x < width; ++x)
                for (int c = 0; c < 3; ++c) run.image.at(x, y, c) = image->at(x, y, c);
    }
    return run;
}

}  // namespace

Expected<PovrayRun> run_povray(const std::string& sdl, const std::string& name, int width, int height,
                               const PovrayRunOptions& options) {
    auto program = find_povray();
    if (!program) return program.error();
    WorkDir w;
    if (auto ok = setup_work_dir(w, options); !ok) return w.path.empty() ? ok.error() : keep_for_error(w, ok.error());
    auto run = run_in(*program, w.path, sdl, name, width, height, options.timeout_seconds);
    if (!run) return keep_for_error(w, run.error());
    return run;
}

Expected<std::vector<PovrayExportRun>> run_povray_exports(const std::vector<PovrayExport>& exports,
                                                          const std::vector<std::string>& name_prefixes,
                                                          const PovrayRunOptions& options, int jobs) {
    auto program = find_povray();
    if (!program) return program.error();
    WorkDir w;
    if (auto ok = setup_work_dir(w, options); !ok) return w.path.empty() ? ok.error() : keep_for_error(w, ok.error());
    struct Job {
        size_t e, p;
    };
    std::vector<Job> list;
    for (size_t e = 0; e < exports.size(); ++e)
        for (size_t p = 0; p < exports[e].passes.size(); ++p) list.push_back({e, p});
    std::vector<std::optional<Expected<PovrayRun>>> results(list.size());
    // POV-Ray start-up is ~0.7 s of mostly single-threaded parsing and set-up, so the passes run
    // side by side; 4 at a time unless told otherwise keeps a small machine responsive.
    if (jobs <= 0) jobs = int(std::clamp(std::thread::hardware_concurrency(), 2u, 4u));
    std::atomic<size_t> next{0};
    const auto start = std::chrono::steady_clock::now();
    std::vector<std::thread> workers;
    for (int t = 0; t < jobs; ++t)
        workers.emplace_back([&] {
            for (size_t j; (j = next++) < list.size();) {
                const PovrayExport& ex = exports[list[j].e];
                const PovrayPass& pass = ex.passes[list[j].p];
                const std::string prefix = list[j].e < name_prefixes.size() ? name_prefixes[list[j].e] : "export" + std::to_string(list[j].e);
                results[j] = run_in(*program, w.path, pass.sdl, prefix + "." + pass.name, ex.width, ex.height,
                                    options.timeout_seconds);
            }
        });
    for (auto& t : workers) t.join();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::vector<PovrayExportRun> out(exports.size());
    for (size_t j = 0; j < list.size(); ++j) {
        if (!*results[j]) return keep_for_error(w, results[j]->error());
        PovrayExportRun& r = out[list[j].e];
        const PovrayExport& ex = exports[list[j].e];
        PovrayRun& run = results[j]->value();
        if (r.image.size() == 0) r.image = Image(ex.width, ex.height, 3);
        const int channel = ex.passes[list[j].p].channel;
        const float inverse_exposure = float(1.0 / ex.exposure);
        for (int y = 0; y < ex.height; ++y)
            for (int x = 0; x < ex.width; ++x)
                for (int c = 0; c < 3; ++c) {
                    const float v = run.image.at(x, y, c);
                    // 16-bit PNG tops out at 1: a saturated value says the exposure was too high.
                    if (v >= 1.0f && (channel < 0 || channel == c)) ++r.saturated_samples;
                    if (channel < 0 || channel == c) r.image.at(x, y, c) += v * inverse_exposure;
                }
        r.passes.push_back(std::move(run));
    }
    for (size_t e = 0; e < exports.size(); ++e) {
        out[e].wall_seconds = wall;
        if (out[e].image.size() == 0) out[e].image = Image(exports[e].width, exports[e].height, 3);
    }
    return out;
}

Expected<PovrayExportRun> run_povray_export(const PovrayExport& exported, const std::string& name_prefix,
                                            const PovrayRunOptions& options) {
    auto r = run_povray_exports({exported}, {name_prefix}, options);
    if (!r) return r.error();
    return std::move(r->front());
}

}  // namespace phongref
