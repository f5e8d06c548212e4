// Drawing a checked folder (gl_folder.h) with the current OpenGL context: the program compiled
// and linked from the folder's shaders, the uniforms matched by name and type against what the
// program declares, the geometry in one buffer, and one image per pass read back from an RGBA32F
// framebuffer. Not for: reading or checking the folder, or writing files (job.h).
#pragma once
#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "base/error.h"
#include "gl_host/gl_folder.h"
#include "image/image.h"

namespace phongref::gl_host {

// A uniform of a list matched to the program: its location and the value to set there.
struct BoundUniform {
    int location = -1;
    UniformValue value;
};

// The OpenGL objects of one job, deleted with it, so that one job's program, buffers and
// framebuffer never reach the next job of the process; only a program from the ProgramCache
// outlives its job (owns_program false), with every uniform back as linked.
struct GlJobObjects {
    unsigned program = 0, vao = 0, vbo = 0, fbo = 0, colour = 0, depth = 0;
    bool owns_program = true;
    std::vector<BoundUniform> initial;  // every uniform any list names, as the program was linked
    std::vector<BoundUniform> global;   // scene.gl.json's "uniforms"
    std::vector<std::vector<BoundUniform>> passes, draws;
    std::vector<std::vector<BoundUniform>> draws_restore;  // after draw k: its uniforms back to the pass's values
    GlJobObjects() = default;
    ~GlJobObjects();
    GlJobObjects(const GlJobObjects&) = delete;
    GlJobObjects& operator=(const GlJobObjects&) = delete;
};

// The last job's program, kept for the next job whose shader sources and attribute names are the
// same, byte for byte: a student's pair drawn on the 30 scenes of an assignment is compiled once
// (about 0.1 s of CPU each on llvmpipe; docs/shader-assignments.md, "Speed"). A compile or link
// failure is kept too, and is the next such job's failure without compiling again. Before a
// kept program is used again, every uniform an earlier job set is put back to its value as
// linked, so that a job sees the program as a fresh link would give it.
struct ProgramCache {
    std::string key;                        // empty: nothing kept
    unsigned program = 0;
    std::optional<Error> failure;           // the key's compile or link error
    std::map<int, BoundUniform> linked;     // by location: each uniform any job bound, as linked
};
void forget_program(ProgramCache& cache);   // deletes the kept program (with the context current)

// Compiles and links the program (or takes the cache's, when given and its key matches), matches
// every uniform list, uploads the geometry and makes the framebuffer. Errors: "scene.frag does not
// compile: <driver log>", "passes[1].uniforms[0]: 'u_kd' is a vec3 in the program, a float in
// scene.gl.json", "framebuffer incomplete: ...".
Expected<bool> prepare_job(const GlFolder& folder, GlJobObjects& objects, ProgramCache* cache = nullptr);

// Pass `pass` of the folder: the framebuffer cleared, the program's uniforms as linked, then the
// global ones, then the pass's, each draw with its own uniforms for that draw only; the image
// read back with row 0 at the top, 3 channels (R G B) or 1 (red).
Expected<Image> draw_pass(const GlFolder& folder, const GlJobObjects& objects, size_t pass);

}  // namespace phongref::gl_host
