// Grading a class that hands in shaders: each scene exported once, each student's pair drawn on
// it contained (run_student_shaders), the drawings staged as an image class and graded by
// grade_class, so every criterion and the diagnosis apply unchanged (docs/shader-assignments.md).
// Not for: running one pair (shader_run.h) or grading images (grade/grade.h).
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "grade/grade.h"
#include "shader_run/shader_run.h"

namespace phongref {

struct ShaderGradeOptions {
    // For grade_class on the staged class. Its shard selects the students drawn (only those), its
    // threads are also the students drawn at a time, and on_listed is called before the drawing.
    GradeOptions grade;
    ShaderRunOptions run;  // phongref-gl, glslangValidator and the limits; passes are set here
    std::string work_dir;  // an empty or absent folder for the exports and the staged class (required)
    // Called from the drawing threads (so it must be thread-safe) when a student's scenes are
    // drawn or have failed: how many scenes, for progress.
    std::function<void(size_t scenes)> on_drawn;
    bool probes = true;    // probe each student who draws a scene but loses points on it (probes.h)
};

// How many of a student's scenes passed (scored every point they can), lab and hidden apart.
struct ShaderPasses {
    size_t lab = 0, lab_passed = 0, hidden = 0, hidden_passed = 0;
};

// What became of one student's shaders on one scene, for the students whose pair did not draw.
struct ShaderProblem {
    std::string student;  // StudentGrade::id
    std::string scene;    // AssignmentScene::name
    ShaderOutcome outcome = ShaderOutcome::host_error;
    std::string message;  // run_student_shaders' one line
};

struct ShaderClassGrade {
    // What was graded: the assignment's scenes, then its hidden ones (hidden_scenes), which the
    // reports of grades (class_doc) take with the grades.
    Assignment graded;
    size_t visible = 0;  // graded.scenes[0, visible) are the assignment's own
    ClassGrade grades;   // as grade_class gives it; a scene not drawn is the student's missing image
    std::vector<ShaderProblem> problems;  // in the order of grades.students, then of the scenes
    // Per student of grades.students: "your shaders pass 2 of 2 lab scenes and 17 of 20 hidden
    // scenes" (a scene passes when it scores all its possible points).
    std::vector<std::string> summaries;
    std::vector<ShaderPasses> passes;  // the same in numbers, per student of grades.students
};

// For each of grades.students, the index in `folders` (the submissions' raw names) of its
// folder: matched by slug (grade_class gave the staged folders, which carry the raw names, the
// slugs it gives an image class: a salted slug, a 64-bit hash collision, is matched by id), or
// kNoFolder when neither matches.
inline constexpr size_t kNoFolder = size_t(-1);
std::vector<size_t> student_folders(const ClassGrade& grades, const std::vector<std::string>& folders);

// The assignment's hidden scenes (hidden-scenes, hidden-seed): the generator's scenes 0, 1, ...
// of the seed (random_scene_json, no OBJ meshes), skipping those with an orthographic camera (the
// hand-out's interface gives the eye, not a view direction) and those with a light, object or
// material of a kind the assignment's hidden-lights, hidden-objects or hidden-models leaves out
// (error after 100 x hidden-scenes indices with such a key), at the assignment's size, with
// per-fragment (Phong) shading and two-sided lighting as the hand-out's shaders compute them,
// unless hidden-shading ("gouraud", "flat") or hidden-sides ("one") names another: then only the
// generator's scenes drawn so.
// Named hidden-1, hidden-2, ...; the image name ends as the encoding asks (.png or .exr).
Expected<std::vector<AssignmentScene>> hidden_scenes(const Assignment& a);

// Only the students of options.grade's shard are drawn and graded, each by one contained
// phongref-gl child for all its scenes (run_student_shaders_on_scenes), options.grade.threads
// students at a time. Errors: the class's, as grade_class's; the work folder or an export cannot
// be written. A student's shaders failing is never an error: it is that student's ShaderProblem,
// and the scene's image is missing, scored by the assignment's rule for a missing image.
Expected<ShaderClassGrade> grade_shader_class(const Assignment& a, const std::string& submissions, const ShaderGradeOptions& options);

}  // namespace phongref
