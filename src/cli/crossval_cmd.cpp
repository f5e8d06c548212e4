// `phongref crossval`: render scenes with phongref and with POV-Ray and/or Blender and compare.
// All scenes checked against Blender share one Blender process (its start-up is ~2 s).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "cli/commands.h"
#include "crossval/blender_crossval.h"
#include "crossval/crossval.h"
#include "scene/text_file.h"

namespace phongref::cli {

namespace {

struct CrossvalCommand {
    std::vector<std::string> scenes;
    std::vector<std::string> with{"povray"};
    std::string out_dir;
    bool analytic = false, json = false, exact_only = false, physical_only = false;
    int threads = 0, samples = 1;
    double timeout = 120;
};

std::string scene_out_dir(const CrossvalCommand& cmd, const std::string& renderer, const std::string& scene) {
    if (cmd.out_dir.empty()) return "";
    std::filesystem::path dir(cmd.out_dir);
    if (cmd.scenes.size() > 1) dir /= std::filesystem::path(scene).stem();
    return (dir / renderer).string();
}

int run_crossval(const CrossvalCommand& cmd) {
    std::vector<Scene> scenes;
    for (const std::string& path : cmd.scenes) {
        auto scene = load_scene_or_report(path);
        if (!scene) return kBadInput;
        scenes.push_back(std::move(scene.value()));
    }
    const bool povray = std::find(cmd.with.begin(), cmd.with.end(), "povray") != cmd.with.end();
    const bool blender = std::find(cmd.with.begin(), cmd.with.end(), "blender") != cmd.with.end();
    if (!povray && !blender) {
        report_error("--with needs povray, blender or both");
        return kUsage;
    }
    bool passed = true;
    std::ostringstream json;  // one report: {"povray": [...], "blender": [...]}
    json << "{";
    if (povray) {
        json << "\"povray\": [";
        for (size_t i = 0; i < scenes.size(); ++i) {
            CrossvalOptions options;
            options.analytic = cmd.analytic;
            options.out_dir = scene_out_dir(cmd, "povray", cmd.scenes[i]);
            options.threads = cmd.threads;
            options.timeout_seconds = cmd.timeout;
            options.scene_label = cmd.scenes[i];
            if (auto ok = check_crossval_input(scenes[i], options); !ok) {
                report_error(cmd.scenes[i] + ": " + ok.error().message);
                return kBadInput;
            }
            auto report = crossval_povray(scenes[i], options);
            if (!report) {
                report_error(report.error().message);
                return kRuntime;
            }
            if (!cmd.json) std::printf("%s", report_summary(report.value()).c_str());
            json << (i ? ", " : "") << report_json(report.value());
            passed = passed && report->passed;
        }
        json << "]";
    }
    if (blender) {
        if (cmd.analytic) {
            report_error("--analytic applies to POV-Ray only: Blender renders the tessellated meshes");
            return kUsage;
        }
        BlenderCrossvalOptions options;
        options.exact = !cmd.physical_only;
        options.physical = !cmd.exact_only;
        options.samples = cmd.samples;
        options.threads = cmd.threads;
        options.timeout_seconds = cmd.timeout * double(scenes.size());
        options.out_dir = cmd.out_dir.empty() ? "" : (std::filesystem::path(cmd.out_dir) / "blender").string();
        std::vector<BlenderCrossvalCase> cases;
        for (size_t i = 0; i < scenes.size(); ++i) cases.push_back({scenes[i], std::nullopt, cmd.scenes[i]});
        auto reports = crossval_blender(cases, options);
        if (!reports) {
            report_error(reports.error().message);
            return kRuntime;
        }
        json << (povray ? ", " : "") << "\"blender\": [";
        for (size_t i = 0; i < reports->size(); ++i) {
            const BlenderCrossvalReport& r = (*reports)[i];
            if (!cmd.json) std::printf("%s", blender_report_summary(r).c_str());
            json << (i ? ", " : "") << blender_report_json(r);
            passed = passed && r.passed;
        }
        json << "]";
    }
    json << "}";
    if (cmd.json) std::printf("%s\n", json.str().c_str());
    if (!cmd.out_dir.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(cmd.out_dir, ec);
        const std::string path = (std::filesystem::path(cmd.out_dir) / "crossval.json").string();
        auto written = write_text_file_atomically(path, json.str() + "\n");
        if (!written) {
            report_error(written.error().message);
            return kRuntime;
        }
    }
    return passed ? kOk : kCheckFailed;
}

}  // namespace

void add_crossval_command(CLI::App& app, Action& action) {
    auto cmd = std::make_shared<CrossvalCommand>();
    CLI::App* sub = app.add_subcommand(
        "crossval", "Cross-validate phongref against POV-Ray 3.7 and/or Blender 3.4 (Cycles): whole image, "
                    "diffuse falloff, highlight placement");
    sub->add_option("scenes", cmd->scenes, "Scene files (JSON); Blender renders all of them in one process")
        ->required();
    sub->add_option("--with", cmd->with, "External renderers, comma-separated")
        ->delimiter(',')
        ->check(CLI::IsMember({"povray", "blender"}))
        ->capture_default_str();
    sub->add_option("--out", cmd->out_dir,
                    "Folder for exported files, images, heat maps, per-renderer reports and crossval.json");
    sub->add_flag("--analytic", cmd->analytic, "POV-Ray: compare the analytic reference (exact spheres and planes)");
    CLI::Option* exact =
        sub->add_flag("--exact", cmd->exact_only, "Blender: only the exact node-built model against the whole image");
    sub->add_flag("--physical", cmd->physical_only, "Blender: only the physical falloff and highlight checks")
        ->excludes(exact);
    sub->add_option("--samples", cmd->samples, "Blender: Cycles samples per pixel")->check(CLI::Range(1, 4096));
    sub->add_option("--threads", cmd->threads, "Render threads (0: all cores)")->check(CLI::Range(0, 256));
    sub->add_option("--timeout", cmd->timeout, "Seconds allowed per external render of one scene")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    sub->add_flag("--json", cmd->json, "Print the JSON report instead of the summaries");
    sub->callback([cmd, &action] { action = [cmd] { return run_crossval(*cmd); }; });
}

}  // namespace phongref::cli
