// `phongref convert IN OUT`: a scene from any format phongref reads (native JSON, glTF, OBJ +
// MTL) into any it writes (native JSON, glTF, OBJ + MTL + sidecar, POV-Ray SDL, a Blender
// script), by OUT's extension or --to. docs/convert.md has every mapping.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "blender/blender_export.h"
#include "cli/checks.h"
#include "cli/commands.h"
#include "gltf/gltf_export.h"
#include "obj/obj_export.h"
#include "povray/povray_export.h"
#include "scene/import_scene.h"
#include "scene/load_scene.h"
#include "base/text_file.h"
#include "scene/write_scene.h"

#include <stdlib.h>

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

// The files a conversion to target writes (a .gltf's buffer and OBJ's MTL and sidecar beside
// the output, as the exporters name them), for the check against the inputs. POV-Ray's further
// passes, <stem>.<pass>.pov, are named only by the export.
std::vector<NamedFile> convert_outputs(const std::string& output, const std::string& target) {
    std::vector<NamedFile> files = {{"the output", output}};
    const fs::path stem = fs::path(output).replace_extension();
    if (target == "gltf") files.push_back({"the output's buffer", stem.string() + ".bin"});
    if (target == "obj") {
        files.push_back({"the output's MTL file", stem.string() + ".mtl"});
        files.push_back({"the output's sidecar", stem.string() + ".scene.json"});
    }
    return files;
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

// convert never writes a scene phongref would refuse to read: a target phongref
// reads is first written into a private folder (the native JSON: kept in memory, since its mesh
// files are named relative to OUT's folder) and loaded from there as the command's own options
// would load it; only then is it written for real, so a refusal leaves nothing behind
// (docs/convert.md, "Checked by reading it back"). Error: the loader's line, naming OUT.
Expected<bool> check_reloads(const Scene& scene, const std::string& target, const std::string& output) {
    ImportOptions options = import_options();
    options.strict = false;  // what the command warns about is not a reason to refuse its output
    options.sidecar.clear();  // an OBJ target reads the sidecar written beside it
    const fs::path out_dir = fs::path(output).parent_path().empty() ? fs::path(".") : fs::path(output).parent_path();
    if (target == "native") {
        const std::string text = scene_to_json(scene, out_dir.string()).dump(2) + "\n";
        auto loaded = load_scene_text(text, output, out_dir.string(), {.allow_outside = options.allow_outside});
        if (!loaded) return Error{"convert: the scene as written would not load back: " + loaded.error().message};
        return true;
    }
    std::string folder = (fs::temp_directory_path() / "phongref-convert-check-XXXXXX").string();
    if (!mkdtemp(folder.data())) return Error{"convert: cannot make a folder to check the output in: " + folder};
    struct Remove {
        std::string folder;
        ~Remove() {
            std::error_code ec;
            fs::remove_all(folder, ec);
        }
    } remove{folder};
    const std::string name = fs::path(output).filename().string(), copy = folder + "/" + name;
    std::string refused;
    if (target == "obj") {
        if (auto written = export_obj_scene(scene, copy); !written) refused = written.error().message;
    } else if (auto written = export_gltf_file(scene, copy); !written) {
        refused = written.error().message;
    }
    if (refused.empty())
        if (auto loaded = import_scene(copy, options); !loaded) refused = loaded.error().message;
    if (refused.empty()) return true;
    // The copy's folder in the message is OUT's.
    for (size_t at; (at = refused.find(folder + "/")) != std::string::npos;) refused.replace(at, folder.size() + 1, (out_dir / "").string());
    return Error{"convert: the scene as written would not load back: " + refused};
}

int run_convert(const ConvertCommand& cmd) {
    const std::string target = cmd.to.empty() ? target_of(cmd.output) : cmd.to;
    if (target.empty()) {
        report_error("convert: cannot tell the target format from '" + cmd.output +
                     "' (.json, .gltf, .glb, .obj, .pov, .py); give --to");
        return kUsage;
    }
    if (!outputs_spare_inputs("convert", convert_outputs(cmd.output, target), scene_inputs(cmd.input))) return kUsage;
    auto scene = load_scene_or_report(cmd.input);
    if (!scene) return kBadInput;
    std::vector<std::string> files, warnings;
    if (target == "native") {
        const std::string text = scene_to_json(*scene, fs::path(cmd.output).parent_path().string()).dump(2) + "\n";
        if (auto ok = check_reloads(*scene, target, cmd.output); !ok) {
            report_error(ok.error().message);
            return kBadInput;
        }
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
        if (auto ok = check_reloads(*scene, target, cmd.output); !ok) {
            report_error(ok.error().message);
            return kBadInput;
        }
        auto written = export_gltf_file(*scene, cmd.output);
        if (!written) {
            report_error(written.error().message);
            return kRuntime;
        }
        files = written->files, warnings = written->warnings;
    } else if (target == "obj") {
        if (auto ok = check_reloads(*scene, target, cmd.output); !ok) {
            report_error(ok.error().message);
            return kBadInput;
        }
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
