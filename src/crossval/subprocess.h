// Running an external renderer as a child process: PATH lookup, a work folder (temp or given),
// fork/exec in its own process group with a private HOME, a time limit, output to a log file,
// and optional resource limits for untrusted work (a student's shaders, docs/shader-assignments.md).
// Not for: what the renderer is asked to do or how its images are read (povray_runner, blender_runner).
#pragma once
#include <csignal>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "image/image.h"
#include "base/error.h"

namespace phongref {

// The absolute path of an executable `name` on PATH (empty entries mean "."), or an empty string.
std::string find_on_path(const std::string& name);

// Limits set in the child before execve (setrlimit(2)); zero or false leaves the inherited one.
struct ProcessLimits {
    // RLIMIT_CPU: SIGXCPU at this many seconds of CPU time (all threads together), SIGKILL one
    // second later if SIGXCPU is caught or ignored.
    int64_t cpu_seconds = 0;
    int64_t address_space_bytes = 0;  // RLIMIT_AS: allocations beyond it fail (mmap ENOMEM)
    bool no_core_dumps = false;       // RLIMIT_CORE 0
    // Every descriptor but 0, 1 and 2 closed (stdin /dev/null, stdout and stderr the log), also
    // those the caller opened without O_CLOEXEC.
    bool close_other_fds = false;
};

struct ProcessOptions {
    std::string label;          // error prefix, e.g. "povray" gives "povray: timed out ..."
    std::string working_dir;    // the child's cwd
    std::string home;           // the child's HOME (replaces the inherited one)
    std::string tmpdir;         // non-empty: the child's TMPDIR (replaces the inherited one), so
                                // that what a killed child leaves there goes with its work folder
    std::string log_path;       // stdout and stderr go here (truncated first); stdin is /dev/null
    // NAME=VALUE entries for the child's environment, each replacing an inherited one of that
    // NAME (HOME and TMPDIR are the fields above).
    std::vector<std::string> environment;
    double timeout_seconds = 0; // the child's process group is killed (SIGKILL) after this
    int poll_milliseconds = 5;  // how often the parent checks for exit and timeout
    // A child killed by a signal (other than the time limit's) returns 128 + the signal, as a
    // shell reports it, instead of an error: for callers that retry a crash.
    bool signal_as_status = false;
    // Called at every poll; a non-empty answer kills the child's group and becomes the error
    // (label + ": " + answer): for callers that time the child's steps, not just the whole.
    std::function<std::string()> watch;
    ProcessLimits limits;
};

// An interrupt (Ctrl-C, SIGTERM, SIGHUP) for every running and later child: each run_process
// kills its child's group at its next poll, waits for it and fails with interrupt_cause().
// request_interrupt is async-signal-safe; `sig` is the signal that asked (SIGINT by default).
void request_interrupt(int sig = SIGINT);
bool interrupt_requested();
// "interrupted (Ctrl-C)" for SIGINT, "interrupted (SIGTERM)", "interrupted (SIGHUP)": what a
// report says of the scenes the interrupt stopped. Every one starts with kInterruptedPrefix.
std::string interrupt_cause();
inline constexpr const char* kInterrupted = "interrupted (Ctrl-C)";
inline constexpr const char* kInterruptedPrefix = "interrupted (";

// For the commands that run renderers as children (crossval, study): from now on SIGINT, SIGTERM
// and SIGHUP request_interrupt instead of ending the process, so that the children's groups are
// killed and waited for, the temporary work folders removed and what is complete still written
// (the process would otherwise die at once and leave the children running, reparented to init).
// The first such signal does this; a second one ends the process at once (its default action).
void stop_children_on_signals();

// Runs argv (argv[0] an absolute path) and returns its exit status. Errors: cannot open the log,
// fork or waitpid failed, cannot enter the working folder or execute argv[0] (with the errno text),
// timed out (killed), killed by a signal.
Expected<int> run_process(const std::vector<std::string>& argv, const ProcessOptions& options);

// The last n lines of text (all of it when it has fewer), for quoting a log in a report.
std::string tail_lines(const std::string& text, int n);

// Whole-file read (empty when unreadable) and write (false on failure, errno saying why), binary.
std::string read_all(const std::string& path);
bool write_all(const std::string& path, const std::string& text);

// A work folder: a fresh one under the system temp dir ("phongref-<label>-XXXXXX", removed on
// destruction unless kept) or the requested one (created if missing, never removed).
struct WorkDir {
    std::string path;
    bool remove = false;
    WorkDir() = default;
    WorkDir(const WorkDir&) = delete;
    WorkDir& operator=(const WorkDir&) = delete;
    ~WorkDir();
};
Expected<bool> open_work_dir(WorkDir& w, const std::string& requested, bool keep_files, const std::string& label);

// Every runner's failure goes through this: the error with a note saying that the work folder
// (whose files the message cites) was kept for inspection; a temporary one is then not removed.
// The note goes at the end of the first line (see split_runner_error).
Error keep_for_inspection(WorkDir& w, const std::string& label, const Error& e);

// A runner's error message: its first line is the one-line error (the renderer, the cause, where
// the log is), for the terminal; the lines after it, if any, are the end of the renderer's log,
// for the report (crossval.json's "error_log") and never for the terminal.
struct RunnerError {
    std::string line;
    std::string log_tail;
};
RunnerError split_runner_error(const std::string& message);

// Whether a runner's cause is its time limit or an interrupt (run_process's "timed out after",
// interrupt_cause(), or a watch's "did not start ... within"): the child's group was killed, and what
// it left is not worth keeping in a temporary folder.
bool stopped_by_limit(const std::string& cause);

// The failure of a renderer run in w, from its one-line cause, its log file and that log's text.
// A time limit or an interrupt leaves a temporary folder to be removed (a requested one, like
// crossval --out's, stays) and says so; any other cause keeps the folder for inspection. The first
// line names where the log is (or that it was removed); the log's last tail_count lines follow it.
Error runner_failure(WorkDir& w, const std::string& label, const std::string& cause, const std::string& log_path,
                     const std::string& log_text, int tail_count);

// A renderer's output image as 3 linear channels (an alpha channel dropped), checked to be
// width x height (either <= 0: any): errors name the file. linear_png as read_image's.
Expected<Image> read_rgb_output(const std::string& path, int width, int height, bool linear_png,
                                const std::string& label);

}  // namespace phongref
