// What the rasteriser needs from the CPU beyond standard C++, written once per target (x86-64,
// aarch64, anything else): the floating-point mode that flushes denormals, a spin-wait hint, the
// fence after streaming stores, and vector shuffles with constant lane indices.
// Not for: vector arithmetic (src/shading/simd.h) or the thread pool (src/raster/parallel.h).
#pragma once
#include <atomic>
#include <cstdint>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace phongref {

// ---------------------------------------------------------------------------------------------
// Denormals. Every worker of the pool (src/raster/parallel.cpp), the calling thread among them,
// shades with denormal results flushed to zero and denormal inputs read as zero: MXCSR's FTZ and
// DAZ on x86, FPCR's FZ on aarch64 (which does both, for scalar and Advanced SIMD float and
// double alike: Arm ARM, "Flushing denormalized numbers to zero"). Images depend on it where a
// float falls below 2^-126 on its way to a pixel:
//   - a light's att·S in the shading kernels (src/raster/shade_kernels.cpp), formed before the
//     colour scales it, flushes to 0 instead of keeping a denormal (docs/stability.md,
//     attenuation_1e12);
//   - fast_log2 reads a denormal base as 0 (src/shading/fast_pow.h; it tests x < FLT_MIN itself,
//     so only the comparison's input is affected), and fast_exp2 clamps below 2^-126 itself;
//   - the spot factor's and a large shininess' tails below 2^-126.
// The mode is set in every worker on both targets, so an image is the same whatever mode the
// caller runs in (tests/platform_test.cpp renders such a scene both ways and compares bits). A
// target with neither register gets no flushing: kFlushesDenormals is false there and its images
// may differ from x86's in those tails (the test says so instead of passing).

#if defined(__x86_64__) || defined(__i386__)
inline constexpr bool kFlushesDenormals = true;
using FloatMode = unsigned;                              // MXCSR
inline constexpr FloatMode kFlushBits = 0x8040;          // FTZ (bit 15) | DAZ (bit 6)
inline FloatMode float_mode() { return _mm_getcsr(); }
inline void set_float_mode(FloatMode m) { _mm_setcsr(m); }
#elif defined(__aarch64__)
inline constexpr bool kFlushesDenormals = true;
using FloatMode = uint64_t;                              // FPCR
inline constexpr FloatMode kFlushBits = FloatMode(1) << 24;  // FZ
inline FloatMode float_mode() {
    FloatMode m;
    __asm__ __volatile__("mrs %0, fpcr" : "=r"(m));
    return m;
}
inline void set_float_mode(FloatMode m) { __asm__ __volatile__("msr fpcr, %0" : : "r"(m)); }
#else
// No portable way to flush denormals: the mode stays as it is (see above).
inline constexpr bool kFlushesDenormals = false;
using FloatMode = unsigned;
inline constexpr FloatMode kFlushBits = 0;
inline FloatMode float_mode() { return 0; }
inline void set_float_mode(FloatMode) {}
#endif

// The calling thread's mode with denormals flushed (keep = false: with them kept).
inline void flush_denormals(bool flush = true) {
    const FloatMode m = float_mode();
    set_float_mode(flush ? m | kFlushBits : m & ~kFlushBits);
}

// ---------------------------------------------------------------------------------------------
// A busy-wait loop's hint that it is spinning: PAUSE on x86 (spares the sibling hyper-thread and
// the memory-order pipeline flush on exit), YIELD on aarch64, nothing elsewhere.
inline void spin_pause() {
#if defined(__x86_64__) || defined(__i386__)
    _mm_pause();
#elif defined(__aarch64__)
    __asm__ __volatile__("yield");
#endif
}

// Orders streaming (non-temporal) stores before what follows. x86's streaming stores are weakly
// ordered even against the pool's release operations, hence SFENCE; the other targets issue only
// ordinary stores (the streaming paths are under __AVX__ / __AVX512F__), which a release fence
// already orders.
inline void streaming_store_fence() {
#if defined(__x86_64__) || defined(__i386__)
    _mm_sfence();
#else
    std::atomic_thread_fence(std::memory_order_release);
#endif
}

// ---------------------------------------------------------------------------------------------
// Lanes of a and b picked by constant indices, 0 .. N-1 from a and N .. 2N-1 from b: a
// permutation of the inputs' bits, so every version gives the same result. Clang and GCC >= 12
// have __builtin_shufflevector (GCC's __builtin_shuffle is GCC only); others get the lane loop.
#if defined(__has_builtin)
#if __has_builtin(__builtin_shufflevector)
#define PHONGREF_HAS_SHUFFLEVECTOR 1
#endif
#endif
template <int... I, class V>
[[gnu::always_inline]] inline V shuffle(V a, V b) {
#ifdef PHONGREF_HAS_SHUFFLEVECTOR
    return __builtin_shufflevector(a, b, I...);
#else
    constexpr int n = sizeof(V) / sizeof(a[0]);
    static_assert(sizeof...(I) == n, "one index per lane");
    constexpr int index[] = {I...};
    V out;
    for (int i = 0; i < n; ++i) out[i] = index[i] < n ? a[index[i]] : b[index[i] - n];
    return out;
#endif
}

}  // namespace phongref
