// Shader submissions of an independent student class for the host interface of
// docs/shader-assignments.md: one correct pair (student_shaders/correct.vert, .frag) and every
// bug of student_mistakes.h written as a visible edit of it (the lines a student writes), or the
// reason it cannot be written there. write_shader_student makes one submission folder.
// Not for: glsl_render's own shaders (shaders.h, other uniform names) or grading (shader_rates.h).
#pragma once
#include <string>
#include <vector>

#include "base/error.h"

namespace phongref {

// One edit: `from` (which must occur exactly once in the file) becomes `to`.
struct ShaderEdit {
    bool vertex;  // the vertex shader; else the fragment shader
    std::string from, to;
};

struct ShaderStudent {
    std::string name;              // student_mistakes.h's name, or "correct"
    std::vector<ShaderEdit> edits;
    std::string pair;              // another pair of student_shaders/ instead ("per_vertex"), or ""
    std::string not_writable;      // why the host interface cannot express the bug; "" if it can
};

// The correct student first, then student_mistakes.h's bugs in its order, each exactly once.
const std::vector<ShaderStudent>& shader_students();
const ShaderStudent* find_shader_student(const std::string& name);

// The student's student.vert and student.frag in `folder` (created), from the pair in
// `shaders_dir` (tests/llvmpipe/student_shaders) with the edits made. Errors: a bug that cannot
// be written, a pair file that cannot be read, an edit whose `from` is not there exactly once,
// or a file that cannot be written.
Expected<bool> write_shader_student(const ShaderStudent& s, const std::string& shaders_dir, const std::string& folder);

}  // namespace phongref
