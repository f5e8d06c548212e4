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

// Each worker owns an equal share of the items, [first_item(w), first_item(w + 1)), and takes
// them in order before it takes what is left of the others' shares. A frame's stages hand out
// the same items to the same worker frame after frame, so what a worker's items write (a
// vertex block, a set-up chunk) stays in its own core's cache instead of being fetched from the
// other core's, while a worker that is late or never wakes leaves its share to the others
// (two threads, per-frame medians: the 512 x 512 frame 1.07 -> 0.93 ms, 1M triangles 24.1 -> 20.8
// ms; bench/README.md, "Each worker's own share"). With more workers than kMaxShares, worker w begins at share
// w % kMaxShares.
constexpr int kMaxShares = 64;

struct alignas(64) Share {
    std::atomic<int> next{0};
    int end = 0;
};

struct Job {
    int count = 0, threads = 0;
    void* context = nullptr;
    void (*body)(void*, int, int) = nullptr;
    Share shares[kMaxShares];
};

int first_item(int count, int threads, int w) { return int(int64_t(count) * w / threads); }

// Who is inside the current job: its generation in the high 32 bits, kClosed once the caller has
// finished the items it could take, and the count of helpers inside in the low bits. A helper
// enters only the generation it was woken for and only while the door is open, so the caller
// waits for helpers that took part, never for one that had not started yet (one descheduled by
// the VM, or still waking from sleep: on this 2-core VM under load that wait was a median 0.2 ms
// per call, bench/README.md).
constexpr uint64_t kClosed = uint64_t(1) << 31;
constexpr uint64_t kInsideMask = kClosed - 1;

void set_shares(Job& job) {
    const int shares = std::min(job.threads, kMaxShares);
    for (int w = 0; w < shares; ++w) {
        job.shares[w].next.store(first_item(job.count, shares, w), std::memory_order_relaxed);
        job.shares[w].end = first_item(job.count, shares, w + 1);
    }
}

void work_on(Job& job, int worker) {
    const FloatMode saved = float_mode();
    flush_denormals();
    const int shares = std::min(job.threads, kMaxShares);
    for (int k = 0; k < shares; ++k) {
        Share& share = job.shares[(worker + k) % shares];
        for (int i; (i = share.next.fetch_add(1, std::memory_order_relaxed)) < share.end;) job.body(job.context, i, worker);
    }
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
            set_shares(job_);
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
        job.threads = n;
        set_shares(job);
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
