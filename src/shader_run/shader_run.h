// One student's shader pair run contained on an exported GLSL folder: the source read as hostile
// input and checked, validated by the Khronos reference compiler, then drawn by phongref-gl in a
// child with CPU, memory and descriptor limits (docs/shader-assignments.md, "Containment").
// Not for: grading what it draws (src/grade), or what the shaders compute (exporters/glsl).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "base/error.h"

namespace phongref {

// What became of one student's shaders. `refused`: rejected before any compiler saw it (too
// large, a NUL byte, #include or #extension, not a regular file).
enum class ShaderOutcome { rendered, refused, nonportable, compile_error, timeout, memory, crashed, host_error };
const char* shader_outcome_name(ShaderOutcome);  // "rendered", "compile-error", "host-error", ...

// The limits' values and the reasons for them are in docs/shader-assignments.md. One phongref-gl
// child draws all of a student's scenes, so its limits are per student, not per scene.
struct ShaderRunLimits {
    int64_t max_source_bytes = int64_t(1) << 20;          // per shader file, as phongref-gl's own limit
    int64_t cpu_seconds = 20;                             // RLIMIT_CPU of the phongref-gl child
    int64_t address_space_bytes = int64_t(2) << 30;       // RLIMIT_AS of the phongref-gl child
    double wall_seconds = 60;                             // the child's group is killed after this
    // A child that crashes or runs out of memory on a scene is started again on the scenes after
    // it, up to this many children per student in all; a timeout is not (the budget is spent).
    int max_children = 3;
    int64_t validator_cpu_seconds = 10;                   // the same for glslangValidator
    int64_t validator_address_space_bytes = int64_t(1) << 30;
    double validator_wall_seconds = 30;
    int log_lines = 4;                                    // lines of a compiler's log quoted
};

struct ShaderRunOptions {
    std::string gl_host;    // phongref-gl's path (required)
    std::string validator;  // glslangValidator's path; empty: looked up on PATH
    std::vector<std::string> passes;  // phongref-gl --passes; empty: every pass of the folder
    ShaderRunLimits limits;
};

struct ShaderRun {
    ShaderOutcome outcome = ShaderOutcome::host_error;
    std::string message;              // one line of printable ASCII: the cause, or what was written
    std::vector<std::string> images;  // rendered: the EXR paths written (out_dir/<pass>.exr), sorted by name
};

// A student's shader file read as hostile: opened with O_NOFOLLOW | O_NONBLOCK (a symlink or a
// FIFO cannot redirect or block the read), a regular file by fstat, at most max_bytes read. Then
// the source rules: no NUL byte, no #include or #extension directive. Errors name the file.
Expected<std::string> read_student_shader(const std::string& path, int64_t max_bytes);

// One scene of a student's run: an exported folder and the folder its EXRs go to.
struct ShaderScene {
    std::string exported_dir, out_dir;
};

// Draws each scene's exported folder with the student's pair, as run_student_shaders does one,
// but with the pair read, checked and validated once, and every scene drawn by one contained
// phongref-gl child (its limits those of the student's whole run). One ShaderRun per scene, in
// order: a pair refused or not compiling is the same outcome on every scene; a child killed on a
// scene leaves the scenes before it rendered, that scene its outcome, and the scenes after it to
// the next child (ShaderRunLimits::max_children). Never fails.
std::vector<ShaderRun> run_student_shaders_on_scenes(const std::vector<ShaderScene>& scenes, const std::string& vertex_path,
                                                     const std::string& fragment_path, const ShaderRunOptions& options);

// Draws `exported_dir` (a `phongref export --to glsl` folder: scene.gl.json, geometry.bin) with
// the student's vertex and fragment shaders in place of scene.vert and scene.frag, writing
// out_dir/<pass>.exr. The work happens in a private temporary folder, removed afterwards.
// Never fails: every failure, the student's or the host's, is an outcome with its one line.
ShaderRun run_student_shaders(const std::string& exported_dir, const std::string& vertex_path,
                              const std::string& fragment_path, const std::string& out_dir,
                              const ShaderRunOptions& options);

}  // namespace phongref
