// phongref-gl: renders exported GLSL folders (docs/opengl.md, "## phongref-gl") headless with
// OpenGL through EGL, one EXR per pass. Not for: exporting (`phongref export --to glsl`) or comparing.
#include <malloc.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <string>
#include <vector>

#include "base/error.h"
#include "gl_host/job.h"

using namespace phongref;
using namespace phongref::gl_host;

namespace {

// One line on stderr, whatever a folder's name or a driver's message holds.
void report(const std::string& line) {
    std::fprintf(stderr, "phongref-gl: %s\n", escape_input(line, 4096).c_str());
}

// A crash just after an allocation failed: Mesa does not check every allocation, and under the
// caller's address-space limit (a student's shader asking for a huge array) a failed one is often
// followed by a write through the null pointer. errno is still ENOMEM then (the failing malloc set
// it on this thread), so the line says so before the signal ends the process as it would have:
// the caller tells memory from other crashes by the log (docs/shader-assignments.md).
void on_crash(int sig) {
    if (errno == ENOMEM) {
        static const char line[] = "phongref-gl: out of memory (an allocation had failed; then a crash)\n";
        [[maybe_unused]] const ssize_t n = write(2, line, sizeof line - 1);
    }
    std::signal(sig, SIG_DFL);
    std::raise(sig);
}

}  // namespace

int main(int argc, char** argv) {
    for (int sig : {SIGSEGV, SIGBUS, SIGABRT}) std::signal(sig, on_crash);
    auto options = parse_command_line(std::vector<std::string>(argv + 1, argv + argc));
    if (!options) {
        report(options.error().message + "; " + kUsage);
        return 2;
    }
    if (options->help) {
        std::printf("%s\n", kUsage);
        return 0;
    }
    // Freed large blocks (each job's framebuffer, read-back image and geometry) kept for the
    // next job instead of returned to the kernel: on this VM the first touch of a fresh page costs
    // about 20 us, a 256^2 job's ~3 MB of new pages some 15 ms (docs/shader-assignments.md, "Speed").
    // 32 MiB is the largest mmap threshold glibc accepts on 64-bit (a larger one is refused).
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    Host host;
    host.device = options->device;
    bool failed = false, told = false;
    for (const Job& job : options->jobs) {
        auto written = run_job(host, job, *options);
        if (options->verbose && host.gl && !told) {
            told = true;
            std::printf("phongref-gl: GL_RENDERER %s, GL_VERSION %s, on %s\n", host.gl->renderer.c_str(),
                        host.gl->version.c_str(), host.gl->route.c_str());
        }
        if (!written) {
            failed = true;
            report(job.in + ": " + written.error().message);
        } else if (options->verbose) {
            std::printf("phongref-gl: %s: %d passes written to %s\n", escape_input(job.in, 1000).c_str(), *written,
                        escape_input(job.out, 1000).c_str());
        }
        std::fflush(stdout);
    }
    if (host.gl) {
        forget_program(host.programs);
        close_gl_context(*host.gl);
    }
    return failed ? 4 : 0;
}
