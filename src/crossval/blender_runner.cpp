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

// The folder of a script (and of its jobs' images).
fs::path script_dir(const BlenderScript& sc, const std::string& work_dir) {
    return sc.dir.empty() ? fs::path(work_dir) : fs::absolute(sc.dir);
}
const BlenderScript* find_script(const BlenderBatch& batch, const std::string& name) {
    for (const BlenderScript& sc : batch.scripts)
        if (sc.name == name) return &sc;
    return nullptr;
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
        const BlenderScript* sc = find_script(batch, j.script);
        const fs::path dir = sc ? script_dir(*sc, work_dir) : fs::path(work_dir);
        s += "    (" + python_string((dir / (j.script + ".py")).string()) + ", " + python_string((dir / job_output(j)).string()) +
             ", " + std::to_string(j.samples) + ", " + python_string(j.pass) + ", " + std::to_string(j.light) + "),\n";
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
    auto kept = [&w](const std::string& m) { return keep_for_inspection(w, "blender", Error{m}); };
    for (const BlenderScript& sc : batch.scripts) {
        const fs::path dir = script_dir(sc, w.path);
        std::error_code ec;
        fs::create_directories(dir, ec);
        if (ec || !write_all(dir / (sc.name + ".py"), sc.text)) return kept("blender: cannot write " + (dir / (sc.name + ".py")).string());
    }
    for (const BlenderJob& j : batch.jobs) {
        std::error_code ec;
        fs::remove(script_dir(*find_script(batch, j.script), w.path) / job_output(j), ec);  // a stale image must not pass for a new one
    }
    const fs::path d(w.path);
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
    std::vector<std::string> cause(batch.jobs.size());  // a failed job's last traceback line
    std::istringstream lines(run.log);
    int reported = 0, failing = -1;
    for (std::string line; std::getline(lines, line);) {
        int i = -1;
        double s = 0;
        char word[16] = {};
        if (std::sscanf(line.c_str(), "PHONGREF_JOB %d %15s %lf", &i, word, &s) >= 2 && i >= 0 && size_t(i) < seconds.size()) {
            ++reported;
            failing = -1;
            if (std::string(word) == "OK") seconds[size_t(i)] = s;
            else failing = i;
        } else if (failing >= 0 && !line.empty() && line[0] != ' ') {
            cause[size_t(failing)] = line;  // the traceback's last unindented line is the exception
        }
    }
    if (*status != 0 && reported < int(batch.jobs.size()))
        return kept("blender: exited with status " + std::to_string(*status) + " after " + std::to_string(reported) + " of " +
                    std::to_string(batch.jobs.size()) + " jobs" + where);
    bool any_failed = false;
    for (size_t i = 0; i < batch.jobs.size(); ++i) {
        const BlenderJob& j = batch.jobs[i];
        const fs::path out = script_dir(*find_script(batch, j.script), w.path) / job_output(j);
        BlenderJobResult r;
        r.path = out.string();
        r.seconds = std::max(seconds[i], 0.0);
        if (seconds[i] < 0) {
            r.error = "blender: job " + std::to_string(i) + " (" + j.script + " --pass " + j.pass +
                      (j.light >= 0 ? " --light " + std::to_string(j.light) : "") + ") failed" +
                      (cause[i].empty() ? std::string() : ": " + cause[i]) + "; its traceback is in " + log_path;
        } else {
            auto image = read_rgb_output(out.string(), 0, 0, /*linear_png=*/false, "blender");
            if (image) r.image = std::move(*image);
            else r.error = image.error().message;
        }
        any_failed = any_failed || !r.error.empty();
        run.jobs.push_back(std::move(r));
    }
    if (any_failed) w.remove = false;  // the failing jobs' files and the log stay for inspection
    return run;
}

}  // namespace phongref
