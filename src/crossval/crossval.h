// Cross-validation of phongref against POV-Ray 3.7: export the scene, render it with POV-Ray
// term by term (ambient, diffuse, specular, per-light diffuse, coverage) and whole, render it
// with phongref's rasteriser (or analytic reference) with passes, and compare: whole-image
// metrics per term, the diffuse falloff law, highlight placement and width. Report format:
// docs/crossval-report.md. Not for: the command line (src/cli/crossval_cmd.cpp) or printing.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "compare/compare.h"
#include "scene/error.h"
#include "scene/scene.h"

namespace phongref {

// Defaults for Scene::crossval's thresholds, each measured on the reference scenes (numbers and
// reasons in docs/crossval-report.md). Whole-image figures are over the silhouette mask.
struct ResolvedThresholds {
    // Measured on the 28 reference scenes (docs/crossval-report.md): total and per-term rmse
    // <= 2.7e-5 (16-bit PNG steps alone give 4.4e-6 rms), so 1e-4 leaves 3x headroom.
    double rmse = 1e-4;
    // Largest masked difference measured 4e-4 (spot_mesh: tessellated folds); 2e-3 stays below one
    // 8-bit step (3.9e-3), so a failure means a visible error somewhere.
    double max_abs = 2e-3;
    // Share of masked pixels with any channel off by more than pixel_threshold: measured 0.
    double pixel_share = 1e-4;     // ~6 pixels of a 256x256 image
    double pixel_threshold = 4e-3; // just above one 8-bit step (1/255): the share counts visible errors
    // |scale - 1|, |exponent - 1| of the cosine law and the largest relative deviation: measured
    // <= 6.3e-3 (spot_mesh: a 2.4e-4 absolute difference near the terminator of a scanned mesh,
    // where its smooth normals bend fastest), <= 1.3e-3 on every other scene; exponent within 2e-3.
    double falloff_rel = 1e-2;
    // Highlight centres: measured <= 0.12 px (flat facets, plateau-shaped peaks), <= 0.075 px on
    // smooth surfaces (0.075: the very broad lobe of shininess 1); a mirrored light or another
    // model moves the peak by many pixels.
    double highlight_px = 0.2;
    // |FWHM_phongref / FWHM_povray - 1|: measured <= 3e-4; halving the shininess changes it by ~40%.
    double highlight_width_rel = 0.01;
};
ResolvedThresholds resolve_thresholds(const CrossvalThresholds& scene_thresholds);

// Where each of a scene's `crossval` thresholds goes in one renderer's set of thresholds; a
// key the scene sets replaces that field, the others keep their defaults. POV-Ray's
// (resolve_thresholds) and Blender's (with_scene_thresholds) both go through this.
struct ThresholdFields {
    double *rmse, *max_abs, *pixel_share, *falloff_rel, *highlight_px, *highlight_width_rel;
};
void apply_scene_thresholds(const CrossvalThresholds& scene_thresholds, const ThresholdFields& fields);

struct CrossvalOptions {
    bool analytic = false;      // compare against render_analytic (spheres and quads only)
    std::string out_dir;        // empty: write nothing; else SDL, images, heat maps, report.json
    double timeout_seconds = 120;  // per POV-Ray process
    int threads = 0;            // phongref's render threads (0: all)
    double heat_scale = 100;    // heat maps: white at |difference| = 1/heat_scale
    // The scene phongref renders when it is not the one POV-Ray renders: the tests that show a
    // check can fail (POV-Ray renders the scene file, phongref a deliberately wrong variant).
    std::optional<Scene> phongref_scene;
    std::string scene_label;    // for the report (usually the scene file's path)
};

struct TermComparison {
    std::string term;           // "total", "ambient", "diffuse", "specular"
    ImageMetrics masked;        // silhouette pixels (and an erode margin) left out
    ImageMetrics unmasked;      // every pixel, for information
    bool passed = true;
};

struct LineProfile {
    int object = -1;
    std::string orientation;    // "row" or "column" through the object's projected centre
    double x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // pixel centres at the ends
    ProfileDeviation deviation; // POV-Ray's diffuse profile against phongref's
};

struct FalloffCheck {
    int light = -1;
    // I_povray * cos / I_phongref fitted as scale * cos^exponent: phongref's attenuation, spot and
    // colour divided out, so POV-Ray's Lambert law shows as scale 1, exponent 1.
    FalloffFit fit;
    double max_rel_deviation = 0;  // max |I_povray / I_phongref - 1| where cos > kFalloffCosFloor
    int samples = 0;
    int worst_x = -1, worst_y = -1;
    // false: the light has a diffuse term but nothing could be checked (reason says why); such a
    // check neither passes nor fails, but a run where no light could be checked fails.
    bool applicable = true;
    std::string reason;
    bool passed = true;
};

struct HighlightCheck {
    std::vector<Highlight> phongref, povray;
    std::vector<HighlightMatch> matches;  // one per phongref highlight
    double max_distance_px = 0, max_width_rel = 0;
    bool applicable = false;  // false: the scene has no specular term
    bool passed = true;
};

struct CrossvalReport {
    std::string scene_label;
    int width = 0, height = 0;
    bool analytic = false;
    ResolvedThresholds thresholds;
    std::vector<std::string> export_notes;   // decompositions and approximations
    double export_max_relative_error = 0;    // largest approximation error the exporter stated
    std::vector<std::string> povray_passes;  // every POV-Ray file rendered
    std::vector<TermComparison> terms;       // total (the exported file(s)) then each term
    int64_t coverage_disagreements = 0;      // pixels fully covered in one renderer and not the other
    int64_t masked_pixels = 0;
    int64_t povray_saturated_samples = 0;    // POV-Ray values clipped at the PNG maximum
    // Flat and Gouraud shading cannot be exported (POV-Ray lights per pixel): what phongref
    // rendered instead, and how far that is from phongref's own image (total, unmasked).
    std::string substitution;
    ImageMetrics substitution_metrics;
    std::vector<FalloffCheck> falloff;       // per light with a diffuse term (applicable or not)
    std::vector<LineProfile> lines;          // across each object on the whole diffuse pass
    std::string lines_reason;                // non-empty: the scene has a diffuse term but no line had samples (why)
    double line_max_rel_deviation = 0;
    HighlightCheck highlights;
    double phongref_seconds = 0, povray_wall_seconds = 0, povray_process_seconds = 0, total_seconds = 0;
    std::vector<std::string> files;          // written into out_dir
    bool whole_image_passed = true, falloff_passed = true, highlights_passed = true;
    bool passed = true;
    std::vector<std::string> failures;       // one line per failed figure
};

// Errors for a scene the requested mode cannot handle (analytic with meshes): exit code 3.
Expected<bool> check_crossval_input(const Scene& scene, const CrossvalOptions& options);
// Errors after check_crossval_input passed are runtime failures (POV-Ray missing, timed out,
// unreadable output, files not writable): exit code 4. A failed comparison is not an error.
Expected<CrossvalReport> crossval_povray(const Scene& scene, const CrossvalOptions& options = {});

std::string report_json(const CrossvalReport& report);     // every figure (docs/crossval-report.md)
std::string report_summary(const CrossvalReport& report);  // a few lines for a terminal

}  // namespace phongref
