#include "crossval/blender_runner.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "blender/blender_export.h"

extern char** environ;

namespace phongref {

namespace fs = std::filesystem;

namespace {

constexpr int kLogTailLines = 40;  // a Python traceback with its context fits

std::string tail_lines(const std::string& text, int n) {
    size_t pos = text.size();
    for (int i = 0; i <= n && pos != std::string::npos && pos > 0; ++i) pos = text.rfind('\n', pos - 1);
    return pos == std::string::npos ? text : text.substr(pos + 1);
}

std::string read_all(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

bool write_all(const fs::path& p, const std::string& text) {
    std::ofstream f(p, std::ios::binary);
    f << text;
    return bool(f);
}

bool safe_name(const std::string& s) {
    if (s.empty() || s[0] == '.') return false;
    for (char c : s)
        if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) return false;
    return true;
}

struct WorkDir {
    std::string path;
    bool remove = false;
    ~WorkDir() {
        if (remove) {
            std::error_code ec;
            fs::remove_all(path, ec);
        }
    }
};

// fork/exec with HOME set to the work dir (Blender then reads and writes no user configuration),
// stdout and stderr to log_path, its own process group (a timeout kills Blender's children too).
Expected<int> run_process(const std::string& program, const std::vector<std::string>& args, const std::string& cwd,
                          const std::string& log_path, double timeout_seconds) {
    // Everything the child needs is built before fork: after fork only async-signal-safe calls.
    std::vector<std::string> argv_s{program};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::vector<std::string> env_s{"HOME=" + cwd};
    for (char** e = environ; *e; ++e)
        if (std::strncmp(*e, "HOME=", 5) != 0) env_s.emplace_back(*e);
    std::vector<char*> envp;
    for (auto& e : env_s) envp.push_back(e.data());
    envp.push_back(nullptr);
    const int log_fd = open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (log_fd < 0) return Error{"blender: cannot write " + log_path};
    const pid_t pid = fork();
    if (pid < 0) {
        close(log_fd);
        return Error{"blender: fork failed: " + std::string(std::strerror(errno))};
    }
    if (pid == 0) {
        setpgid(0, 0);
        const int null_fd = open("/dev/null", O_RDONLY);
        if (null_fd >= 0) dup2(null_fd, 0);
        dup2(log_fd, 1);
        dup2(log_fd, 2);
        if (chdir(cwd.c_str()) != 0) _exit(126);
        execve(argv[0], argv.data(), envp.data());
        _exit(127);
    }
    close(log_fd);
    setpgid(pid, pid);  // also from the parent, so the group exists before any kill below
    const auto start = std::chrono::steady_clock::now();
    int status = 0;
    for (;;) {
        const pid_t r = waitpid(pid, &status, WNOHANG);
        if (r == pid) break;
        if (r < 0 && errno != EINTR) return Error{"blender: waitpid failed: " + std::string(std::strerror(errno))};
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        if (elapsed > timeout_seconds) {
            kill(-pid, SIGKILL);
            waitpid(pid, &status, 0);
            return Error{"blender: timed out after " + std::to_string(int(timeout_seconds)) + " s (killed)"};
        }
        // 5 ms polls against a ~2 s start-up: well under 1% of a run.
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (WIFSIGNALED(status)) return Error{"blender: killed by signal " + std::to_string(WTERMSIG(status))};
    return WEXITSTATUS(status);
}

std::string job_output(const BlenderJob& j) {
    if (!j.output.empty()) return j.output;
    std::string s = j.script + "." + j.pass;
    if (j.light >= 0) s += ".l" + std::to_string(j.light);
    return s + ".exr";
}

}  // namespace

Expected<std::string> find_blender() {
    const char* path = std::getenv("PATH");
    std::string p = path ? path : "/usr/local/bin:/usr/bin:/bin";
    std::stringstream s(p);
    std::string dir;
    while (std::getline(s, dir, ':')) {
        if (dir.empty()) dir.assign(1, '.');
        const fs::path candidate = fs::path(dir) / "blender";
        if (access(candidate.c_str(), X_OK) == 0 && fs::is_regular_file(candidate)) return fs::absolute(candidate).string();
    }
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
    if (options.work_dir.empty()) {
        std::string pattern = (fs::temp_directory_path() / "phongref-blender-XXXXXX").string();
        if (!mkdtemp(pattern.data())) return Error{"blender: cannot create a temporary folder: " + std::string(std::strerror(errno))};
        w.path = pattern;
        w.remove = !options.keep_files;
    } else {
        std::error_code ec;
        fs::create_directories(options.work_dir, ec);
        w.path = fs::absolute(options.work_dir).string();
    }
    const fs::path d(w.path);
    for (const BlenderScript& sc : batch.scripts)
        if (!write_all(d / (sc.name + ".py"), sc.text)) return Error{"blender: cannot write " + (d / (sc.name + ".py")).string()};
    for (const BlenderJob& j : batch.jobs) {
        std::error_code ec;
        fs::remove(d / job_output(j), ec);  // a stale image must not pass for a new one
    }
    const std::string driver = (d / "phongref_driver.py").string();
    if (!write_all(driver, blender_driver_script(batch, w.path))) return Error{"blender: cannot write " + driver};
    std::vector<std::string> args{"-b", "--factory-startup", "-noaudio"};
    if (options.threads > 0) args.insert(args.end(), {"-t", std::to_string(options.threads)});
    args.insert(args.end(), {"--python-exit-code", "1", "--python", driver});
    const std::string log_path = (d / "blender.log").string();
    const auto start = std::chrono::steady_clock::now();
    auto status = run_process(*program, args, w.path, log_path, options.timeout_seconds);
    BlenderBatchRun run;
    run.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    run.log = read_all(log_path);
    run.work_dir = w.path;
    const std::string where = " (" + driver + "); Blender's output ends:\n" + tail_lines(run.log, kLogTailLines);
    if (!status) return Error{status.error().message + where};
    // Per-job times and failures from the driver's PHONGREF_JOB lines.
    std::vector<double> seconds(batch.jobs.size(), -1);
    std::istringstream lines(run.log);
    for (std::string line; std::getline(lines, line);) {
        int i = -1;
        double s = 0;
        if (std::sscanf(line.c_str(), "PHONGREF_JOB %d OK %lf", &i, &s) == 2 && i >= 0 && size_t(i) < seconds.size())
            seconds[size_t(i)] = s;
    }
    if (*status != 0) return Error{"blender: exited with status " + std::to_string(*status) + where};
    for (size_t i = 0; i < batch.jobs.size(); ++i) {
        const BlenderJob& j = batch.jobs[i];
        const fs::path out = d / job_output(j);
        if (seconds[i] < 0 || !fs::exists(out))
            return Error{"blender: job " + std::to_string(i) + " (" + j.script + " --pass " + j.pass + ") wrote no image" + where};
        auto image = read_image(out.string());
        if (!image) return Error{"blender: cannot read " + out.string() + ": " + image.error().message};
        if (image->channels() < 3) return Error{"blender: " + out.string() + " has fewer than 3 channels"};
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
