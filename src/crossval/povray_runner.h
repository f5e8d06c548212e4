// Runs POV-Ray 3.7 headless on exported SDL and reads the images back in linear light: finds
// `povray` on PATH, gives it its own HOME (with an empty .povray/3.7/povray.conf), a time limit
// and a log of its output, renders 16-bit linear PNG and sums an export's passes.
// Not for: writing SDL (exporters/povray/) or comparing images (crossval.h, compare/).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "image/image.h"
#include "povray/povray_export.h"
#include "scene/error.h"

namespace phongref {

// The absolute path of `povray` on PATH, or an error saying how to install it.
Expected<std::string> find_povray();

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
    std::vector<PovrayRun> passes;    // in export order
    double wall_seconds = 0;          // from its first pass's start to its last pass's end
    double process_seconds = 0;       // its passes' processes, summed
    int64_t saturated_samples = 0;    // channel values at the PNG's maximum (clipped at 1 / exposure)
};

// One export of a batch, rendered in `work_dir` (empty: the batch's temporary folder) with its
// files named <name>.<pass>.{pov,png,log}.
struct PovrayBatchItem {
    PovrayExport exported;
    std::string name;      // [A-Za-z0-9_.-] only, unique within one work folder
    std::string work_dir;
};

// Every pass of every item, at most `jobs` POV-Ray processes at a time (0: four per hardware
// thread, at most 8: POV-Ray's start-up is ~0.7 s of which ~0.03 s is CPU time, so processes
// side by side cost little more than one; measured: 8 at once in 1.0 s on 2 cores, 16 in 1.4 s,
// but 16 beside other work made POV-Ray time out waiting for its own worker threads).
// One result per item: an item whose pass fails (POV-Ray missing, timed out, exited non-zero, no
// image) gets that error, and its folder is kept; the others are unaffected.
std::vector<Expected<PovrayExportRun>> run_povray_batch(const std::vector<PovrayBatchItem>& items,
                                                        const PovrayRunOptions& options = {}, int jobs = 0);
Expected<PovrayExportRun> run_povray_export(const PovrayExport& exported, const std::string& name_prefix,
                                            const PovrayRunOptions& options = {});

}  // namespace phongref
