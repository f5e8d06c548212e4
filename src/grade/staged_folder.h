// A run's outputs that appear together or not at all, also under SIGINT, SIGTERM and SIGHUP:
// `grade` writes images/, students/, index.html, gradebook.csv and grades.json into a hidden
// staging folder and moves them into --out only when all are written (docs/grading.md).
// Not for: a single file or a few files (OutputBatch in base/text_file.h).
#pragma once
#include <signal.h>

#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "base/error.h"

namespace phongref {

// While a StagedFolder lives, SIGINT, SIGTERM and SIGHUP are blocked in the thread that began
// it and in every thread started after it (the workers inherit the mask), and one watcher
// thread waits for them with sigwaitinfo. A signal before commit() removes the staging folder
// and ends the process as the signal's default action would (the shell sees 128 + signal): the
// cleanup runs in an ordinary thread, not a signal handler, so it may remove a whole tree. A
// signal during commit() waits for the commit to finish.
//
// The staging folder is ".<name>.phongref-tmp-<pid>" beside --out when --out does not exist
// (commit is one rename), else ".phongref-tmp-<pid>" inside it (commit moves each named entry,
// replacing the old one, with the signals held off). Entries of --out that are not named are
// left alone, so `--out .` never loses anything but the outputs it replaces.
class StagedFolder {
public:
    // Begin before any worker thread exists. Errors: --out is not a folder, or the staging
    // folder cannot be made: "<out>: <cause>".
    static Expected<std::unique_ptr<StagedFolder>> begin(const std::string& out_dir, std::vector<std::string> entries);
    ~StagedFolder();  // without commit(): removes the staging folder; then restores the mask
    StagedFolder(const StagedFolder&) = delete;
    StagedFolder& operator=(const StagedFolder&) = delete;

    const std::string& path() const { return staging_; }  // write the entries here
    // Moves the entries into --out. Error "<out>: cannot move <entry> into place: <cause>";
    // what was moved is moved back.
    Expected<bool> commit();

private:
    StagedFolder() = default;
    void watch();
    Expected<bool> move_entries();
    std::string out_, staging_;
    bool inside_ = false;  // the staging folder is inside --out (which existed)
    std::vector<std::string> entries_;
    std::mutex mutex_;     // held by commit() and by the watcher's cleanup
    bool committed_ = false, dying_ = false, stopping_ = false;
    sigset_t signals_{}, previous_mask_{};
    std::thread watcher_;
};

}  // namespace phongref
