// `phongref grade ASSIGNMENT SUBMISSIONS --out DIR`: a class of students' renders against the
// assignment's scenes (src/grade, docs/grading.md), and `phongref grade merge` for shards.
// Exit 0 when every student was graded (whatever the grades), 3 for a bad assignment or
// submissions folder, 4 when the outputs cannot be written.
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>

#include "cli/checks.h"
#include "cli/commands.h"
#include "cli/progress.h"
#include "grade/grade_report.h"
#include "grade/staged_folder.h"
#include "crossval/gl_runner.h"
#include "shader_grade/shader_grade.h"
#include "runreport/json_fields.h"
#include "base/read_file.h"
#include "scene/safe_copy.h"
#include "scene/text_sanitize.h"

namespace phongref::cli {

namespace {

namespace fs = std::filesystem;

struct GradeCommand {
    std::string assignment, submissions, out_dir, shard;
    int threads = 0;
    bool quiet = false, json = false;
};

struct GradeMergeCommand {
    std::vector<std::string> dirs;
    std::string out_dir;
    bool json = false;
};

void print_summary(const nlohmann::json& doc) {
    std::printf("%-24s %10s  %s\n", "student", "points", "diagnosis");
    // Through the tolerant readers: a merged document comes from shards' files (checked for types
    // by merge_class_docs, but a field may still be missing).
    for (const auto& st : field(doc, "students", true)) {
        std::string diag;
        for (const auto& sc : field(st, "scenes", true)) {
            if (field(sc, "diagnosis").value("diagnosed", false))
                diag += (diag.empty() ? "" : "; ") + text(sc, "scene") + ": " + text(field(sc, "diagnosis"), "best");
            if (!sc.value("graded", false)) diag += (diag.empty() ? "" : "; ") + text(sc, "scene") + ": not graded";
        }
        char pts[48];
        std::snprintf(pts, sizeof pts, "%.2f/%.2f", st.value("score", 0.0), st.value("possible", 0.0));
        // A merged document comes from shards' files: printed through the sanitiser again.
        std::printf("%-24s %10s  %s\n", printable_text(st.value("id", std::string())).c_str(), pts, printable_text(diag).c_str());
    }
}

// Whether the reports leave the inputs alone: --out is not the submissions folder or inside it
// (its images/ and students/ would be read as students), and no report file is the assignment
// or one of its scenes. Prints one line otherwise.
bool grading_spares_inputs(const GradeCommand& cmd, const Assignment& a) {
    if (path_in_folders({cmd.out_dir}, {cmd.submissions})) {
        report_error("grade: --out " + cmd.out_dir + " lies in the submissions folder " + cmd.submissions +
                     "; refusing to write the reports among the students' folders");
        return false;
    }
    const fs::path out(cmd.out_dir);
    std::vector<NamedFile> inputs = {{"the assignment", a.path}}, outputs;
    for (const AssignmentScene& s : a.scenes)
        for (const NamedFile& f : scene_inputs(s.file, "the scene file of '" + s.name + "'")) inputs.push_back(f);
    for (const char* name : {"grades.json", "gradebook.csv", "index.html"}) outputs.push_back({"--out's", (out / name).string()});
    if (!outputs_spare_inputs("grade", outputs, inputs)) return false;
    std::vector<std::string> paths;
    for (const NamedFile& in : inputs) paths.push_back(in.path);
    if (const auto held = path_in_folders(paths, {(out / "images").string(), (out / "students").string()})) {
        const NamedFile& in = inputs[held->first];
        report_error("grade: " + in.what + " " + in.path + " lies in " + held->second +
                     ", which grading writes into; refusing to overwrite an input");
        return false;
    }
    return true;
}

// A shader class (docs/shader-assignments.md): drawn in `tmpl`, a folder inside the staging
// folder (so a signal removes it with the rest), removed before the outputs are committed; its
// students' problem rows are in the grades it returns. `a` becomes what was graded: its scenes
// and then its hidden ones.
Expected<ClassGrade> grade_shaders(Assignment& a, const std::string& submissions, const GradeOptions& o, const std::string& tmpl,
                                   const std::function<void(size_t)>& on_drawn, std::vector<std::string>& summaries,
                                   std::vector<ShaderPasses>& passes) {
    auto gl = find_phongref_gl();
    if (!gl) return gl.error();
    ShaderGradeOptions so;
    so.grade = o;
    so.run.gl_host = *gl;
    so.work_dir = tmpl;
    so.on_drawn = on_drawn;
    auto graded = grade_shader_class(a, submissions, so);
    std::error_code ec;
    fs::remove_all(tmpl, ec);
    if (!graded) return graded.error();
    a = std::move(graded->graded);
    summaries = std::move(graded->summaries);
    passes = std::move(graded->passes);
    return std::move(graded->grades);
}

// A shader class's summary per student in grades.json (and so in students/SLUG.json):
// "shaders": {"summary": "your shaders pass 2 of 2 lab scenes and 17 of 20 hidden scenes",
// "lab_scenes", "lab_passed", "hidden_scenes", "hidden_passed"} (docs/shader-assignments.md).
void add_shader_summaries(nlohmann::json& doc, const std::vector<std::string>& summaries, const std::vector<ShaderPasses>& passes) {
    nlohmann::json& students = doc["students"];
    for (size_t k = 0; k < students.size() && k < summaries.size() && k < passes.size(); ++k)
        students[k]["shaders"] = {{"summary", summaries[k]},
                                  {"lab_scenes", passes[k].lab},
                                  {"lab_passed", passes[k].lab_passed},
                                  {"hidden_scenes", passes[k].hidden},
                                  {"hidden_passed", passes[k].hidden_passed}};
}

// The summary lines of a shader class's document, one per student (none for an image class).
void print_shader_summaries(const nlohmann::json& doc) {
    for (const auto& st : field(doc, "students", true)) {
        const std::string line = text(field(st, "shaders"), "summary");
        if (!line.empty())
            std::printf("%s: %s\n", printable_text(st.value("id", std::string())).c_str(), printable_text(line).c_str());
    }
}

int run_grade(const GradeCommand& cmd) {
    std::pair<long, long> shard{1, 1};
    if (!cmd.shard.empty()) {
        auto sh = parse_shard(cmd.shard);
        if (!sh) {
            report_error("grade: --shard must be I/N with 1 <= I <= N, not '" + cmd.shard + "'");
            return kUsage;
        }
        shard = *sh;
    }
    // First, before any thread exists: the outputs appear together or not at all, also when a
    // signal ends the run (the staging folder is removed; docs/grading.md).
    auto staged = StagedFolder::begin(cmd.out_dir, {"images", "students", "index.html", "gradebook.csv", "grades.json"});
    if (!staged) {
        report_error("grade: " + staged.error().message);
        return kRuntime;
    }
    const std::string work = (*staged)->path();
    auto a = load_assignment(cmd.assignment, import_options());
    if (!a) {
        report_error(a.error().message);
        return kBadInput;
    }
    std::error_code ec;
    if (!fs::is_directory(cmd.submissions, ec)) {
        report_error(cmd.submissions + ": not a folder of student folders");
        return kBadInput;
    }
    if (!grading_spares_inputs(cmd, *a)) return kUsage;
    std::optional<Progress> progress;  // sized when grade_class has listed this shard's students
    GradeOptions o;
    o.threads = cmd.threads;
    o.shard_index = int(shard.first - 1);
    o.shard_count = int(shard.second);
    o.images_dir = (fs::path(work) / "images").string();
    if (std::getenv("PHONGREF_GRADE_TIMES"))  // phase times on stderr, for profiling (docs/cli.md)
        o.on_phase_time = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
    // A shader assignment's hidden scenes are graded after its own (grade_shader_class).
    const bool shaders = a->submit == Submit::shaders;
    const size_t scene_count = a->scenes.size() + size_t(shaders ? a->hidden_scenes : 0);
    // A unit is a (student, scene): half done when drawn (a shader class) or read, done when graded.
    o.on_listed = [&](size_t students) { progress.emplace(students * scene_count, !cmd.json && !cmd.quiet); };
    const auto on_drawn = [&](size_t scenes) {
        for (size_t k = 0; k < scenes; ++k) progress->rendered();
    };
    o.on_graded = [&](const StudentGrade& student, size_t scene) {
        if (!shaders) progress->rendered();
        if (scene + 1 < scene_count) return progress->counted();
        double score = 0, possible = 0;
        for (const SceneGrade& g : student.scenes) score += g.score, possible += g.possible;
        char pts[64];
        std::snprintf(pts, sizeof pts, "%.2f/%.2f points", score, possible);
        progress->finished(student.id, "", pts, "");
    };
    std::vector<std::string> summaries;  // shader assignments: one line per student
    std::vector<ShaderPasses> passes;
    // The whole command's time: graded->seconds is the grading alone, without a shader class's drawing.
    const auto start = std::chrono::steady_clock::now();
    auto graded = shaders ? grade_shaders(*a, cmd.submissions, o, (fs::path(work) / ".shader-work").string(), on_drawn, summaries, passes)
                          : grade_class(*a, cmd.submissions, o);
    if (progress) progress->close();
    if (!graded) {
        report_error("grade: " + graded.error().message);
        return kBadInput;
    }
    nlohmann::json doc = class_doc(*a, *graded, o.shard_index, o.shard_count);
    if (shaders) add_shader_summaries(doc, summaries, passes);
    if (auto w = write_class_outputs(doc, work); !w) {
        report_error("grade: " + w.error().message);
        return kRuntime;
    }
    if (auto c = (*staged)->commit(); !c) {
        report_error("grade: " + c.error().message);
        return kRuntime;
    }
    if (cmd.json) {
        std::printf("%s\n", doc.dump(2).c_str());
    } else {
        print_summary(doc);
        print_shader_summaries(doc);
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        std::printf("graded %zu students x %zu scenes in %.1f s; %s/index.html, gradebook.csv, students/\n", graded->students.size(),
                    scene_count, seconds, printable_text(cmd.out_dir).c_str());
    }
    return kOk;
}

int run_grade_merge(const GradeMergeCommand& cmd) {
    std::vector<nlohmann::json> docs;
    for (const std::string& d : cmd.dirs) {
        auto text = read_regular_file((fs::path(d) / "grades.json").string());
        if (!text) {
            report_error("grade merge: " + d + ": no grades.json (not a grade --out folder?)");
            return kBadInput;
        }
        try {
            docs.push_back(nlohmann::json::parse(*text));
        } catch (const nlohmann::json::parse_error& e) {
            report_error("grade merge: " + d + "/grades.json: " + one_line(e.what()));
            return kBadInput;
        }
    }
    // Everything is checked before anything is written: the documents (types, slugs), then
    // every file of every shard's images/ (copy_shard_folder follows no link).
    auto merged = merge_class_docs(docs, cmd.dirs);
    if (!merged) {
        report_error(merged.error().message);
        return kBadInput;
    }
    std::error_code ec;
    for (const std::string& d : cmd.dirs)
        if (auto ok = copy_shard_folder(d, "images", fs::equivalent(d, cmd.out_dir, ec) ? std::string() : cmd.out_dir, /*write=*/false);
            !ok) {
            report_error("grade merge: " + ok.error().message + "; nothing written");
            return kBadInput;
        }
    fs::create_directories(cmd.out_dir, ec);
    if (ec) {
        report_error("grade merge: " + cmd.out_dir + ": cannot create: " + ec.message());
        return kRuntime;
    }
    for (const std::string& d : cmd.dirs) {
        if (fs::equivalent(d, cmd.out_dir, ec)) continue;  // merged into one of the shards: its images are there
        if (auto ok = copy_shard_folder(d, "images", cmd.out_dir, /*write=*/true); !ok) {
            report_error("grade merge: " + ok.error().message);
            return kRuntime;
        }
    }
    if (auto w = write_class_outputs(*merged, cmd.out_dir); !w) {
        report_error("grade merge: " + w.error().message);
        return kRuntime;
    }
    if (cmd.json) {
        std::printf("%s\n", merged->dump(2).c_str());
    } else {
        print_summary(*merged);
        print_shader_summaries(*merged);
    }
    return kOk;
}

}  // namespace

void add_grade_command(CLI::App& app, Action& action) {
    auto cmd = std::make_shared<GradeCommand>();
    CLI::App* sub = app.add_subcommand("grade", "Grade a class's renders against an assignment's scenes: scores per rubric "
                                                "criterion, the mistake each image shows, gradebook and report page");
    sub->add_option("assignment", cmd->assignment, "The assignment file (.toml or .json, docs/grading.md)");
    sub->add_option("submissions", cmd->submissions, "Folder with one folder of images per student");
    sub->add_option("--out", cmd->out_dir, "Folder for the reports (created)");
    sub->add_option("--threads", cmd->threads, "Threads (0: all cores)")->check(CLI::Range(0, 256));
    sub->add_option("--shard", cmd->shard, "Grade every N-th student starting at the I-th (I/N, 1-based); join the folders "
                                           "with `phongref grade merge`");
    sub->add_flag("--quiet", cmd->quiet, "No progress, only the summary");
    sub->add_flag("--json", cmd->json, "Print the class document as JSON (no progress, no summary)");
    auto merge = std::make_shared<GradeMergeCommand>();
    CLI::App* m = sub->add_subcommand("merge", "Join the --out folders of shards into one gradebook and page");
    m->add_option("dirs", merge->dirs, "The shards' --out folders")->required();
    m->add_option("--out", merge->out_dir, "Folder for the merged reports")->required();
    m->add_flag("--json", merge->json, "Print the merged document as JSON");
    m->callback([merge, &action] { action = [merge] { return run_grade_merge(*merge); }; });
    sub->callback([cmd, m, &action] {
        if (m->parsed()) return;
        if (cmd->assignment.empty() || cmd->submissions.empty() || cmd->out_dir.empty())
            throw CLI::RequiredError("grade needs ASSIGNMENT SUBMISSIONS --out DIR");
        action = [cmd] { return run_grade(*cmd); };
    });
}

}  // namespace phongref::cli
