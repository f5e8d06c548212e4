// Writing generated files (images, exported scenes, scripts, reports): atomic replacement of a
// file, and numbers in shortest round-trip form. Not for: reading files, or a format's own
// number syntax.
#pragma once
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "base/error.h"

namespace phongref {

// Lets write_to fill a temporary name in path's folder (same file system, so the rename is
// atomic; unique per process and call), then renames it over path: afterwards the file is
// complete or absent. write_to returns false with a cause on failure. Error: "<path>: <cause>";
// the temporary is removed.
Expected<bool> write_file_atomically(const std::string& path,
                                     const std::function<bool(const std::string& temp, std::string& cause)>& write_to);
// While an OutputBatch is alive on a thread, write_file_atomically on that thread writes the
// temporary but leaves the rename to commit(): a command with several outputs (an image and its
// passes, a multi-pass POV-Ray export) renames them only when every one has been written, and a
// batch destroyed without commit() removes them, so a failure leaves none of them behind
// (docs/cli.md, "Limits"), and a signal during commit() waits until every rename is done (SignalDeferral),
// so that a signal leaves all of them or none. Batches nest; the innermost takes the files.
class OutputBatch {
public:
    OutputBatch();
    ~OutputBatch();
    OutputBatch(const OutputBatch&) = delete;
    OutputBatch& operator=(const OutputBatch&) = delete;
    // Renames every temporary to its target, in the order written. Error "<path>: cannot rename
    // temporary file: <cause>"; the temporaries not yet renamed are removed.
    Expected<bool> commit();
    void add(std::string temp, std::string target);  // used by write_file_atomically

private:
    std::vector<std::pair<std::string, std::string>> files_;  // (temporary, target)
    OutputBatch* outer_ = nullptr;
};

// The temporaries of write_file_atomically are removed if SIGINT, SIGTERM or SIGHUP ends the
// process first (where the command has not installed its own handler: then phongref dies of the
// signal as it would have). While a SignalDeferral is alive, on any thread, such a signal waits
// until the last one ends, and ends the process then: what must happen together or not at all
// (OutputBatch::commit's renames, several files removed) is not cut in the middle, since
// renaming several files is not atomic. Keep the guarded steps short: they delay the signal.
// Guards nest; an OutputBatch's commit holds one.
class SignalDeferral {
public:
    SignalDeferral();
    ~SignalDeferral();
    SignalDeferral(const SignalDeferral&) = delete;
    SignalDeferral& operator=(const SignalDeferral&) = delete;
};

// The same for a text: error "<path>: cannot write[: <cause>]".
Expected<bool> write_text_file_atomically(const std::string& path, const std::string& text);

}  // namespace phongref
