// phongref-gl's command line and its jobs: each IN OUT pair read, drawn and written on the one
// OpenGL context of the process, opened at the first job that needs it. Not for: the folder's
// checks (gl_folder.h) or OpenGL calls (gl_draw.h, egl_context.h).
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "base/error.h"
#include "gl_host/egl_context.h"
#include "gl_host/gl_draw.h"

namespace phongref::gl_host {

struct Job {
    std::string in, out;  // the exported folder, the folder its EXRs go to
};

struct HostOptions {
    DeviceChoice device;
    std::vector<std::string> passes;  // --passes: only these (empty: every pass of each folder)
    std::string shaders;              // --shaders DIR: every job's scene.vert and scene.frag from DIR
    bool verbose = false;
    bool help = false;
    std::vector<Job> jobs;
};

extern const char* const kUsage;

// argv[1..]: "phongref-gl [--device auto|surfaceless|N] [--passes a,b,...] [--shaders DIR] [--verbose] IN OUT [IN OUT ...]".
// Error: what is wrong with the command line (exit 2).
Expected<HostOptions> parse_command_line(const std::vector<std::string>& args);

// The process's context, opened once; a failure to open it is kept and is each job's failure.
struct Host {
    DeviceChoice device;
    bool tried = false;
    std::optional<GlContext> gl;
    std::string gl_error;
    ProgramCache programs;  // the last job's program, for a next job of the same shaders
};

// One job: the folder read and checked, the selected passes drawn, each written to
// OUT/<pass>.exr; the files appear together when all are written, or none does. Returns the
// number of passes written. Error: the cause, for "phongref-gl: IN: <cause>".
Expected<int> run_job(Host& host, const Job& job, const HostOptions& options);

}  // namespace phongref::gl_host
