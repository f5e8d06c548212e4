// What a study writes (docs/study.md): every point as CSV and JSON, one log-log SVG of error
// against time per scene, and the fitted orders. Text in, text out: no rendering, no files
// other than write_study's.
#pragma once
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/study.h"

namespace phongref {

// One scene's study as the outputs hold it.
struct SceneStudy {
    std::string name;         // the file's stem
    std::string path;         // as given on the command line
    std::string description;  // the scene's own text (escaped wherever written)
    int width = 0, height = 0;
    int box_grid = 0;
    double box_floor = 0, box_floor_covered = 0, peak = 0;
    std::vector<StudyPoint> points;
    std::vector<OrderFit> orders;
};

// Each external renderer's start-up (trivial run, median), or why it is not in the study.
struct StudyRenderer {
    std::string name;          // "phongref", "povray", "cycles"
    double startup_seconds = 0;
    std::string unavailable;   // non-empty: not studied, and why
};

struct StudyRun {
    std::vector<SceneStudy> scenes;
    std::vector<StudyRenderer> renderers;
    std::vector<std::string> notes;  // e.g. what physical mode's samples knob can and cannot show
    std::string range;               // "full", "quick" or "custom"
    int repeats = 1;
    int cores = 0;
    double wall_seconds = 0;
};

// The median over points with more than one repeat of (max - min) / median of their wall
// times: the machine's timing noise as the study saw it; 0 with single repeats.
double timing_noise(const StudyRun& run);

std::string study_csv(const StudyRun& run);
nlohmann::json study_json(const StudyRun& run);
// Two log-log panels, covered rmse and whole-image rmse against wall seconds, a curve per
// renderer, knob and variant; hollow markers for start-up-bound points; each renderer's
// start-up as a dashed vertical line.
std::string study_svg(const SceneStudy& scene, const StudyRun& run);
// A plain-text table of the fitted orders (stdout).
std::string orders_table(const StudyRun& run);

// DIR/study.csv, DIR/study.json, DIR/<scene>.svg and DIR/index.html (with the folder's
// cross-validation run when it holds one, write_index_html), each written whole or not at all.
Expected<bool> write_study(const std::string& dir, const StudyRun& run);

}  // namespace phongref
