// `phongref crossval`: render a scene with phongref and an external renderer and compare.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "cli/commands.h"
#include "crossval/crossval.h"

namespace phongref::cli {

namespace {

struct CrossvalCommand {
    std::string scene, with = "povray", out_dir;
    bool analytic = false, json = false;
    int threads = 0;
    double timeout = 120;
};

int run_crossval(const CrossvalCommand& cmd) {
    auto scene = load_scene_or_report(cmd.scene);
    if (!scene) return kBadInput;
    CrossvalOptions options;
    options.analytic = cmd.analytic;
    options.out_dir = cmd.out_dir;
    options.threads = cmd.threads;
    options.timeout_seconds = cmd.timeout;
    options.scene_label = cmd.scene;
    if (auto ok = check_crossval_input(scene.value(), options); !ok) {
        report_error(cmd.scene + ": " + ok.error().message);
        return kBadInput;
    }
    auto report = crossval_povray(scene.value(), options);
    if (!report) {
        report_error(report.error().message);
        return kRuntime;
    }
    if (cmd.json)
        std::printf("%s\n", report_json(report.value()).c_str());
    else
        std::printf("%s", report_summary(report.value()).c_str());
    return report->passed ? kOk : kCheckFailed;
}

}  // namespace

void add_crossval_command(CLI::App& app, Action& action) {
    auto cmd = std::make_shared<CrossvalCommand>();
    CLI::App* sub = app.add_subcommand(
        "crossval", "Cross-validate phongref against POV-Ray 3.7: whole image, diffuse falloff, highlight placement");
    sub->add_option("scene", cmd->scene, "Scene file (JSON)")->required();
    sub->add_option("--with", cmd->with, "External renderer")->check(CLI::IsMember({"povray"}))->capture_default_str();
    sub->add_option("--out", cmd->out_dir, "Folder for the SDL, images, heat maps and report.json");
    sub->add_flag("--analytic", cmd->analytic, "Compare the analytic reference (exact spheres and planes) instead");
    sub->add_option("--threads", cmd->threads, "phongref's render threads (0: all cores)")->check(CLI::Range(0, 256));
    sub->add_option("--timeout", cmd->timeout, "Seconds before a POV-Ray run is stopped")
        ->check(CLI::PositiveNumber)->capture_default_str();
    sub->add_flag("--json", cmd->json, "Print the JSON report instead of the summary");
    sub->callback([cmd, &action] { action = [cmd] { return run_crossval(*cmd); }; });
}

}  // namespace phongref::cli
