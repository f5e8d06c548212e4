// `phongref convert IN OUT`: a scene from any format phongref reads (native JSON, glTF, OBJ +
// MTL) into any it writes (native JSON, glTF, OBJ + MTL + sidecar, POV-Ray SDL, a Blender
// script), by OUT's extension or --to. docs/convert.md has every mapping.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "blender/blender_export.h"
#include "cli/commands.h"
#include "gltf/gltf_export.h"
#include "obj/obj_export.h"
#include "povray/povray_export.h"
#include "scene/text_file.h"
#include "scene/write_scene.h"

namespace phongref::cli {

namespace {

namespace fs = std::filesystem;

struct ConvertCommand {
    std::string input, output, to;
};

std::string target_of(const std::string& output) {
    std::string ext = fs::path(output).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".json") return "native";
    if (ext == ".gltf") return "gltf";
    if (ext == ".glb") return "glb";
    if (ext == ".obj") return "obj";
    if (ext == ".pov") return "povray";
    if (ext == ".py") return "blender";
    return "";
}

int report_warnings(const std::vector<std::string>& warnings) {
    for (const std::string& w : warnings) {
        if (import_options().strict) {
            report_error("--strict: " + w);
            return kBadInput;
        }
        std::fprintf(stderr, "warning: %s\n", w.c_str());
    }
    return kOk;
}

int run_convert(const ConvertCommand& cmd) {
    const std::string target = cmd.to.empty() ? target_of(cmd.output) : cmd.to;
    if (target.empty()) {
        report_error("convert: cannot tell the target format from '" + cmd.output +
                     "' (.json, .gltf, .glb, .obj, .pov, .py); give --to");
        return kUsage;
    }
    auto scene = load_scene_or_report(cmd.input);
    if (!scene) return kBadInput;
    std::vector<std::string> files, warnings;
    if (target == "native") {
        const std::string text = scene_to_json(*scene, fs::path(cmd.output).parent_path().string()).dump(2) + "\n";
        if (auto ok = write_text_file_atomically(cmd.output, text); !ok) {
            report_error(ok.error().message);
            return kRuntime;
        }
        files.push_back(cmd.output);
    } else if (target == "gltf" || target == "glb") {
        if ((target == "glb") != (target_of(cmd.output) == "glb") && target_of(cmd.output) != "") {
            report_error("convert: --to " + target + " does not match the extension of '" + cmd.output + "'");
            return kUsage;
        }
        if (import_options().strict)  // refused before anything is written
            if (auto f = export_gltf(*scene, target == "glb"); f && !f->warnings.empty()) return report_warnings(f->warnings);
        auto written = export_gltf_file(*scene, cmd.output);
        if (!written) {
            report_error(written.error().message);
            return kRuntime;
        }
        files = written->files, warnings = written->warnings;
    } else if (target == "obj") {
        auto written = export_obj_scene(*scene, cmd.output);
        if (!written) {
            report_error(written.error().message);
            return kRuntime;
        }
        warnings = *written;
        const fs::path stem = fs::path(cmd.output).replace_extension();
        files = {cmd.output, stem.string() + ".mtl", stem.string() + ".scene.json"};
        if (import_options().strict && !warnings.empty()) {  // nothing half-done: take the files back
            std::error_code ec;
            const SignalDeferral all_or_none;  // a signal must not leave some of them
            for (const std::string& f : files) fs::remove(f, ec);
            return report_warnings(warnings);
        }
    } else if (target == "povray") {
        auto exported = export_povray(*scene, {});
        if (!exported) {
            report_error(cmd.input + ": " + exported.error().message);
            return kBadInput;
        }
        if (auto ok = export_scene_povray(*scene, cmd.output, {}); !ok) {
            report_error(ok.error().message);
            return kRuntime;
        }
        files.push_back(cmd.output);
        warnings = exported->notes;
    } else if (target == "blender") {
        auto exported = export_blender(*scene, {});
        if (!exported) {
            report_error(cmd.input + ": " + exported.error().message);
            return kBadInput;
        }
        if (auto ok = export_scene_blender(*scene, cmd.output, {}); !ok) {
            report_error(ok.error().message);
            return kRuntime;
        }
        files.push_back(cmd.output);
        warnings = exported->notes;
    }
    for (const std::string& f : files) std::printf("wrote %s\n", f.c_str());
    return report_warnings(warnings);
}

}  // namespace

void add_convert_command(CLI::App& app, Action& action) {
    auto cmd = std::make_shared<ConvertCommand>();
    CLI::App* sub = app.add_subcommand(
        "convert", "Convert a scene between phongref's JSON, glTF 2.0 (.gltf, .glb) and OBJ + MTL, or export it to "
                   "POV-Ray SDL (.pov) or a Blender script (.py)");
    sub->add_option("input", cmd->input, "Scene file: .json, .gltf, .glb or .obj")->required();
    sub->add_option("output", cmd->output, "File to write; its extension chooses the format unless --to is given")->required();
    sub->add_option("--to", cmd->to, "Target format")->check(CLI::IsMember({"native", "gltf", "glb", "obj", "povray", "blender"}));
    sub->callback([cmd, &action] { action = [cmd] { return run_convert(*cmd); }; });
}

}  // namespace phongref::cli
