// An allocator for large buffers (images, per-frame geometry) that asks the kernel for
// transparent huge pages. On the virtual machines phongref is measured on, a 4 KiB page fault
// costs ~20 us, so first touching a 1920x1080 float RGB image (25 MB) took ~120 ms; with 2 MiB
// pages it takes ~8 ms (bench/README.md). Small buffers use the ordinary heap.
#pragma once
#include <sys/mman.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <utility>
#include <vector>

namespace phongref {

// Large blocks freed by a thread, kept for that thread's next allocation of the same size: a
// grader reading thousands of images of one size, or a renderer's per-frame buffers, then touch
// pages that are already mapped. A block given back to the kernel and asked for again costs the
// kernel's zeroing of every page (on the grading benchmark, a fifth of all CPU time).
//
// The slots are trivially destructible, so that a buffer freed after the thread's cache is closed
// (a static image destroyed at exit, after the main thread's thread_locals) is simply freed.
struct BlockCache {
    static constexpr int kMaxBlocks = 8;  // per thread: a few images' worth in flight at once
    void* block[kMaxBlocks];
    size_t bytes[kMaxBlocks];
    int count;
    bool closed;
    void* take(size_t n);
    void give(void* p, size_t n);
};
inline thread_local BlockCache block_cache{};
// Frees a thread's cached blocks when the thread ends.
struct BlockCacheCloser {
    ~BlockCacheCloser() {
        for (int i = 0; i < block_cache.count; ++i) std::free(block_cache.block[i]);
        block_cache.count = 0;
        block_cache.closed = true;
    }
};
inline thread_local BlockCacheCloser block_cache_closer;

inline void* BlockCache::take(size_t n) {
    for (int i = count; i-- > 0;)
        if (bytes[i] == n) {
            void* p = block[i];
            for (int k = i + 1; k < count; ++k) block[k - 1] = block[k], bytes[k - 1] = bytes[k];
            --count;
            return p;
        }
    return nullptr;
}

inline void BlockCache::give(void* p, size_t n) {
    if (closed) return std::free(p);
    (void)&block_cache_closer;  // constructs the closer, so that its destructor runs at thread exit
    if (count == kMaxBlocks) {
        std::free(block[0]);
        for (int k = 1; k < count; ++k) block[k - 1] = block[k], bytes[k - 1] = bytes[k];
        --count;
    }
    block[count] = p;
    bytes[count] = n;
    ++count;
}

// Advises the kernel to back the 2 MiB-aligned part of [p, p + bytes) with huge pages; for a
// buffer that is allocated but not yet touched (a vector after reserve), so that its first touch
// maps 2 MiB at a time. Advice only: without THP support it changes nothing.
inline void advise_huge_pages(void* p, size_t bytes) {
    constexpr uintptr_t kHuge = uintptr_t(2) << 20;
    const uintptr_t begin = (reinterpret_cast<uintptr_t>(p) + kHuge - 1) & ~(kHuge - 1);
    const uintptr_t end = (reinterpret_cast<uintptr_t>(p) + bytes) & ~(kHuge - 1);
    if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
}

template <class T>
struct HugePageAllocator {
    using value_type = T;
    static constexpr size_t kHugePage = size_t(2) << 20;
    HugePageAllocator() = default;
    template <class U>
    HugePageAllocator(const HugePageAllocator<U>&) {}
    T* allocate(size_t n) {
        const size_t bytes = n * sizeof(T);
        if (bytes < kHugePage) {
            // Whole cache lines: vector stores stay aligned and two buffers never share a line.
            const size_t lines = std::max<size_t>(1, (bytes + 63) / 64);
            if (void* p = std::aligned_alloc(64, 64 * lines)) return static_cast<T*>(p);
            throw std::bad_alloc();
        }
        const size_t rounded = (bytes + kHugePage - 1) / kHugePage * kHugePage;
        if (void* p = block_cache.take(rounded)) return static_cast<T*>(p);
        void* p = std::aligned_alloc(kHugePage, rounded);
        if (!p) throw std::bad_alloc();
        madvise(p, rounded, MADV_HUGEPAGE);  // advice only: without THP support it changes nothing
        return static_cast<T*>(p);
    }
    void deallocate(T* p, size_t n) {
        const size_t bytes = n * sizeof(T);
        if (bytes < kHugePage) return std::free(p);
        block_cache.give(p, (bytes + kHugePage - 1) / kHugePage * kHugePage);
    }
    // resize(n) default-initialises (leaves floats as they are) rather than zeroing: a frame's
    // buffers are written whole by their producer, and zeroing 25 MB first cost ~2.5 ms.
    template <class U>
    void construct(U* p) noexcept(noexcept(U())) {
        ::new (static_cast<void*>(p)) U;
    }
    template <class U, class... Args>
    void construct(U* p, Args&&... args) {
        ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
    }
    friend bool operator==(const HugePageAllocator&, const HugePageAllocator&) { return true; }
};

template <class T>
using BigVector = std::vector<T, HugePageAllocator<T>>;

}  // namespace phongref
