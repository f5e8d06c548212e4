#include "crossval/blender_runner.h"

#include <cctype>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include "blender/blender_export.h"
#include "crossval/subprocess.h"

namespace phongref {

namespace fs = std::filesystem;

namespace {

constexpr int kLogTailLines = 40;  // a Python traceback with its context fits

bool safe_name(const std::string& s) {
    if (s.empty() || s[0] == '.') return false;
    for (char c : s)
        if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) return false;
    return true;
}

std::string job_output(const BlenderJob& j) {
    if (!j.output.empty()) return j.output;
    std::string s = j.script + "." + j.pass;
    if (j.light >= 0) s += ".l" + std::to_string(j.light);
    return s + ".exr";
}

}  // namespace

Expected<std::string> find_blender() {
    std::string found = find_on_path("blender");
    if (!found.empty()) return found;
    return Error{"blender: not found on PATH; install Blender 3.4 with `bash scripts/bootstrap.sh test` "
                 "(apt-get install -y --no-install-recommends blender)"};
}

std::string blender_driver_script(const BlenderBatch& batch, const std::string& work_dir) {
    std::string s =
        "# phongref batch driver: renders every job below in this one Blender process.\n"
        "import runpy, sys, time, traceback\n"
        "JOBS = [\n";
    for (const BlenderJob& j : batch.jobs) {
        s += "    (" + python_string((fs::path(work_dir) / (j.script + ".py")).string()) + ", " +
             python_string((fs::path(work_dir) / job_output(j)).string()) + ", " + std::to_string(j.samples) + ", " +
             python_string(j.pass) + ", " + std::to_string(j.light) + "),\n";
    }
    s += "]\n"
         "failed = 0\n"
         "scripts = {}\n"
         "for i, (script, output, samples, pass_name, light) in enumerate(JOBS):\n"
         "    try:\n"
         "        if script not in scripts:\n"
         "            scripts[script] = runpy.run_path(script, run_name='phongref_job')\n"
         "        seconds = scripts[script]['run'](output, samples, pass_name, light)\n"
         "        print('PHONGREF_JOB %d OK %.6f' % (i, seconds), flush=True)\n"
         "    except Exception:\n"
         "        failed += 1\n"
         "        print('PHONGREF_JOB %d FAILED' % i, flush=True)\n"
         "        traceback.print_exc()\n"
         "        sys.stdout.flush()\n"
         "if failed:\n"
         "    sys.exit(1)\n";
    return s;
}

Expected<BlenderBatchRun> run_blender_batch(const BlenderBatch& batch, const BlenderRunOptions& options) {
    auto program = find_blender();
    if (!program) return program.error();
    std::map<std::string, const BlenderScript*> by_name;
    for (const BlenderScript& sc : batch.scripts) {
        if (!safe_name(sc.name)) return Error{"blender: script name '" + sc.name + "' is not a safe file name"};
        by_name[sc.name] = &sc;
    }
    for (const BlenderJob& j : batch.jobs) {
        if (!by_name.count(j.script)) return Error{"blender: job names unknown script '" + j.script + "'"};
        if (!j.output.empty() && !safe_name(j.output)) return Error{"blender: output '" + j.output + "' is not a safe file name"};
    }
    WorkDir w;
    if (auto ok = open_work_dir(w, options.work_dir, options.keep_files, "blender"); !ok) return ok.error();
    // Every error below cites files in the work folder: keep it (a temp one would be removed) and say so.
    auto kept = [&w](std::string m) {
        w.remove = false;
        if (!m.empty() && m.back() != '\n') m += "\n";
        return Error{m + "blender: the work folder " + w.path + " was kept for inspection"};
    };
    const fs::path d(w.path);
    for (const BlenderScript& sc : batch.scripts)
        if (!write_all(d / (sc.name + ".py"), sc.text)) return kept("blender: cannot write " + (d / (sc.name + ".py")).string());
    for (const BlenderJob& j : batch.jobs) {
        std::error_code ec;
        fs::remove(d / job_output(j), ec);  // a stale image must not pass for a new one
    }
    const std::string driver = (d / "phongref_driver.py").string();
    if (!write_all(driver, blender_driver_script(batch, w.path))) return kept("blender: cannot write " + driver);
    std::vector<std::string> argv{*program, "-b", "--factory-startup", "-noaudio"};
    if (options.threads > 0) argv.insert(argv.end(), {"-t", std::to_string(options.threads)});
    argv.insert(argv.end(), {"--python-exit-code", "1", "--python", driver});
    const std::string log_path = (d / "blender.log").string();
    const auto start = std::chrono::steady_clock::now();
    // HOME is the work dir: Blender then reads and writes no user configuration. 5 ms polls
    // against a ~2 s start-up: well under 1% of a run.
    auto status = run_process(argv, {.label = "blender",
                                     .working_dir = w.path,
                                     .home = w.path,
                                     .log_path = log_path,
                                     .timeout_seconds = options.timeout_seconds,
                                     .poll_milliseconds = 5});
    BlenderBatchRun run;
    run.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    run.log = read_all(log_path);
    run.work_dir = w.path;
    const std::string where = " (" + driver + "); Blender's output ends:\n" + tail_lines(run.log, kLogTailLines);
    if (!status) return kept(status.error().message + where);
    // Per-job times and failures from the driver's PHONGREF_JOB lines.
    std::vector<double> seconds(batch.jobs.size(), -1);
    std::istringstream lines(run.log);
    for (std::string line; std::getline(lines, line);) {
        int i = -1;
        double s = 0;
        if (std::sscanf(line.c_str(), "PHONGREF_JOB %d OK %lf", &i, &s) == 2 && i >= 0 && size_t(i) < seconds.size())
            seconds[size_t(i)] = s;
    }
    if (*status != 0) return kept("blender: exited with status " + std::to_string(*status) + where);
    for (size_t i = 0; i < batch.jobs.size(); ++i) {
        const BlenderJob& j = batch.jobs[i];
        const fs::path out = d / job_output(j);
        if (seconds[i] < 0 || !fs::exists(out))
            return kept("blender: job " + std::to_string(i) + " (" + j.script + " --pass " + j.pass + ") wrote no image" + where);
        auto image = read_image(out.string());
        if (!image) return kept("blender: cannot read " + out.string() + ": " + image.error().message);
        if (image->channels() < 3) return kept("blender: " + out.string() + " has fewer than 3 channels");
        BlenderJobResult r;
        r.seconds = seconds[i];
        r.path = out.string();
        if (image->channels() == 3) {
            r.image = std::move(*image);
        } else {  // drop an alpha channel
            r.image = Image(image->width(), image->height(), 3);
            for (int y = 0; y < image->height(); ++y)
                for (int x = 0; x < image->width(); ++x)
                    for (int c = 0; c < 3; ++c) r.image.at(x, y, c) = image->at(x, y, c);
        }
        run.jobs.push_back(std::move(r));
    }
    return run;
}

}  // namespace phongref
