// `phongref export`: translate a scene for another renderer.
#include <cstdio>
#include <memory>

#include "cli/checks.h"
#include "cli/commands.h"
#include "blender/blender_export.h"
#include "povray/povray_export.h"

namespace phongref::cli {

namespace {

struct ExportCommand {
    std::string scene, target, output;
    bool analytic = false, exact = false;
};

int export_povray_file(const ExportCommand& cmd, const Scene& scene) {
    PovrayOptions options;
    options.analytic = cmd.analytic;
    // One pass over the scene, streamed to the files: exporting first in memory to find the
    // scene's errors held the whole SDL twice. An error of the export itself names
    // the exporter ("povray export: ..."); anything else is the file system's.
    auto exported = write_povray_files(scene, cmd.output, options);
    if (!exported) {
        const bool scene_error = exported.error().message.rfind("povray export:", 0) == 0;
        report_error(scene_error ? cmd.scene + ": " + exported.error().message : exported.error().message);
        return scene_error ? kBadInput : kRuntime;
    }
    std::printf("wrote %s (%zu POV-Ray pass%s)\n", cmd.output.c_str(), exported->passes.size(),
                exported->passes.size() == 1 ? "" : "es");
    for (const std::string& note : exported->notes) std::printf("note: %s\n", note.c_str());
    return kOk;
}

int export_blender_file(const ExportCommand& cmd, const Scene& scene) {
    BlenderOptions options;
    options.mode = cmd.exact ? BlenderMode::exact : BlenderMode::physical;
    auto exported = export_blender(scene, options);
    if (!exported) {
        report_error(cmd.scene + ": " + exported.error().message);
        return kBadInput;
    }
    auto written = export_scene_blender(scene, cmd.output, options);
    if (!written) {
        report_error(written.error().message);
        return kRuntime;
    }
    std::printf("wrote %s (Blender script, %s mode)\n", cmd.output.c_str(), to_string(options.mode));
    for (const std::string& note : exported->notes) std::printf("note: %s\n", note.c_str());
    return kOk;
}

int run_export(const ExportCommand& cmd) {
    if (cmd.analytic && cmd.target != "povray") {
        report_error("--analytic applies to --to povray only");
        return kUsage;
    }
    if (cmd.exact && cmd.target != "blender") {
        report_error("--exact applies to --to blender only");
        return kUsage;
    }
    if (!outputs_spare_inputs("export", {{"-o", cmd.output}}, scene_inputs(cmd.scene))) return kUsage;
    auto scene = load_scene_or_report(cmd.scene);
    if (!scene) return kBadInput;
    return cmd.target == "povray" ? export_povray_file(cmd, scene.value()) : export_blender_file(cmd, scene.value());
}

}  // namespace

void add_export_command(CLI::App& app, Action& action) {
    auto cmd = std::make_shared<ExportCommand>();
    CLI::App* sub = app.add_subcommand("export", "Translate a scene into another renderer's format");
    sub->add_option("scene", cmd->scene, "Scene file (JSON)")->required();
    sub->add_option("--to", cmd->target, "Target: povray (SDL) or blender (a Python script for blender -b)")
        ->required()
        ->check(CLI::IsMember({"povray", "blender"}));
    sub->add_option("-o,--output", cmd->output, "Output file (.pov for povray, .py for blender)")->required();
    sub->add_flag("--analytic", cmd->analytic, "povray: exact spheres and planes instead of the rasteriser's triangles");
    sub->add_flag("--exact", cmd->exact, "blender: the phongref formula built from shader nodes instead of lights and BSDFs");
    sub->callback([cmd, &action] { action = [cmd] { return run_export(*cmd); }; });
}

}  // namespace phongref::cli
