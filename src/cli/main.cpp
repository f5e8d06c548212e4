// phongref: the command-line front end. Thin by design: parse, call the library, report.
#include <cstdio>
#include <exception>

#include "cli/commands.h"
#include "scene/load_scene.h"

namespace phongref::cli {

void report_error(const std::string& message) { std::fprintf(stderr, "phongref: %s\n", message.c_str()); }

Expected<Scene> load_scene_or_report(const std::string& path) {
    auto scene = load_scene_file(path);
    if (!scene) report_error(scene.error().message);
    return scene;
}

}  // namespace phongref::cli

int main(int argc, char** argv) {
    using namespace phongref::cli;
    CLI::App app{
        "phongref: the reference renderer for the classic Phong / Blinn-Phong local illumination model.\n"
        "Run with no arguments to render the embedded default scene to phongref-default.png."};
    app.require_subcommand(0, 1);
    app.set_version_flag("--version", "phongref 0.1.0");
    Action action;
    add_render_command(app, action);
    add_info_command(app, action);
    add_export_command(app, action);
    add_crossval_command(app, action);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int code = app.exit(e);
        return code == 0 ? kOk : kUsage;
    }
    try {
        return action ? action() : render_default_scene();
    } catch (const std::exception& e) {
        report_error(std::string("internal error: ") + e.what());
        return kRuntime;
    }
}
