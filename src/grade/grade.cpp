#include "grade/grade.h"

#include "grade/grade_stages.h"
#include "grade/consistency.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <filesystem>
#include <map>
#include <set>

#include "base/parallel.h"
#include "scene/text_sanitize.h"

namespace phongref {

namespace fs = std::filesystem;

const StudentGrade* find_student(const ClassGrade& c, const std::string& id) {
    for (const StudentGrade& s : c.students)
        if (s.id == id) return &s;
    return nullptr;
}

std::string slug_of(const std::string& id, unsigned salt) {
    std::string s;
    size_t prefix = 0;  // the longest run of whole escapes within the hashed form's prefix
    constexpr size_t kPrefixBytes = kMaxSlugBytes - 2 - 16;
    for (size_t i = 0; i < id.size(); ++i) {
        const unsigned char c = static_cast<unsigned char>(id[i]);
        if (std::isalnum(c) || c == '-' || (c == '.' && i > 0)) {
            s += char(c);
        } else {
            char b[4];
            std::snprintf(b, sizeof b, "_%02x", c);
            s += b;
        }
        if (s.size() <= kPrefixBytes) prefix = s.size();
    }
    if (s.empty()) return "_";  // no folder is named "", but a slug must not be empty
    if (s.size() <= kMaxSlugBytes && salt == 0) return s;
    // FNV-1a, 64 bits (Fowler, Noll, Vo; IETF draft-eastlake-fnv): a stable hash of the bytes,
    // the same on every machine and shard, so a student's slug does not depend on the others.
    uint64_t h = 0xcbf29ce484222325ull;
    auto mix = [&](unsigned char c) { h = (h ^ c) * 0x100000001b3ull; };
    for (unsigned char c : id) mix(c);
    for (unsigned k = salt; k > 0; k >>= 8) mix(static_cast<unsigned char>(k & 0xff));
    char hex[20];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
    return s.substr(0, prefix) + "__" + hex;
}

namespace {

std::string fmt(const char* f, double a) {
    char b[256];  // the longest format here is under 100 characters before its figures
    std::snprintf(b, sizeof b, f, a);
    return b;
}

// A line of GradeOptions::on_phase_time: a scene's name (at most a path component's 255 bytes)
// and a few figures.
template <class... Args>
std::string fmt_line(const char* f, Args... args) {
    char b[512];
    std::snprintf(b, sizeof b, f, args...);
    return b;
}

// Why another scene of the same shaders rules a variant out, with its figures.
std::string ruled_out_words(const Diagnosis::Contradiction& c) {
    std::string there = fmt("%.3g%%", 100 * c.share_outside) + " of its compared surface (the overall criterion allows " +
                        fmt("%.3g%%", 100 * c.share_tolerance) + ")";
    if (c.gross_pixels > 0)
        there += " and " + std::to_string(c.gross_pixels) + (c.gross_pixels == 1 ? " pixel lies" : " pixels lie") +
                 fmt(" more than %g band widths outside it", c.gross_tolerance);
    return "But your shaders also drew " + c.scene + ", and there your image lies outside the band of phongref's render with " + c.label +
           " on " + there + ".";
}

// The diagnosis in words: a mistake is named only when it explains the image (diagnose.h), and
// every sentence gives its figure and where it was measured.
void diagnosis_lines(const SceneGrade& g, std::vector<std::string>& out) {
    const Diagnosis& d = *g.diagnosis;
    if (d.best.empty()) {
        out.push_back("Diagnosis: no mistake of phongref's catalogue changes this scene's image, so none is named.");
        return;
    }
    const std::string share = fmt("%.3g%%", 100 * d.share_outside), allowed = fmt("%.3g%%", 100 * d.share_tolerance);
    const std::string margin = fmt("%.3g", d.margin), widths = fmt("%g band widths", d.gross_tolerance);
    const std::string within = ", what phongref's own renders of that mistake at other sample positions leave, at least one pixel";
    // The measured holding of a variant named nothing for a reason the sentence goes on to give.
    const auto inside = [&](const std::string& variant) {
        return "Diagnosis: your image lies inside the tolerance band of phongref's render with " + variant + " on all but " + share +
               " of the compared surface and nowhere more than " + widths + " outside it, and it is " + margin +
               "x nearer that render than the correct one";
    };
    if (d.diagnosed) {
        out.push_back("Diagnosis: your image lies inside the tolerance band of phongref's render with " +
                      std::string(d.pair ? "two mistakes" : "one mistake") + " injected (" + d.best_label + ") on all but " + share +
                      " of the compared surface (a mistake is named only within " + allowed + within + ") and nowhere more than " + widths +
                      " outside it, and it is " + margin + "x nearer that render than the correct one. So your image is what " +
                      "phongref draws with " + (d.pair ? "these mistakes" : "this mistake") + "; a different bug that draws the same " +
                      "image on this scene cannot be told from it by this image. " + (d.pair ? "What phongref's render of each does:" : "What phongref's render of it does:"));
        // One description per mistake, each its own item.
        for (size_t i = 0; i < d.best.size(); ++i)
            out.push_back((d.pair ? std::to_string(i + 1) + ". " : std::string()) + std::string(mistake_name(d.best[i])) + ": " +
                          std::string(mistake_description(d.best[i])));
        if (!d.equally_labels.empty()) {
            std::string others;
            for (size_t i = 0; i < d.equally_labels.size() && i < 4; ++i) others += (i ? ", " : "") + d.equally_labels[i];
            out.push_back("On this scene " + others + " leave" + (d.equally_labels.size() == 1 ? "s" : "") +
                          " your image as far outside their bands (band error within 1%), so the scene cannot tell " +
                          (d.equally_labels.size() == 1 ? "it" : "them") + " apart from " + d.best_label + ".");
        }
        // Variants this scene could not tell from the name, which another scene of the same
        // shaders ruled out (check_names_across_scenes).
        for (const Diagnosis::Contradiction& c : d.ruled_out)
            out.push_back("This scene alone could not tell " + c.label + " from it. " + ruled_out_words(c) + " So " + c.label +
                          " is not what your shaders do.");
        return;
    }
    if (!d.diagnosed && !d.ruled_out.empty() && d.ruled_out[0].label == d.best_label) {
        out.push_back(inside(d.best_label) + ". " + ruled_out_words(d.ruled_out[0]) + " One program drew both, so " +
                      d.best_label + " does not account for what your shaders do, and no mistake is named.");
        for (size_t i = 1; i < d.ruled_out.size(); ++i)
            out.push_back("Of the mistakes this scene cannot tell from it, " + d.ruled_out[i].label + " is ruled out as well. " +
                          ruled_out_words(d.ruled_out[i]));
        return;
    }
    if (!d.undetermined_by.empty()) {
        out.push_back(inside(d.best_label) + ", but it lies as well inside the band of the render with " +
                      d.undetermined_by + ": the image cannot determine which, so no mistake is named.");
        return;
    }
    if (is_shininess_factor(d) && d.explains && d.margin >= kClearMargin) {
        out.push_back(inside("every shininess scaled (" + d.best_label + ")") +
                      ". A shininess is a number, so the fit below measures it rather than naming a factor.");
        return;
    }
    std::string why = "Diagnosis: no known mistake explains your image. The nearest, " + d.best_label + ", leaves " + share +
                      " of the compared surface outside its tolerance band (a mistake is named only within " + allowed + within + ")";
    if (d.gross_pixels > 0)
        why += ", " + std::to_string(d.gross_pixels) + (d.gross_pixels == 1 ? " pixel lies" : " pixels lie") + " more than " + widths +
               fmt(" outside it (the farthest %.3g; named only with none)", d.gross_farthest);
    if (d.margin < kClearMargin) why += fmt(", and is only %.3gx nearer than the correct render (named from ", d.margin) + fmt("%gx)", kClearMargin);
    out.push_back(why + ".");
    out.push_back("Measured over the " + std::to_string(g.metrics.pixels_compared) + fmt(" compared pixels: rms difference %.3g", g.metrics.rmse) +
                  fmt(" from phongref's render, the largest %.3g", g.metrics.max_abs) +
                  fmt(" at pixel (%.0f, ", double(g.metrics.worst_x)) + fmt("%.0f).", double(g.metrics.worst_y)));
}

}  // namespace

std::vector<std::string> feedback_lines(const SceneGrade& g, const Scene& scene) {
    std::vector<std::string> out;
    for (const SubmissionProblem& p : g.problems) out.push_back(p.message + ".");
    if (!g.graded) {
        out.push_back("This image was not graded.");
        // An image barred by its NaN or infinite pixels alone is still diagnosed (grade_image).
        if (g.diagnosis) diagnosis_lines(g, out);
        return out;
    }
    for (const CriterionResult& c : g.criteria)
        if (c.verdict == Verdict::fail) out.push_back(std::string(criterion_name(c.kind)) + ": " + c.reason + ".");
    if (g.diagnosis) diagnosis_lines(g, out);
    if (g.fit)
        for (std::string& line : fit_sentences(*g.fit, scene)) out.push_back(std::move(line));
    if (out.empty()) out.push_back("Every criterion passed.");
    return out;
}

// ---- the diagnosis of one scene, in stages ---------------------------------------------------

std::vector<std::vector<size_t>> wanted_pairs(const std::vector<Variant>& singles, const std::vector<Variant>& pairs,
                                              const VariantErrors& single) {
    std::vector<std::vector<size_t>> wanted(pairs.size());
    const size_t images = single.error.empty() ? 0 : single.error[0].size();
    for (size_t w = 0; w < images; ++w) {
        std::vector<size_t> order(singles.size());
        for (size_t v = 0; v < order.size(); ++v) order[v] = v;
        std::stable_sort(order.begin(), order.end(), [&](size_t x, size_t y) { return single.error[x][w] < single.error[y][w]; });
        if (order.empty() || single.error[order[0]][w] <= kBandSlack) continue;
        for (size_t p = 0; p < pairs.size(); ++p)
            for (size_t t = 0; t < 2 && t < order.size(); ++t)
                if ((pairs[p].mistakes.set & singles[order[t]].mistakes.set) == singles[order[t]].mistakes.set &&
                    (singles[order[t]].list[0] != Mistake::shininess_scaled ||
                     pairs[p].mistakes.shininess_factor == singles[order[t]].mistakes.shininess_factor)) {
                    wanted[p].push_back(w);
                    break;
                }
    }
    return wanted;
}

namespace {

// Every single mistake's 1-sample band against every image that failed (one render per variant,
// the variants in parallel on the workers' contexts).
VariantErrors rank_singles(const DiagnosisInputs& in, const std::vector<Variant>& singles, std::vector<RenderContext>& contexts) {
    VariantErrors out;
    out.error.assign(singles.size(), std::vector<double>(in.images.size()));
    out.outside.assign(singles.size(), std::vector<int64_t>(in.images.size()));
    parallel_for(int(singles.size()), in.threads, [&](int v, int worker) {
        const Band band = variant_band(in.scene->scene, singles[size_t(v)], in.encoding, contexts[size_t(worker)]);
        for (size_t w = 0; w < in.images.size(); ++w)
            out.error[size_t(v)][w] = band_error(*in.images[w], band, in.ref->compared, &out.outside[size_t(v)][w]);
    });
    return out;
}

// The pairs wanted_pairs chose, each rendered once and compared with the images that want it;
// per image and pair (the transpose of VariantErrors), INFINITY and -1 where not compared.
VariantErrors rank_pairs(const DiagnosisInputs& in, const std::vector<Variant>& pairs, const std::vector<std::vector<size_t>>& wanted,
                         std::vector<RenderContext>& contexts) {
    VariantErrors out;
    out.error.assign(in.images.size(), std::vector<double>(pairs.size(), INFINITY));
    out.outside.assign(in.images.size(), std::vector<int64_t>(pairs.size(), -1));
    std::vector<size_t> needed;
    for (size_t p = 0; p < pairs.size(); ++p)
        if (!wanted[p].empty()) needed.push_back(p);
    parallel_for(int(needed.size()), in.threads, [&](int k, int worker) {
        const size_t p = needed[size_t(k)];
        const Band band = variant_band(in.scene->scene, pairs[p], in.encoding, contexts[size_t(worker)]);
        for (size_t w : wanted[p]) out.error[w][p] = band_error(*in.images[w], band, in.ref->compared, &out.outside[w][p]);
    });
    return out;
}

}  // namespace

std::vector<FullBand> full_bands(const AssignmentScene& scene, const Mistakes& mistakes, Encoding encoding, const Image& compared) {
    std::vector<FullBand> out;
    for (const Mistakes& form : mistake_forms(scene.scene, mistakes)) out.push_back(full_band(scene, form, encoding, compared));
    return out;
}

// One form's explanation is enough (grade_stages.h).
void explain_by_forms(Diagnosis& d, const Image& image, const std::vector<const FullBand*>& forms,
                      const std::vector<Mistakes>& form_mistakes, const SceneReference& ref, double tolerance, double gross_tolerance) {
    std::optional<Diagnosis> chosen;
    for (size_t i = 0; i < forms.size(); ++i) {
        const FullBand& fb = *forms[i];
        Diagnosis probe = d;
        probe.best_mistakes = form_mistakes[i];
        explain(probe, outside_share(count_outside_band(image, fb.band, ref.compared), ref.compared_pixels),
                naming_share(fb.sampling_share, ref.compared_pixels, tolerance),
                count_gross(image, fb.band, fb.unresolved, ref.compared, gross_tolerance), gross_tolerance);
        if (!chosen || (probe.explains && !chosen->explains) ||
            (probe.explains == chosen->explains && probe.share_outside < chosen->share_outside))
            chosen = std::move(probe);
    }
    if (chosen) d = std::move(*chosen);
}

namespace {

// A mistake that replaces a coefficient by a number (ks-ignored: the specular's coefficient is 1
// where ks was asked) is determined by the image only when the image tells that number from the
// other coefficients a shader has in the same place: the material's ka, kd and ke, the lines a
// student writes in place of ks (kd-on-specular, docs/grading.md "Rates on shader submissions").
// Each such render that differs from the variant's (a coefficient that is 1 on every used material
// draws the variant's very image, and ks the correct one, which the margin already separates) and
// explains the image by the same absolute test leaves the mistake undetermined. The band admits a
// one-pixel shift, and where the specular changes faster than its scale's difference between
// neighbouring pixels (a small highlight at 64 x 64) it holds both renders.
struct CoefficientAlternative {
    std::string description;
    AssignmentScene scene;
};

std::vector<CoefficientAlternative> coefficient_alternatives(const AssignmentScene& scene, const Diagnosis& d) {
    std::vector<CoefficientAlternative> out;
    if (!d.diagnosed || !d.best_mistakes.has(Mistake::ks_ignored)) return out;
    const Rgbd one{1, 1, 1};
    const std::pair<const char*, Rgbd Material::*> in_place[] = {{"ka", &Material::ka}, {"kd", &Material::kd}, {"ke", &Material::ke}};
    for (const auto& [name, k] : in_place) {
        bool other = false, not_ks = false;
        for (const Material& m : scene.scene.materials) other |= !(m.*k == one), not_ks |= !(m.*k == m.ks);
        if (!other || !not_ks) continue;
        CoefficientAlternative a{std::string("the material's ") + name + " in place of ks", scene};
        for (Material& m : a.scene.scene.materials) m.ks = m.*k;
        for (Scene& s : a.scene.alternatives) for (Material& m : s.materials) m.ks = m.*k;
        out.push_back(std::move(a));
    }
    return out;
}

// Sets undetermined_by (and names nothing) where an alternative coefficient explains the image
// as well as the named variant, by explain()'s test against that render's full band.
void check_coefficients(const DiagnosisInputs& in, std::vector<Diagnosis>& out, double tolerance, double gross_tolerance) {
    const SceneReference& ref = *in.ref;
    // By variant and alternative, each form's: rendered once per scene.
    std::map<std::string, std::pair<std::vector<Mistakes>, std::vector<FullBand>>> bands;
    for (size_t w = 0; w < in.images.size(); ++w) {
        Diagnosis& d = out[w];
        for (const CoefficientAlternative& a : coefficient_alternatives(*in.scene, d)) {
            const std::string key = d.best_label + "|" + a.description;
            if (!bands.count(key)) {
                Mistakes rest = d.best_mistakes;
                rest.remove(Mistake::ks_ignored);
                bands[key] = {mistake_forms(a.scene.scene, rest), full_bands(a.scene, rest, in.encoding, ref.compared)};
            }
            const auto& [forms, fbs] = bands[key];
            std::vector<const FullBand*> pointers;
            for (const FullBand& fb : fbs) pointers.push_back(&fb);
            Diagnosis probe;
            probe.margin = d.margin;
            probe.best = d.best;
            explain_by_forms(probe, *in.images[w], pointers, forms, ref, tolerance, gross_tolerance);
            if (!probe.explains) continue;
            d.undetermined_by = a.description;
            d.diagnosed = false;
            break;
        }
    }
}

}  // namespace

std::vector<Diagnosis> decide_diagnoses(const DiagnosisInputs& in, const std::vector<Variant>& singles, const VariantErrors& single,
                                        const std::vector<Variant>& pairs, const VariantErrors& pair) {
    const SceneReference& ref = *in.ref;
    const double tolerance = overall_tolerance(in.rubric), gross_tolerance = outliers_tolerance(in.rubric);
    std::vector<Diagnosis> out;
    std::vector<std::string> full_labels;  // the best variants of this scene's images, once each
    std::vector<Mistakes> full_mistakes;
    for (size_t w = 0; w < in.images.size(); ++w) {
        std::vector<double> se, shares;
        for (size_t v = 0; v < singles.size(); ++v) {
            se.push_back(single.error[v][w]);
            shares.push_back(outside_share(single.outside[v][w], ref.compared_pixels));
        }
        const double e0 = band_error(*in.images[w], ref.band, ref.compared);
        Diagnosis d = diagnose(e0, singles, se, pairs, pair.error[w], shares, tolerance);
        if (!d.best.empty() && std::find(full_labels.begin(), full_labels.end(), d.best_label) == full_labels.end())
            full_labels.push_back(d.best_label), full_mistakes.push_back(d.best_mistakes);
        out.push_back(std::move(d));
    }
    // The absolute test, against the best variant's band built as the correct render's, for each
    // form the variant takes on this scene (mistake_forms), all of them in parallel.
    std::vector<std::pair<size_t, Mistakes>> jobs;  // (index in full_labels, form)
    for (size_t k = 0; k < full_mistakes.size(); ++k)
        for (const Mistakes& form : mistake_forms(in.scene->scene, full_mistakes[k])) jobs.push_back({k, form});
    std::vector<FullBand> full(jobs.size());
    parallel_for(int(jobs.size()), in.threads,
                 [&](int j, int) { full[size_t(j)] = full_band(*in.scene, jobs[size_t(j)].second, in.encoding, ref.compared); });
    for (size_t w = 0; w < in.images.size(); ++w) {
        Diagnosis& d = out[w];
        if (d.best.empty()) continue;
        const size_t k = size_t(std::find(full_labels.begin(), full_labels.end(), d.best_label) - full_labels.begin());
        std::vector<const FullBand*> forms;
        std::vector<Mistakes> form_mistakes;
        for (size_t j = 0; j < jobs.size(); ++j)
            if (jobs[j].first == k) forms.push_back(&full[j]), form_mistakes.push_back(jobs[j].second);
        explain_by_forms(d, *in.images[w], forms, form_mistakes, ref, tolerance, gross_tolerance);
    }
    check_coefficients(in, out, tolerance, gross_tolerance);
    return out;
}

namespace {

// The time of each phase of a scene since the last, for GradeOptions::on_phase_time.
struct PhaseClock {
    const GradeOptions* options;
    const std::string* scene;
    std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
    void lap(const char* what) {
        const auto t = std::chrono::steady_clock::now();
        if (options->on_phase_time)
            options->on_phase_time(fmt_line("grade: %s %s %.3f s", scene->c_str(), what, std::chrono::duration<double>(t - t0).count()));
        t0 = t;
    }
};

// The continuous fits, for the images no discrete mistake explains (one that does is already
// the answer within the absolute test's tolerance): each single-threaded, the images in
// parallel, so the result is the same on any thread count.
void fit_unexplained(const DiagnosisInputs& in, std::vector<Diagnosis>& diagnoses, std::vector<RenderContext>& contexts,
                     std::vector<std::optional<FitReport>>& fits, const GradeOptions& options) {
    std::vector<size_t> unexplained;
    for (size_t w = 0; w < diagnoses.size(); ++w)
        if (!diagnoses[w].diagnosed) unexplained.push_back(w);
    const std::shared_ptr<const FitScene> fs = unexplained.empty() ? nullptr : prepare_fit_scene(*in.scene, *in.ref);
    const double tolerance = overall_tolerance(in.rubric), gross_tolerance = outliers_tolerance(in.rubric);
    parallel_for(int(unexplained.size()), in.threads, [&](int k, int worker) {
        const size_t w = unexplained[size_t(k)];
        fits[w] = fit_image(*fs, *in.images[w], &diagnoses[w], tolerance, gross_tolerance, contexts[size_t(worker)]);
        // A shininess factor the fit could not measure (Gouraud or flat shading, say) is named
        // as the discrete variant after all: it explains the image.
        Diagnosis& d = diagnoses[w];
        const bool fitted = fits[w]->named && fits[w]->tried[*fits[w]->named].group == FitGroup::shininess;
        if (is_shininess_factor(d) && d.explains && d.margin >= kClearMargin && !fitted) {
            d.diagnosed = true;
            fits[w].reset();
        }
    });
    if (options.on_phase_time) {  // the cost of a fit, for docs/grading.md "Fits"
        double sum = 0;
        int renders = 0;
        for (size_t w : unexplained)
            if (fits[w]) sum += fits[w]->seconds, renders += fits[w]->renders;
        options.on_phase_time(fmt_line("grade: %s %zu fits, %.3f s of thread time, %d renders", in.scene->name.c_str(),
                                       unexplained.size(), sum, renders));
    }
}

// Diagnosis: the variants are rendered once for the scene, each compared with every image that
// failed a criterion (pending[k] set), whose student's diagnosis and fit of scene si it sets.
void diagnose_scene(const Assignment& a, const AssignmentScene& scene, const SceneReference& ref, size_t si,
                    const std::vector<std::optional<Image>>& pending, int threads, ClassGrade& cls, PhaseClock& clock,
                    const GradeOptions& options) {
    DiagnosisInputs in{&scene, &ref, a.encoding, a.rubric, threads, {}};
    std::vector<int> who;  // the students the images are of
    for (int k = 0; k < int(pending.size()); ++k)
        if (pending[size_t(k)]) who.push_back(k), in.images.push_back(&*pending[size_t(k)]);
    if (who.empty()) return;
    // Each worker's renders reuse its own buffers (RenderContext, render.h).
    std::vector<RenderContext> contexts(size_t(std::max(1, threads)));
    const std::vector<Variant> singles = single_variants(scene.scene, a.shininess_factors);
    const std::vector<Variant> pairs = pair_variants(singles);
    const VariantErrors single = rank_singles(in, singles, contexts);
    const std::vector<std::vector<size_t>> wanted = wanted_pairs(singles, pairs, single);
    clock.lap("singles");
    const VariantErrors pair = rank_pairs(in, pairs, wanted, contexts);
    std::vector<Diagnosis> diagnoses = decide_diagnoses(in, singles, single, pairs, pair);
    clock.lap("pairs");
    std::vector<std::optional<FitReport>> fits(who.size());
    fit_unexplained(in, diagnoses, contexts, fits, options);
    clock.lap("fits");
    for (size_t w = 0; w < who.size(); ++w) {
        SceneGrade& g = cls.students[size_t(who[w])].scenes[si];
        g.diagnosis = std::move(diagnoses[w]);
        g.fit = std::move(fits[w]);
    }
}

}  // namespace

// ---- listing the class and grading its images ------------------------------------------------

Expected<SubmissionEntries> list_submissions(const std::string& submissions) {
    std::error_code ec;
    if (!fs::is_directory(submissions, ec)) return Error{submissions + ": not a folder of student folders"};
    SubmissionEntries out;
    fs::directory_iterator it(submissions, ec), end;
    if (ec) return Error{submissions + ": cannot list: " + ec.message()};
    for (size_t entries = 0; it != end; it.increment(ec)) {
        if (ec) return Error{submissions + ": cannot list: " + ec.message()};
        if (++entries > kMaxSubmissionEntries)
            return Error{submissions + ": more than " + std::to_string(kMaxSubmissionEntries) +
                         " entries, the most a submissions folder may hold (docs/grading.md, \"Limits\")"};
        std::string raw = it->path().filename().string();
        (it->is_directory(ec) ? out.folders : out.others).push_back(std::move(raw));
    }
    return out;
}

std::vector<std::string> shard_folders(const SubmissionEntries& entries, int shard_index, int shard_count) {
    std::vector<std::pair<std::string, std::string>> found;  // printable id, the name's bytes
    for (const std::string& raw : entries.folders) found.push_back({printable_text(raw), raw});
    // In the order reports show the names (byte order of the printable id, as grade merge sorts),
    // two names that print alike in the order of their bytes.
    std::sort(found.begin(), found.end());
    std::vector<std::string> out;
    for (size_t i = 0; i < found.size(); ++i)
        if (shard_count > 0 && int(i % size_t(shard_count)) == shard_index) out.push_back(found[i].second);
    return out;
}

namespace {

// The students of this shard, each with a printable id and a slug, and the folder each is read
// from; the class's other entries as `ignored`. The limits are checked here, before any work.
std::optional<Error> list_class(const Assignment& a, const std::string& submissions, const GradeOptions& options, ClassGrade& cls,
                                std::vector<std::string>& folders) {
    auto entries = list_submissions(submissions);
    if (!entries) return entries.error();
    for (const std::string& raw : entries->others) cls.ignored.push_back(printable_text(raw));
    std::sort(cls.ignored.begin(), cls.ignored.end());
    std::set<std::string> slugs;
    for (const std::string& raw : shard_folders(*entries, options.shard_index, options.shard_count)) {
        StudentGrade s;
        s.id = printable_text(raw);
        // Distinct names give distinct slugs but for a collision of two 64-bit hashes.
        for (unsigned salt = 0; s.slug.empty() || !slugs.insert(s.slug).second; ++salt) s.slug = slug_of(raw, salt);
        s.scenes.resize(a.scenes.size());
        cls.students.push_back(std::move(s));
        folders.push_back((fs::path(submissions) / raw).string());
    }
    if (int64_t(cls.students.size()) * a.width * a.height > kMaxHeldPixels)
        return Error{submissions + ": " + std::to_string(cls.students.size()) + " students at " + std::to_string(a.width) + "x" +
                     std::to_string(a.height) + " are more pixels than one run holds (" + std::to_string(kMaxHeldPixels) +
                     ", docs/grading.md, \"Limits\"): grade the class in shards (--shard I/N)"};
    return std::nullopt;
}

// The images folder, with reference/ and one folder per student (GradeOptions::images_dir).
std::optional<Error> make_image_folders(const std::string& images_dir, const std::vector<StudentGrade>& students) {
    if (images_dir.empty()) return std::nullopt;
    std::error_code mk;
    const fs::path images(images_dir);
    if (!fs::is_directory(images, mk)) fs::create_directories(images, mk);
    if (!mk) fs::create_directory(images / "reference", mk);
    for (const StudentGrade& st : students)
        if (!mk) fs::create_directory(images / st.slug, mk);
    if (mk) return Error{images_dir + ": cannot create: " + mk.message()};
    return std::nullopt;
}

// The preview of the image as handed in and its heat map, into `folder`; the error, if any.
std::string write_student_images(const Submission& sub, const StudentPass& pass, const std::string& folder, const std::string& scene) {
    const fs::path dir(folder);
    // An 8-bit RGB PNG is shown as handed in (copied, not decoded and encoded again).
    const std::string preview = (dir / (scene + ".png")).string();
    Expected<bool> w1 = true;
    std::error_code ce;
    if (!sub.linear_file && sub.problems.empty()) {
        fs::copy_file(sub.path, preview, fs::copy_options::overwrite_existing, ce);
        if (ce) w1 = Error{preview + ": cannot copy: " + ce.message()};
    } else {
        w1 = write_image(preview, *sub.image);
    }
    auto w2 = write_palette_png((dir / (scene + "_diff.png")).string(), sub.image->width(), sub.image->height(), pass.heat,
                                heat_palette());
    if (!w1) return w1.error().message;
    if (!w2) return w2.error().message;
    return "";
}

}  // namespace

double possible_points(const SceneReference& ref) {
    double possible = 0;
    for (const CriterionResult& c : ref.on_reference)
        if (c.verdict != Verdict::not_measurable) possible += c.points;
    return possible;
}

namespace {

// NaN and infinities: a NaN is what a window shows black and what phongref's variants draw black
// (specular-unclamped), so 0 is its reading; an infinity is kept as itself (Submission::
// with_infinities), which only a render drawing that infinity there holds (measure.h,
// excess_beyond_finite): read as 0, +inf made an ambient-only variant hold a light-unnormalised
// image whose lit pixels were +inf (the shader class's example hidden-1, docs/grading.md).
bool only_nonfinite_bars(const Submission& s, const Assignment& a) {
    if (!s.image) return false;
    bool nonfinite = false;
    for (const SubmissionProblem& p : s.problems) {
        if (a.rule(p.problem) != ProblemRule::zero) continue;
        if (p.problem != ImageProblem::nonfinite) return false;
        nonfinite = true;
    }
    return nonfinite;
}

}  // namespace

ImageGrade grade_image(const SceneReference& ref, const Assignment& a, Submission sub, double possible, const std::string& image_folder) {
    ImageGrade out;
    SceneGrade& g = out.grade;
    g.scene = ref.scene->name;
    g.image_path = sub.path;
    g.problems = sub.problems;
    g.possible = possible;
    g.graded = gradable(sub, a);
    if (!g.graded) {
        // An image whose only bar to grading is NaN or infinite pixels (the `nonfinite` rule
        // "zero") scores 0, but it is still evidence of what the student's shader draws: read
        // with NaN as 0, as an 8-bit window shows NaN and as phongref's variants draw
        // specular-unclamped's NaN, and infinities kept, it goes on to the diagnosis
        // (docs/grading.md, "Problems").
        // As for a graded image, only one that fails a criterion is diagnosed; the criteria
        // decide that and are not kept, since the rule gives the scene no points.
        if (only_nonfinite_bars(sub, a)) {
            Image& seen = sub.with_infinities ? *sub.with_infinities : *sub.image;
            const StudentPass pass = student_pass(ref, seen, 0);
            bool failed = false;
            for (const CriterionResult& c : measure_criteria(ref, seen, a.rubric, &pass)) failed = failed || c.verdict == Verdict::fail;
            if (failed) g.metrics = pass.metrics, out.pending = std::move(seen);
        }
        return out;
    }
    // White at a difference of 0.1 in linear light: a tenth of full scale. Without an images
    // folder no heat map is written, so none is made.
    const StudentPass pass = student_pass(ref, *sub.image, image_folder.empty() ? 0 : 10);
    g.criteria = measure_criteria(ref, *sub.image, a.rubric, &pass);
    bool failed = false;
    for (const CriterionResult& c : g.criteria) {
        failed = failed || c.verdict == Verdict::fail;
        g.score += c.score;
    }
    g.metrics = pass.metrics;
    if (!image_folder.empty()) out.write_error = write_student_images(sub, pass, image_folder, ref.scene->name);
    // The diagnosis sees infinities as themselves, the criteria above the values as graded (0).
    if (failed) out.pending = std::move(sub.with_infinities ? *sub.with_infinities : *sub.image);
    return out;
}

namespace {

// Scene si for every student of the class: the reference, each image's criteria (the students
// in parallel), the diagnosis of those that failed, and the feedback.
std::optional<Error> grade_scene(const Assignment& a, size_t si, const std::string& submissions, const std::vector<std::string>& folders,
                                 const GradeOptions& options, int threads, ClassGrade& cls) {
    const AssignmentScene& scene = a.scenes[si];
    PhaseClock clock{&options, &scene.name};
    // The rubric measured on phongref's own render decides what the scene can measure.
    const SceneReference ref = make_reference(scene, a.encoding, a.rubric);
    clock.lap("reference");
    // The possible points are the scene's, the same for every student of it whatever their
    // image: a criterion the reference cannot be measured on is out of everyone's total, and
    // one a student's image cannot be measured on fails (measure_criteria).
    const double possible = possible_points(ref);
    if (!options.images_dir.empty())
        if (auto w = write_image((fs::path(options.images_dir) / "reference" / (scene.name + ".png")).string(), ref.render.color); !w)
            return w.error();
    const int n = int(cls.students.size());
    std::vector<std::string> write_errors(static_cast<size_t>(n));
    std::vector<std::optional<Image>> pending(size_t(n), std::nullopt);  // images to diagnose
    parallel_for(n, threads, [&](int k, int) {
        StudentGrade& st = cls.students[size_t(k)];
        const std::string folder = options.images_dir.empty() ? "" : (fs::path(options.images_dir) / st.slug).string();
        ImageGrade ig = grade_image(ref, a, read_submission(submissions, folders[size_t(k)], scene, a), possible, folder);
        st.scenes[si] = std::move(ig.grade);
        write_errors[size_t(k)] = std::move(ig.write_error);
        pending[size_t(k)] = std::move(ig.pending);
    });
    clock.lap("students");
    for (const std::string& e : write_errors)
        if (!e.empty()) return Error{e};
    diagnose_scene(a, scene, ref, si, pending, threads, cls, clock, options);
    for (int k = 0; k < n; ++k) {
        SceneGrade& g = cls.students[size_t(k)].scenes[si];
        g.feedback = feedback_lines(g, scene.scene);
        if (options.on_graded) options.on_graded(cls.students[size_t(k)], si);
    }
    return std::nullopt;
}

}  // namespace

Expected<ClassGrade> grade_class(const Assignment& a, const std::string& submissions, const GradeOptions& options) {
    const auto start = std::chrono::steady_clock::now();
    if (options.shard_count < 1 || options.shard_index < 0 || options.shard_index >= options.shard_count)
        return Error{"--shard: expected I/N with 0 <= I < N"};
    ClassGrade cls;
    std::vector<std::string> folders;
    if (auto e = list_class(a, submissions, options, cls, folders)) return *e;
    if (options.on_listed) options.on_listed(cls.students.size());
    if (auto e = make_image_folders(options.images_dir, cls.students)) return *e;
    const int threads = resolve_thread_count(options.threads);
    for (size_t si = 0; si < a.scenes.size(); ++si)
        if (auto e = grade_scene(a, si, submissions, folders, options, threads, cls)) return *e;
    if (options.one_program) {
        const std::string every = "(every scene)";
        PhaseClock clock{&options, &every};
        check_names_across_scenes(a, submissions, folders, cls.students, threads);
        clock.lap("names-across-scenes");
    }
    for (StudentGrade& s : cls.students)
        for (const SceneGrade& g : s.scenes) {
            s.score += g.score;
            s.possible += g.possible;
        }
    cls.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return cls;
}

}  // namespace phongref
