#include "crossval/povray_runner.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

extern char** environ;

namespace phongref {

namespace fs = std::filesystem;

namespace {

constexpr int kLogTailLines = 30;  // enough for a POV-Ray parse error with its context lines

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

// A fresh folder under the system temp dir (POV-Ray's Debian I/O restrictions allow /tmp).
Expected<std::string> make_temp_dir() {
    std::string pattern = (fs::temp_directory_path() / "phongref-povray-XXXXXX").string();
    if (!mkdtemp(pattern.data())) return Error{"povray: cannot create a temporary folder: " + std::string(std::strerror(errno))};
    return pattern;
}

// POV-Ray reads $HOME/.povray/3.7/povray.conf and warns when it is missing; an empty one is
// enough, and a private HOME keeps the user's own settings out of the comparison.
Expected<bool> prepare_home(const fs::path& home) {
    std::error_code ec;
    fs::create_directories(home / ".povray" / "3.7", ec);
    if (ec || !write_all(home / ".povray" / "3.7" / "povray.conf", ""))
        return Error{"povray: cannot prepare " + home.string()};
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

Expected<bool> setup_work_dir(WorkDir& w, const PovrayRunOptions& options) {
    if (options.work_dir.empty()) {
        auto t = make_temp_dir();
        if (!t) return t.error();
        w.path = *t;
        w.remove = !options.keep_files;
    } else {
        std::error_code ec;
        fs::create_directories(options.work_dir, ec);
        w.path = fs::absolute(options.work_dir).string();
    }
    return prepare_home(fs::path(w.path) / "home");
}

// fork/exec with a private HOME, cwd = work dir, stdout and stderr to log_path, its own process
// group (so a timeout kills POV-Ray and anything it started). Returns the exit status or an error.
Expected<int> run_process(const std::string& program, const std::vector<std::string>& args, const std::string& cwd,
                          const std::string& home, const std::string& log_path, double timeout_seconds) {
    // Everything the child needs is built before fork: after fork only async-signal-safe calls.
    std::vector<std::string> argv_s{program};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::vector<std::string> env_s{"HOME=" + home};
    for (char** e = environ; *e; ++e)
        if (std::strncmp(*e, "HOME=", 5) != 0) env_s.emplace_back(*e);
    std::vector<char*> envp;
    for (auto& e : env_s) envp.push_back(e.data());
    envp.push_back(nullptr);
    const int log_fd = open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (log_fd < 0) return Error{"povray: cannot write " + log_path};
    const pid_t pid = fork();
    if (pid < 0) {
        close(log_fd);
        return Error{"povray: fork failed: " + std::string(std::strerror(errno))};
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
        if (r < 0 && errno != EINTR) return Error{"povray: waitpid failed: " + std::string(std::strerror(errno))};
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        if (elapsed > timeout_seconds) {
            kill(-pid, SIGKILL);
            waitpid(pid, &status, 0);
            return Error{"povray: timed out after " + std::to_string(int(timeout_seconds)) + " s (killed)"};
        }
        // 2 ms polls: POV-Ray's start-up is ~0.7 s, so this costs well under 1% of a run.
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (WIFSIGNALED(status)) return Error{"povray: killed by signal " + std::to_string(WTERMSIG(status))};
    return WEXITSTATUS(status);
}

}  // namespace

Expected<std::string> find_povray() {
    const char* path = std::getenv("PATH");
    std::string p = path ? path : "/usr/local/bin:/usr/bin:/bin";
    std::stringstream s(p);
    std::string dir;
    while (std::getline(s, dir, ':')) {
        if (dir.empty()) dir.assign(1, '.');
        const fs::path candidate = fs::path(dir) / "povray";
        if (access(candidate.c_str(), X_OK) == 0 && fs::is_regular_file(candidate)) return fs::absolute(candidate).string();
    }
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
    auto status = run_process(program, povray_arguments(pov, png, width, height), dir, (d / "home").string(), log, timeout);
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
    if (auto ok = setup_work_dir(w, options); !ok) return ok.error();
    return run_in(*program, w.path, sdl, name, width, height, options.timeout_seconds);
}

Expected<std::vector<PovrayExportRun>> run_povray_exports(const std::vector<PovrayExport>& exports,
                                                          const std::vector<std::string>& name_prefixes,
                                                          const PovrayRunOptions& options, int jobs) {
    auto program = find_povray();
    if (!program) return program.error();
    WorkDir w;
    if (auto ok = setup_work_dir(w, options); !ok) return ok.error();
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
        if (!*results[j]) return results[j]->error();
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
