// x^alpha for x in [0, 1] and alpha >= 0, written as straight-line code over float or f32x16
// so the shading loops stay vectorised (libm's powf is a call per lane).
// x^alpha = 2^(alpha log2 x), with
//   log2 x = e + log2 m, m in [sqrt(1/2), sqrt(2)), log2 m = (2 / ln 2) atanh(t), t = (m - 1) / (m + 1),
//            atanh t = t + t^3/3 + t^5/5 + t^7/7 + t^9/9   (|t| <= 0.1716: next term < 4e-10)
//   2^y    = 2^k 2^f, k = round(y), f in [-1/2, 1/2], 2^f by its Taylor series to f^7
//            (remainder (ln2 / 2)^8 / 8! < 3e-9).
// Relative error about 1e-6 at alpha |log2 x| <= 20 (tests/render_test.cpp measures it).
// x = 0 gives 0^alpha = 0 for alpha > 0 and 0^0 = 1, as std::pow has it.
// Integer exponents, the common case in scenes, take pow_int instead.
#pragma once
#include <bit>
#include <cmath>
#include <cstdint>

#include "shading/simd.h"

namespace phongref {

// log2 x for x >= FLT_MIN. Below (0, and denormals, which DAZ reads as 0 anyway) it gives
// -3e38, a finite stand-in for -inf: alpha log2 x then underflows fast_exp2 to 0 for every
// alpha > 4e-37 and is 0 for alpha = 0, so that 0^alpha = 0 and 0^0 = 1 as std::pow has them.
// (Flooring x at FLT_MIN instead would make 0^alpha = 2^(-126 alpha): 0.42 for alpha = 0.01.)
template <class F>
[[gnu::always_inline]] inline F fast_log2(F x) {
    using I = IntFor<F>;
    constexpr float kMinNormal = 1.17549435e-38f;
    const auto tiny = x < kMinNormal;  // the bit manipulation below is meaningless there
    // The sign bit cleared: x is never below zero here, but -0.0 (0x80000000) minus the constant
    // below would overflow int32 (undefined, and UBSan says so); its result is `tiny`'s anyway.
    const I bits = std::bit_cast<I>(x) & int32_t(0x7fffffff);
    // Split so the mantissa m lies in [sqrt(1/2), sqrt(2)): subtract the bit pattern of sqrt(1/2).
    const I shifted = bits - int32_t(0x3f3504f3);
    const I e = shifted >> 23;
    const F m = std::bit_cast<F>(I(bits - (e << 23)));
    const F t = (m - 1.0f) / (m + 1.0f);
    const F t2 = t * t;
    const F series = t * (1.0f + t2 * (1.0f / 3 + t2 * (1.0f / 5 + t2 * (1.0f / 7 + t2 * (1.0f / 9)))));
    return tiny ? splat<F>(-3e38f) : to_float<F>(e) + 2.8853900817779268f * series;  // 2 / ln 2
}

template <class F>
[[gnu::always_inline]] inline F fast_exp2(F y) {
    // Below 2^-126 the result would be denormal; the shading flushes those to zero anyway.
    const auto underflow = y < -126.0f;
    y = underflow ? splat<F>(-126.0f) : (y > 0.0f ? splat<F>(0.0f) : y);  // x <= 1, alpha >= 0: y <= 0
    // Round to nearest by adding and removing 1.5 * 2^23 (exact for |y| <= 2^22).
    const F k = (y + 12582912.0f) - 12582912.0f;
    const F f = y - k;
    constexpr float c1 = 0.69314718056f, c2 = 0.24022650695f, c3 = 0.05550410866f, c4 = 0.00961812911f,
                    c5 = 0.00133335581f, c6 = 0.00015403530f, c7 = 0.00001525273f;
    const F p = 1.0f + f * (c1 + f * (c2 + f * (c3 + f * (c4 + f * (c5 + f * (c6 + f * c7))))));
    const F scale = std::bit_cast<F>(IntFor<F>((to_int(k) + 127) << 23));
    return underflow ? splat<F>(0.0f) : p * scale;
}

template <class F>
[[gnu::always_inline]] inline F fast_pow01(F x, float alpha) {
    return fast_exp2(alpha * fast_log2(x));
}

// Exponents that are whole numbers up to 4096 (12 squarings) are raised by pow_int, any other by
// fast_pow01 (docs/shading.md, "Powers in the rasteriser"): the exponent pow_int takes, or -1.
inline int repeated_squaring_exponent(double e) { return e >= 0 && e <= 4096 && e == std::floor(e) ? int(e) : -1; }

// x^n by repeated squaring: about log2 n + popcount n multiplications, each rounded once, so
// the relative error stays near n ulp (the conditioning of x^n itself), with 0^0 = 1.
// The products are those of the textbook loop (result = 1; per bit from the lowest: result *= x
// where the bit is set, x *= x while bits are left), in its order, but the first is taken as
// x itself, 1 x being x exactly: one multiplication and the loop's control for the low zero bits
// fewer. That matters to the fragment loops, where the squarings are the longest chain of
// dependent operations (shininess 64: six squarings, a seventh multiplication before).
template <class F>
[[gnu::always_inline]] inline F pow_int(F x, uint32_t n) {
    if (n == 0) return splat<F>(1.0f);
    for (; (n & 1u) == 0; n >>= 1) x *= x;
    F result = x;
    while ((n >>= 1) != 0) {
        x *= x;
        if (n & 1u) result *= x;
    }
    return result;
}

}  // namespace phongref
