// The grader measured on an independent class: glsl_render (another rasteriser, its own GLSL)
// draws each scene correctly in several ways and with every bug of student_mistakes.h, the
// grader grades them, and per bug the images where it shows are counted as (a) named correctly,
// (b) left unnamed, (c) named as something else. docs/grading.md ("Rates on an independent
// class") holds the table; with `shaders`, the class of shader_students.h is handed in as shader
// submissions instead ("Rates on shader submissions"). Not for: changing the grader.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "base/error.h"

namespace phongref {

struct RatesOptions {
    std::string glsl_render;     // the glsl_render executable
    std::string source_dir;      // the repository: examples/ and reference_scenes/meshes
    std::string work_dir;        // scratch folder, created
    bool example = true;         // the example assignment (examples/assignment, its rubric and size)
    int generated = 20;          // generated scenes (random_scene_json), in an every-criterion assignment
    uint64_t seed = 20261223;
    int size = 192;              // the generated assignment's image side
    bool catalogue = true;       // the catalogue's bugs too, not only the held-out ones
    int jobs = 2;                // glsl_render processes (or grading threads) at a time
    // The shader run instead: the class of shader_students.h handed in as shader submissions
    // (grade_shader_class) on the example shader assignment and `generated` hidden scenes.
    bool shaders = false;
    std::string gl_host;         // phongref-gl
    std::string validator;       // glslangValidator; empty: found on PATH
    std::string shaders_dir;     // tests/llvmpipe/student_shaders
};

// One bug over every image of the run.
struct MistakeRate {
    std::string name;
    std::string kind;            // "catalogue", "catalogue (unknown to phongref)" or "held out"
    bool open_set = false;       // held out, or a catalogue name phongref does not know yet
    int images = 0;              // scenes tried
    int shows = 0;               // images where it shows (see docs/grading.md)
    int lost_points = 0;         // of those, the ones that lost a point
    int named_right = 0, unnamed = 0, named_wrong = 0;  // (a), (b), (c)
    // Unnamed images of scenes that show the mistake only as one term's scale, which the grader
    // does not name by design (diagnose.h, mistake_only_scales_a_term): apart from (a) and (b),
    // whose shares are of the images that can show the formula.
    int only_a_scale = 0;
    std::map<std::string, int> wrong_names;             // what (c) named, how often
    std::string first_wrong;     // the first (c): scene and the diagnosis's label
    std::vector<std::string> wrong_where;  // every (c): scene, label, share outside, margin
    std::vector<std::string> unnamed_where;  // every (b) of a catalogue mistake: scene, nearest variant, figures
    std::string not_writable;    // the shader run: why the host interface cannot express it; "" if it can
};

// One way of drawing the scene correctly.
struct CorrectRate {
    std::string name;
    int images = 0, lost_points = 0;
    std::string first_loss;      // scene, criterion and detail of the first loss
};

struct Rates {
    std::vector<MistakeRate> mistakes;
    std::vector<CorrectRate> correct;
    int scenes = 0;
    double seconds = 0;
};

// Renders, grades and counts. Errors: a render or the grading fails (one line).
Expected<Rates> measure_rates(const RatesOptions& options);
// The tables, in Markdown.
std::string rates_markdown(const Rates& rates);

}  // namespace phongref
