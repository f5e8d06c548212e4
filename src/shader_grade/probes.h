// "Which line is wrong": a shader submission drawn again with one term, light or uniform switched
// (kd = 0, ks = 0, Ld = 0, ...), its change of image measured against phongref's change of the
// same switched scene, and the difference fitted by the model's terms (docs/shader-assignments.md, "Probes").
// Not for: grading the drawings (grade_shader_class) or running one pair contained (shader_run.h).
#pragma once
#include <string>
#include <vector>

#include "grade/grade.h"
#include "grade/measure.h"
#include "shader_grade/shader_grade.h"

namespace phongref {

enum class ProbeKind { kd_zero, ks_zero, Ld_zero, Ls_zero, La_zero, shininess_doubled, attenuation_off, light_off };
struct Probe {
    ProbeKind kind = ProbeKind::kd_zero;
    int light = -1;  // light_off: the light's index
};
// "kd = 0", "ks = 0", "Ld = 0", "Ls = 0", "La = 0", "shininess x 2", "attenuation off", "light 2 off" (1-based).
std::string probe_name(const Probe& p);

// The probes a scene gets: the seven switches of every material or light, then "light I off" for
// each of its first kMaxLightProbes lights when it has two or more (with one light, Ld = 0 and
// Ls = 0 already switch it). At most 7 + kMaxLightProbes probes, so a student costs at most
// 1 + 7 + kMaxLightProbes drawings of their shaders (docs/shader-assignments.md, "Probes").
inline constexpr int kMaxLightProbes = 4;
std::vector<Probe> scene_probes(const Scene& scene);

// The scene with the switch applied: kd, ks or shininess (x 2) of every material; Ld, Ls or La of
// every light; every point and spot light's attenuation (1, 0, 0); light_off: its La, Ld and Ls 0.
Scene switched_scene(const Scene& scene, const Probe& p);

// phongref's side of one probe: the switched scene's render (per-light passes) and band.
struct ProbeRender {
    Probe probe;
    bool same_scene = false;  // the switch changes nothing in the scene (no attenuated light, ...)
    std::string export_dir;   // the switched scene exported for phongref-gl (empty when same_scene or not written)
    std::string export_error; // why it was not written
    Image shown;              // displayable colour
    Band band;                // tolerance_band of the switched scene
    RenderPasses passes;      // ambient, diffuse_light, specular_light (the rest dropped)
};
// phongref's side of every probe of one scene: the same for every student of the scene.
struct ProbeScene {
    const AssignmentScene* scene = nullptr;
    Encoding encoding = Encoding::srgb_png;
    SceneReference base;     // make_reference of the scene as it is
    std::string export_dir;  // the scene as it is, exported (empty when it could not be written)
    std::string export_error;
    std::vector<ProbeRender> probes;
    double tolerance = 0.01; // overall_tolerance of the rubric: a drawing's share outside a band
};
// Renders and exports the scene's probes into `dir` (created), the probes on `threads` workers
// (0: one per hardware thread). Never fails: a folder that cannot be written leaves its probe's
// export_error, which that probe reports.
ProbeScene prepare_probe_scene(const AssignmentScene& scene, Encoding encoding, double tolerance, const std::string& dir, int threads = 1);

// The measurement of one probe on a student's two drawings (linear, the assignment's size): the
// scene as it is and as switched. Fills every field of ProbeResult but `probe` and `message`
// and returns it with verdict "agrees", "differs" or "cannot-show"; independent of any GL.
ProbeResult measure_probe(const ProbeScene& ps, const ProbeRender& pr, const Image& drawn_base, const Image& drawn_switched);
// The feedback sentence of a measured probe (ProbeResult::message), with its figures.
std::string probe_message(const ProbeScene& ps, const ProbeRender& pr, const ProbeResult& r);

// Every probe of the scene on one student's pair: 1 + (probes that change the scene) drawings,
// all by one contained phongref-gl child (run_student_shaders_on_scenes), in `work_dir` (removed afterwards). A drawing that fails is that probe's "not-drawn"
// result, and every drawing after it counts as skipped.
std::vector<ProbeResult> probe_student(const ProbeScene& ps, const std::string& vertex, const std::string& fragment,
                                       const ShaderRunOptions& run, const std::string& work_dir);

// After grading: for each student whose shaders drew a scene and lost points on it, the first
// such scene (the assignment's own before the hidden ones) is probed, its results stored in
// that SceneGrade's `probes` and their messages appended to its feedback. phongref's renders of
// a probed scene are made once for all its students, one scene at a time (by count, 36 floats
// a pixel per probe with 4 lights: about 100 MB at 256^2). `folders` are the submissions' raw names.
// Errors: the work folder cannot be made.
Expected<bool> probe_failing_students(ShaderClassGrade& out, const std::string& submissions, const std::vector<std::string>& folders,
                                      const ShaderRunOptions& run, const std::string& work_dir, int threads);

}  // namespace phongref
