// The vector types the rasteriser's inner loops are written in: GCC vector extensions, so the
// same source is one AVX-512 register per 16 floats here and two AVX2 registers elsewhere,
// with no intrinsics. Operators work lane-wise; a comparison gives 0 / -1 per lane, and
// `mask ? a : b` selects per lane.
#pragma once
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <new>
#include <type_traits>
#include <vector>

namespace phongref {

using f32x16 = float __attribute__((vector_size(64)));
using i32x16 = int32_t __attribute__((vector_size(64)));
inline constexpr int kVectorLanes = 16;

// Unaligned vector loads and stores typed as the element (GCC gives a vector type its
// element's alias set), so the compiler still knows they cannot change the pointers around
// them; memcpy would be a char access that may alias anything, and every pointer would be
// reloaded after each store.
template <class V, class T>
[[gnu::always_inline]] inline V load(const T* p) {
    typedef V Unaligned __attribute__((aligned(alignof(T))));
    return *reinterpret_cast<const Unaligned*>(p);
}
template <class V, class T>
[[gnu::always_inline]] inline void store(T* p, const V& v) {
    typedef V Unaligned __attribute__((aligned(alignof(T))));
    *reinterpret_cast<Unaligned*>(p) = v;
}
// The first n (< 16) lanes from p, zeros after: for a loop's last, partial vector.
[[gnu::always_inline]] inline f32x16 load_first(const float* p, int n) {
    f32x16 v = {};
    std::memcpy(&v, p, sizeof(float) * size_t(n));
    return v;
}
[[gnu::always_inline]] inline void store_first(float* p, int n, const f32x16& v) { std::memcpy(p, &v, sizeof(float) * size_t(n)); }

[[gnu::always_inline]] inline f32x16 sqrt(f32x16 v) {
    for (int i = 0; i < kVectorLanes; ++i) v[i] = std::sqrt(v[i]);  // GCC emits one vsqrtps
    return v;
}

// Whole, aligned cache lines per allocation: two threads' scratch arrays never share a line
// (sharing one made the fragment stage's stores stall on two cores), and vector loads are aligned.
template <class T>
struct CacheLineAllocator {
    using value_type = T;
    static constexpr size_t kLine = 64;
    CacheLineAllocator() = default;
    template <class U>
    CacheLineAllocator(const CacheLineAllocator<U>&) {}
    T* allocate(size_t n) {
        const size_t bytes = (n * sizeof(T) + kLine - 1) / kLine * kLine;
        if (void* p = std::aligned_alloc(kLine, bytes ? bytes : kLine)) return static_cast<T*>(p);
        throw std::bad_alloc();
    }
    void deallocate(T* p, size_t) { std::free(p); }
    friend bool operator==(const CacheLineAllocator&, const CacheLineAllocator&) { return true; }
};
template <class T>
using LineVector = std::vector<T, CacheLineAllocator<T>>;

// Lets one formula serve float and f32x16 (fast_pow.h).
template <class F>
inline F splat(float c) {
    if constexpr (std::is_same_v<F, float>) return c;
    else return F{} + c;
}
template <class F>
using IntFor = std::conditional_t<std::is_same_v<F, float>, int32_t, i32x16>;
template <class F>
inline IntFor<F> to_int(F x) {  // truncating
    if constexpr (std::is_same_v<F, float>) return int32_t(x);
    else return __builtin_convertvector(x, i32x16);
}
template <class F>
inline F to_float(IntFor<F> x) {
    if constexpr (std::is_same_v<F, float>) return float(x);
    else return __builtin_convertvector(x, f32x16);
}

}  // namespace phongref
