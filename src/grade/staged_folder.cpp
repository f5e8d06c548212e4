#include "grade/staged_folder.h"

#include <pthread.h>
#include <unistd.h>

#include <filesystem>

namespace phongref {

namespace fs = std::filesystem;

Expected<std::unique_ptr<StagedFolder>> StagedFolder::begin(const std::string& out_dir, std::vector<std::string> entries) {
    std::unique_ptr<StagedFolder> f(new StagedFolder);
    fs::path out = fs::path(out_dir).lexically_normal();
    if (out.filename().empty() && out.has_parent_path()) out = out.parent_path();  // "grades/"
    f->out_ = out.string();
    f->entries_ = std::move(entries);
    const std::string tag = ".phongref-tmp-" + std::to_string(getpid());
    std::error_code ec;
    const fs::file_status st = fs::status(out, ec);
    if (fs::exists(st)) {
        if (!fs::is_directory(st)) return Error{out_dir + ": exists and is not a folder"};
        f->inside_ = true;
        f->staging_ = (out / tag).string();
    } else {
        fs::path parent = out.parent_path();
        if (parent.empty()) parent = ".";
        fs::create_directories(parent, ec);
        if (ec) return Error{out_dir + ": cannot create: " + ec.message()};
        f->staging_ = (parent / ("." + out.filename().string() + tag)).string();
    }
    // Blocked before the staging folder exists, so that no signal can find it unwatched.
    sigemptyset(&f->signals_);
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&f->signals_, sig);
    pthread_sigmask(SIG_BLOCK, &f->signals_, &f->previous_mask_);
    fs::remove_all(f->staging_, ec);  // left by a killed process that had this pid
    if (!fs::create_directory(f->staging_, ec) || ec) {
        const std::string cause = ec ? ec.message() : "exists";
        pthread_sigmask(SIG_SETMASK, &f->previous_mask_, nullptr);
        return Error{f->staging_ + ": cannot create: " + cause};
    }
    f->watcher_ = std::thread([p = f.get()] { p->watch(); });
    return f;
}

void StagedFolder::watch() {
    for (;;) {
        siginfo_t info{};
        const int sig = sigwaitinfo(&signals_, &info);
        if (sig < 0) continue;  // EINTR
        std::unique_lock<std::mutex> lock(mutex_);
        // The destructor's own wake-up call: pthread_kill from this process (glibc reports its
        // SI_TKILL as SI_USER). A signal from a terminal (si_pid 0) or another process is not it.
        if (stopping_ && info.si_code == SI_USER && info.si_pid == getpid()) return;
        dying_ = true;
        if (!committed_) {
            // Moved away first: a worker still writing then finds no folder to write into (its
            // subfolders are never made recursively, GradeOptions::images_dir), so nothing
            // appears again while the tree is removed.
            std::error_code ec;
            const std::string away = staging_ + "-removing";
            fs::rename(staging_, away, ec);
            fs::remove_all(ec ? staging_ : away, ec);
            fs::remove_all(staging_, ec);
        }
        // End as the signal's default action would (the shell then sees 128 + signal).
        struct sigaction dfl {};
        dfl.sa_handler = SIG_DFL;
        sigemptyset(&dfl.sa_mask);
        sigaction(sig, &dfl, nullptr);
        sigset_t one;
        sigemptyset(&one);
        sigaddset(&one, sig);
        pthread_sigmask(SIG_UNBLOCK, &one, nullptr);
        raise(sig);
        _exit(128 + sig);  // not reached
    }
}

StagedFolder::~StagedFolder() {
    {
        std::unique_lock<std::mutex> lock(mutex_);
        if (dying_) {
            lock.unlock();
            for (;;) pause();  // the watcher is ending the process
        }
        stopping_ = true;
        std::error_code ec;
        if (!committed_) fs::remove_all(staging_, ec);
    }
    pthread_kill(watcher_.native_handle(), SIGTERM);
    watcher_.join();
    pthread_sigmask(SIG_SETMASK, &previous_mask_, nullptr);
}

Expected<bool> StagedFolder::move_entries() {
    std::error_code ec;
    if (!inside_) {
        fs::rename(staging_, out_, ec);
        if (ec) return Error{out_ + ": cannot move the outputs into place: " + ec.message()};
        return true;
    }
    // The old entries go into the staging folder's ".old" and are removed with it; every move is
    // a rename within one file system, undone in reverse order on a failure.
    const fs::path out(out_), staging(staging_), old = staging / ".old";
    fs::create_directory(old, ec);
    if (ec) return Error{staging_ + ": cannot create: " + ec.message()};
    std::vector<std::pair<fs::path, fs::path>> done;  // (from, to)
    auto move = [&](const fs::path& from, const fs::path& to) {
        fs::rename(from, to, ec);
        if (!ec) done.emplace_back(from, to);
        return !ec;
    };
    for (const std::string& e : entries_) {
        std::error_code ignore;
        const bool present = fs::exists(fs::symlink_status(out / e, ignore));
        const bool made = fs::exists(fs::symlink_status(staging / e, ignore));
        if ((present && !move(out / e, old / e)) || (made && !move(staging / e, out / e))) {
            const std::string cause = ec.message();
            for (auto it = done.rbegin(); it != done.rend(); ++it) fs::rename(it->second, it->first, ignore);
            return Error{out_ + ": cannot move " + e + " into place: " + cause};
        }
    }
    return true;
}

Expected<bool> StagedFolder::commit() {
    std::lock_guard<std::mutex> lock(mutex_);  // a signal now waits for the outputs to be in place
    auto moved = move_entries();
    if (!moved) return moved;
    committed_ = true;
    std::error_code ec;
    if (inside_) fs::remove_all(staging_, ec);  // with the replaced entries in .old
    return true;
}

}  // namespace phongref
