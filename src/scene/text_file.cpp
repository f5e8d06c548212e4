#include "scene/text_file.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <system_error>

namespace phongref {

namespace {

template <class T>
std::string shortest(T v) {
    if (v == 0) return "0";  // also turns -0 into 0
    char buffer[64];
    auto r = std::to_chars(buffer, buffer + sizeof buffer, v);
    return std::string(buffer, r.ptr);
}

// Temporaries being written or waiting for their batch, removed if SIGINT or SIGTERM ends the
// process first (a SIGTERM during a large PNG write left .NAME.tmp-PID-N.png, issue 13). The
// handler may only make async-signal-safe calls, so the names are C strings in fixed slots it
// reads without locking; a name is registered before its file is created and unregistered after
// its rename. Slots beyond kTempSlots (a render's passes with 1,300 lights) go unregistered.
constexpr size_t kTempSlots = 4096;
std::atomic<char*> temp_slots[kTempSlots];
std::mutex temp_mutex;  // registration only, never in the handler
struct sigaction previous_int, previous_term;

void remove_temporaries_and_die(int sig) {
    for (auto& slot : temp_slots)
        if (char* name = slot.load()) unlink(name);
    // Then die of the signal as if no handler had been installed (the shell sees 128 + sig).
    sigaction(sig, sig == SIGINT ? &previous_int : &previous_term, nullptr);
    raise(sig);
}

void install_handler_once() {
    static std::once_flag once;
    std::call_once(once, [] {
        struct sigaction current {};
        // Only where nobody else handles the signal: crossval's SIGINT handler stops its runs
        // and removes its own files.
        for (int sig : {SIGINT, SIGTERM}) {
            sigaction(sig, nullptr, &current);
            if (current.sa_handler != SIG_DFL) continue;
            (sig == SIGINT ? previous_int : previous_term) = current;
            struct sigaction act {};
            act.sa_handler = remove_temporaries_and_die;
            sigemptyset(&act.sa_mask);
            sigaction(sig, &act, nullptr);
        }
    });
}

void register_temporary(const std::string& name) {
    install_handler_once();
    std::lock_guard<std::mutex> lock(temp_mutex);
    for (auto& slot : temp_slots)
        if (!slot.load()) {
            slot.store(strdup(name.c_str()));
            return;
        }
}

void unregister_temporary(const std::string& name) {
    std::lock_guard<std::mutex> lock(temp_mutex);
    for (auto& slot : temp_slots)
        if (char* p = slot.load(); p && name == p) {
            slot.store(nullptr);
            std::free(p);
            return;
        }
}

thread_local OutputBatch* current_batch = nullptr;

}  // namespace

OutputBatch::OutputBatch() : outer_(current_batch) { current_batch = this; }

OutputBatch::~OutputBatch() {
    current_batch = outer_;
    std::error_code ec;
    for (const auto& [temp, target] : files_) {
        std::filesystem::remove(temp, ec);
        unregister_temporary(temp);
    }
}

void OutputBatch::add(std::string temp, std::string target) { files_.emplace_back(std::move(temp), std::move(target)); }

Expected<bool> OutputBatch::commit() {
    std::error_code ec;
    // What would make a rename fail half-way (a folder holding a target's name) is checked for
    // every file before any is renamed, so that a failure leaves none of them in place.
    for (const auto& [temp, target] : files_)
        if (std::filesystem::is_directory(target, ec)) return Error{target + ": cannot replace a folder with a file"};
    for (size_t i = 0; i < files_.size(); ++i) {
        std::filesystem::rename(files_[i].first, files_[i].second, ec);
        if (ec) {
            const std::string failed = files_[i].second;
            files_.erase(files_.begin(), files_.begin() + long(i));  // the destructor removes the rest
            return Error{failed + ": cannot rename temporary file: " + ec.message()};
        }
        unregister_temporary(files_[i].first);
    }
    files_.clear();
    return true;
}

std::string format_shortest(double v) { return shortest(v); }
std::string format_shortest(float v) { return shortest(v); }

Expected<bool> write_file_atomically(const std::string& path,
                                     const std::function<bool(const std::string& temp, std::string& cause)>& write_to) {
    namespace fs = std::filesystem;
    static std::atomic<unsigned> counter{0};
    const fs::path target(path);
    // Hidden, in the same folder, with pid and a per-process counter so that two writers of the
    // same name (processes or threads) never share a temporary; the extension is kept.
    const fs::path temp = target.parent_path() / ("." + target.stem().string() + ".tmp-" + std::to_string(getpid()) +
                                                  "-" + std::to_string(counter++) + target.extension().string());
    std::string cause;
    std::error_code ec;
    register_temporary(temp.string());
    if (!write_to(temp.string(), cause)) {
        fs::remove(temp, ec);  // best effort; the error reported is the writer's cause
        unregister_temporary(temp.string());
        return Error{path + ": " + cause};
    }
    if (current_batch) {
        current_batch->add(temp.string(), path);
        return true;
    }
    fs::rename(temp, target, ec);
    unregister_temporary(temp.string());
    if (ec) {
        const std::string message = ec.message();
        fs::remove(temp, ec);
        return Error{path + ": cannot rename temporary file: " + message};
    }
    return true;
}

Expected<bool> write_text_file_atomically(const std::string& path, const std::string& text) {
    return write_file_atomically(path, [&](const std::string& temp, std::string& cause) {
        std::ofstream f(temp, std::ios::binary);
        f << text;
        f.close();
        if (!f) cause = "cannot write";
        return bool(f);
    });
}

}  // namespace phongref
