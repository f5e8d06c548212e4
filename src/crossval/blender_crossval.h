// Cross-validation of phongref against Blender 3.4 / Cycles: export each scene twice (exact and
// physical mode, exporters/blender/), render every scene's jobs in ONE Blender process
// (blender_runner.h), render phongref's rasteriser with per-light passes, and compare:
//   exact mode     the whole image (the model as shader nodes) over the silhouette mask;
//   physical mode  the Emission term against the ambient pass, each light's Lambert falloff (Cycles' Diffuse BSDF under the documented power
//                  mapping, no fitted factor) and the highlights' positions and widths (Glossy
//                  BSDF, Ashikhmin-Shirley) against phongref's specular pass.
// Thresholds and their measurements: docs/blender.md. Not for: the command line or printing.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "compare/compare.h"
#include "scene/error.h"
#include "scene/scene.h"

namespace phongref {

// Defaults, each measured on the reference scenes (docs/blender.md, "Measured agreement").
struct BlenderThresholds {
    // Exact mode, masked: both renderers evaluate the same float formula at the same pixel
    // centre; what differs is float rounding of the hit point, the interpolation and pow().
    // Measured over the 28 reference scenes: rmse <= 1.9e-5, except 3.2e-5 on spot_mesh.
    double exact_rmse = 1e-4;
    // Measured max <= 4.1e-4 (shininess 500: a 1e-7 change of n.h is 5e-5 relative), except
    // 1.9e-3 on spot_mesh at a fold of the scanned mesh where the image changes by 0.2 per pixel:
    // the rasteriser snaps vertices to 1/256 px (raster/setup.h), Cycles intersects in float,
    // so the sample lands ~0.005 px apart there. 3e-3 stays below one 8-bit step (3.9e-3).
    double exact_max_abs = 3e-3;
    double exact_pixel_share = 1e-4;
    double pixel_threshold = 4e-3;  // one 8-bit step and a bit: the share counts visible errors
    // Physical mode Lambert law (point, sun and spot lights are exact in Cycles: no sampling
    // noise). Fitted scale and exponent: measured within 1.5e-4 of 1 on every scene. The
    // largest per-pixel deviation: <= 1e-3 on 21 of 22 lights (float EXR, phongref's float
    // kernels, near the terminator where the value is small), 7.4e-3 on spot_mesh next to a fold.
    // A wrong power (4 pi instead of 4 pi^2) is a factor 1/pi; a light moved by 0.25 deviates 19%.
    double falloff_fit_rel = 1e-3;  // |scale - 1| and |exponent - 1| of the fitted cosine law
    double falloff_rel = 1e-2;      // max |I_blender / I_phongref - 1| over the checked pixels
    // Highlight centres (physical mode) against phongref's Blinn-Phong / Phong peak. Cycles'
    // Glossy lobe carries Fresnel, shadowing and 1 / (4 n.l n.v) terms whose gradient drags its
    // peak a little: measured <= 0.24 px at roughness <= kMaxHighlightRoughness (0.24 at 0.37,
    // <= 0.11 at <= 0.27). A mirrored camera or a shifted light moves the peak by many pixels.
    double highlight_px = 0.5;
    // |FWHM_blender / FWHM_phongref - 1|: the Ashikhmin-Shirley lobe of the mapped roughness is
    // not Blinn-Phong's, so the width agrees only roughly: measured <= 0.058 (Phong 100, through
    // the 4 alpha exponent mapping), <= 0.03 for Blinn-Phong; halving the exponent widens the
    // lobe by 41% (FWHM ~ 1 / sqrt(exponent)).
    double highlight_width_rel = 0.15;
};
// The defaults with a scene's own `crossval` thresholds put in for the checks they name:
// rmse, max_abs and pixel_share for the exact-mode image, falloff_rel for the largest deviation
// from the Lambert law (not the fit's scale and exponent), highlight_px and highlight_width_rel.
BlenderThresholds with_scene_thresholds(BlenderThresholds defaults, const CrossvalThresholds& scene);

// Above this Glossy roughness (Blinn-Phong exponent below 2/0.4^4 - 2 = 76) the peak of the
// Cycles lobe drifts from the Blinn-Phong peak (measured 0.25-0.84 px at 0.47-0.64, 1-1.8 px at
// 0.76-0.9) and isolated one-pixel glints appear near silhouettes (two_lights, coloured_lights
// at 0.47-0.49), so the highlight check is not applicable there.
inline constexpr double kMaxHighlightRoughness = 0.4;

struct BlenderCrossvalCase {
    Scene scene;                          // what Blender renders
    std::optional<Scene> phongref_scene;  // what phongref renders when deliberately different
    std::string label;                    // for the report (usually the scene file's path)
};

struct BlenderCrossvalOptions {
    bool exact = true;      // run the exact-mode whole-image comparison
    bool physical = true;   // run the physical falloff and highlight checks
    int samples = 1;        // Cycles samples (pixel-centre sampling: more samples change nothing)
    double timeout_seconds = 300;  // the whole Blender process
    int threads = 0;        // phongref's and Cycles' render threads (0: all)
    std::string out_dir;    // empty: a temp folder, removed; else scripts, EXR, log, heat maps
    double heat_scale = 100;
    BlenderThresholds thresholds;
};

struct BlenderFalloffCheck {
    int light = -1;
    FalloffFit fit;                // (I_blender / I_phongref) * cos against cos: scale 1, exponent 1
    double max_rel_deviation = 0;  // max |I_blender / I_phongref - 1| where cos > kFalloffCosFloor
    int worst_x = -1, worst_y = -1;
    bool applicable = true;  // false: no lit pixel above the cosine floor (nothing to fit)
    int excluded = 0;  // pixels left out where Cycles alters the Lambert law on purpose (docs/blender.md)
    bool passed = true;
};

struct BlenderHighlightCheck {
    bool applicable = false;        // a specular term lit by some light, roughness small enough
    std::string reason;             // why not applicable
    double roughness = 0;           // the largest Glossy roughness in the scene
    std::vector<Highlight> phongref, blender;
    std::vector<HighlightMatch> matches;
    double max_distance_px = 0, max_width_rel = 0;
    bool passed = true;
};

struct BlenderCrossvalReport {
    std::string scene_label;
    int width = 0, height = 0;
    BlenderThresholds thresholds;
    std::vector<std::string> export_notes;
    bool exact_run = false;
    ImageMetrics exact_masked, exact_unmasked;
    bool ambient_run = false;  // physical mode's Emission term against phongref's ambient pass
    ImageMetrics ambient_masked;
    int64_t coverage_disagreements = 0;  // pixels covered in one renderer and not the other
    int64_t masked_pixels = 0;
    std::vector<BlenderFalloffCheck> falloff;
    BlenderHighlightCheck highlights;
    double phongref_seconds = 0;
    double blender_job_seconds = 0;    // this scene's jobs inside Blender (build + render + save)
    double blender_wall_seconds = 0;   // the whole shared Blender process, start-up included
    std::vector<std::string> files;    // kept in out_dir
    // passed also needs at least one applicable check (exact, ambient, a falloff or the
    // highlights): a report that compared nothing fails with "nothing to compare".
    bool exact_passed = true, ambient_passed = true, falloff_passed = true, highlights_passed = true, passed = true;
    std::vector<std::string> failures;
};

// Every case's jobs in one Blender process. Errors (exit code 4 in a CLI): blender missing or
// failing, unreadable images, unwritable out_dir. A failed comparison is not an error.
Expected<std::vector<BlenderCrossvalReport>> crossval_blender(const std::vector<BlenderCrossvalCase>& cases,
                                                              const BlenderCrossvalOptions& options = {});
Expected<BlenderCrossvalReport> crossval_blender(const Scene& scene, const std::string& label,
                                                 const BlenderCrossvalOptions& options = {});

std::string blender_report_json(const BlenderCrossvalReport& report);
std::string blender_report_summary(const BlenderCrossvalReport& report);

}  // namespace phongref
