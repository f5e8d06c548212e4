#include "base/parallel.h"

#include "base/platform.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <vector>

namespace phongref {

namespace {

struct Job {
    int count = 0, threads = 0;
    void* context = nullptr;
    void (*body)(void*, int, int) = nullptr;
    std::atomic<int> next{0};
    std::atomic<int> running{0};  // helpers still inside this job
};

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
            job_.running.store(helpers);
            if (helpers > 0) generation_.fetch_add(1, std::memory_order_release);
        }
        if (helpers > 0) wake_.notify_all();
        work_on(job_, 0);
        // Helpers leave the job quickly once the counter runs out; wait for them so the job's
        // context (on the caller's stack) outlives every use.
        while (job_.running.load(std::memory_order_acquire) != 0) std::this_thread::yield();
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
            {
                // The job's fields and its generation are read together, under the lock the
                // caller publishes them with, so each generation is seen exactly once.
                std::unique_lock<std::mutex> lock(mutex_);
                wake_.wait(lock, [&] { return generation_.load() != seen; });
                seen = generation_.load();
                if (shutdown_) return;
                take_part = index < job_.threads;
            }
            if (take_part) {
                work_on(job_, index);
                job_.running.fetch_sub(1, std::memory_order_acq_rel);
            }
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
