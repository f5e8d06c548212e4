// The rates run of rates.h: scenes, renders by glsl_render and by phongref, one graded class per
// assignment, and the counting. Not for: the command line (rates_main.cpp) or the goals a test
// holds (tests/llvmpipe_rates_test.cpp).
#include "rates.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "grade/diagnose.h"
#include "grade/grade.h"
#include "image/image.h"
#include "render_api/mistakes.h"
#include "raster/render.h"
#include "scene/load_scene.h"
#include "scenegen/random_scene.h"
#include "shader_grade/shader_grade.h"
#include "shader_students.h"
#include "student_mistakes.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

// Ways of drawing a scene correctly: glsl_render's options for each.
struct CorrectWay {
    std::string name, options;
};
const std::vector<CorrectWay>& correct_ways() {
    static const std::vector<CorrectWay> ways = {
        {"1 sample", ""},
        {"MSAA 4", "--samples 4"},
        {"MSAA 16", "--samples 16"},
        {"shifted 1 px in x", "--shift 1,0"},
        {"shifted 1 px in y", "--shift 0,1"},
        {"samples at pixel corners", "--shift 0.5,0.5"},
        {"other fill rule (mirrored draw)", "--mirror"},
    };
    return ways;
}

std::string quoted(const std::string& s) {
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

// A folder name for a student: the way's or the bug's name with spaces as '-'.
std::string folder(const std::string& prefix, const std::string& name) {
    std::string f = prefix + name;
    for (char& c : f)
        if (c == ' ' || c == '(' || c == ')') c = '-';
    return f;
}

// Runs the commands, `jobs` at a time; the first failure's command and output, or "".
std::string run_all(const std::vector<std::string>& commands, int jobs) {
    std::atomic<size_t> next{0};
    std::mutex m;
    std::string failure;
    auto worker = [&] {
        for (size_t i; (i = next++) < commands.size();) {
            const std::string cmd = commands[i] + " 2>&1";
            FILE* p = popen(cmd.c_str(), "r");
            std::string out;
            char buf[512];
            while (p && std::fgets(buf, sizeof buf, p)) out += buf;
            const int status = p ? pclose(p) : -1;
            if (status != 0) {
                std::lock_guard<std::mutex> lock(m);
                if (failure.empty()) failure = commands[i] + ": " + one_line(out);
            }
        }
    };
    std::vector<std::thread> threads;
    for (int j = 0; j < std::max(1, jobs); ++j) threads.emplace_back(worker);
    for (std::thread& t : threads) t.join();
    return failure;
}

// The label the grader gives the variant of this bug ("shininess-scaled x4").
std::string expected_label(const glsl_render::StudentMistake& m) {
    if (m.name != "shininess-scaled") return m.name;
    return m.name + " x" + short_number(m.shininess_factor);
}

bool same_pixels(const std::string& a, const std::string& b) {
    auto x = read_image(a), y = read_image(b);
    if (!x || !y || x->width() != y->width() || x->height() != y->height()) return false;
    for (int yy = 0; yy < x->height(); ++yy)
        for (int xx = 0; xx < x->width(); ++xx)
            for (int c = 0; c < 3; ++c)
                if (x->at(xx, yy, c) != y->at(xx, yy, c)) return false;
    return true;
}

bool lost(const SceneGrade& g) { return g.score < g.possible; }

std::string first_failure(const SceneGrade& g) {
    for (const CriterionResult& r : g.criteria)
        if (r.verdict == Verdict::fail) return std::string(criterion_name(r.kind)) + ": " + r.detail;
    return "a problem with the file";
}

// Why a catalogue mistake's image was not named: the nearest variant and the absolute test's
// figures, or that no diagnosis ran, with the first criterion it failed.
std::string why_unnamed(const SceneGrade& g) {
    char b[256];
    if (!g.diagnosis) {
        std::snprintf(b, sizeof b, "no diagnosis (%s)", first_failure(g).c_str());
        return b;
    }
    const Diagnosis& d = *g.diagnosis;
    std::snprintf(b, sizeof b, "nearest %s, %.2f%% of the compared surface outside its band, margin %.3gx",
                  d.best_label.c_str(), 100 * d.share_outside, d.margin);
    std::string why = b;
    if (d.gross_pixels > 0) why += ", " + std::to_string(d.gross_pixels) + " pixels grossly outside it";
    if (!d.ruled_out.empty() && d.ruled_out[0].label == d.best_label) {
        std::snprintf(b, sizeof b, "; ruled out by %s (%.2f%% outside its band there)", d.ruled_out[0].scene.c_str(),
                      100 * d.ruled_out[0].share_outside);
        why += b;
    }
    return why;
}

// The bugs measured: whether phongref knows each name, and whether the run can write it (the
// shader class cannot write every bug: shader_students.h).
struct Bug {
    const glsl_render::StudentMistake* m;
    std::optional<Mistake> known;
    bool writable = true;
};

// Who is who in a graded class, for count_class.
struct ClassIds {
    const ClassGrade* students = nullptr;  // the independent students: correct ones and one per bug
    const ClassGrade* variants = nullptr;  // phongref's variants, "phongref-NAME" (the same class for images)
    const std::vector<AssignmentScene>* scenes = nullptr;  // the graded scenes, in the classes' order
    std::vector<std::string> correct;      // per rates.correct, its student's id
    std::string student_prefix;            // a bug's student is prefix + name
    std::string scene_prefix;              // before scene names in the tables ("generated/")
    std::string tables_dir;                // named.tsv and correct.tsv are appended to here
};

// Counts one graded class into `rates` (its mistakes parallel to `bugs`): per correct way the
// images that lost a point, per bug (a), (b), (c) over the images where it shows.
std::string count_class(const ClassIds& ids, const std::vector<Bug>& bugs, Rates& rates) {
    const std::string root = ids.tables_dir;
    auto student = [&](const std::string& id) -> const StudentGrade* { return find_student(*ids.students, id); };
    for (size_t w = 0; w < ids.correct.size(); ++w) {
        const StudentGrade* st = student(ids.correct[w]);
        if (!st) return "no student for " + rates.correct[w].name;
        CorrectRate& r = rates.correct[w];
        for (const SceneGrade& g : st->scenes) {
            ++r.images;
            if (FILE* f = std::fopen((root + "/correct.tsv").c_str(), "a")) {
                for (const CriterionResult& c : g.criteria)
                    if (c.kind == CriterionKind::overall)
                        std::fprintf(f, "%s\t%s\t%.6g\n", rates.correct[w].name.c_str(), g.scene.c_str(), c.figure);
                std::fclose(f);
            }
            if (!lost(g)) continue;
            ++r.lost_points;
            if (r.first_loss.empty()) r.first_loss = ids.scene_prefix + g.scene + ", " + first_failure(g);
        }
    }
    const StudentGrade* reference = student(ids.correct[0]);
    if (!reference) return "no correct student";
    for (size_t bi = 0; bi < bugs.size(); ++bi) {
        const Bug& b = bugs[bi];
        if (!b.writable) continue;
        const StudentGrade* st = student(ids.student_prefix + b.m->name);
        const StudentGrade* ph = b.known ? find_student(*ids.variants, "phongref-" + b.m->name) : nullptr;
        if (!st || (b.known && !ph)) return "no student for " + b.m->name;
        MistakeRate& r = rates.mistakes[bi];
        for (size_t si = 0; si < st->scenes.size(); ++si) {
            const SceneGrade& g = st->scenes[si];
            ++r.images;
            // Shows: for a name phongref knows, where its variant or the GLSL image loses a
            // point; otherwise where the image differs from the correct 1-sample one at all.
            const bool shows = b.known ? lost(ph->scenes[si]) || lost(g)
                                       : !same_pixels(g.image_path, reference->scenes[si].image_path);
            if (!shows) continue;
            ++r.shows;
            r.lost_points += lost(g);
            // The shininess is fitted, not named (diagnose.h, is_shininess_factor): a named
            // shininess fit whose factor is the bug's within 3 sigma is the right answer.
            if (b.known == Mistake::shininess_scaled && !(g.diagnosis && g.diagnosis->diagnosed)) {
                const FitResult* f = g.fit && g.fit->named ? &g.fit->tried[*g.fit->named] : nullptr;
                if (f && f->group == FitGroup::shininess &&
                    std::abs(f->parameters[0].value - b.m->shininess_factor) <= 3 * f->parameters[0].sigma) {
                    ++r.named_right;
                    continue;
                }
            }
            const bool named = g.diagnosis && g.diagnosis->diagnosed;
            if (!named && b.known && si < ids.scenes->size() && mistake_only_scales_a_term((*ids.scenes)[si].scene, *b.known)) {
                ++r.only_a_scale;
                continue;
            }
            if (!named) {
                ++r.unnamed;
                if (!r.open_set) r.unnamed_where.push_back(ids.scene_prefix + g.scene + ": " + why_unnamed(g));
                continue;
            }
            const Diagnosis& d = *g.diagnosis;
            const std::string want = expected_label(*b.m);
            const bool right = !r.open_set && (d.best_label == want ||
                               std::find(d.equally_labels.begin(), d.equally_labels.end(), want) != d.equally_labels.end());
            if (FILE* f = std::fopen((root + "/named.tsv").c_str(), "a")) {
                std::fprintf(f, "%s\t%s\t%s\t%s\t%.6g\t%.6g\n", b.m->name.c_str(), (ids.scene_prefix + g.scene).c_str(), right ? "right" : "wrong",
                             d.best_label.c_str(), d.share_outside, d.margin);
                std::fclose(f);
            }
            if (right) {
                ++r.named_right;
            } else {
                ++r.named_wrong;
                ++r.wrong_names[d.best_label];
                if (r.first_wrong.empty()) r.first_wrong = ids.scene_prefix + g.scene + ": " + d.best_label;
                char where[160];
                std::snprintf(where, sizeof where, "%s: %s (%.2f%% of the compared surface outside its band, margin %.3gx)",
                              (ids.scene_prefix + g.scene).c_str(), d.best_label.c_str(), 100 * d.share_outside, d.margin);
                r.wrong_where.push_back(where);
            }
        }
    }
    return "";
}

// phongref's own variant of each bug it knows and the run writes, as "phongref-NAME" students
// of `root`: where it loses a point, the scene shows the bug.
std::string render_variants(const std::vector<AssignmentScene>& scenes, const std::vector<Bug>& bugs, const std::string& root) {
    for (const AssignmentScene& s : scenes)
        for (const Bug& b : bugs) {
            if (!b.known || !b.writable) continue;
            RenderOptions ro;
            ro.mistakes.add(*b.known);
            if (*b.known == Mistake::shininess_scaled) ro.mistakes.shininess_factor = b.m->shininess_factor;
            const std::string d = root + "/phongref-" + b.m->name;
            fs::create_directories(d);
            auto w = write_image(d + "/" + s.image, render(s.scene, ro).color);
            if (!w) return w.error().message;
        }
    return "";
}

// The bugs of student_mistakes.h the options ask for, and their rows in `rates`.
std::vector<Bug> rates_bugs(const RatesOptions& o, Rates& rates) {
    std::vector<Bug> bugs;
    for (const glsl_render::StudentMistake& m : glsl_render::student_mistakes()) {
        if (!m.held_out && !o.catalogue) continue;
        Bug b{&m, m.held_out ? std::nullopt : parse_mistake(m.name)};
        MistakeRate r;
        r.name = m.name;
        r.kind = m.held_out ? "held out" : b.known ? "catalogue" : "catalogue (unknown to phongref)";
        r.open_set = !b.known;
        if (o.shaders) {
            const ShaderStudent* st = find_shader_student(m.name);
            r.not_writable = st ? st->not_writable : "not in shader_students.h";
            b.writable = r.not_writable.empty();
        }
        bugs.push_back(b);
        rates.mistakes.push_back(r);
    }
    return bugs;
}

// One assignment: renders, grades, counts into `rates`.
std::string run_assignment(const Assignment& a, const std::string& dir, const RatesOptions& o, const std::vector<Bug>& bugs,
                           Rates& rates) {
    const std::string root = dir + "/class";
    // The per-image tables are appended to image by image: a work folder used before starts them anew.
    for (const char* table : {"/named.tsv", "/correct.tsv"}) fs::remove(root + table);
    std::vector<std::string> commands;
    auto glsl = [&](const AssignmentScene& s, const std::string& student, const std::string& options) {
        fs::create_directories(root + "/" + student);
        commands.push_back(quoted(o.glsl_render) + " " + quoted(s.file) + " " + quoted(root + "/" + student + "/" + s.image) +
                           " --allow-outside --size " + std::to_string(a.width) + "x" + std::to_string(a.height) + " " + options);
    };
    for (const AssignmentScene& s : a.scenes) {
        for (const CorrectWay& w : correct_ways()) glsl(s, folder("correct-", w.name), w.options);
        for (const Bug& b : bugs) glsl(s, "glsl-" + b.m->name, "--mistake " + b.m->name);
    }
    if (std::string f = run_all(commands, o.jobs); !f.empty()) return f;
    if (std::string f = render_variants(a.scenes, bugs, root); !f.empty()) return f;
    auto c = grade_class(a, root);
    if (!c) return c.error().message;
    ClassIds ids;
    ids.students = ids.variants = &*c;
    ids.scenes = &a.scenes;
    for (const CorrectWay& w : correct_ways()) ids.correct.push_back(folder("correct-", w.name));
    ids.student_prefix = "glsl-";
    ids.tables_dir = root;
    if (std::string f = count_class(ids, bugs, rates); !f.empty()) return f;
    rates.scenes += int(a.scenes.size());
    return "";
}

// One shader assignment: the class of shader_students.h handed in and graded by
// grade_shader_class on the assignment's scenes and its hidden ones, phongref's variants graded
// as an image class on the same scenes, and both counted. `dir` is made anew.
std::string run_shader_assignment(const Assignment& a, const std::string& dir, const RatesOptions& o, const std::vector<Bug>& bugs,
                                  const std::string& prefix, Rates& rates) {
    std::error_code ec;
    fs::remove_all(dir, ec);  // grade_shader_class takes an empty or absent work folder
    const std::string cls = dir + "/class", variants = dir + "/variants";
    std::vector<std::pair<const ShaderStudent*, std::string>> students = {{find_shader_student("correct"), "correct"}};
    for (const Bug& b : bugs)
        if (b.writable) students.push_back({find_shader_student(b.m->name), "shader-" + b.m->name});
    for (const auto& [st, id] : students) {
        if (!st) return "no shader student for " + id;
        if (auto w = write_shader_student(*st, o.shaders_dir, cls + "/" + id); !w) return w.error().message;
    }
    ShaderGradeOptions so;
    so.run.gl_host = o.gl_host;
    so.run.validator = o.validator;
    so.grade.threads = o.jobs;
    so.work_dir = dir + "/work";
    auto g = grade_shader_class(a, cls, so);
    if (!g) return g.error().message;
    for (const ShaderProblem& p : g->problems)
        if (p.student == "correct") return "the correct shaders did not draw " + p.scene + ": " + p.message;
    if (std::string f = render_variants(g->graded.scenes, bugs, variants); !f.empty()) return f;
    GradeOptions go;
    go.threads = o.jobs;
    auto v = grade_class(g->graded, variants, go);
    if (!v) return v.error().message;
    ClassIds ids;
    ids.students = &g->grades;
    ids.variants = &*v;
    ids.scenes = &g->graded.scenes;
    ids.correct = {"correct"};
    ids.student_prefix = "shader-";
    ids.scene_prefix = prefix;
    ids.tables_dir = dir;
    if (std::string f = count_class(ids, bugs, rates); !f.empty()) return f;
    rates.scenes += int(g->graded.scenes.size());
    return "";
}

// The shader run: the example shader assignment (its lab and hidden scenes) and the same
// assignment with `generated` hidden scenes of the seed alone, 8-bit sRGB at `size`.
Expected<Rates> measure_shader_rates(const RatesOptions& o) {
    const auto start = std::chrono::steady_clock::now();
    Rates rates;
    const std::vector<Bug> bugs = rates_bugs(o, rates);
    rates.correct.push_back(CorrectRate{"correct shaders", 0, 0, ""});
    fs::create_directories(o.work_dir);
    auto a = load_assignment(o.source_dir + "/examples/shader-assignment/assignment.toml");
    if (!a) return a.error();
    if (o.example)
        if (std::string f = run_shader_assignment(*a, o.work_dir + "/shader-example", o, bugs, "example/", rates); !f.empty())
            return Error{f};
    if (o.generated > 0) {
        Assignment g = *a;
        g.scenes.clear();
        g.hidden_scenes = o.generated;
        g.hidden_seed = o.seed;
        g.encoding = Encoding::srgb_png;
        g.width = g.height = o.size;
        if (std::string f = run_shader_assignment(g, o.work_dir + "/shader-generated", o, bugs, "generated/", rates); !f.empty())
            return Error{f};
    }
    rates.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return rates;
}

}  // namespace

Expected<Rates> measure_rates(const RatesOptions& o) {
    if (o.shaders) return measure_shader_rates(o);
    const auto start = std::chrono::steady_clock::now();
    Rates rates;
    const std::vector<Bug> bugs = rates_bugs(o, rates);
    for (const CorrectWay& w : correct_ways()) rates.correct.push_back(CorrectRate{w.name, 0, 0, ""});
    fs::create_directories(o.work_dir);

    if (o.example) {
        auto a = load_assignment(o.source_dir + "/examples/assignment/assignment.toml");
        if (!a) return a.error();
        if (std::string f = run_assignment(*a, o.work_dir + "/example", o, bugs, rates); !f.empty()) return Error{f};
    }
    if (o.generated > 0) {
        const std::string dir = o.work_dir + "/generated";
        fs::create_directories(dir);
        Assignment a = every_criterion_assignment(dir + "/generated.json", o.size, o.size);
        RandomSceneOptions ro;
        ro.mesh_dir = o.source_dir + "/reference_scenes/meshes";
        for (int i = 0; i < o.generated; ++i) {
            const std::string name = "g" + std::to_string(i), file = dir + "/" + name + ".json";
            const std::string text = random_scene_json(o.seed, uint64_t(i), ro);
            std::ofstream(file) << text;
            LoadOptions lo;
            lo.allow_outside = true;  // the generator names the repository's meshes by absolute path
            auto scene = load_scene_text(text, file, dir, lo);
            if (!scene) return scene.error();
            scene->camera.width = a.width;
            scene->camera.height = a.height;
            a.scenes.push_back({name, file, name + ".png", std::move(*scene), {}});
        }
        if (std::string f = run_assignment(a, dir, o, bugs, rates); !f.empty()) return Error{f};
    }
    rates.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return rates;
}

// A table cell: '|' escaped, line breaks as spaces.
std::string cell(std::string t) {
    std::string out;
    for (char c : t) out += c == '|' ? std::string("\\|") : c == '\n' ? std::string(" ") : std::string(1, c);
    return out;
}

std::string rates_markdown(const Rates& r) {
    std::ostringstream s;
    auto pct = [](int n, int of) {
        if (of == 0) return std::string("-");
        char b[32];
        std::snprintf(b, sizeof b, "%d (%.0f%%)", n, 100.0 * n / of);
        return std::string(b);
    };
    s << "| bug | kind | shows in | lost points | only as a term's scale | (a) named correctly | (b) left unnamed | (c) named as something else |\n";
    s << "|---|---|---|---|---|---|---|---|\n";
    for (const MistakeRate& m : r.mistakes) {
        if (!m.not_writable.empty()) {
            s << "| " << m.name << " | " << m.kind << " | cannot be written: " << cell(m.not_writable) << " | | | | | |\n";
            continue;
        }
        std::string wrong = pct(m.named_wrong, m.shows);
        if (!m.wrong_names.empty()) {
            std::string names;
            for (const auto& [label, n] : m.wrong_names) names += (names.empty() ? "" : "; ") + label + " " + std::to_string(n);
            wrong += ": " + cell(names);
        }
        // (a) and (b) are shares of the images that can show the formula; (c) of all that show it.
        const int formula = m.shows - m.only_a_scale;
        s << "| " << m.name << " | " << m.kind << " | " << m.shows << " of " << m.images << " | " << m.lost_points << " | "
          << (m.open_set ? std::string("n/a") : std::to_string(m.only_a_scale)) << " | "
          << (m.open_set ? std::string("n/a") : pct(m.named_right, formula)) << " | " << pct(m.unnamed, formula) << " | " << wrong
          << " |\n";
    }
    bool any = false;
    for (const MistakeRate& m : r.mistakes)
        for (const std::string& w : m.wrong_where) {
            if (!any) s << "\nNamed as something else:\n\n";
            any = true;
            s << "- " << m.name << ", " << cell(w) << "\n";
        }
    bool unnamed = false;
    for (const MistakeRate& m : r.mistakes)
        for (const std::string& w : m.unnamed_where) {
            if (!unnamed) s << "\nCatalogue mistakes left unnamed:\n\n";
            unnamed = true;
            s << "- " << m.name << ", " << cell(w) << "\n";
        }
    s << "\n| correct render | images | lost a point | first loss |\n|---|---|---|---|\n";
    for (const CorrectRate& c : r.correct)
        s << "| " << c.name << " | " << c.images << " | " << c.lost_points << " | " << (c.first_loss.empty() ? "-" : cell(c.first_loss))
          << " |\n";
    return s.str();
}

}  // namespace phongref
