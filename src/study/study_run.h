// The sweeps of the work-precision study (study.h): phongref's rasteriser and analytic mode in
// this process, POV-Ray 3.7 and Blender 3.4 / Cycles as child processes. Each returns the
// points of one scene; a renderer that is missing or fails gives an error, not invented points.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "study/study.h"

namespace phongref {

struct StudyOptions {
    KnobRange range = full_range();
    int threads = 0;                 // phongref's render threads (0: all cores)
    double timeout_seconds = 1800;   // per external process
    // A program whose trivial run (`--version`) is phongref's process start-up; empty: none is
    // added (a library caller rendering in its own process).
    std::string phongref_exe;
    std::function<void(const std::string&)> progress;  // one line per point done (may be empty)
};

// The two references of a scene: the analytic mode at the pixel centres (the filter of every
// 1-sample image) and on a reference_aa x reference_aa grid per pixel (the box filter every
// supersampled image approximates), each with its interior mask (interior_mask).
struct StudyReferences {
    Image centres, centres_diffuse, centres_mask, centres_coverage;
    Image box, box_mask;
    int box_grid = 0;
    // The box reference's own error, estimated as the rmse between the F x F grid and the
    // (F/2) x (F/2) one (an aa-order-1 error halves from F/2 to F, so this bounds it): the floor
    // below which no aa curve's figures mean anything.
    double box_floor = 0;          // over the whole image
    double box_floor_covered = 0;  // over the box reference's interior mask
    double peak = 0;  // brightest reference value (an exposure for POV-Ray's 16-bit PNG)
};
Expected<StudyReferences> make_references(const Scene& scene, const KnobRange& range, int threads);

// Rasteriser: segments x each shading mode at 1 sample, then aa at range.aa_segments; the
// analytic mode: aa (against the box reference).
std::vector<StudyPoint> study_phongref(const std::string& name, const Scene& scene, const StudyReferences& refs,
                                       const StudyOptions& options);

// A trivial run's wall seconds (median of `repeats`): the renderer's process start-up.
Expected<double> povray_startup_seconds(int repeats, double timeout_seconds);
Expected<double> blender_startup_seconds(int repeats, double timeout_seconds);
Expected<double> phongref_startup_seconds(const std::string& exe, int repeats);

// POV-Ray: mesh2 at the segments, the exact sphere, +A0 +AM1/+AM2 at the +R depths.
Expected<std::vector<StudyPoint>> study_povray(const std::string& name, const Scene& scene, const StudyReferences& refs,
                                               const StudyOptions& options, double startup_seconds);
// Cycles: exact mode at the cycles_segments (1 sample), physical mode's diffuse term at the
// cycles_samples (the term physical mode is meant to reproduce exactly; docs/study.md).
Expected<std::vector<StudyPoint>> study_cycles(const std::string& name, const Scene& scene, const StudyReferences& refs,
                                               const StudyOptions& options, double startup_seconds);

// The floors fit_order is given per curve: float storage for phongref against the centres, the
// box reference's own error for aa knobs, half a 16-bit step for POV-Ray's PNG.
double study_floor(const StudyPoint& p, const StudyReferences& refs, bool whole);

// Every curve's fitted orders, of the covered and of the whole-image rmse against the knob: two
// per scene x renderer x knob x variant.
std::vector<OrderFit> fit_orders(const std::vector<StudyPoint>& points, const StudyReferences& refs);

}  // namespace phongref
