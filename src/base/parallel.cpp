#include "base/parallel.h"

#include "base/platform.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <vector>

namespace phongref {

namespace {

struct Job {
    int count = 0, threads = 0;
    void* context = nullptr;
    void (*body)(void*, int, int) = nullptr;
    std::atomic<int> next{0};
};

// Who is inside the current job: its generation in the high 32 bits, kClosed once the caller has
// finished the items it could take, and the count of helpers inside in the low bits. A helper
// enters only the generation it was woken for and only while the door is open, so the caller
// waits for helpers that took part, never for one that had not started yet (one descheduled by
// the VM, or still waking from sleep: on this 2-core VM under load that wait was a median 0.2 ms
// per call, bench/README.md).
constexpr uint64_t kClosed = uint64_t(1) << 31;
constexpr uint64_t kInsideMask = kClosed - 1;

void work_on(Job& job, int worker) {
    const FloatMode saved = float_mode();
    flush_denormals();
    for (int i; (i = job.next.fetch_add(1, std::memory_order_relaxed)) < job.count;) job.body(job.context, i, worker);
    set_float_mode(saved);
}

class Pool {
public:
    ~Pool() {
        {
            std::lock_guard<std::mutex> lock(mutex_);
            shutdown_ = true;
            generation_.fetch_add(1);
        }
        wake_.notify_all();
        for (std::thread& t : helpers_) t.join();
    }

    void run(int count, int threads, void* context, void (*body)(void*, int, int)) {
        // One job at a time; a call that finds the pool busy (another thread's render) runs
        // on threads of its own rather than wait.
        std::unique_lock<std::mutex> busy(busy_, std::try_to_lock);
        if (!busy.owns_lock()) return run_unpooled(count, threads, context, body);
        const int helpers = std::max(0, std::min(threads, count) - 1);
        while (int(helpers_.size()) < helpers) {
            const int index = int(helpers_.size()) + 1;
            helpers_.emplace_back([this, index] { helper_loop(index); });
        }
        {
            std::lock_guard<std::mutex> lock(mutex_);
            job_.count = count;
            job_.threads = helpers + 1;
            job_.context = context;
            job_.body = body;
            job_.next.store(0);
            if (helpers > 0) {
                const unsigned generation = generation_.load() + 1;
                door_.store(uint64_t(generation) << 32);
                generation_.store(generation, std::memory_order_release);
            }
        }
        if (helpers == 0) return work_on(job_, 0);
        wake_.notify_all();
        work_on(job_, 0);
        // Close the door, then wait for the helpers inside, so that the job's context (on the
        // caller's stack) outlives every use. Those leave quickly once the counter runs out.
        door_.fetch_or(kClosed);
        for (int spins = 0; (door_.load(std::memory_order_acquire) & kInsideMask) != 0; ++spins) {
            if (spins < 2000) spin_pause();
            else std::this_thread::yield();
        }
    }

private:
    void helper_loop(int index) {
        unsigned seen = 0;
        for (;;) {
            // Spin briefly before sleeping: a frame's stages follow each other within
            // microseconds, and waking a sleeping thread costs tens of them on a VM.
            const auto spin_until = std::chrono::steady_clock::now() + std::chrono::microseconds(200);
            while (generation_.load(std::memory_order_acquire) == seen && std::chrono::steady_clock::now() < spin_until)
                spin_pause();
            bool take_part;
            unsigned generation;
            {
                // The job's fields and its generation are read together, under the lock the
                // caller publishes them with, so each generation is seen exactly once.
                std::unique_lock<std::mutex> lock(mutex_);
                wake_.wait(lock, [&] { return generation_.load() != seen; });
                seen = generation = generation_.load();
                if (shutdown_) return;
                take_part = index < job_.threads;
            }
            if (take_part && enter(generation)) {
                work_on(job_, index);
                door_.fetch_sub(1, std::memory_order_acq_rel);
            }
        }
    }

    // Enters job `generation` if its door is still open.
    bool enter(unsigned generation) {
        uint64_t door = door_.load();
        for (;;) {
            if ((door >> 32) != generation || (door & kClosed)) return false;
            if (door_.compare_exchange_weak(door, door + 1, std::memory_order_acq_rel)) return true;
        }
    }

    static void run_unpooled(int count, int threads, void* context, void (*body)(void*, int, int)) {
        Job job;
        job.count = count;
        job.context = context;
        job.body = body;
        const int n = std::max(1, std::min(threads, count));
        std::vector<std::thread> pool;
        for (int t = 1; t < n; ++t) pool.emplace_back([&job, t] { work_on(job, t); });
        work_on(job, 0);
        for (std::thread& t : pool) t.join();
    }

    std::mutex busy_, mutex_;
    std::condition_variable wake_;
    std::atomic<unsigned> generation_{0};
    std::atomic<uint64_t> door_{0};
    bool shutdown_ = false;
    std::vector<std::thread> helpers_;
    Job job_;
};

}  // namespace

void parallel_run(int count, int threads, void* context, void (*body)(void*, int, int)) {
    if (count <= 0) return;
    static Pool pool;
    pool.run(count, threads, context, body);
}

}  // namespace phongref
