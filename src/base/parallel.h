// A fork-join loop over a persistent pool of workers: items [0, count) handed out one at a time
// to at most `threads` workers (the calling thread among them; a helper that wakes after the
// caller has taken every item stays out, and the caller never waits for it). Worker w of T takes
// the items of its own share, [count w / T, count (w + 1) / T), in order, then what is left of
// the others': a stage called frame after frame gives each worker the same items.
// Each worker flushes denormals to zero while it works, as the shading assumes
// (src/base/platform.h). What an item computes must not depend on which worker runs it; that is
// what keeps images bit-identical for any thread count. The pool outlives a call, so a frame's
// stages do not each pay for starting threads.
#pragma once
#include <thread>

namespace phongref {

inline int resolve_thread_count(int requested) {
    if (requested > 0) return requested;
    const unsigned hw = std::thread::hardware_concurrency();
    return hw == 0 ? 1 : int(hw);
}

// body(context, item, worker) for item in [0, count), worker in [0, threads).
void parallel_run(int count, int threads, void* context, void (*body)(void*, int, int));

template <class F>
void parallel_for(int count, int threads, F&& body) {
    parallel_run(count, threads, &body, [](void* f, int item, int worker) { (*static_cast<F*>(f))(item, worker); });
}

}  // namespace phongref
