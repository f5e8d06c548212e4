// The work-precision study (docs/study.md): for each scene and renderer, sweep that
// renderer's cost knob, measure the error against the analytic reference integrated over the
// pixel with the image's own filter, and the time; fit each knob's convergence order.
// Plain structs and free functions; running the external renderers is in study_run.h, the
// CSV, JSON and SVG in study_output.h. Not for: command-line parsing (src/cli/study_cmd.cpp).
#pragma once
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "image/image.h"
#include "base/error.h"
#include "scene/scene.h"

namespace phongref {

// Error of an image against the reference over a set of pixels, every channel counted.
struct ErrorStats {
    double rmse = 0;     // sqrt(mean of (test - ref)^2) over pixels x channels
    double max_abs = 0;  // largest |test - ref|
    double p99_abs = 0;  // 99th percentile of |test - ref| (nearest rank)
    int64_t pixels = 0;  // pixels counted
};
// mask: 1 ch, a pixel counts where it is > 0.5; nullptr: every pixel.
ErrorStats error_stats(const Image& test, const Image& ref, const Image* mask = nullptr);

// The pixels "covered" means in every figure: where the reference sees a surface at every
// sample of the pixel and no silhouette or occlusion edge passes within one pixel (a step of
// the reference's depth), so that a tessellated silhouette's O(1) pixel errors count only in
// the whole-image figures. coverage and depth are the reference's passes. test_coverage
// (optional, the rasteriser's pass) also removes pixels the image under test does not fill.
Image interior_mask(const Image& coverage, const Image& depth, const Image* test_coverage = nullptr);

// One point of a sweep.
struct StudyPoint {
    std::string scene;     // the scene file's stem
    std::string renderer;  // "phongref-raster", "phongref-analytic", "povray", "cycles"
    std::string knob;      // "segments", "aa", "exact", "aa-method1", "aa-method2", "samples"
    std::string variant;   // shading mode (raster), "mesh2"/"sphere" (POV-Ray), "exact"/"physical" (Cycles)
    double value = 0;      // the knob's value
    std::string reference; // which reference the errors are against ("centres", "box NxN")
    std::string term = "total";  // the model's term compared ("diffuse" for Cycles' physical mode)
    ErrorStats covered, whole;
    // Sampling noise, for knobs that draw random samples (Cycles' samples): the rmse between this
    // image and the one at the knob's largest value; NaN where not measured.
    double noise = NAN;
    double wall_seconds = 0;     // median over repeats, process start-up included
    double compute_seconds = 0;  // wall_seconds minus the renderer's measured start-up
    double spread = 0;           // (max - min) / median of the repeats' wall seconds: this point's noise
    int repeats = 1;
    bool startup_bound = false;  // start-up is at least half of wall_seconds
    std::string note;            // one line, e.g. why a point has no figure
};

// A fitted convergence order: log(rmse) = order * log(value) + c, least squares.
struct OrderFit {
    std::string scene, renderer, knob, variant, error = "covered rmse";
    double order = 0;           // the slope
    double r2 = 0;              // coefficient of determination of the fit
    double from = 0, to = 0;    // knob range fitted
    int points = 0;             // 0: not fitted (see why)
    std::string why;            // why not, or what was left out
};
// The asymptotic range: the points above `floor` (3x it: the reference's or the format's own
// error, below which a curve flattens for reasons that are not the knob's), then the last
// `tail` of them by knob value, after dropping trailing points that flatten (a last local slope
// below 0.6 x the median of the others: the renderer's own floor). Fewer than 3: not fitted.
OrderFit fit_order(const std::vector<double>& value, const std::vector<double>& rmse, double floor, int tail = 5);

// The cost knobs swept, per renderer.
struct KnobRange {
    std::vector<int> segments;         // raster, POV-Ray mesh2 and Cycles exact; rings = segments / 2
    std::vector<int> aa;               // raster and analytic N x N grids
    int aa_segments = 512;             // the tessellation the raster's aa sweep runs at
    int reference_aa = 16;             // the box filter's reference grid, F x F per pixel
    std::vector<int> povray_method1;   // +AM1 +R depths (+A0: every pixel supersampled)
    std::vector<int> povray_method2;   // +AM2 +R depths
    std::vector<int> cycles_samples;   // physical mode
    std::vector<int> cycles_segments;  // exact mode, at 1 sample (noise-free)
    int repeats = 3;                   // timed runs per point (median)
};
KnobRange full_range();
KnobRange quick_range();  // a few points per knob, for CI

// Every scene object of type Sphere tessellated with `segments` x segments / 2.
Scene with_segments(const Scene& scene, int segments);

// Refuses (one line naming the point) a range whose largest point would need more than
// `limit_bytes` of memory, or more than the loader's limits (samples, triangles), before
// anything runs. The estimate: 16 B per raster sample (colour + depth), the passes at
// 64 B per pixel, ~100 B per triangle (measured: `render` at 2^25 triangles peaks at 3.0 GB),
// and for POV-Ray's mesh2 text ~75 B per triangle held by the exporter.
Expected<bool> check_memory(const Scene& scene, const KnobRange& range, int64_t limit_bytes);
// The machine's physical memory, in bytes (sysconf), or 8 GiB when unknown.
int64_t physical_memory_bytes();

// Whether the analytic reference can render the scene (spheres and planes only): the error
// from render_analytic, or true.
Expected<bool> has_analytic_reference(const Scene& scene);

double median(std::vector<double> v);

}  // namespace phongref
