// The fork-join pool the rasteriser's stages run on: every item exactly once, worker indices
// within the thread count, denormals flushed inside and restored after, and two callers at
// once (the pool busy) both served.
#include <gtest/gtest.h>

#include <atomic>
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
    for (int threads : {1, 2, 3, 4, 8})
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

}  // namespace
}  // namespace phongref
