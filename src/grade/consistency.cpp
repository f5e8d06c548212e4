// check_names_across_scenes: a named mistake held to every other scene the same program drew.
// Not for: naming (grade_stages.h decides a scene's name from that scene alone).
#include "grade/consistency.h"

#include <algorithm>
#include <map>
#include <optional>

#include "base/parallel.h"
#include "grade/diagnose.h"
#include "grade/grade_stages.h"
#include "grade/submission.h"

namespace phongref {
namespace {

using Contradiction = Diagnosis::Contradiction;

// A variant some named scene of a student offers: its best, or one equally near.
struct Alternative {
    std::string label;
    Mistakes mistakes;
    std::vector<Mistake> list;
    std::vector<size_t> scenes;  // the scenes that offer it
};

// The named scene's variants: the best first, then those the scene cannot tell from it.
std::vector<Alternative> offered(const Diagnosis& d) {
    std::vector<Alternative> out{{d.best_label, d.best_mistakes, d.best, {}}};
    for (size_t i = 0; i < d.equally_labels.size() && i < d.equally_mistakes.size() && i < d.equally.size(); ++i)
        out.push_back({d.equally_labels[i], d.equally_mistakes[i], d.equally[i], {}});
    return out;
}

std::vector<Alternative> alternatives_of(const StudentGrade& st) {
    std::vector<Alternative> out;
    for (size_t s = 0; s < st.scenes.size(); ++s) {
        const std::optional<Diagnosis>& d = st.scenes[s].diagnosis;
        if (!d || !d->diagnosed) continue;
        for (Alternative& a : offered(*d)) {
            auto same = std::find_if(out.begin(), out.end(), [&](const Alternative& x) { return x.label == a.label; });
            if (same == out.end()) out.push_back(std::move(a)), same = out.end() - 1;
            same->scenes.push_back(s);
        }
    }
    return out;
}

// A scene whose image is evidence about the student's code: measured (graded, or barred by NaN
// alone and diagnosed), and not explained by a fitted number (which says the formula may be
// right and one of the material's numbers not).
bool usable_evidence(const SceneGrade& g) {
    if (!g.graded && !g.diagnosis) return false;
    return !(g.fit && g.fit->named);
}

// One test: student k's image of a scene against the render with one of k's alternatives.
struct Job {
    size_t student, alternative;
};

// The image fails the overall or outliers criterion against every form's full band of the
// variant: the nearest form's figures (the fewest pixels outside). nullopt where one form holds it.
std::optional<Contradiction> test_image(const Image& image, const SceneReference& ref, const std::vector<FullBand>& forms,
                                        double tolerance, double gross_tolerance) {
    std::optional<Contradiction> nearest;
    for (const FullBand& fb : forms) {
        Contradiction c;
        c.scene = ref.scene->name;
        c.share_outside = outside_share(count_outside_band(image, fb.band, ref.compared), ref.compared_pixels);
        c.share_tolerance = tolerance;
        c.gross_pixels = count_gross(image, fb.band, fb.unresolved, ref.compared, gross_tolerance).pixels;
        c.gross_tolerance = gross_tolerance;
        if (within_overall(c.share_outside, tolerance) && c.gross_pixels == 0) return std::nullopt;
        if (!nearest || c.share_outside < nearest->share_outside) nearest = c;
    }
    return nearest;
}

// Whether the variant draws scene t differently from the correct render at all: a variant of
// mistakes none of which can change the scene (mistake_changes_scene) draws the correct image
// bit for bit (docs/mistakes.md), and its full band is the reference's.
bool changes_scene(const Scene& scene, const Alternative& v) {
    RenderOptions o;
    o.mistakes = v.mistakes;
    for (Mistake m : v.list)
        if (mistake_changes_scene(scene, m, o)) return true;
    return false;
}

// Scene t's tests of the jobs `wanted` picks, each job's result in order (nullopt for the others).
// The reference is made once for the scene and each variant's bands once; a variant that
// cannot change the scene is tested against the reference's band, and the others' full bands
// are built only when some image leaves their ranking band.
template <class Wanted>
std::vector<std::optional<Contradiction>> test_scene(const Assignment& a, size_t t, const std::string& submissions,
                                                     const std::vector<std::string>& folders,
                                                     const std::vector<std::vector<Alternative>>& alternatives,
                                                     const std::vector<Job>& jobs, Wanted wanted) {
    const AssignmentScene& scene = a.scenes[t];
    std::vector<std::optional<Contradiction>> out(jobs.size());
    std::optional<SceneReference> ref;
    const double tolerance = overall_tolerance(a.rubric), gross_tolerance = outliers_tolerance(a.rubric);
    struct Bands {
        Band ranking;
        std::optional<std::vector<FullBand>> full;
    };
    std::map<std::string, Bands> bands;
    for (size_t j = 0; j < jobs.size(); ++j) {
        const Alternative& v = alternatives[jobs[j].student][jobs[j].alternative];
        if (!wanted(jobs[j], v)) continue;
        const Submission sub = read_submission(submissions, folders[jobs[j].student], scene, a);
        // Infinite pixels read as 0 would make up differences: no evidence.
        if (!sub.image || sub.infinite > 0) continue;
        if (!ref) ref = make_reference(scene, a.encoding, a.rubric);
        if (!changes_scene(scene.scene, v)) {
            out[j] = test_image(*sub.image, *ref, {FullBand{ref->band, ref->unresolved, 0}}, tolerance, gross_tolerance);
        } else {
            auto [it, fresh] = bands.try_emplace(v.label);
            if (fresh) it->second.ranking = variant_band(scene.scene, Variant{v.mistakes, v.list, v.label}, a.encoding);
            // Nothing outside the ranking band (the 1-sample render's, which every form's full
            // band contains): held without building the full bands.
            int64_t outside = 0;
            band_error(*sub.image, it->second.ranking, ref->compared, &outside);
            if (outside == 0) continue;
            if (!it->second.full) it->second.full = full_bands(scene, v.mistakes, a.encoding, ref->compared);
            out[j] = test_image(*sub.image, *ref, *it->second.full, tolerance, gross_tolerance);
        }
        if (out[j]) out[j]->label = v.label;
    }
    return out;
}

// d's best was ruled out and `e`, equally near on this scene, was not: e is named instead when
// it explains the student's image of the scene by the absolute test on its own.
bool promote(Diagnosis& d, const Alternative& e, const Assignment& a, size_t s, const std::string& submissions, const std::string& folder) {
    const AssignmentScene& scene = a.scenes[s];
    const Submission sub = read_submission(submissions, folder, scene, a);
    if (!sub.image) return false;
    const SceneReference ref = make_reference(scene, a.encoding, a.rubric);
    const std::vector<FullBand> forms = full_bands(scene, e.mistakes, a.encoding, ref.compared);
    std::vector<const FullBand*> pointers;
    for (const FullBand& f : forms) pointers.push_back(&f);
    Diagnosis probe = d;
    probe.best = e.list;
    probe.best_label = e.label;
    explain_by_forms(probe, *sub.image, pointers, mistake_forms(scene.scene, e.mistakes), ref, overall_tolerance(a.rubric),
                     outliers_tolerance(a.rubric));
    if (!probe.diagnosed) return false;
    d = std::move(probe);
    return true;
}

// The scene's diagnosis after its ruled-out variants: the equally near ones left out, and the
// best withdrawn, or replaced by the first equally near one left that explains the image.
void apply(Diagnosis& d, const std::map<std::string, Contradiction>& ruled_out, const std::vector<Alternative>& alternatives,
           const Assignment& a, size_t s, const std::string& submissions, const std::string& folder) {
    for (const Alternative& v : offered(d))
        if (auto r = ruled_out.find(v.label); r != ruled_out.end()) d.ruled_out.push_back(r->second);
    if (d.ruled_out.empty()) return;
    const bool best_out = ruled_out.count(d.best_label) > 0;
    std::vector<std::vector<Mistake>> equally;
    std::vector<std::string> labels;
    std::vector<Mistakes> mistakes;
    for (size_t i = 0; i < d.equally_labels.size(); ++i)
        if (!ruled_out.count(d.equally_labels[i]))
            equally.push_back(d.equally[i]), labels.push_back(d.equally_labels[i]), mistakes.push_back(d.equally_mistakes[i]);
    d.equally = std::move(equally), d.equally_labels = std::move(labels), d.equally_mistakes = std::move(mistakes);
    if (!best_out) return;
    d.diagnosed = false;
    for (size_t i = 0; i < d.equally_labels.size(); ++i) {
        auto e = std::find_if(alternatives.begin(), alternatives.end(), [&](const Alternative& x) { return x.label == d.equally_labels[i]; });
        Diagnosis candidate = d;
        candidate.equally.erase(candidate.equally.begin() + std::ptrdiff_t(i));
        candidate.equally_labels.erase(candidate.equally_labels.begin() + std::ptrdiff_t(i));
        candidate.equally_mistakes.erase(candidate.equally_mistakes.begin() + std::ptrdiff_t(i));
        if (e != alternatives.end() && promote(candidate, *e, a, s, submissions, folder)) {
            d = std::move(candidate);
            return;
        }
    }
}

}  // namespace

void check_names_across_scenes(const Assignment& a, const std::string& submissions, const std::vector<std::string>& folders,
                               std::vector<StudentGrade>& students, int threads) {
    std::vector<std::vector<Alternative>> alternatives(students.size());
    std::vector<std::vector<Job>> jobs(a.scenes.size());  // per scene tested
    for (size_t k = 0; k < students.size(); ++k) {
        alternatives[k] = alternatives_of(students[k]);
        for (size_t j = 0; j < alternatives[k].size(); ++j)
            for (size_t t = 0; t < students[k].scenes.size(); ++t) {
                const Alternative& v = alternatives[k][j];
                // A scene that names it (or offers it equally near) holds it already.
                if (std::find(v.scenes.begin(), v.scenes.end(), t) != v.scenes.end() || !usable_evidence(students[k].scenes[t])) continue;
                jobs[t].push_back({k, j});
            }
    }
    // Per student, each ruled-out variant with the first scene (in the assignment's order) that
    // rules it out. First the tests that need no render of the variant (scenes it cannot change),
    // then the others, only for the variants those left standing.
    std::vector<std::map<std::string, Contradiction>> ruled_out(students.size());
    std::vector<size_t> tested;
    for (size_t t = 0; t < jobs.size(); ++t)
        if (!jobs[t].empty()) tested.push_back(t);
    for (const bool cheap : {true, false}) {
        std::vector<std::vector<std::optional<Contradiction>>> results(a.scenes.size());
        parallel_for(int(tested.size()), threads, [&](int i, int) {
            const size_t t = tested[size_t(i)];
            const Scene& scene = a.scenes[t].scene;
            results[t] = test_scene(a, t, submissions, folders, alternatives, jobs[t], [&](const Job& job, const Alternative& v) {
                return !ruled_out[job.student].count(v.label) && cheap != changes_scene(scene, v);
            });
        });
        for (size_t t = 0; t < jobs.size(); ++t)
            for (size_t j = 0; j < jobs[t].size(); ++j)
                if (results[t][j]) ruled_out[jobs[t][j].student].try_emplace(results[t][j]->label, *results[t][j]);
    }
    std::vector<size_t> changed;
    for (size_t k = 0; k < students.size(); ++k)
        if (!ruled_out[k].empty()) changed.push_back(k);
    parallel_for(int(changed.size()), threads, [&](int i, int) {
        const size_t k = changed[size_t(i)];
        for (size_t s = 0; s < students[k].scenes.size(); ++s) {
            SceneGrade& g = students[k].scenes[s];
            if (!g.diagnosis || !g.diagnosis->diagnosed) continue;
            apply(*g.diagnosis, ruled_out[k], alternatives[k], a, s, submissions, folders[k]);
            if (!g.diagnosis->ruled_out.empty()) g.feedback = feedback_lines(g, a.scenes[s].scene);
        }
    });
}

}  // namespace phongref
