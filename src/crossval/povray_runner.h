// Runs POV-Ray 3.7 headless on exported SDL and reads the images back in linear light: finds
// `povray` on PATH, gives it its own HOME (with an empty .povray/3.7/povray.conf), a time limit
// and a log of its output, renders 16-bit linear PNG and sums an export's passes. Every POV-Ray
// process phongref starts (crossval, the study, the tests) is started here.
// Not for: writing SDL (exporters/povray/) or comparing images (crossval/core.h, compare/).
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "image/image.h"
#include "povray/povray_export.h"
#include "base/error.h"

namespace phongref {

// The absolute path of `povray` on PATH, or an error saying how to install it.
Expected<std::string> find_povray();

// Makes `dir` a folder POV-Ray can be run in: a private HOME at dir/home with an empty
// .povray/3.7/povray.conf, so that the user's own settings stay out of the run.
Expected<bool> prepare_povray_dir(const std::string& dir);

// Runs the .pov file `pov` of `dir` (prepared by prepare_povray_dir; names relative to it) to the
// 16-bit linear PNG `png`, width x height, with `extra` switches after the runner's own (so
// that they take precedence: the study's +A settings), POV-Ray's output in <png>.log. Returns
// the process's wall seconds. Errors: cannot start, timeout, a signal or a non-zero exit, each
// with the tail of POV-Ray's output. For a caller that times repeated runs of one file; the
// batch below is for rendering exports.
Expected<double> run_povray_file(const std::string& program, const std::string& dir, const std::string& pov,
                                 const std::string& png, int width, int height, const std::vector<std::string>& extra,
                                 double timeout_seconds);

struct PovrayRunOptions {
    double timeout_seconds = 120;  // per POV-Ray process; killed (with its process group) after that
    std::string work_dir;          // where the .pov, .png and log files go; empty: a fresh temp folder
    bool keep_files = false;       // keep a temp work_dir (an explicit work_dir is never removed)
};

struct PovrayRun {
    Image image;     // 3 channels, linear, row 0 at the top
    double seconds = 0;  // wall time of the POV-Ray process, start-up included
    std::string log;     // everything POV-Ray printed (its banner goes to stderr)
};

// Renders one SDL text. Errors: povray missing, cannot start, timeout, non-zero exit, missing or
// unreadable output; the message ends with the tail of POV-Ray's output.
Expected<PovrayRun> run_povray(const std::string& sdl, const std::string& name, int width, int height,
                               const PovrayRunOptions& options = {});

struct PovrayExportRun {
    Image image;                      // the passes summed in linear light (channel-restricted passes
                                      // contribute only their channel), divided by the exposure
    std::vector<PovrayRun> passes;    // in export order (a pass's seconds: its share of its process's)
    double wall_seconds = 0;          // of the process that rendered it, start-up included
    double process_seconds = 0;       // its share of that process's wall time (by frames)
    int64_t saturated_samples = 0;    // channel values at the PNG's maximum (clipped at 1 / exposure)
};

// One export of a batch, rendered in `work_dir` (empty: the batch's temporary folder).
// Items with the same non-empty `process` (and work folder) are rendered by one POV-Ray process:
// every pass of every such item is one frame of its animation loop (+KFI1 +KFF<n>, the file
// choosing its pass with #switch (frame_number)), written as <process>.pov with one
// <process><frame>.png per pass. An item without `process` is a process of its own, named <name>.
struct PovrayBatchItem {
    PovrayExport exported;
    std::string name;      // [A-Za-z0-9_.-] only, unique within one work folder
    std::string work_dir;
    std::string process;   // [A-Za-z0-9_.-] only; empty: its own process
};

// Every process of the batch, at most `jobs` at a time (0: four per hardware thread, at most 8:
// POV-Ray's start-up is ~0.7 s of which ~0.03 s is CPU time, so processes side by side cost
// little more than one; measured: 8 at once in 1.0 s on 2 cores, 16 in 1.4 s, but 16 beside
// other work made POV-Ray time out waiting for its own worker threads). The time limit is per
// process. One result per item: the items of a process that fails (POV-Ray missing, timed out,
// exited non-zero, no image) get that error, and its folder is kept; the others are unaffected.
// `on_process_done` (may be empty) is called with the process's name (an item's `process`, or
// its `name`), from a worker thread, as each process ends.
std::vector<Expected<PovrayExportRun>> run_povray_batch(const std::vector<PovrayBatchItem>& items,
                                                        const PovrayRunOptions& options = {}, int jobs = 0,
                                                        const std::function<void(const std::string&)>& on_process_done = {});
Expected<PovrayExportRun> run_povray_export(const PovrayExport& exported, const std::string& name_prefix,
                                            const PovrayRunOptions& options = {});

}  // namespace phongref
