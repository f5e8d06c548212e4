// x^alpha for x in [0, 1] and alpha >= 0, written as straight-line float code so the shading
// loops vectorise (libm's powf is a call, which stops GCC from vectorising a loop).
// x^alpha = 2^(alpha log2 x), with
//   log2 x = e + log2 m, m in [sqrt(1/2), sqrt(2)), log2 m = (2 / ln 2) atanh(t), t = (m - 1) / (m + 1),
//            atanh t = t + t^3/3 + t^5/5 + t^7/7 + t^9/9   (|t| <= 0.1716: next term < 4e-10)
//   2^y    = 2^k 2^f, k = round(y), f in [-1/2, 1/2], 2^f by its Taylor series to f^7
//            (remainder (ln2 / 2)^8 / 8! < 3e-9).
// Relative error about 1e-6 at alpha |log2 x| <= 20 (tests/fast_pow_test.cpp measures it).
// x = 0 is raised to FLT_MIN, so 0^0 = 1 as std::pow has it, and 0^alpha ~ 2^(-126 alpha) ~ 0.
#pragma once
#include <bit>
#include <cstdint>

namespace phongref {

inline float fast_log2(float x) {
    constexpr float kMinNormal = 1.17549435e-38f;
    x = x < kMinNormal ? kMinNormal : x;
    const uint32_t bits = std::bit_cast<uint32_t>(x);
    // Split so the mantissa m lies in [sqrt(1/2), sqrt(2)): subtract the bit pattern of sqrt(1/2).
    const int32_t shifted = int32_t(bits) - int32_t(0x3f3504f3);
    const int32_t e = shifted >> 23;
    const float m = std::bit_cast<float>(uint32_t(int32_t(bits) - (e << 23)));
    const float t = (m - 1.0f) / (m + 1.0f);
    const float t2 = t * t;
    const float series = t * (1.0f + t2 * (1.0f / 3 + t2 * (1.0f / 5 + t2 * (1.0f / 7 + t2 * (1.0f / 9)))));
    return float(e) + 2.8853900817779268f * series;  // 2 / ln 2
}

inline float fast_exp2(float y) {
    // Below 2^-126 the result would be denormal; the shading flushes those to zero anyway.
    const bool underflow = y < -126.0f;
    y = underflow ? -126.0f : (y > 0.0f ? 0.0f : y);  // x <= 1 and alpha >= 0 keep y <= 0
    const float k = __builtin_roundf(y);
    const float f = y - k;
    constexpr float c1 = 0.69314718056f, c2 = 0.24022650695f, c3 = 0.05550410866f, c4 = 0.00961812911f,
                    c5 = 0.00133335581f, c6 = 0.00015403530f, c7 = 0.00001525273f;
    const float p = 1.0f + f * (c1 + f * (c2 + f * (c3 + f * (c4 + f * (c5 + f * (c6 + f * c7))))));
    const float scale = std::bit_cast<float>(uint32_t(int32_t(k) + 127) << 23);
    return underflow ? 0.0f : p * scale;
}

inline float fast_pow01(float x, float alpha) { return fast_exp2(alpha * fast_log2(x)); }

}  // namespace phongref
