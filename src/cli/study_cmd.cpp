// `phongref study`: the work-precision study of issue 12 (docs/study.md). Parses, checks the
// whole run before anything renders (scenes, references, memory), calls src/study, reports.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "cli/checks.h"
#include "cli/commands.h"
#include "crossval/subprocess.h"
#include "study/study_output.h"
#include "study/study_run.h"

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

int run_study(StudyCommand& cmd) {
    const auto start = std::chrono::steady_clock::now();
    bool use_phongref = false, use_povray = false, use_cycles = false;
    for (size_t a = 0; a <= cmd.with.size();) {
        size_t b = cmd.with.find(',', a);
        if (b == std::string::npos) b = cmd.with.size();
        const std::string r = cmd.with.substr(a, b - a);
        if (r == "phongref") use_phongref = true;
        else if (r == "povray") use_povray = true;
        else if (r == "blender" || r == "cycles") use_cycles = true;
        else {
            report_error("--with " + r + ": unknown renderer; known: phongref, povray, blender");
            return kUsage;
        }
        a = b + 1;
    }
    KnobRange range = cmd.quick ? quick_range() : full_range();
    bool custom = false;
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
        return kUsage;
    {
        // study.csv, study.json, index.html and one <stem>.svg a scene (study_output.h).
        const std::filesystem::path out(cmd.out);
        std::vector<NamedFile> inputs, outputs;
        for (const char* name : {"study.csv", "study.json", "index.html"}) outputs.push_back({"--out's", (out / name).string()});
        for (const std::string& path : cmd.scenes) {
            for (const NamedFile& f : scene_inputs(path)) inputs.push_back(f);
            outputs.push_back({"--out's", (out / (std::filesystem::path(path).stem().string() + ".svg")).string()});
        }
        if (!outputs_spare_inputs("study", outputs, inputs)) return kUsage;
    }
    const int64_t limit = cmd.memory_gib > 0 ? int64_t(cmd.memory_gib * double(int64_t(1) << 30)) : physical_memory_bytes();

    // Everything is checked before anything renders: a bad file, a scene without a reference or
    // a range beyond memory stops the run in one line, not an hour in.
    struct Loaded { std::string path, name; Scene scene; };
    std::vector<Loaded> scenes;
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
    for (const Loaded& l : scenes)
        if (auto ok = check_memory(l.scene, range, limit); !ok) {
            report_error("study: " + l.path + ": refused before running: " + ok.error().message);
            return kUsage;
        }

    StudyOptions options;
    options.range = range;
    options.threads = cmd.threads;
    options.timeout_seconds = cmd.timeout;
    options.phongref_exe = "/proc/self/exe";
    if (!cmd.quiet) options.progress = [](const std::string& line) { std::fprintf(stderr, "%s\n", escape_input(line).c_str()); };

    // Ctrl-C, SIGTERM or SIGHUP: POV-Ray and Blender are killed and waited for, their temporary
    // folders removed, the points not measured marked failed, what is complete written, exit 4.
    stop_children_on_signals();
    StudyRun run;
    run.range = custom ? "custom" : (cmd.quick ? "quick" : "full");
    run.repeats = range.repeats;
    run.cores = int(std::thread::hardware_concurrency());
    bool failed = false;
    StudyRenderer pr{"phongref", 0, ""}, pov{"povray", 0, ""}, cyc{"cycles", 0, ""};
    if (use_phongref) {
        if (auto s = phongref_startup_seconds(options.phongref_exe, range.repeats)) pr.startup_seconds = *s;
        run.renderers.push_back(pr);
    }
    if (use_povray) {
        if (auto s = povray_startup_seconds(std::max(3, range.repeats), 120)) pov.startup_seconds = *s;
        else pov.unavailable = s.error().message, failed = true, report_error(s.error().message);
        run.renderers.push_back(pov);
    }
    if (use_cycles) {
        if (auto s = blender_startup_seconds(std::max(1, std::min(3, range.repeats)), 600)) cyc.startup_seconds = *s;
        else cyc.unavailable = s.error().message, failed = true, report_error(s.error().message);
        run.renderers.push_back(cyc);
    }
    bool physical_noise_free = use_cycles && cyc.unavailable.empty(), any_physical = false;
    for (const Loaded& l : scenes) {
        if (interrupt_requested()) break;  // the scenes not begun are left out
        auto refs = make_references(l.scene, range, cmd.threads);
        if (!refs) {
            report_error(l.path + ": " + refs.error().message);
            return kBadInput;
        }
        SceneStudy sc;
        sc.name = l.name, sc.path = l.path, sc.description = l.scene.description;
        sc.width = l.scene.camera.width, sc.height = l.scene.camera.height;
        sc.box_grid = refs->box_grid, sc.box_floor = refs->box_floor, sc.box_floor_covered = refs->box_floor_covered, sc.peak = refs->peak;
        if (use_phongref) {
            auto p = study_phongref(l.name, l.scene, *refs, options);
            sc.points.insert(sc.points.end(), p.begin(), p.end());
        }
        if (use_povray && pov.unavailable.empty()) {
            auto p = study_povray(l.name, l.scene, *refs, options, pov.startup_seconds);
            if (p) sc.points.insert(sc.points.end(), p->begin(), p->end());
            else report_error(l.path + ": " + p.error().message), failed = true;
        }
        if (use_cycles && cyc.unavailable.empty()) {
            auto p = study_cycles(l.name, l.scene, *refs, options, cyc.startup_seconds);
            if (p) sc.points.insert(sc.points.end(), p->begin(), p->end());
            else report_error(l.path + ": " + p.error().message), failed = true;
        }
        for (const StudyPoint& p : sc.points) {
            if (p.note.rfind("failed:", 0) == 0) failed = true;
            if (p.renderer == "cycles" && p.knob == "samples") {
                any_physical = true;
                if (!p.note.empty() && p.note.find("no sampling noise") == std::string::npos) physical_noise_free = false;
            }
        }
        sc.orders = fit_orders(sc.points, *refs);
        run.scenes.push_back(std::move(sc));
    }
    if (any_physical && physical_noise_free)
        run.notes.push_back("Cycles physical mode has no sampling noise here: the exporter's point, sun and spot lights have "
                            "radius 0, there are no bounces and every sample sits at the pixel centre, so every sample "
                            "count gives the same image and no samples^-0.5 order can be measured (docs/study.md)");
    if (interrupt_requested()) {
        report_error("study: " + interrupt_cause() + ": the points not measured are marked failed, the scenes not begun "
                     "left out; what is complete is written");
        failed = true;
    }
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
    return failed ? kRuntime : kOk;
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
