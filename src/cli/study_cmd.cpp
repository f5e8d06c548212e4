// `phongref study`: the work-precision study (docs/study.md). Parses, checks the
// whole run before anything renders (scenes, references, memory), calls src/study, reports.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <thread>

#include "cli/checks.h"
#include "cli/commands.h"
#include "crossval/subprocess.h"
#include "study/study_output.h"
#include "study/study_run.h"
#include "study/study_session.h"

namespace phongref::cli {

namespace {

struct StudyCommand {
    std::vector<std::string> scenes;
    std::string with = "phongref", out;
    bool quick = false;
    std::vector<int> segments, aa, samples, cycles_segments, method1, method2;
    int reference_aa = 0, repeats = 0, threads = 0;
    double timeout = 1800, memory_gib = 0;
    bool quiet = false;
};

bool valid_list(const std::vector<int>& v, int lo, int hi, const char* option) {
    for (int x : v)
        if (x < lo || x > hi) {
            report_error(std::string(option) + " " + std::to_string(x) + ": each value must be in [" + std::to_string(lo) +
                         ", " + std::to_string(hi) + "]");
            return false;
        }
    return true;
}

// --with as the renderers asked for, or the usage error it makes (printed).
bool parse_renderers(const std::string& with, StudySession& session) {
    for (size_t a = 0; a <= with.size();) {
        size_t b = with.find(',', a);
        if (b == std::string::npos) b = with.size();
        const std::string r = with.substr(a, b - a);
        if (r == "phongref") session.phongref = true;
        else if (r == "povray") session.povray = true;
        else if (r == "blender" || r == "cycles") session.cycles = true;
        else {
            report_error("--with " + r + ": unknown renderer; known: phongref, povray, blender");
            return false;
        }
        a = b + 1;
    }
    return true;
}

// The knob ranges: --quick's or the full ones, with the lists given on the command line.
std::optional<KnobRange> parse_range(const StudyCommand& cmd, bool& custom) {
    KnobRange range = cmd.quick ? quick_range() : full_range();
    auto take = [&](std::vector<int>& into, const std::vector<int>& given) {
        if (!given.empty()) into = given, custom = true;
    };
    take(range.segments, cmd.segments);
    take(range.aa, cmd.aa);
    take(range.cycles_samples, cmd.samples);
    take(range.cycles_segments, cmd.cycles_segments);
    take(range.povray_method1, cmd.method1);
    take(range.povray_method2, cmd.method2);
    if (cmd.reference_aa > 0) range.reference_aa = cmd.reference_aa, custom = true;
    if (cmd.repeats > 0) range.repeats = cmd.repeats;
    if (!valid_list(range.segments, 3, 4096, "--segments") || !valid_list(range.aa, 1, 64, "--aa") ||
        !valid_list(range.cycles_samples, 1, 4096, "--samples") || !valid_list(range.cycles_segments, 3, 4096, "--cycles-segments") ||
        !valid_list(range.povray_method1, 1, 9, "--povray-method1") || !valid_list(range.povray_method2, 1, 9, "--povray-method2"))
        return std::nullopt;
    return range;
}

// Whether no scene file is one the study writes: study.csv, study.json, index.html and one
// <stem>.svg a scene (study_output.h). Prints one line otherwise.
bool study_spares_inputs(const StudyCommand& cmd) {
    const std::filesystem::path out(cmd.out);
    std::vector<NamedFile> inputs, outputs;
    for (const char* name : {"study.csv", "study.json", "index.html"}) outputs.push_back({"--out's", (out / name).string()});
    for (const std::string& path : cmd.scenes) {
        for (const NamedFile& f : scene_inputs(path)) inputs.push_back(f);
        outputs.push_back({"--out's", (out / (std::filesystem::path(path).stem().string() + ".svg")).string()});
    }
    return outputs_spare_inputs("study", outputs, inputs);
}

// Everything is checked before anything renders: a bad file, a scene without a reference or a
// range beyond memory stops the run in one line, not an hour in. Returns the exit code on failure.
std::optional<int> load_study_scenes(const StudyCommand& cmd, const KnobRange& range, std::vector<StudyScene>& scenes) {
    const int64_t limit = cmd.memory_gib > 0 ? int64_t(cmd.memory_gib * double(int64_t(1) << 30)) : physical_memory_bytes();
    std::vector<std::string> skipped;
    for (const std::string& path : cmd.scenes) {
        auto s = load_scene_or_report(path);
        if (!s) return kBadInput;
        if (auto ok = has_analytic_reference(*s); !ok) {
            skipped.push_back(path + ": " + ok.error().message);
            continue;
        }
        scenes.push_back({path, std::filesystem::path(path).stem().string(), std::move(*s)});
    }
    if (scenes.empty()) {
        report_error("study: no scene has an analytic reference (exact spheres and planes only), so there is nothing to "
                     "measure error against" + (skipped.size() == 1 ? " (" + skipped.front() + ")" : std::string()));
        return kBadInput;
    }
    for (const std::string& s : skipped)
        std::fprintf(stderr, "phongref: study: skipped, no analytic reference: %s\n", escape_input(s).c_str());
    for (const StudyScene& l : scenes)
        if (auto ok = check_memory(l.scene, range, limit); !ok) {
            report_error("study: " + l.path + ": refused before running: " + ok.error().message);
            return kUsage;
        }
    return std::nullopt;
}

int run_study(StudyCommand& cmd) {
    const auto start = std::chrono::steady_clock::now();
    StudySession session;
    if (!parse_renderers(cmd.with, session)) return kUsage;
    bool custom = false;
    const auto range = parse_range(cmd, custom);
    if (!range) return kUsage;
    if (!study_spares_inputs(cmd)) return kUsage;
    std::vector<StudyScene> scenes;
    if (auto code = load_study_scenes(cmd, *range, scenes)) return *code;

    session.options.range = *range;
    session.options.threads = cmd.threads;
    session.options.timeout_seconds = cmd.timeout;
    session.options.phongref_exe = "/proc/self/exe";
    if (!cmd.quiet) session.options.progress = [](const std::string& line) { std::fprintf(stderr, "%s\n", escape_input(line).c_str()); };
    session.range_name = custom ? "custom" : (cmd.quick ? "quick" : "full");
    session.on_error = [](const std::string& line) { report_error(line); };

    // Ctrl-C, SIGTERM or SIGHUP: POV-Ray and Blender are killed and waited for, their temporary
    // folders removed, the points not measured marked failed, what is complete written, exit 4.
    stop_children_on_signals();
    auto result = run_study_session(scenes, session);
    if (!result) {
        report_error(result.error().message);
        return kBadInput;
    }
    StudyRun& run = result->run;
    run.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (auto ok = write_study(cmd.out, run); !ok) {
        report_error(ok.error().message);
        return kRuntime;
    }
    if (!cmd.quiet) {
        std::printf("%s", orders_table(run).c_str());
        for (const std::string& n : run.notes) std::printf("note: %s\n", n.c_str());
        std::printf("timing noise: %.1f%% (median spread of repeats), %d cores; wrote %s/study.csv, study.json and %zu SVG\n",
                    100 * timing_noise(run), run.cores, cmd.out.c_str(), run.scenes.size());
    }
    return result->failed ? kRuntime : kOk;
}

}  // namespace

void add_study_command(CLI::App& app, Action& action) {
    auto cmd = std::make_shared<StudyCommand>();
    CLI::App* sub = app.add_subcommand("study", "Work-precision study: error against time for each renderer's cost knob (docs/study.md)");
    sub->add_option("scenes", cmd->scenes, "Scene files (spheres and planes: the analytic reference)")->required();
    sub->add_option("--with", cmd->with, "Renderers, comma-separated: phongref, povray, blender (default phongref)");
    sub->add_option("--out", cmd->out, "Folder for study.csv, study.json and <scene>.svg")->required();
    sub->add_flag("--quick", cmd->quick, "A few points per knob, one repeat (CI)");
    sub->add_option("--segments", cmd->segments, "Sphere segments swept (rings = segments / 2), comma-separated")->delimiter(',');
    sub->add_option("--aa", cmd->aa, "N x N supersampling grids swept (rasteriser and analytic)")->delimiter(',');
    sub->add_option("--samples", cmd->samples, "Cycles physical-mode samples swept")->delimiter(',');
    sub->add_option("--cycles-segments", cmd->cycles_segments, "Cycles exact-mode segments swept")->delimiter(',');
    sub->add_option("--povray-method1", cmd->method1, "POV-Ray +AM1 +R depths swept")->delimiter(',');
    sub->add_option("--povray-method2", cmd->method2, "POV-Ray +AM2 +R depths swept")->delimiter(',');
    sub->add_option("--reference-aa", cmd->reference_aa, "F: the box reference's F x F grid per pixel (default 16)")
        ->check(CLI::Range(2, 64));
    sub->add_option("--repeats", cmd->repeats, "Timed runs per point, median taken (default 3; --quick 1)")->check(CLI::Range(1, 100));
    sub->add_option("--threads", cmd->threads, "phongref render threads (0: all cores)")->check(CLI::Range(0, 256));
    sub->add_option("--timeout", cmd->timeout, "Seconds allowed per external process")->check(number_in(0.001, 86400));
    sub->add_option("--max-memory", cmd->memory_gib, "GiB a point may use (default: the machine's memory)")->check(number_in(0.001, 1e6));
    sub->add_flag("--quiet", cmd->quiet, "Print nothing but errors");
    sub->callback([cmd, &action] { action = [cmd] { return run_study(*cmd); }; });
}

}  // namespace phongref::cli
