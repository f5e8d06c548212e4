// The subcommands of `phongref`, one file each (CLI11's subcommands-in-files pattern): each
// adds its options to the app and leaves the function that runs it in `action`. Only this
// folder talks to the user and chooses exit codes.
#pragma once
#include <functional>
#include <optional>
#include <utility>
#include <string>

#include <CLI/CLI.hpp>

#include "base/error.h"
#include "scene/import_scene.h"
#include "scene/scene.h"

namespace phongref::cli {

// Exit codes, documented in docs/cli.md.
enum ExitCode : int {
    kOk = 0,          // success; crossval: every check passed
    kCheckFailed = 1, // crossval: a comparison exceeded its threshold
    kUsage = 2,       // bad command line
    kBadInput = 3,    // the scene or a file it names is invalid
    kRuntime = 4,     // I/O failure, missing or failing external renderer, internal error
};

using Action = std::function<int()>;

void add_render_command(CLI::App& app, Action& action);
void add_info_command(CLI::App& app, Action& action);
void add_export_command(CLI::App& app, Action& action);
void add_crossval_command(CLI::App& app, Action& action);
void add_convert_command(CLI::App& app, Action& action);
void add_compare_command(CLI::App& app, Action& action);
void add_grade_command(CLI::App& app, Action& action);
void add_study_command(CLI::App& app, Action& action);

// --shard I/N of the batch commands: 1 <= I <= N, or nullopt.
std::optional<std::pair<long, long>> parse_shard(const std::string& s);

// How every command reads scene files (--allow-outside, --strict, --scene: options of the app,
// accepted after any subcommand).
ImportOptions& import_options();
void add_import_options(CLI::App& app);

// Renders the embedded default scene to phongref-default.png: what `phongref` alone does.
int render_default_scene();

// Loads a scene file of any format phongref reads (import_scene.h), printing its warnings one
// per line, or prints its one-line error; shared by every subcommand.
Expected<Scene> load_scene_or_report(const std::string& path);
void report_error(const std::string& message);

}  // namespace phongref::cli
