// A whole work-precision study as a library call, in stages: each renderer's start-up, then
// per scene its references, every renderer's sweep and the fitted orders (docs/study.md).
// Not for: parsing or printing (src/cli/study_cmd.cpp), one renderer's sweep (study_run.h) or
// the files written (study_output.h).
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "base/error.h"
#include "scene/scene.h"
#include "study/study_output.h"
#include "study/study_run.h"

namespace phongref {

struct StudyScene {
    std::string path, name;  // name: the file's stem
    Scene scene;             // one with an analytic reference (has_analytic_reference)
};

struct StudySession {
    bool phongref = false, povray = false, cycles = false;  // the renderers asked for
    StudyOptions options;                                   // options.range: the sweep
    std::string range_name;                                 // "full", "quick" or "custom"
    // A failure the study goes on after (a renderer missing, one scene's sweep failing, an
    // interrupt): one line, for the caller to print.
    std::function<void(const std::string&)> on_error;
};

struct StudyResult {
    StudyRun run;         // wall_seconds left to the caller
    bool failed = false;  // some renderer, sweep or point failed, or the run was interrupted
};

// Each renderer asked for, with its start-up time, or why it is unavailable (which fails the run).
std::vector<StudyRenderer> measure_renderers(const StudySession& session, bool& failed);
// One scene: its references (their failure is the scene's bad input and stops the study),
// each available renderer's points, the orders fitted to them.
Expected<SceneStudy> study_scene(const StudyScene& scene, const std::vector<StudyRenderer>& renderers, const StudySession& session,
                                 bool& failed);
// The note that Cycles' samples knob has nothing to measure, when every physical point says so.
std::vector<std::string> study_notes(const StudyRun& run, bool cycles_available);
// All the stages; after an interrupt (subprocess.h) the scenes not begun are left out.
Expected<StudyResult> run_study_session(const std::vector<StudyScene>& scenes, const StudySession& session);

}  // namespace phongref
