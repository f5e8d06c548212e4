#include "grade/grade.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <set>

#include "raster/parallel.h"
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

// The diagnosis in words: a mistake is named only when it explains the image (diagnose.h), and
// every sentence gives its figure and where it was measured.
void diagnosis_lines(const SceneGrade& g, std::vector<std::string>& out) {
    const Diagnosis& d = *g.diagnosis;
    if (d.best.empty()) {
        out.push_back("Diagnosis: no mistake of phongref's catalogue changes this scene's image, so none is named.");
        return;
    }
    const std::string share = fmt("%.2f%%", 100 * d.share_outside), allowed = fmt("%.2f%%", 100 * d.share_tolerance);
    const std::string margin = fmt("%.3g", d.margin);
    if (d.diagnosed) {
        out.push_back("Diagnosis: your image lies inside the tolerance band of phongref's render with " +
                      std::string(d.pair ? "two mistakes" : "one mistake") + " injected (" + d.best_label + ") on all but " + share +
                      " of the compared surface (a mistake is named only within " + allowed + "), and it is " + margin +
                      "x nearer that render than the correct one. " + (d.pair ? "The mistakes:" : "The mistake:"));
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
        return;
    }
    std::string why = "Diagnosis: no known mistake explains your image. The nearest, " + d.best_label + ", leaves " + share +
                      " of the compared surface outside its tolerance band (a mistake is named only within " + allowed + ")";
    if (d.margin < kClearMargin) why += fmt(", and is only %.3gx nearer than the correct render (named from ", d.margin) + fmt("%gx)", kClearMargin);
    out.push_back(why + ".");
    out.push_back("Measured over the " + std::to_string(g.metrics.pixels_compared) + fmt(" compared pixels: rms difference %.3g", g.metrics.rmse) +
                  fmt(" from phongref's render, the largest %.3g", g.metrics.max_abs) +
                  fmt(" at pixel (%.0f, ", double(g.metrics.worst_x)) + fmt("%.0f).", double(g.metrics.worst_y)));
}

// What a student reads first: each problem with the image, each failed criterion's
// measurement, then the diagnosis.
std::vector<std::string> feedback_lines(const SceneGrade& g, const Scene& scene) {
    std::vector<std::string> out;
    for (const SubmissionProblem& p : g.problems) out.push_back(p.message + ".");
    if (!g.graded) {
        out.push_back("This image was not graded.");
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

// Diagnosis: the variants are rendered once for the scene, each compared with every image that
// failed a criterion (pending[k] set), whose student's diagnosis of scene si it sets.
void diagnose_scene(const Assignment& a, const AssignmentScene& scene, const SceneReference& ref, size_t si,
                    const std::vector<std::optional<Image>>& pending, int threads, ClassGrade& cls,
                    const std::function<void(const char*)>& lap) {
    std::vector<int> who;
    for (int k = 0; k < int(pending.size()); ++k)
        if (pending[size_t(k)]) who.push_back(k);
    if (!who.empty()) {
        const std::vector<Variant> singles = single_variants(scene.scene, a.shininess_factors);
        const std::vector<Variant> pairs = pair_variants(singles);
        // Every single mistake against every image that failed.
        std::vector<std::vector<double>> single_errors(singles.size(), std::vector<double>(who.size()));
        std::vector<std::vector<int64_t>> single_outside(singles.size(), std::vector<int64_t>(who.size()));
        // Each worker's renders reuse its own buffers (RenderContext, render.h).
        std::vector<RenderContext> contexts(size_t(std::max(1, threads)));
        parallel_for(int(singles.size()), threads, [&](int v, int worker) {
            const Band band = variant_band(scene.scene, singles[size_t(v)], a.encoding, contexts[size_t(worker)]);
            for (size_t w = 0; w < who.size(); ++w)
                single_errors[size_t(v)][w] = band_error(*pending[size_t(who[w])], band, ref.compared, &single_outside[size_t(v)][w]);
        });
        // Pairs only for an image its best single mistake leaves more than float slack of
        // error in (kBandSlack: an exact render of one mistake has none), and among those
        // only the pairs holding one of that image's two best single mistakes: a pair that
        // explains twice as well as every single one contains a good single one in practice,
        // and a class of single mistakes then costs no pair renders at all.
        std::vector<std::vector<double>> pair_errors(who.size(), std::vector<double>(pairs.size(), INFINITY));
        std::vector<std::vector<int64_t>> pair_outside(who.size(), std::vector<int64_t>(pairs.size(), -1));
        std::vector<std::vector<size_t>> wanted(pairs.size());  // per pair: the images (index into who)
        for (size_t w = 0; w < who.size(); ++w) {
            std::vector<size_t> order(singles.size());
            for (size_t v = 0; v < order.size(); ++v) order[v] = v;
            std::stable_sort(order.begin(), order.end(), [&](size_t x, size_t y) { return single_errors[x][w] < single_errors[y][w]; });
            if (order.empty() || single_errors[order[0]][w] <= kBandSlack) continue;
            for (size_t p = 0; p < pairs.size(); ++p)
                for (size_t t = 0; t < 2 && t < order.size(); ++t)
                    if ((pairs[p].mistakes.set & singles[order[t]].mistakes.set) == singles[order[t]].mistakes.set &&
                        (singles[order[t]].list[0] != Mistake::shininess_scaled ||
                         pairs[p].mistakes.shininess_factor == singles[order[t]].mistakes.shininess_factor)) {
                        wanted[p].push_back(w);
                        break;
                    }
        }
        std::vector<size_t> needed;
        for (size_t p = 0; p < pairs.size(); ++p)
            if (!wanted[p].empty()) needed.push_back(p);
        lap("singles");
        parallel_for(int(needed.size()), threads, [&](int k, int worker) {
            const size_t p = needed[size_t(k)];
            const Band band = variant_band(scene.scene, pairs[p], a.encoding, contexts[size_t(worker)]);
            for (size_t w : wanted[p])
                pair_errors[w][p] = band_error(*pending[size_t(who[w])], band, ref.compared, &pair_outside[w][p]);
        });
        const double tolerance = overall_tolerance(a.rubric);
        // The absolute test, against the best variant's band built as the correct render's.
        // Its 1-sample band (ranked on above) is contained in that one, so a share within the
        // tolerance there already passes: the full band is rendered only for the images it
        // does not settle, once per variant.
        std::vector<size_t> unsettled;
        std::vector<std::string> full_labels;
        std::vector<Mistakes> full_mistakes;
        for (size_t w = 0; w < who.size(); ++w) {
            std::vector<double> se, shares;
            for (size_t v = 0; v < singles.size(); ++v) {
                se.push_back(single_errors[v][w]);
                shares.push_back(outside_share(single_outside[v][w], ref.compared_pixels));
            }
            const double e0 = band_error(*pending[size_t(who[w])], ref.band, ref.compared);
            Diagnosis d = diagnose(e0, singles, se, pairs, pair_errors[w], shares, tolerance);
            int64_t outside = -1;
            for (size_t v = 0; v < singles.size() && outside < 0; ++v)
                if (singles[v].label == d.best_label) outside = single_outside[v][w];
            for (size_t p = 0; p < pairs.size() && outside < 0; ++p)
                if (pairs[p].label == d.best_label) outside = pair_outside[w][p];
            if (!d.best.empty()) {
                if (outside >= 0 && within_overall(outside_share(outside, ref.compared_pixels), tolerance)) {
                    explain(d, outside_share(outside, ref.compared_pixels), tolerance);
                } else {
                    unsettled.push_back(w);
                    if (std::find(full_labels.begin(), full_labels.end(), d.best_label) == full_labels.end())
                        full_labels.push_back(d.best_label), full_mistakes.push_back(d.best_mistakes);
                }
            }
            cls.students[size_t(who[w])].scenes[si].diagnosis = std::move(d);
        }
        std::vector<Band> full(full_labels.size());
        parallel_for(int(full_labels.size()), threads,
                     [&](int k, int) { full[size_t(k)] = tolerance_band(scene, full_mistakes[size_t(k)], a.encoding); });
        for (size_t w : unsettled) {
            Diagnosis& d = *cls.students[size_t(who[w])].scenes[si].diagnosis;
            const size_t k = size_t(std::find(full_labels.begin(), full_labels.end(), d.best_label) - full_labels.begin());
            const int64_t outside = count_outside_band(*pending[size_t(who[w])], full[k], ref.compared);
            explain(d, outside_share(outside, ref.compared_pixels), tolerance);
        }
        lap("pairs");
        // The continuous fits, for the images no discrete mistake explains (one that does is
        // already the answer within the absolute test's tolerance): each single-threaded, the
        // images in parallel, so the result is the same on any thread count.
        std::vector<size_t> unexplained;
        for (size_t w = 0; w < who.size(); ++w)
            if (!cls.students[size_t(who[w])].scenes[si].diagnosis->diagnosed) unexplained.push_back(w);
        const std::shared_ptr<const FitScene> fs = unexplained.empty() ? nullptr : prepare_fit_scene(scene, ref);
        parallel_for(int(unexplained.size()), threads, [&](int k, int worker) {
            const size_t w = unexplained[size_t(k)];
            SceneGrade& g = cls.students[size_t(who[w])].scenes[si];
            g.fit = fit_image(*fs, *pending[size_t(who[w])], &*g.diagnosis, tolerance, contexts[size_t(worker)]);
        });
        if (std::getenv("PHONGREF_GRADE_TIMES")) {  // the cost of a fit, for docs/grading.md "Fits"
            double sum = 0;
            int renders = 0;
            for (size_t w : unexplained) {
                sum += cls.students[size_t(who[w])].scenes[si].fit->seconds;
                renders += cls.students[size_t(who[w])].scenes[si].fit->renders;
            }
            std::fprintf(stderr, "grade: %s %zu fits, %.3f s of thread time, %d renders\n", scene.name.c_str(), unexplained.size(), sum, renders);
        }
        lap("fits");
    }
}
}  // namespace

namespace {

// The students of this shard, each with a printable id and a slug, and the folder each is read
// from; the class's other entries as `ignored`. The limits are checked here, before any work.
std::optional<Error> list_class(const Assignment& a, const std::string& submissions, const GradeOptions& options, ClassGrade& cls,
                                std::vector<std::string>& folders) {
    std::error_code ec;
    if (!fs::is_directory(submissions, ec)) return Error{submissions + ": not a folder of student folders"};
    struct Found {
        std::string id, raw, folder;  // printable id, the name's bytes, the folder's path
    };
    std::vector<Found> found;
    fs::directory_iterator it(submissions, ec), end;
    if (ec) return Error{submissions + ": cannot list: " + ec.message()};
    for (size_t entries = 0; it != end; it.increment(ec)) {
        if (ec) return Error{submissions + ": cannot list: " + ec.message()};
        if (++entries > kMaxSubmissionEntries)
            return Error{submissions + ": more than " + std::to_string(kMaxSubmissionEntries) +
                         " entries, the most a submissions folder may hold (docs/grading.md, \"Limits\")"};
        const std::string raw = it->path().filename().string();
        if (it->is_directory(ec)) found.push_back({printable_text(raw), raw, it->path().string()});
        else cls.ignored.push_back(printable_text(raw));
    }
    // In the order reports show the names (byte order of the printable id, as grade merge sorts),
    // two names that print alike in the order of their bytes.
    std::sort(found.begin(), found.end(), [](const Found& x, const Found& y) {
        return x.id != y.id ? x.id < y.id : x.raw < y.raw;
    });
    std::sort(cls.ignored.begin(), cls.ignored.end());
    std::set<std::string> slugs;
    for (size_t i = 0; i < found.size(); ++i) {
        if (int(i % size_t(options.shard_count)) != options.shard_index) continue;
        StudentGrade s;
        s.id = found[i].id;
        // Distinct names give distinct slugs but for a collision of two 64-bit hashes.
        for (unsigned salt = 0; s.slug.empty() || !slugs.insert(s.slug).second; ++salt) s.slug = slug_of(found[i].raw, salt);
        s.scenes.resize(a.scenes.size());
        cls.students.push_back(std::move(s));
        folders.push_back(found[i].folder);
    }
    if (int64_t(cls.students.size()) * a.width * a.height > kMaxHeldPixels)
        return Error{submissions + ": " + std::to_string(cls.students.size()) + " students at " + std::to_string(a.width) + "x" +
                     std::to_string(a.height) + " are more pixels than one run holds (" + std::to_string(kMaxHeldPixels) +
                     ", docs/grading.md, \"Limits\"): grade the class in shards (--shard I/N)"};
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
    const int threads = resolve_thread_count(options.threads);
    const int n = int(cls.students.size());
    std::error_code mk;
    if (!options.images_dir.empty()) {
        const fs::path images(options.images_dir);
        if (!fs::is_directory(images, mk)) fs::create_directories(images, mk);
        if (!mk) fs::create_directory(images / "reference", mk);
        for (const StudentGrade& st : cls.students)
            if (!mk) fs::create_directory(images / st.slug, mk);
        if (mk) return Error{options.images_dir + ": cannot create: " + mk.message()};
    }
    std::vector<std::string> write_errors(static_cast<size_t>(n));

    for (size_t si = 0; si < a.scenes.size(); ++si) {
        const AssignmentScene& scene = a.scenes[si];
        const bool times = std::getenv("PHONGREF_GRADE_TIMES") != nullptr;  // phase times on stderr, for profiling
        auto t0 = std::chrono::steady_clock::now();
        auto lap = [&](const char* what) {
            const auto t = std::chrono::steady_clock::now();
            if (times) std::fprintf(stderr, "grade: %s %s %.3f s\n", scene.name.c_str(), what, std::chrono::duration<double>(t - t0).count());
            t0 = t;
        };
        // The rubric measured on phongref's own render decides what the scene can measure.
        const SceneReference ref = make_reference(scene, a.encoding, a.rubric);
        lap("reference");
        // The possible points are the scene's, the same for every student of it whatever their
        // image: a criterion the reference cannot be measured on is out of everyone's total, and
        // one a student's image cannot be measured on fails (measure_criteria).
        double possible = 0;
        for (const CriterionResult& c : ref.on_reference)
            if (c.verdict != Verdict::not_measurable) possible += c.points;
        if (!options.images_dir.empty())
            if (auto w = write_image((fs::path(options.images_dir) / "reference" / (scene.name + ".png")).string(), ref.render.color); !w)
                return w.error();
        std::vector<std::optional<Image>> pending(size_t(n), std::nullopt);  // images to diagnose
        parallel_for(n, threads, [&](int k, int) {
            StudentGrade& st = cls.students[size_t(k)];
            SceneGrade& g = st.scenes[si];
            g.scene = scene.name;
            Submission sub = read_submission(submissions, folders[size_t(k)], scene, a);
            g.image_path = sub.path;
            g.problems = sub.problems;
            g.possible = possible;
            g.graded = gradable(sub, a);
            if (g.graded) {
                // White at a difference of 0.1 in linear light: a tenth of full scale. Without an
                // images folder no heat map is written, so none is made.
                const StudentPass pass = student_pass(ref, *sub.image, options.images_dir.empty() ? 0 : 10);
                g.criteria = measure_criteria(ref, *sub.image, a.rubric, &pass);
                bool failed = false;
                for (const CriterionResult& c : g.criteria) {
                    failed = failed || c.verdict == Verdict::fail;
                    g.score += c.score;
                }
                g.metrics = pass.metrics;
                if (!options.images_dir.empty()) {
                    const fs::path dir = fs::path(options.images_dir) / st.slug;
                    // An 8-bit RGB PNG is shown as handed in (copied, not decoded and encoded again).
                    const std::string preview = (dir / (scene.name + ".png")).string();
                    Expected<bool> w1 = true;
                    std::error_code ce;
                    if (!sub.linear_file && sub.problems.empty()) {
                        fs::copy_file(sub.path, preview, fs::copy_options::overwrite_existing, ce);
                        if (ce) w1 = Error{preview + ": cannot copy: " + ce.message()};
                    } else {
                        w1 = write_image(preview, *sub.image);
                    }
                    auto w2 = write_palette_png((dir / (scene.name + "_diff.png")).string(), sub.image->width(),
                                                sub.image->height(), pass.heat, heat_palette());
                    if (!w1) write_errors[size_t(k)] = w1.error().message;
                    else if (!w2) write_errors[size_t(k)] = w2.error().message;
                }
                if (failed) pending[size_t(k)] = std::move(*sub.image);
            }
        });
        lap("students");
        for (const std::string& e : write_errors)
            if (!e.empty()) return Error{e};
        diagnose_scene(a, scene, ref, si, pending, threads, cls, lap);
        for (int k = 0; k < n; ++k) {
            SceneGrade& g = cls.students[size_t(k)].scenes[si];
            g.feedback = feedback_lines(g, scene.scene);
            if (options.on_graded) options.on_graded(cls.students[size_t(k)], si);
        }
    }
    for (StudentGrade& s : cls.students) {
        for (const SceneGrade& g : s.scenes) {
            s.score += g.score;
            s.possible += g.possible;
        }
    }
    cls.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return cls;
}

}  // namespace phongref
