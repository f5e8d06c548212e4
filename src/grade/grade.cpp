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
    char b[64];
    std::snprintf(b, sizeof b, f, a);
    return b;
}

// What a student reads first: each problem with the image, each failed criterion's reason,
// then the diagnosis with its margin.
std::vector<std::string> feedback_lines(const SceneGrade& g) {
    std::vector<std::string> out;
    for (const SubmissionProblem& p : g.problems) out.push_back(p.message + ".");
    if (!g.graded) {
        out.push_back("This image was not graded.");
        return out;
    }
    for (const CriterionResult& c : g.criteria)
        if (c.verdict == Verdict::fail) out.push_back(std::string(criterion_name(c.kind)) + ": " + c.reason + ".");
    if (g.diagnosis && g.diagnosis->diagnosed) {
        const Diagnosis& d = *g.diagnosis;
        std::string what;
        for (size_t i = 0; i < d.best.size(); ++i)
            what += (i ? " and " : "") + std::string(mistake_description(d.best[i]));
        out.push_back("Diagnosis: your image matches phongref's render with " + std::string(d.pair ? "two mistakes" : "one mistake") +
                      " injected (" + d.best_label + ", " + fmt("%.1f", d.margin) + "x closer than to the correct render): " + what);
        if (!d.equally_labels.empty()) {
            std::string others;
            for (size_t i = 0; i < d.equally_labels.size() && i < 4; ++i) others += (i ? ", " : "") + d.equally_labels[i];
            out.push_back("This scene cannot tell that apart from " + others + ", which give the same image.");
        }
    } else if (g.diagnosis) {
        out.push_back("No common mistake explains the differences clearly (the closest, " + g.diagnosis->best_label + ", only " +
                      fmt("%.2f", g.diagnosis->margin) + "x closer than the correct render).");
    }
    if (out.empty()) out.push_back("Every criterion passed.");
    return out;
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
        const SceneReference ref = make_reference(scene, a.encoding);
        lap("reference");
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
            for (const Criterion& c : a.rubric) g.possible += c.points;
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
                // A criterion that cannot be measured on this scene takes its points out of the
                // possible total rather than giving or taking them.
                for (const CriterionResult& c : g.criteria)
                    if (c.verdict == Verdict::not_measurable) g.possible -= c.points;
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
        // Diagnosis: the variants are rendered once for the scene, each compared with every
        // image that failed a criterion.
        std::vector<int> who;
        for (int k = 0; k < n; ++k)
            if (pending[size_t(k)]) who.push_back(k);
        if (!who.empty()) {
            const std::vector<Variant> singles = single_variants(scene.scene, a.shininess_factors);
            const std::vector<Variant> pairs = pair_variants(singles);
            // Every single mistake against every image that failed.
            std::vector<std::vector<double>> single_errors(singles.size(), std::vector<double>(who.size()));
            parallel_for(int(singles.size()), threads, [&](int v, int) {
                const Band band = variant_band(scene.scene, singles[size_t(v)], a.encoding);
                for (size_t w = 0; w < who.size(); ++w)
                    single_errors[size_t(v)][w] = band_error(*pending[size_t(who[w])], band, ref.compared);
            });
            // Pairs only for an image its best single mistake leaves more than float slack of
            // error in (kBandSlack: an exact render of one mistake has none), and among those
            // only the pairs holding one of that image's two best single mistakes: a pair that
            // explains twice as well as every single one contains a good single one in practice,
            // and a class of single mistakes then costs no pair renders at all.
            std::vector<std::vector<double>> pair_errors(who.size(), std::vector<double>(pairs.size(), INFINITY));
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
            parallel_for(int(needed.size()), threads, [&](int k, int) {
                const size_t p = needed[size_t(k)];
                const Band band = variant_band(scene.scene, pairs[p], a.encoding);
                for (size_t w : wanted[p]) pair_errors[w][p] = band_error(*pending[size_t(who[w])], band, ref.compared);
            });
            for (size_t w = 0; w < who.size(); ++w) {
                std::vector<double> se;
                for (size_t v = 0; v < singles.size(); ++v) se.push_back(single_errors[v][w]);
                const double e0 = band_error(*pending[size_t(who[w])], ref.band, ref.compared);
                cls.students[size_t(who[w])].scenes[si].diagnosis = diagnose(e0, singles, se, pairs, pair_errors[w]);
            }
        }
        lap("pairs");
        for (int k = 0; k < n; ++k) {
            SceneGrade& g = cls.students[size_t(k)].scenes[si];
            g.feedback = feedback_lines(g);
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
