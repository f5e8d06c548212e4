// grade_shader_class: export, draw each student's shaders contained, stage, grade as images.
// Not for: the rules of one run (shader_run.cpp) or the criteria (grade/measure.cpp).
#include "shader_grade/shader_grade.h"

#include <algorithm>
#include <filesystem>
#include <map>

#include "base/parallel.h"
#include "glsl/glsl_export.h"
#include "image/image.h"
#include "scene/load_scene.h"
#include "scene/text_sanitize.h"
#include "scenegen/random_scene.h"
#include "shader_grade/probes.h"

namespace phongref {
namespace fs = std::filesystem;

namespace {

// One student's drawing of one scene as the image the assignment asks for: the total pass's
// linear EXR, written by write_image by the image's extension (sRGB 8-bit for .png), which is the
// encoding the assignment's loader matched to the image name. An .exr image is phongref-gl's
// file itself (written by the same write_image), moved into place rather than decoded and
// encoded again.
std::string stage_image(const std::string& exr, const std::string& out) {
    if (fs::path(out).extension() == ".exr") {
        std::error_code ec;
        fs::rename(exr, out, ec);
        if (!ec) return "";
    }
    auto img = read_image(exr);
    if (!img) return img.error().message;
    if (auto w = write_image(out, *img); !w) return w.error().message;
    return "";
}

// A scene passes when its criteria give every point they can.
bool passes(const SceneGrade& g) { return g.graded && g.possible > 0 && g.score >= g.possible; }

ShaderPasses count_passes(const StudentGrade& st, size_t visible) {
    ShaderPasses p;
    for (size_t si = 0; si < st.scenes.size(); ++si) {
        const bool lab = si < visible, ok = passes(st.scenes[si]);
        (lab ? p.lab : p.hidden) += 1;
        (lab ? p.lab_passed : p.hidden_passed) += ok ? 1 : 0;
    }
    return p;
}

std::string summary_line(const ShaderPasses& p) {
    std::string line = "your shaders pass " + std::to_string(p.lab_passed) + " of " + std::to_string(p.lab) + " lab scenes";
    if (p.hidden > 0) line += " and " + std::to_string(p.hidden_passed) + " of " + std::to_string(p.hidden) + " hidden scenes";
    return line;
}

// Each student of `folders` (a shard's) drawn on every exported scene, students side by side on
// `threads` workers (each only waits on its student's children), the drawings staged as
// staged/STUDENT/IMAGE. runs[k][si]: what became of student k's pair on scene si.
std::vector<std::vector<ShaderRun>> draw_class(const Assignment& a, const std::string& submissions,
                                               const std::vector<std::string>& folders, const fs::path& work,
                                               const ShaderRunOptions& ro, const ShaderGradeOptions& options) {
    const fs::path exports = work / "export", staged = work / "class", drawn = work / "drawn";
    std::vector<std::vector<ShaderRun>> runs(folders.size());
    parallel_for(int(folders.size()), resolve_thread_count(options.grade.threads), [&](int item, int) {
        const size_t k = size_t(item);
        const fs::path src = fs::path(submissions) / folders[k];
        std::vector<ShaderScene> scenes;
        for (size_t si = 0; si < a.scenes.size(); ++si)
            scenes.push_back({(exports / std::to_string(si)).string(), (drawn / std::to_string(k) / std::to_string(si)).string()});
        runs[k] = run_student_shaders_on_scenes(scenes, (src / a.shaders.vertex).string(), (src / a.shaders.fragment).string(), ro);
        for (size_t si = 0; si < a.scenes.size(); ++si) {
            ShaderRun& r = runs[k][si];
            if (r.outcome != ShaderOutcome::rendered) continue;
            const std::string image = (staged / folders[k] / a.scenes[si].image).string();
            if (std::string e = stage_image(fs::path(scenes[si].out_dir) / "total.exr", image); !e.empty()) {
                r.outcome = ShaderOutcome::host_error;
                r.message = "the drawing could not be staged: " + e;
            }
        }
        std::error_code ec;
        fs::remove_all(drawn / std::to_string(k), ec);
        if (options.on_drawn) options.on_drawn(a.scenes.size());
    });
    return runs;
}

Expected<ShaderClassGrade> grade_scenes(ShaderClassGrade& out, const std::string& submissions, const ShaderGradeOptions& options);

// The scene format's names of a scene's kinds, as hidden-lights, hidden-objects and
// hidden-models list them (a mesh is "mesh", which no list allows: the hidden scenes have none).
const char* light_kind(const Light& l) {
    if (std::holds_alternative<PointLight>(l.kind)) return "point";
    return std::holds_alternative<DirectionalLight>(l.kind) ? "directional" : "spot";
}
const char* object_kind(const Object& o) {
    if (std::holds_alternative<Sphere>(o.shape)) return "sphere";
    if (std::holds_alternative<Box>(o.shape)) return "box";
    return std::holds_alternative<Quad>(o.shape) ? "plane" : "mesh";
}
const char* model_kind(const Material& m) { return m.model == SpecularModel::phong ? "phong" : "blinn-phong"; }

// Every item's kind is in `allowed`, or `allowed` is empty (every kind).
template <class T, class F>
bool only_kinds(const std::vector<T>& items, const std::vector<std::string>& allowed, F kind) {
    if (allowed.empty()) return true;
    for (const T& item : items)
        if (std::find(allowed.begin(), allowed.end(), kind(item)) == allowed.end()) return false;
    return true;
}
// hidden-shading "gouraud" or "flat" and hidden-sides "one" keep the generator's own scenes of
// that mode (it adapts a per-vertex scene's first light to it, so forcing the mode on a scene
// drawn for per-pixel shading could leave a large quad black); "phong" and "two" (or the key
// absent) are forced on every scene, as before the keys: per-pixel, two-sided lighting suits any.
bool per_vertex_mode(const HiddenKinds& k) { return k.shading == "gouraud" || k.shading == "flat"; }
bool has_allowed_kinds(const Scene& s, const HiddenKinds& k) {
    if (per_vertex_mode(k) && s.shading != (k.shading == "flat" ? ShadingMode::flat : ShadingMode::gouraud)) return false;
    if (k.sides == "one" && s.two_sided) return false;
    return only_kinds(s.lights, k.lights, light_kind) && only_kinds(s.objects, k.objects, object_kind) &&
           only_kinds(s.materials, k.models, model_kind);
}

// "hidden-lights, hidden-models": the kind keys the assignment sets (hidden-shading and
// hidden-sides when they filter), for the error that names them.
std::string kind_keys(const HiddenKinds& k) {
    std::string out;
    for (auto [key, list] : {std::pair{"hidden-lights", &k.lights}, {"hidden-objects", &k.objects}, {"hidden-models", &k.models}})
        if (!list->empty()) out += std::string(out.empty() ? "" : ", ") + key;
    if (per_vertex_mode(k)) out += std::string(out.empty() ? "" : ", ") + "hidden-shading";
    if (k.sides == "one") out += std::string(out.empty() ? "" : ", ") + "hidden-sides";
    return out;
}

}  // namespace

std::vector<size_t> student_folders(const ClassGrade& grades, const std::vector<std::string>& folders) {
    std::map<std::string, size_t> by_slug, by_id;
    for (size_t k = 0; k < folders.size(); ++k) {
        by_slug[slug_of(folders[k])] = k;
        by_id[printable_text(folders[k])] = k;
    }
    std::vector<size_t> out;
    for (const StudentGrade& st : grades.students) {
        if (auto slug = by_slug.find(st.slug); slug != by_slug.end()) out.push_back(slug->second);
        else if (auto id = by_id.find(st.id); id != by_id.end()) out.push_back(id->second);
        else out.push_back(kNoFolder);
    }
    return out;
}

Expected<std::vector<AssignmentScene>> hidden_scenes(const Assignment& a) {
    std::vector<AssignmentScene> out;
    const std::string keys = kind_keys(a.hidden_kinds);
    // Most draws have a perspective camera; a cap keeps a generator change from looping here.
    // With kind keys, a list the generator rarely meets (one light kind in scenes of several
    // lights) is refused after 100 draws per scene rather than drawing on for minutes.
    const uint64_t max_index = keys.empty() ? uint64_t(a.hidden_scenes) * 20 + 100 : uint64_t(a.hidden_scenes) * 100;
    size_t perspective = 0;  // draws with a perspective camera, for the kind keys' error
    for (uint64_t i = 0; int(out.size()) < a.hidden_scenes; ++i) {
        if (i >= max_index) {
            if (keys.empty() || perspective < size_t(a.hidden_scenes))
                return Error{a.path + ": hidden-seed: too few perspective scenes among the generator's first " + std::to_string(max_index)};
            return Error{a.path + ": " + keys + ": " + std::to_string(max_index) + " generated scenes drew only " +
                         std::to_string(out.size()) + " with these kinds (hidden-scenes = " + std::to_string(a.hidden_scenes) + ")"};
        }
        const std::string name = "hidden-" + std::to_string(out.size() + 1);
        const std::string label = a.path + ": hidden-seed " + std::to_string(a.hidden_seed) + " scene " + std::to_string(i);
        auto scene = load_scene_text(random_scene_json(a.hidden_seed, i), label, "");
        if (!scene) return scene.error();
        if (!std::holds_alternative<PerspectiveCamera>(scene->camera.projection)) continue;
        ++perspective;
        if (!has_allowed_kinds(*scene, a.hidden_kinds)) continue;
        scene->camera.width = a.width;
        scene->camera.height = a.height;
        if (!per_vertex_mode(a.hidden_kinds)) scene->shading = ShadingMode::phong;
        if (a.hidden_kinds.sides != "one") scene->two_sided = true;
        out.push_back({name, label, name + (a.encoding == Encoding::srgb_png ? ".png" : ".exr"), std::move(*scene), {}});
    }
    return out;
}

Expected<ShaderClassGrade> grade_shader_class(const Assignment& a, const std::string& submissions, const ShaderGradeOptions& options) {
    if (a.submit != Submit::shaders) return Error{a.path + ": submit: not \"shaders\""};
    if (options.work_dir.empty()) return Error{"shader grading: no work folder"};
    ShaderClassGrade out;
    out.graded = a;
    out.visible = a.scenes.size();
    auto hidden = hidden_scenes(a);
    if (!hidden) return hidden.error();
    for (AssignmentScene& h : *hidden) out.graded.scenes.push_back(std::move(h));
    return grade_scenes(out, submissions, options);
}

namespace {
Expected<ShaderClassGrade> grade_scenes(ShaderClassGrade& out, const std::string& submissions, const ShaderGradeOptions& options) {
    const Assignment& a = out.graded;
    const GradeOptions& go = options.grade;
    if (go.shard_count < 1 || go.shard_index < 0 || go.shard_index >= go.shard_count)
        return Error{"--shard: expected I/N with 0 <= I < N"};
    auto listed = list_submissions(submissions);
    if (!listed) return listed.error();
    // Only this shard's students are drawn. The shaders are read with O_NOFOLLOW by
    // read_student_shader, so a folder that is a link to one (listed as grade_class lists it)
    // cannot redirect them to a file elsewhere.
    const std::vector<std::string> folders = shard_folders(*listed, go.shard_index, go.shard_count);
    const fs::path work(options.work_dir), exports = work / "export", staged = work / "class", drawn = work / "drawn";
    std::error_code ec;
    for (const fs::path& p : {exports, staged, drawn})
        if (fs::create_directories(p, ec); ec) return Error{p.string() + ": cannot create: " + ec.message()};
    // Each scene exported once, with the one pass the grade reads.
    GlslExportOptions eo;
    eo.passes = {"total"};
    for (size_t si = 0; si < a.scenes.size(); ++si)
        if (auto w = write_glsl_folder(a.scenes[si].scene, (exports / std::to_string(si)).string(), eo); !w)
            return Error{a.scenes[si].file + ": " + w.error().message};
    ShaderRunOptions ro = options.run;
    ro.passes = {"total"};
    for (const std::string& raw : folders)
        if (fs::create_directory(staged / raw, ec); ec) return Error{(staged / raw).string() + ": cannot create: " + ec.message()};
    if (go.on_listed) go.on_listed(folders.size());
    const std::vector<std::vector<ShaderRun>> runs = draw_class(a, submissions, folders, work, ro, options);
    // The staged folder holds this shard's students only: graded whole, as one shard of one.
    GradeOptions whole = go;
    whole.shard_index = 0;
    whole.shard_count = 1;
    whole.on_listed = nullptr;
    whole.one_program = true;  // one student's pair drew every scene
    auto graded = grade_class(a, staged.string(), whole);
    if (!graded) return graded.error();
    out.grades = std::move(*graded);
    for (const std::string& i : listed->others) out.grades.ignored.push_back(printable_text(i));
    std::sort(out.grades.ignored.begin(), out.grades.ignored.end());
    const std::vector<size_t> folder_of = student_folders(out.grades, folders);
    for (size_t i = 0; i < out.grades.students.size(); ++i) {
        StudentGrade& st = out.grades.students[i];
        out.passes.push_back(count_passes(st, out.visible));
        out.summaries.push_back(summary_line(out.passes.back()));
        if (folder_of[i] == kNoFolder) continue;
        for (size_t si = 0; si < st.scenes.size(); ++si) {
            const ShaderRun& r = runs[folder_of[i]][si];
            if (r.outcome == ShaderOutcome::rendered) continue;
            out.problems.push_back({st.id, a.scenes[si].name, r.outcome, r.message});
            // The report's "missing image" line, with the shaders' outcome as its reason.
            std::string why = std::string("not drawn: your shaders: ") + shader_outcome_name(r.outcome) + ": " + r.message;
            while (!why.empty() && (why.back() == '.' || why.back() == ' ')) why.pop_back();  // the feedback adds its own '.'
            for (SubmissionProblem& p : st.scenes[si].problems) {
                if (p.problem != ImageProblem::missing) continue;
                for (std::string& f : st.scenes[si].feedback)
                    if (f == p.message + ".") f = why + ".";
                p.message = why;
            }
        }
    }
    // "Which line is wrong" (probes.h): students whose shaders drew a scene but lost points on it.
    if (options.probes)
        if (auto p = probe_failing_students(out, submissions, folders, ro, (work / "probes").string(), options.grade.threads); !p) return p.error();
    return std::move(out);
}
}  // namespace

}  // namespace phongref
