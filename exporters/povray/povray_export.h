// Scene -> POV-Ray 3.7 SDL: camera, lights (with OpenGL attenuation mapped onto `fade`),
// finishes and the rasteriser's own triangles as mesh2 (or exact spheres and polygons for the
// analytic reference). Where one POV-Ray file cannot express the scene, the export is split
// into passes whose images sum, in linear light, to the scene's image (docs/povray.md).
// Not for: running POV-Ray or comparing images (src/crossval/); never includes the renderer.
#pragma once
#include <string>
#include <vector>

#include "base/error.h"
#include "scene/scene.h"

namespace phongref {

// Which part of the model a POV-Ray export renders, to match phongref's RenderPasses.
enum class PovrayTerms {
    all,       // the whole image: ke + ka La + diffuse + specular
    ambient,   // ke + ka (La_global + sum La_i)            (RenderPasses::ambient)
    diffuse,   // sum_i att_i spot_i kd Ld_i max(n.l_i, 0)  (RenderPasses::diffuse)
    specular,  // sum_i att_i spot_i ks Ls_i S_i            (RenderPasses::specular)
    coverage,  // red 1 on every object, 0 elsewhere (silhouettes, for the comparison mask); green
               // (i + 1) / (objects + 1) on object i (occlusion boundaries); blue the eye-space depth
               // over coverage_depth_range (which surface is seen): the same encoding as the Blender
               // exporter's coverage pass
};
const char* to_string(PovrayTerms terms);

struct PovrayOptions {
    bool analytic = false;  // spheres as `sphere`, quads as `polygon` (render_analytic's shapes)
    PovrayTerms terms = PovrayTerms::all;
    int light = -1;  // >= 0: only Scene::lights[light] (per-light diffuse/specular passes)
    // Every light colour, ambient_light and emission times `exposure`, so that values above 1,
    // which a PNG clips, stay below it; whoever reads the images divides by it (the runner does).
    double exposure = 1;
};

// OpenGL attenuation 1 / (a + b d + c d^2) as a sum of POV-Ray fade terms
// weight * 2 / (1 + (d / fade_distance)^fade_power) (fade_power 0: the constant weight).
struct FadeTerm {
    double weight = 1;
    double fade_distance = 0;
    double fade_power = 0;
};
struct FadeMapping {
    std::vector<FadeTerm> terms;
    double max_relative_error = 0;  // over [d_min, d_max]
    std::string method;             // how the mapping was made, for the notes
};

// One POV-Ray file. Its rendered image, restricted to `channel` (-1: all three channels; 0..2:
// only that channel, the others are to be ignored), is one addend of the exported image.
struct PovrayPass {
    std::string name;  // "full", "ambient", "diffuse", "specular", "specular_r", ...
    std::string sdl;
    int channel = -1;
};

struct PovrayExport {
    std::vector<PovrayPass> passes;  // sum in linear light = the requested terms
    // One line per decomposition or approximation (what was done and, for an approximation,
    // the largest error over the scene's range); empty when the export is exact in one file.
    std::vector<std::string> notes;
    double max_relative_error = 0;  // largest relative error of any approximation (0: exact)
    // Per scene light, the fade terms its attenuation became (a single {1, 0, 0} term: none),
    // so that a comparison can evaluate what POV-Ray renders where the mapping approximates.
    std::vector<FadeMapping> attenuation;
    int width = 0, height = 0;      // +W and +H to render with
    double exposure = 1;            // PovrayOptions::exposure: divide the images by it
};

// ---- The export's stages, in the order export_povray runs them (each testable alone) ----

// What one POV-Ray file renders of the model.
struct PovrayPassSpec {
    std::string name;
    bool ambient = false, diffuse = false, specular = false, coverage = false;
    int channel = -1;         // specular amount from ks[channel], image channel kept
    double spec_scale = 1;    // Ls_i = spec_scale Ld_i when specular shares the diffuse lights
    int light = -1;
    bool colour_is_ls = false;  // lights coloured Ls, diffuse amount diffuse_scale (Ld_i = diffuse_scale Ls_i)
    double diffuse_scale = 1;
};
struct PovrayPassPlan {
    std::vector<PovrayPassSpec> passes;  // the first is the file the caller names
    std::vector<std::string> notes;      // one per split, saying why and that it is exact
};

// The options in range, and the analytic mode's rule (phong shading; spheres and quads only).
Expected<bool> check_povray_export(const Scene& scene, const PovrayOptions& options);
// The files whose images sum to options.terms of the scene: one, unless a POV-Ray light's one
// colour, its pigment-scaled ambient or its grey highlight amount cannot carry the scene's
// terms (docs/povray.md, "Decomposition").
PovrayPassPlan plan_povray_passes(const Scene& scene, const PovrayOptions& options);

// Fails (one line) only for scenes the mode cannot express at all: analytic mode with shapes
// other than spheres and quads, or options out of range.
Expected<PovrayExport> export_povray(const Scene& scene, const PovrayOptions& options = {});

// The command-line arguments (after the program name) that render `pov` to the 16-bit linear
// PNG `png` without display or antialiasing, one ray through each pixel centre.
std::vector<std::string> povray_arguments(const std::string& pov, const std::string& png, int width,
                                          int height);

// Writes the export of the whole image to out_path (the first pass) and any further passes next
// to it as <stem>.<pass name>.pov; each file appears complete or not at all. The first file's
// header lists the other passes and how to sum them.
Expected<bool> export_scene_povray(const Scene& scene, const std::string& out_path,
                                   const PovrayOptions& options = {});

// The same, returning what export_povray returns except the passes' text (PovrayPass::sdl
// empty): the files are written as they are made, never held in memory whole.
Expected<PovrayExport> write_povray_files(const Scene& scene, const std::string& out_path,
                                          const PovrayOptions& options = {});
// Scene text (names, descriptions) made safe for an SDL line comment: printable ASCII other
// than '\\', '/', '*', '"' and '#' is kept, every other byte becomes \xNN.
std::string sdl_comment_text(const std::string& text);

// Shortest round-trip decimal (std::to_chars) for doubles and floats.
std::string sdl_number(double v);
std::string sdl_number(float v);

// POV-Ray's Blinn-Phong highlight is specular * max(n.h, 0)^(1/roughness) (POV-Ray 3.7 finish
// `specular`; docs/povray.md), so the model's exponent alpha becomes roughness 1/alpha. alpha = 0
// is written as 1e300 (exponent 1e-300: 1 wherever the cosine is positive).
double povray_roughness(double shininess);

FadeMapping map_attenuation(const Attenuation& k, double d_min, double d_max);
double evaluate_fade(const FadeMapping& m, double d);  // the mapped attenuation at distance d

}  // namespace phongref
