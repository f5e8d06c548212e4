#include "crossval/subprocess.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <chrono>
#include <cstdio>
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
volatile std::sig_atomic_t interrupt_flag = 0;  // 0, or the signal that asked for the interrupt

// "120", "0.5": a time limit as the user wrote it, not truncated to whole seconds.
std::string seconds_text(double s) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", s);
    return b;
}

// In the forked child, before execve: async-signal-safe calls only. A limit that cannot be set
// fails the start (stage 3), rather than running untrusted work unlimited.
bool apply_limits(const ProcessLimits& l, int keep_fd) {
    auto set = [](int resource, rlim_t soft, rlim_t hard) {
        struct rlimit r {soft, hard};
        return setrlimit(resource, &r) == 0;
    };
    if (l.cpu_seconds > 0 && !set(RLIMIT_CPU, rlim_t(l.cpu_seconds), rlim_t(l.cpu_seconds) + 1)) return false;
    if (l.address_space_bytes > 0 && !set(RLIMIT_AS, rlim_t(l.address_space_bytes), rlim_t(l.address_space_bytes)))
        return false;
    if (l.no_core_dumps && !set(RLIMIT_CORE, 0, 0)) return false;
    if (l.close_other_fds) {
        // keep_fd is the O_CLOEXEC error pipe, which execve itself closes.
        if (keep_fd > 3 && close_range(3, unsigned(keep_fd) - 1, 0) != 0) return false;
        if (close_range(unsigned(keep_fd) + 1, ~0U, 0) != 0) return false;
    }
    return true;
}
}  // namespace

void request_interrupt(int sig) {
    if (interrupt_flag == 0) interrupt_flag = sig > 0 ? sig : SIGINT;
}
bool interrupt_requested() { return interrupt_flag != 0; }

std::string interrupt_cause() {
    switch (interrupt_flag) {
        case 0:
        case SIGINT: return kInterrupted;
        case SIGTERM: return std::string(kInterruptedPrefix) + "SIGTERM)";
        case SIGHUP: return std::string(kInterruptedPrefix) + "SIGHUP)";
        default: return std::string(kInterruptedPrefix) + "signal " + std::to_string(int(interrupt_flag)) + ")";
    }
}

namespace {
extern "C" void on_stop_signal(int sig) {
    request_interrupt(sig);
    // The next one of the same signal ends the process (SA_RESETHAND has already restored the
    // default action of this one); async-signal-safe calls only.
}
}  // namespace

void stop_children_on_signals() {
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
        struct sigaction act {};
        act.sa_handler = on_stop_signal;
        sigemptyset(&act.sa_mask);
        // SA_RESETHAND: the handler runs once, then the default action is back (a second Ctrl-C
        // ends phongref at once); SA_RESTART: reads and writes in progress are not cut short.
        act.sa_flags = SA_RESETHAND | SA_RESTART;
        sigaction(sig, &act, nullptr);
    }
}

std::string find_on_path(const std::string& name) {
    const char* path = std::getenv("PATH");
    std::string p = path ? path : "/usr/local/bin:/usr/bin:/bin";
    std::stringstream s(p);
    std::string dir;
    while (std::getline(s, dir, ':')) {
        if (dir.empty()) dir.assign(1, '.');
        const fs::path candidate = fs::path(dir) / name;
        if (access(candidate.c_str(), X_OK) == 0 && fs::is_regular_file(candidate)) return fs::absolute(candidate).string();
    }
    return {};
}

Expected<int> run_process(const std::vector<std::string>& argv_in, const ProcessOptions& options) {
    const std::string& label = options.label;
    // Everything the child needs is built before fork: after fork only async-signal-safe calls.
    std::vector<std::string> argv_s = argv_in;
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::vector<std::string> env_s{"HOME=" + options.home};
    if (!options.tmpdir.empty()) env_s.push_back("TMPDIR=" + options.tmpdir);
    env_s.insert(env_s.end(), options.environment.begin(), options.environment.end());
    // An inherited entry is passed on unless one of the above sets its name.
    const auto set_here = [&](const char* entry) {
        const char* eq = std::strchr(entry, '=');
        const size_t name = eq ? size_t(eq - entry) + 1 : std::strlen(entry);
        for (const std::string& mine : env_s)
            if (mine.compare(0, name, entry, name) == 0) return true;
        return false;
    };
    for (char** e = environ; *e; ++e)
        if (!set_here(*e)) env_s.emplace_back(*e);
    std::vector<char*> envp;
    for (auto& e : env_s) envp.push_back(e.data());
    envp.push_back(nullptr);
    const std::string cwd = options.working_dir;
    const int log_fd = open(options.log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (log_fd < 0) return Error{label + ": cannot write " + options.log_path + ": " + std::strerror(errno)};
    if (interrupt_requested()) {
        close(log_fd);
        return Error{label + ": " + interrupt_cause()};
    }
    // A chdir or execve failure in the child is reported through this pipe (which a successful
    // execve closes, O_CLOEXEC): {stage, errno}, stage 1 chdir, 2 execve, 3 setrlimit or close_range.
    int err_pipe[2];
    if (pipe2(err_pipe, O_CLOEXEC) != 0) {
        const int e = errno;
        close(log_fd);
        return Error{label + ": pipe failed: " + std::string(std::strerror(e))};
    }
    const pid_t pid = fork();
    if (pid < 0) {
        const int e = errno;
        close(log_fd);
        close(err_pipe[0]);
        close(err_pipe[1]);
        return Error{label + ": fork failed: " + std::string(std::strerror(e))};
    }
    if (pid == 0) {
        setpgid(0, 0);
        close(err_pipe[0]);
        const int null_fd = open("/dev/null", O_RDONLY);
        if (null_fd >= 0) {
            dup2(null_fd, 0);
            if (null_fd != 0) close(null_fd);
        }
        dup2(log_fd, 1);
        dup2(log_fd, 2);
        int failure[2] = {1, 0};
        if (!apply_limits(options.limits, err_pipe[1])) {
            failure[0] = 3;
        } else if (chdir(cwd.c_str()) == 0) {
            execve(argv[0], argv.data(), envp.data());
            failure[0] = 2;
        }
        failure[1] = errno;
        ssize_t ignored = write(err_pipe[1], failure, sizeof failure);
        (void)ignored;
        _exit(failure[0] == 1 ? 126 : 127);
    }
    close(log_fd);
    close(err_pipe[1]);
    int failure[2] = {0, 0};
    ssize_t got;
    do got = read(err_pipe[0], failure, sizeof failure);
    while (got < 0 && errno == EINTR);
    close(err_pipe[0]);
    if (got == ssize_t(sizeof failure)) {
        int ignored_status = 0;
        while (waitpid(pid, &ignored_status, 0) < 0 && errno == EINTR) {
        }
        const std::string why(std::strerror(failure[1]));
        if (failure[0] == 1) return Error{label + ": cannot enter working folder " + cwd + ": " + why};
        if (failure[0] == 3) return Error{label + ": cannot set the resource limits: " + why};
        return Error{label + ": cannot execute " + argv_s[0] + ": " + why};
    }
    setpgid(pid, pid);  // also from the parent, so the group exists before any kill below
    const auto start = std::chrono::steady_clock::now();
    int status = 0;
    for (;;) {
        const pid_t r = waitpid(pid, &status, WNOHANG);
        if (r == pid) break;
        if (r < 0 && errno != EINTR) {
            const int e = errno;
            kill(-pid, SIGKILL);  // do not leave the child running unwatched
            waitpid(pid, &status, 0);
            return Error{label + ": waitpid failed: " + std::string(std::strerror(e))};
        }
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        if (elapsed > options.timeout_seconds) {
            kill(-pid, SIGKILL);
            waitpid(pid, &status, 0);
            return Error{label + ": timed out after " + seconds_text(options.timeout_seconds) + " s (killed)"};
        }
        std::string stop = interrupt_requested() ? interrupt_cause() : options.watch ? options.watch() : std::string();
        if (!stop.empty()) {
            kill(-pid, SIGKILL);
            waitpid(pid, &status, 0);
            return Error{label + ": " + stop};
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(options.poll_milliseconds));
    }
    if (WIFSIGNALED(status)) {
        if (options.signal_as_status) return 128 + WTERMSIG(status);
        return Error{label + ": killed by signal " + std::to_string(WTERMSIG(status))};
    }
    return WEXITSTATUS(status);
}

std::string tail_lines(const std::string& text, int n) {
    // A final newline ends the last line rather than starting an empty one.
    size_t end = text.size();
    if (end > 0 && text[end - 1] == '\n') --end;
    size_t pos = end;
    for (int i = 0; i < n; ++i) {
        if (pos == 0) return text;
        const size_t nl = text.rfind('\n', pos - 1);
        if (nl == std::string::npos) return text;
        pos = nl;
    }
    return text.substr(pos + 1);
}

std::string read_all(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

bool write_all(const std::string& path, const std::string& text) {
    // POSIX calls, so that errno says why (ENOSPC, EROFS) for the caller's message.
    const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) return false;
    size_t done = 0;
    while (done < text.size()) {
        const ssize_t n = write(fd, text.data() + done, text.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            const int e = n < 0 ? errno : ENOSPC;
            close(fd);
            errno = e;
            return false;
        }
        done += size_t(n);
    }
    return close(fd) == 0;
}

WorkDir::~WorkDir() {
    if (remove) {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
}

Error keep_for_inspection(WorkDir& w, const std::string& label, const Error& e) {
    w.remove = false;
    const RunnerError r = split_runner_error(e.message);
    std::string m = r.line + "; " + label + "'s work folder " + w.path + " is kept for inspection";
    if (!r.log_tail.empty()) m += "\n" + r.log_tail;
    return Error{m};
}

RunnerError split_runner_error(const std::string& message) {
    const size_t nl = message.find('\n');
    if (nl == std::string::npos) return {message, {}};
    return {message.substr(0, nl), message.substr(nl + 1)};
}

bool stopped_by_limit(const std::string& cause) {
    return cause.find(": timed out after ") != std::string::npos || cause.find(kInterruptedPrefix) != std::string::npos ||
           cause.find(": did not start its first job within ") != std::string::npos;
}

Error runner_failure(WorkDir& w, const std::string& label, const std::string& cause, const std::string& log_path,
                     const std::string& log_text, int tail_count) {
    std::string m = cause;
    if (stopped_by_limit(cause) && w.remove) {
        m += "; its temporary work folder (and log) is removed (a work folder given, as by crossval --out, is kept)";
    } else {
        if (w.remove) m += "; " + label + "'s work folder " + w.path + " is kept for inspection";
        w.remove = false;
        m += "; its log: " + log_path;
    }
    const std::string tail = tail_lines(log_text, tail_count);
    if (!tail.empty()) m += "\n" + tail;
    return Error{m};
}

Expected<Image> read_rgb_output(const std::string& path, int width, int height, bool linear_png, const std::string& label) {
    if (!fs::exists(path)) return Error{label + ": wrote no image " + path};
    auto image = read_image(path, linear_png);
    if (!image) return Error{label + ": cannot read its image: " + image.error().message};
    const int w = width > 0 ? width : image->width(), h = height > 0 ? height : image->height();
    if (image->width() != w || image->height() != h || image->channels() < 3)
        return Error{label + ": " + path + " is " + std::to_string(image->width()) + "x" + std::to_string(image->height()) +
                     "x" + std::to_string(image->channels()) + ", expected " + std::to_string(w) + "x" +
                     std::to_string(h) + "x3"};
    if (image->channels() == 3) return image;
    Image rgb(w, h, 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) rgb.at(x, y, c) = image->at(x, y, c);
    return rgb;
}

Expected<bool> open_work_dir(WorkDir& w, const std::string& requested, bool keep_files, const std::string& label) {
    if (requested.empty()) {
        std::string pattern = (fs::temp_directory_path() / ("phongref-" + label + "-XXXXXX")).string();
        if (!mkdtemp(pattern.data()))
            return Error{label + ": cannot create a temporary folder: " + std::string(std::strerror(errno))};
        w.path = pattern;
        w.remove = !keep_files;
    } else {
        std::error_code ec;
        fs::create_directories(requested, ec);
        if (ec) return Error{label + ": cannot create the folder " + requested + ": " + ec.message()};
        w.path = fs::absolute(requested).string();
    }
    return true;
}

}  // namespace phongref
