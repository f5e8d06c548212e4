// `phongref export`: translate a scene for another renderer.
#include <cstdio>
#include <memory>

#include "cli/commands.h"
#include "povray/povray_export.h"

namespace phongref::cli {

namespace {

struct ExportCommand {
    std::string scene, target, output;
    bool analytic = false;
};

int run_export(const ExportCommand& cmd) {
    auto scene = load_scene_or_report(cmd.scene);
    if (!scene) return kBadInput;
    PovrayOptions options;
    options.analytic = cmd.analytic;
    auto exported = export_povray(scene.value(), options);
    if (!exported) {
        report_error(cmd.scene + ": " + exported.error().message);
        return kBadInput;
    }
    auto written = export_scene_povray(scene.value(), cmd.output, options);
    if (!written) {
        report_error(written.error().message);
        return kRuntime;
    }
    std::printf("wrote %s (%zu POV-Ray pass%s)\n", cmd.output.c_str(), exported->passes.size(),
                exported->passes.size() == 1 ? "" : "es");
    for (const std::string& note : exported->notes) std::printf("note: %s\n", note.c_str());
    return kOk;
}

}  // namespace

void add_export_command(CLI::App& app, Action& action) {
    auto cmd = std::make_shared<ExportCommand>();
    CLI::App* sub = app.add_subcommand("export", "Translate a scene into another renderer's format");
    sub->add_option("scene", cmd->scene, "Scene file (JSON)")->required();
    sub->add_option("--to", cmd->target, "Target format")->required()->check(CLI::IsMember({"povray"}));
    sub->add_option("-o,--output", cmd->output, "Output file (.pov)")->required();
    sub->add_flag("--analytic", cmd->analytic, "Exact spheres and planes instead of the rasteriser's triangles");
    sub->callback([cmd, &action] { action = [cmd] { return run_export(*cmd); }; });
}

}  // namespace phongref::cli
