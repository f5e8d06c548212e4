#include "cli/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace phongref::cli {

namespace {

std::string clock_text(double seconds) {
    const long s = long(seconds + 0.5);
    char b[32];
    if (s >= 3600) std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", s / 3600, s / 60 % 60, s % 60);
    else std::snprintf(b, sizeof b, "%ld:%02ld", s / 60, s % 60);
    return b;
}

}  // namespace

Progress::Progress(size_t total, bool enabled)
    : total_(std::max<size_t>(total, 1)), enabled_(enabled), tty_(isatty(2) != 0),
      start_(std::chrono::steady_clock::now()), last_draw_(start_) {
    if (enabled_ && tty_) draw(true);
}

Progress::~Progress() { close(); }

void Progress::rendered() {
    std::lock_guard lock(mutex_);
    ++rendered_;
    draw(false);
}

void Progress::finished(const std::string& scene, const std::string& renderer, const std::string& verdict, const std::string& worst) {
    std::lock_guard lock(mutex_);
    ++finished_;
    if (!enabled_ || closed_) return;
    if (!tty_) {
        std::fprintf(stderr, "[%zu/%zu] %s %s %s%s%s\n", finished_, total_, scene.c_str(), renderer.c_str(), verdict.c_str(),
                     worst.empty() ? "" : ": ", worst.c_str());
        std::fflush(stderr);
        return;
    }
    draw(true);
}

void Progress::counted() {
    std::lock_guard lock(mutex_);
    ++finished_;
    draw(false);
}

void Progress::close() {
    std::lock_guard lock(mutex_);
    if (enabled_ && tty_ && !closed_) std::fprintf(stderr, "\r\033[K");
    closed_ = true;
}

void Progress::draw(bool force) {
    if (!enabled_ || !tty_ || closed_) return;
    const auto now = std::chrono::steady_clock::now();
    if (!force && now - last_draw_ < std::chrono::milliseconds(100)) return;
    last_draw_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    // A unit is half done when its render is back and done when checked.
    const double done = (double(std::min(rendered_, total_)) + double(finished_)) / (2.0 * double(total_));
    constexpr int kWidth = 30;
    const int filled = std::clamp(int(done * kWidth + 0.5), 0, kWidth);
    std::string bar(size_t(filled), '#');
    bar += std::string(size_t(kWidth - filled), '.');
    const std::string left = done > 0.02 ? "~" + clock_text(elapsed * (1 - done) / done) + " left" : "estimating";
    std::fprintf(stderr, "\r\033[K[%s] %zu/%zu done  %s elapsed  %s", bar.c_str(), finished_, total_, clock_text(elapsed).c_str(),
                 left.c_str());
    std::fflush(stderr);
}

}  // namespace phongref::cli
