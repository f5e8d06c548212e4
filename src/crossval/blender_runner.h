// Runs Blender 3.4 headless on exported scripts and reads the EXR images back: finds `blender`
// on PATH, writes one driver script that renders a whole list of (scene script, pass, output)
// jobs in ONE Blender process (start-up is ~2 s, a small render ~0.1 s), with a time limit and
// a log of Blender's output that failures quote.
// Not for: writing scene scripts (exporters/blender/) or comparing images (crossval/core.h).
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "image/image.h"
#include "base/error.h"

namespace phongref {

// The absolute path of `blender` on PATH, or an error saying how to install it.
Expected<std::string> find_blender();

struct BlenderJob {
    std::string script;  // index into BlenderBatch::scripts
    std::string pass = "all";  // all, ambient, diffuse, specular, coverage
    int light = -1;            // >= 0: only that light
    int samples = 1;           // Cycles samples per pixel (point lights and emission: noise-free at 1)
    std::string output;        // EXR file name inside the work dir (empty: <script>.<pass>[.l<light>].exr)
};

struct BlenderScript {
    std::string name;  // file name stem: [A-Za-z0-9_.-] only (the runner refuses others)
    std::string text;  // an exported script (export_blender)
    std::string dir;   // where the script and its jobs' images go; empty: the batch's work folder
    std::string scene; // scripts of one scene share its time limit and fail together; empty: its name
};

struct BlenderBatch {
    std::vector<BlenderScript> scripts;
    std::vector<BlenderJob> jobs;  // BlenderJob::script names one of the scripts
};

struct BlenderRunOptions {
    // Per scene: from the start of its first job to the end of its last (Blender's start-up gets
    // at least 120 s). Past it Blender is killed (with its group), that scene's unfinished jobs
    // fail, and a new Blender process takes up the other scenes' jobs.
    double timeout_seconds = 300;
    std::string work_dir;          // where scripts, images and the log go; empty: a fresh temp folder
    bool keep_files = false;       // keep a temp work_dir (an explicit work_dir is never removed)
    int threads = 0;               // Cycles render threads (0: Blender's choice, all cores)
    // Called with a job's index as it ends (rendered or failed), from the calling thread.
    std::function<void(size_t)> on_job_done;
};

struct BlenderJobResult {
    std::string error;    // non-empty: this job failed (its traceback is in the log); the rest is unset
    Image image;          // 3 channels, linear, row 0 at the top
    double seconds = 0;   // scene build + render + save inside Blender
    std::string path;     // the EXR written
};

struct BlenderBatchRun {
    std::vector<BlenderJobResult> jobs;  // in BlenderBatch::jobs order
    double wall_seconds = 0;             // the whole Blender process, start-up included
    std::string log;                     // everything Blender printed
    std::string work_dir;
};

// Renders every job in one Blender process. Errors, for the whole batch: blender missing, or it
// cannot start (dies, hangs or exits before its first job); the message ends with the tail of
// Blender's output. A job that fails (a Python traceback, a missing or unreadable image) has its
// own error and leaves the other jobs alone. When Blender dies in the middle of a job (a signal,
// a crash, the script's time limit), that job's script fails with the cause and a new process
// renders the remaining scripts. The work folder is kept whenever something failed.
Expected<BlenderBatchRun> run_blender_batch(const BlenderBatch& batch, const BlenderRunOptions& options = {});

// ---- run_blender_batch's stages (each testable alone) ----

// The batch's names: safe file names ([A-Za-z0-9_.-], not starting with '.'), every job's
// script one of the batch's.
Expected<bool> check_blender_batch(const BlenderBatch& batch);

// What one Blender process's log says about its jobs so far, read as it grows: the driver
// prints PHONGREF_START i before job i and PHONGREF_JOB i OK seconds or FAILED after it.
struct BlenderDriverLog {
    std::vector<double> seconds;     // per job of the batch: -1 not done, -2 failed, else OK
    std::vector<std::string> cause;  // a failed job's last traceback line
    int current = -1;                // started and not ended
    int failing = -1;                // the job whose traceback is being read
    size_t offset = 0;               // bytes of the log parsed
    std::string partial;             // an unfinished last line
    // Reads what the log file gained; returns the jobs that ended in it.
    std::vector<size_t> update(const std::string& log_path);
};

// The driver script run_blender_batch writes (exposed for tests): for each job of `jobs` (indices
// into batch.jobs; empty: all), runpy the scene script once without running its main, then call
// its run(output, samples, pass, light), printing PHONGREF_START i before and PHONGREF_JOB i
// OK seconds or FAILED after.
std::string blender_driver_script(const BlenderBatch& batch, const std::string& work_dir,
                                  const std::vector<size_t>& jobs = {});

}  // namespace phongref
