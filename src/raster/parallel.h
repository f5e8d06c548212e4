// A minimal fork-join loop: items [0, count) handed out one at a time from an atomic counter to
// `threads` workers (the calling thread among them). Each worker flushes denormals to zero, as
// the shading assumes. What an item computes must not depend on which worker runs it; that is
// what keeps images bit-identical for any thread count.
#pragma once
#include <atomic>
#include <thread>
#include <vector>
#include <xmmintrin.h>

namespace phongref {

inline void flush_denormals() {
    // MXCSR bits FTZ (15) and DAZ (6).
    _mm_setcsr(_mm_getcsr() | 0x8040);
}

inline int resolve_thread_count(int requested) {
    if (requested > 0) return requested;
    const unsigned hw = std::thread::hardware_concurrency();
    return hw == 0 ? 1 : int(hw);
}

template <class F>
void parallel_for(int count, int threads, F&& body) {
    std::atomic<int> next{0};
    auto worker = [&](int worker_index) {
        const unsigned saved = _mm_getcsr();
        flush_denormals();
        for (int i; (i = next.fetch_add(1, std::memory_order_relaxed)) < count;) body(i, worker_index);
        _mm_setcsr(saved);
    };
    const int n = std::max(1, std::min(threads, count));
    std::vector<std::thread> pool;
    pool.reserve(n - 1);
    for (int t = 1; t < n; ++t) pool.emplace_back(worker, t);
    worker(0);
    for (auto& t : pool) t.join();
}

}  // namespace phongref
