// Progress of a batch command on stderr, the one place the CLI draws it. On a terminal: a bar
// redrawn in place (units done / total, elapsed, estimated remaining); otherwise one line per
// finished unit (scene, renderer, PASS/FAIL, the worst figure). Thread-safe: renderers report
// from their own threads. Not for: the end-of-run table (runreport/run_doc.h).
#pragma once
#include <chrono>
#include <cstddef>
#include <mutex>
#include <string>

namespace phongref::cli {

class Progress {
public:
    // total: the units of work (scene x renderer); `enabled` false draws nothing at all.
    Progress(size_t total, bool enabled);
    ~Progress();
    void rendered();  // a unit's external render is back (counts half a unit in the estimate)
    void finished(const std::string& scene, const std::string& renderer, const std::string& verdict, const std::string& worst);
    void counted();   // a unit is done, with no line of its own (a student's scene before the last)
    void close();     // clears the bar (a terminal) so that the table prints on a clean line

private:
    void draw(bool force);
    std::mutex mutex_;
    size_t total_, rendered_ = 0, finished_ = 0;
    bool enabled_, tty_, closed_ = false;
    std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace phongref::cli
