#include "base/text_file.h"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <filesystem>
#include <fstream>
#include <system_error>

namespace phongref {

namespace {

// Temporaries being written or waiting for their batch, removed if SIGINT, SIGTERM or SIGHUP
// ends the process first (a SIGTERM during a large PNG write left .NAME.tmp-PID-N.png behind).
// The handler may only make async-signal-safe calls, so the names are C strings in fixed slots it
// reads without locking; a name is registered before its file is created and unregistered after
// its rename. Slots beyond kTempSlots (a render's passes with 1,300 lights) go unregistered.
constexpr size_t kTempSlots = 4096;
std::atomic<char*> temp_slots[kTempSlots];
std::mutex temp_mutex;  // registration only, never in the handler
constexpr int kEndingSignals[] = {SIGINT, SIGTERM, SIGHUP};
struct sigaction previous_action[3];

// SignalDeferral's state: the number of guards alive, or -1 once a signal is ending the process
// (then no guard may begin: its steps would be cut). Lock-free atomics, so the handler may use
// them (C++20 [support.signal]). pending_signal: the signal that came while guards were alive.
std::atomic<int> deferral_state{0};
std::atomic<int> pending_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);

struct sigaction& previous_of(int sig) {
    for (size_t i = 0; i < 3; ++i)
        if (kEndingSignals[i] == sig) return previous_action[i];
    return previous_action[0];
}

// Called with deferral_state at -1: no guarded sequence is in progress or can begin.
[[noreturn]] void remove_temporaries_and_die(int sig) {
    for (auto& slot : temp_slots)
        if (char* name = slot.load()) unlink(name);
    // Then die of the signal as if no handler had been installed (the shell sees 128 + sig).
    sigaction(sig, &previous_of(sig), nullptr);
    sigset_t only;
    sigemptyset(&only);
    sigaddset(&only, sig);
    pthread_sigmask(SIG_UNBLOCK, &only, nullptr);  // from the handler, the signal is blocked
    raise(sig);
    _exit(128 + sig);  // the default action of these signals ends the process: not reached
}

// Takes deferral_state from 0 to -1: true if this caller is to end the process.
bool begin_ending() {
    int expected = 0;
    return deferral_state.compare_exchange_strong(expected, -1);
}

void on_ending_signal(int sig) {
    // The signal is recorded before the guards are counted: a guard ending after the load below
    // finds it (every access is sequentially consistent) and ends the process itself.
    pending_signal.store(sig);
    for (;;) {
        const int guards = deferral_state.load();
        if (guards != 0) return;  // > 0: the last guard ends the process; -1: it is being ended
        if (begin_ending()) remove_temporaries_and_die(sig);
    }
}

void install_handler_once() {
    static std::once_flag once;
    std::call_once(once, [] {
        struct sigaction current {};
        // Only where nobody else handles the signal: crossval's and study's handlers stop their
        // runs and remove their own files (stop_children_on_signals).
        for (int sig : kEndingSignals) {
            sigaction(sig, nullptr, &current);
            if (current.sa_handler != SIG_DFL) continue;
            previous_of(sig) = current;
            struct sigaction act {};
            act.sa_handler = on_ending_signal;
            sigemptyset(&act.sa_mask);
            act.sa_flags = SA_RESTART;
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
    // Guarded, so that the handler never reads a name being freed.
    SignalDeferral guard;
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

SignalDeferral::SignalDeferral() {
    install_handler_once();  // without the handler, the signal's default action cannot be held
    int guards = deferral_state.load();
    for (;;) {
        if (guards < 0) {  // a signal is ending the process, on another thread: wait for the end
            pause();
            guards = deferral_state.load();
            continue;
        }
        if (deferral_state.compare_exchange_weak(guards, guards + 1)) return;
    }
}

SignalDeferral::~SignalDeferral() {
    if (deferral_state.fetch_sub(1) != 1) return;
    // The last guard: a signal that came meanwhile ends the process now.
    if (const int sig = pending_signal.load(); sig != 0 && begin_ending()) remove_temporaries_and_die(sig);
}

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
    // Renaming several files is not atomic: a signal between two renames would leave some of the
    // outputs new and the rest missing (a SIGTERM left y.mtl and y.scene.json without y.obj).
    // It waits until the last rename.
    SignalDeferral guard;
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
