// Scene -> a standalone Blender 3.4 Python script that builds the scene in an empty file and
// renders it with Cycles on the CPU to linear float EXR (docs/blender.md). Two modes: physical
// (Diffuse and Glossy BSDFs lit by point, sun and spot lights whose powers are mapped so that
// Cycles' Lambert result equals phongref's diffuse term) and exact (phongref's formula built from
// Geometry, Math and Emission nodes, so Cycles reproduces the whole image).
// Not for: running Blender or comparing images (src/crossval/); never includes the renderer.
#pragma once
#include <string>
#include <vector>

#include "base/error.h"
#include "scene/scene.h"

namespace phongref {

enum class BlenderMode {
    physical,  // BSDFs and lights: checks Cycles' light transport against the model's physics
    exact,     // the model as shader nodes on an Emission: checks geometry, camera, interpolation
};
const char* to_string(BlenderMode mode);

struct BlenderOptions {
    BlenderMode mode = BlenderMode::physical;
};

struct BlenderExport {
    std::string script;              // the whole Python script
    std::vector<std::string> notes;  // substitutions and approximations (one line each)
    int width = 0, height = 0;
};

// The script's command line, after Blender's `--`:
//   [--output IMG.exr] [--samples N] [--pass all|ambient|diffuse|specular|coverage] [--light I]
// --light I keeps only Scene::lights[I] (per-light passes for the falloff check). The script
// also defines run(output, samples, pass_name, light), which the batch driver calls.
// Fails (one line) only for scenes the exporter cannot express at all.
Expected<BlenderExport> export_blender(const Scene& scene, const BlenderOptions& options = {});

// Writes export_blender's script to out_path; the file appears complete or not at all.
Expected<bool> export_scene_blender(const Scene& scene, const std::string& out_path,
                                    const BlenderOptions& options = {});

// Ashikhmin-Shirley roughness of the Glossy BSDF standing in for a material's highlight:
// (2 / (e + 2))^(1/4) with e = shininess (Blinn-Phong) or 4 shininess (Phong); docs/blender.md.
double blender_glossy_roughness(const Material& m);

// Any bytes as a Python expression that evaluates to the same text and cannot break out of the
// literal: b'...'.decode('utf-8', 'replace') with only printable ASCII other than ' and \ kept,
// every other byte as \xNN.
std::string python_string(const std::string& text);
// Shortest round-trip decimal (std::to_chars); Python reads it back to the same double/float.
std::string py_number(double v);
std::string py_number(float v);

// The command line (after `blender`) that runs `script` headless with the given arguments
// after `--`: -b --factory-startup -noaudio --python-exit-code 1 --python script -- args.
std::vector<std::string> blender_arguments(const std::string& script, const std::vector<std::string>& script_args);

}  // namespace phongref
