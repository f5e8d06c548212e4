// The fork-join pool the rasteriser's stages run on: every item exactly once, worker indices
// within the thread count, denormals flushed inside and restored after, and two callers at
// once (the pool busy) both served; each worker starts on a share of its own.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include "base/parallel.h"
#include "base/platform.h"

namespace phongref {
namespace {

void expect_each_item_once(int count, int threads) {
    std::vector<std::atomic<int>> hits(size_t(std::max(count, 1)));
    std::atomic<int> bad_worker{0};
    parallel_for(count, threads, [&](int item, int worker) {
        hits[size_t(item)].fetch_add(1);
        if (worker < 0 || worker >= std::max(1, threads)) bad_worker.fetch_add(1);
    });
    for (int i = 0; i < count; ++i) ASSERT_EQ(hits[size_t(i)].load(), 1) << "item " << i << ", " << threads << " threads";
    EXPECT_EQ(bad_worker.load(), 0);
}

TEST(Parallel, EveryItemRunsExactlyOnceForAnyThreadCount) {
    // 100: more workers than the pool has shares (kMaxShares, parallel.cpp), so some share theirs.
    for (int threads : {1, 2, 3, 4, 8, 100})
        for (int count : {0, 1, 2, 7, 1000}) expect_each_item_once(count, threads);
}

TEST(Parallel, WorkersFlushDenormalsAndTheCallerGetsItsModeBack) {
    if (!kFlushesDenormals) GTEST_SKIP() << "this target has no denormal flushing (src/base/platform.h)";
    const FloatMode before = float_mode();
    std::atomic<int> flushed{0};
    parallel_for(64, 2, [&](int, int) {
        if ((float_mode() & kFlushBits) == kFlushBits) flushed.fetch_add(1);
    });
    EXPECT_EQ(flushed.load(), 64);
    EXPECT_EQ(float_mode(), before);
}

TEST(Parallel, TwoCallersAtOnceAreBothServed) {
    // One caller holds the pool; the other runs on threads of its own. Both see every item.
    std::atomic<long> sum_a{0}, sum_b{0};
    std::thread other([&] {
        for (int rep = 0; rep < 50; ++rep) parallel_for(200, 2, [&](int i, int) { sum_b.fetch_add(i); });
    });
    for (int rep = 0; rep < 50; ++rep) parallel_for(200, 2, [&](int i, int) { sum_a.fetch_add(i); });
    other.join();
    EXPECT_EQ(sum_a.load(), 50L * 199 * 200 / 2);
    EXPECT_EQ(sum_b.load(), 50L * 199 * 200 / 2);
}

// A frame's stages count on worker w running the same items every frame (bench/README.md, "Each
// worker's own share"): [count w / T, count (w + 1) / T) first, in order, and only then what the
// others left. To see it without timing luck, every worker's first item waits until all T are
// inside: none can have taken another's items before then, so each must have begun at its own
// share's start.
TEST(Parallel, EachWorkerBeginsWithItsOwnShareAndTakesItInOrder) {
    for (int threads : {2, 3, 4}) {
        constexpr int kCount = 1000;
        std::vector<std::vector<int>> taken(static_cast<size_t>(threads));
        std::mutex mutex;
        std::atomic<int> inside{0};
        std::atomic<bool> timed_out{false};
        parallel_for(kCount, threads, [&](int item, int worker) {
            bool first;
            {
                std::lock_guard<std::mutex> lock(mutex);
                first = taken[size_t(worker)].empty();
                taken[size_t(worker)].push_back(item);
            }
            if (!first) return;
            inside.fetch_add(1);
            // 60 s: a helper thread that has not run for that long would be a hung pool, not a
            // busy machine; the test then fails instead of hanging.
            const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
            while (inside.load() < threads) {
                if (std::chrono::steady_clock::now() > deadline) {
                    timed_out = true;
                    break;
                }
                std::this_thread::yield();
            }
        });
        ASSERT_FALSE(timed_out.load()) << threads << " threads: not every worker took part";
        for (int w = 0; w < threads; ++w) {
            const int begin = kCount * w / threads, end = kCount * (w + 1) / threads;
            const std::vector<int>& mine = taken[size_t(w)];
            ASSERT_FALSE(mine.empty()) << "worker " << w << " of " << threads;
            EXPECT_EQ(mine.front(), begin) << "worker " << w << " of " << threads;
            // Its own share's items come first and in increasing order; whatever follows is
            // another share's.
            size_t k = 0;
            for (; k < mine.size() && mine[k] >= begin && mine[k] < end; ++k) {
                if (k > 0) {
                    EXPECT_LT(mine[k - 1], mine[k]) << "worker " << w << " of " << threads;
                }
            }
            for (; k < mine.size(); ++k) {
                EXPECT_TRUE(mine[k] < begin || mine[k] >= end)
                    << "worker " << w << " of " << threads << " went back to its own share for item " << mine[k];
            }
        }
    }
}

}  // namespace
}  // namespace phongref
