// An allocator for large buffers (images, per-frame geometry) that asks the kernel for
// transparent huge pages. On the virtual machines phongref is measured on, a 4 KiB page fault
// costs ~20 us, so first touching a 1920x1080 float RGB image (25 MB) took ~120 ms; with 2 MiB
// pages it takes ~8 ms (bench/README.md). Small buffers use the ordinary heap.
#pragma once
#include <sys/mman.h>

#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <new>
#include <utility>
#include <vector>

namespace phongref {

// Large blocks freed by a thread, kept for that thread's next allocation of the same size: a
// grader reading thousands of images of one size, or a renderer's per-frame buffers, then touch
// pages that are already mapped. A block given back to the kernel and asked for again costs the
// kernel's zeroing of every page (on the grading benchmark, a fifth of all CPU time).
struct BlockCache {
    static constexpr size_t kMaxBlocks = 8;  // per thread: a few images' worth in flight at once
    std::vector<std::pair<void*, size_t>> blocks;
    void* take(size_t bytes) {
        for (size_t i = blocks.size(); i-- > 0;)
            if (blocks[i].second == bytes) {
                void* p = blocks[i].first;
                blocks.erase(blocks.begin() + std::ptrdiff_t(i));
                return p;
            }
        return nullptr;
    }
    void give(void* p, size_t bytes) {
        if (blocks.size() == kMaxBlocks) {
            std::free(blocks.front().first);
            blocks.erase(blocks.begin());
        }
        blocks.push_back({p, bytes});
    }
    ~BlockCache() {
        for (const auto& b : blocks) std::free(b.first);
    }
};
inline thread_local BlockCache block_cache;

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
