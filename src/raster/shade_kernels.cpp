#include "raster/shade_kernels.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "shading/phong.h"

namespace phongref {

// Everything constant per material and light is formed here once, in double, from phong.h,
// and rounded to float; the per-point formulas below are phong.h's, inlined into the loops.
KernelLight make_kernel_light(const Light& light, const Material& m, const Mistakes& mistakes) {
    KernelLight k;
    // ld_ls_swapped: the rows as the student paired them, kd Ls and ks Ld.
    const bool rows_swapped = mistakes.has(Mistake::ld_ls_swapped);
    const Rgbd diffuse = rows_swapped ? m.kd * light.colours.Ls : kd_Ld(m, light);
    Rgbd specular = rows_swapped ? m.ks * light.colours.Ld : ks_Ls(m, light);
    // ks_ignored: the light's colour of that row alone.
    if (mistakes.has(Mistake::ks_ignored)) specular = rows_swapped ? light.colours.Ld : light.colours.Ls;
    const bool model_swapped = mistakes.has(Mistake::swapped_model);
    const bool phong_model = (m.model == SpecularModel::phong) != model_swapped;
    k.diffuse = !is_black(diffuse);
    double shininess = m.shininess;
    if (mistakes.has(Mistake::shininess_scaled) && shininess_factor_applies(mistakes.shininess_factor)) {
        // An exponent past float's range would make inf * log2(1) = NaN in fast_pow01, so it
        // stops at FLT_MAX.
        shininess = std::min(shininess * mistakes.shininess_factor, double(std::numeric_limits<float>::max()));
    }
    // The student's pow runs for every light and material, also where ks Ls is 0, and there
    // 0 x NaN (specular_unclamped) and 0 x inf (the unnormalised half vector's power past float's
    // range) are NaN: the power is evaluated for a black row too.
    const bool overflows = mistakes.has(Mistake::unnormalised_half_vector) && !phong_model &&
                           unnormalised_half_power_can_overflow(shininess);
    if (!is_black(specular) || mistakes.has(Mistake::specular_unclamped) || overflows)
        k.specular = phong_model ? KernelSpecular::phong : KernelSpecular::blinn_phong;
    for (int c = 0; c < 3; ++c) {
        k.kd_Ld[c] = float(diffuse[c]);
        k.ks_Ls[c] = float(specular[c]);
    }
    k.shininess = float(shininess);
    k.shininess_int = repeated_squaring_exponent(shininess);
    std::visit(
        [&](const auto& kind) {
            using K = std::decay_t<decltype(kind)>;
            if constexpr (std::is_same_v<K, DirectionalLight>) {
                k.kind = KernelLightKind::directional;
                for (int c = 0; c < 3; ++c) k.l[c] = float(-kind.direction[c]);
            } else {
                k.kind = std::is_same_v<K, SpotLight> ? KernelLightKind::spot : KernelLightKind::point;
                for (int c = 0; c < 3; ++c) k.position[c] = float(kind.position[c]);
                if (!mistakes.has(Mistake::no_attenuation)) {
                    k.attenuated = is_attenuated(light);
                    k.att_a = float(kind.attenuation.a);
                    k.att_b = float(kind.attenuation.b);
                    k.att_c = float(kind.attenuation.c);
                }
                if constexpr (std::is_same_v<K, SpotLight>) {
                    for (int c = 0; c < 3; ++c) k.spot_axis[c] = float(kind.direction[c]);
                    // cutoff_as_angle: -l.s >= radians(cutoff), i.e. |l + s|^2 = 2 - 2 (-l.s) <=
                    // 2 - 2 radians(cutoff); negative (nothing lit) past 1 radian (57.3 degrees).
                    k.spot_chord2_max = mistakes.has(Mistake::cutoff_as_angle) ? float(2 - 2 * radians(kind.cutoff))
                                                                               : float(spot_chord2_max(kind));
                    const double exponent = mistakes.has(Mistake::spot_exponent_ignored) ? 0.0 : kind.exponent;
                    k.spot_exponent = float(exponent);
                    k.spot_power_int = repeated_squaring_exponent(exponent);
                }
            }
        },
        light.kind);
    // The per-point mistakes, each only where its term exists, so that a light and material
    // that cannot show a mistake keep the loops of the correct model (and its exact result).
    const bool lit_terms = k.contributes();
    k.unclamped_n_dot_l = mistakes.has(Mistake::unclamped_n_dot_l) && k.diffuse;
    k.highlight_behind = mistakes.has(Mistake::highlight_behind) && k.specular != KernelSpecular::none;
    k.reversed_light = mistakes.has(Mistake::reversed_light) && lit_terms;
    k.unnormalised_half_vector =
        mistakes.has(Mistake::unnormalised_half_vector) && k.specular == KernelSpecular::blinn_phong;
    k.reflect_wrong_sign = mistakes.has(Mistake::reflect_wrong_sign) && k.specular == KernelSpecular::phong;
    k.half_vector_minus_view =
        mistakes.has(Mistake::half_vector_minus_view) && k.specular == KernelSpecular::blinn_phong;
    k.specular_unclamped = mistakes.has(Mistake::specular_unclamped) && k.specular != KernelSpecular::none;
    k.overflow_nan = k.unnormalised_half_vector && overflows &&
                     (specular[0] == 0 || specular[1] == 0 || specular[2] == 0);
    k.skip_outside_cone = mistakes.skip_outside_cone && k.kind == KernelLightKind::spot && k.may_be_undefined();
    const Rgbd ka_La = m.ka * light.colours.La;
    for (int c = 0; c < 3; ++c) k.ka_La[c] = float(ka_La[c]);
    // att_i spot_i is 1 everywhere for directional and unattenuated point lights.
    k.attenuated_ambient = mistakes.has(Mistake::attenuated_ambient) && !is_black(ka_La) &&
                           (k.attenuated || k.kind == KernelLightKind::spot);
    return k;
}

namespace {

// Sixteen points in vector registers, and their terms for one light.
struct Points16 {
    f32x16 px, py, pz, nx, ny, nz, vx, vy, vz;
};
struct Terms16 {
    f32x16 diffuse, specular, n_dot_l;  // att spot max(n.l, 0); att spot S; max(n.l, 0)
    f32x16 ambient;                     // att spot, for attenuated_ambient (Mistaken loops only)
    f32x16 overflow_nan;                // NaN where the power is inf (KernelLight::overflow_nan only)
};

// The unnormalised half vector's power: n.(l + v) reaches 2, where fast_pow01 (x <= 1) does not
// go. 2^y for y > 0 as 1 / 2^-y keeps fast_exp2's range, and from y = 126 (where 2^-y would be
// denormal, which fast_exp2 flushes) as 4 / 2^(2 - y). overflow: the lanes where GLSL's float
// pow, exp2(y log2(x)), passes FLT_MAX (y >= 128); there S is +inf, as GLSL has it, and times a
// black channel of ks Ls that is NaN (docs/mistakes.md). Lit per vertex (L.cap_overflow) S stops
// at 2^64 instead, so that the image stays finite: an infinite vertex value interpolates to NaN.
[[gnu::always_inline]] inline f32x16 unnormalised_half_power(const KernelLight& L, f32x16 x, i32x16& overflow) {
    constexpr float kCap = 18446744073709551616.0f;  // 2^64, docs/mistakes.md
    constexpr float kInf = std::numeric_limits<float>::infinity();
    f32x16 S;
    if (L.shininess_int >= 0) {
        S = pow_int(x, uint32_t(L.shininess_int));
        overflow = S > std::numeric_limits<float>::max();
    } else {
        const f32x16 y = L.shininess * fast_log2(x);
        S = y >= 126.0f ? 4.0f / fast_exp2(2.0f - y) : (y > 0.0f ? 1.0f / fast_exp2(-y) : fast_exp2(y));
        overflow = y >= kFloatPowerOverflowLog2;
        S = overflow ? f32x16{} + kInf : S;
    }
    if (L.cap_overflow) return S > kCap ? f32x16{} + kCap : S;
    return S;
}

// specular_unclamped: GLSL's pow(x, y) is exp2(y log2(x)), undefined for x < 0 and NaN on Mesa;
// the NaN goes through every product and sum of the pixel (docs/mistakes.md).
// reached: the lanes the student's loop gets to (skip_outside_cone: inside the cone; outside it
// the power stays finite and the spot factor 0 makes the terms 0).
[[gnu::always_inline]] inline f32x16 undefined_below_zero(f32x16 base, f32x16 S, i32x16 reached) {
    return (base < 0.0f) & reached ? f32x16{} + std::numeric_limits<float>::quiet_NaN() : S;
}

// Every `if constexpr` is decided at compile time for one instantiation, so a term the light
// and material do not have is not in the loop. Mistaken: the per-point mistakes of KernelLight
// are tested (at run time, once per 16 points); the correct model's loops are the instances
// with Mistaken = false, which contain none of it.
template <KernelLightKind Kind, KernelSpecular Spec, bool Attenuated, bool Mistaken>
[[gnu::always_inline]] inline Terms16 shade16(const KernelLight& L, const Points16& P) {
    const f32x16 zero = {}, one = zero + 1.0f;
    f32x16 lx, ly, lz, factor = one;
    [[maybe_unused]] i32x16 reached = i32x16{} - 1;  // Mistaken only: where a NaN may reach (skip_outside_cone)
    if constexpr (Kind == KernelLightKind::directional) {
        lx = zero + L.l[0];
        ly = zero + L.l[1];
        lz = zero + L.l[2];
    } else {
        const f32x16 tx = L.position[0] - P.px, ty = L.position[1] - P.py, tz = L.position[2] - P.pz;
        const f32x16 d2 = tx * tx + ty * ty + tz * tz;
        const f32x16 d = sqrt(d2);
        // A light exactly at the point has no direction: l = 0 makes n.l = 0, so it adds nothing.
        const f32x16 inv_d = d > 0.0f ? one / d : zero;
        lx = tx * inv_d;
        ly = ty * inv_d;
        lz = tz * inv_d;
        if constexpr (Attenuated) factor = light_attenuation(L.att_a, L.att_b, L.att_c, d, d2);
        if constexpr (Kind == KernelLightKind::spot) {
            const f32x16 cos_angle = -(lx * L.spot_axis[0] + ly * L.spot_axis[1] + lz * L.spot_axis[2]);  // -l.s
            const f32x16 c = clamp_cosine(cos_angle);
            const f32x16 spot = L.spot_power_int >= 0 ? pow_int(c, uint32_t(L.spot_power_int)) : fast_pow01(c, L.spot_exponent);
            // The cone on the chord |l + s|^2, not on -l.s (phong.h spot_chord2_max: float has no
            // resolution left in -l.s near the axis).
            const f32x16 cx = lx + L.spot_axis[0], cy = ly + L.spot_axis[1], cz = lz + L.spot_axis[2];
            const auto inside = inside_spot_chord(cx * cx + cy * cy + cz * cz, L.spot_chord2_max);
            factor = inside ? factor * spot : zero;
            if constexpr (Mistaken)
                if (L.skip_outside_cone) reached = inside;
        }
    }
    Terms16 t;
    if constexpr (Mistaken) {
        t.ambient = factor;
        t.overflow_nan = zero;
        // The student's l points from the light; the cone above was tested with the right one.
        if (L.reversed_light) lx = -lx, ly = -ly, lz = -lz;
    }
    const f32x16 n_dot_l_raw = P.nx * lx + P.ny * ly + P.nz * lz;
    const auto lit = is_lit(n_dot_l_raw);
    t.n_dot_l = lit ? n_dot_l_raw : zero;
    if constexpr (Mistaken)
        if (L.unclamped_n_dot_l) t.n_dot_l = n_dot_l_raw;
    t.diffuse = factor * t.n_dot_l;
    if constexpr (Spec != KernelSpecular::none) {
        f32x16 c;
        if constexpr (Spec == KernelSpecular::phong) {
            const f32x16 n_dot_v = P.nx * P.vx + P.ny * P.vy + P.nz * P.vz;
            const f32x16 l_dot_v = lx * P.vx + ly * P.vy + lz * P.vz;
            c = phong_cosine(n_dot_l_raw, n_dot_v, l_dot_v);
            if constexpr (Mistaken)
                if (L.reflect_wrong_sign) c = -c;  // reflect(l, n) = -reflect(-l, n)
        } else {
            // l + v = 0 gives 1/|l + v| = 0, so S = 0^alpha: phong.h's S = 0 but for alpha = 0, and
            // such a point is lit only where a one-sided normal faces away (n.v < 0).
            f32x16 hx = lx + P.vx, hy = ly + P.vy, hz = lz + P.vz;
            if constexpr (Mistaken) {
                if (L.half_vector_minus_view) hx = lx - P.vx, hy = ly - P.vy, hz = lz - P.vz;
                if (L.unnormalised_half_vector) {
                    // S = max(n.(l + v), 0)^alpha: no 1/|l + v| and no clamp at 1.
                    const f32x16 n_dot_sum = P.nx * hx + P.ny * hy + P.nz * hz;
                    i32x16 overflow;
                    f32x16 S = unnormalised_half_power(L, n_dot_sum > 0.0f ? n_dot_sum : zero, overflow);
                    if (L.specular_unclamped) S = undefined_below_zero(n_dot_sum, S, reached);
                    // Outside a spot's cone the factor is 0, and so is the term (0 x inf would be NaN).
                    const f32x16 specular = factor > 0.0f ? factor * S : zero;
                    t.specular = L.highlight_behind ? specular : (lit ? specular : zero);
                    if (L.overflow_nan) {
                        const f32x16 nan = zero + std::numeric_limits<float>::quiet_NaN();
                        const i32x16 where = (L.highlight_behind ? overflow : (lit & overflow)) & reached;
                        t.overflow_nan = where ? nan : zero;
                    }
                    return t;
                }
            }
            const f32x16 h2 = hx * hx + hy * hy + hz * hz;
            const f32x16 inv_h = h2 > 0.0f ? one / sqrt(h2) : zero;
            c = blinn_phong_cosine(P.nx * hx + P.ny * hy + P.nz * hz, inv_h);
        }
        [[maybe_unused]] const f32x16 base = c;  // before the clamp, for specular_unclamped
        c = clamp_cosine(c);
        f32x16 S = L.shininess_int >= 0 ? pow_int(c, uint32_t(L.shininess_int)) : fast_pow01(c, L.shininess);
        if constexpr (Mistaken) {
            if (L.specular_unclamped) S = undefined_below_zero(base, S, reached);
            const f32x16 specular = factor * S;
            t.specular = L.highlight_behind ? specular : (lit ? specular : zero);
        } else {
            t.specular = lit ? factor * S : zero;
        }
    } else {
        t.specular = zero;
    }
    return t;
}

// Mistaken: one loop per (kind, specular, attenuation) for every mistaken light, Diffuse and
// Lambert then meaning "decided at run time" (L.diffuse, out.lambert), so the mistakes add
// 15 loops rather than doubling the correct model's.
template <KernelLightKind Kind, KernelSpecular Spec, bool Attenuated, bool Diffuse, bool Lambert, bool Mistaken = false>
void shade_loop(const KernelLight& L, const PointBatch& P, int n, const TermOutput& out) {
    // Whole vectors, then the last n % 16 points through zero-padded copies.
    auto run = [&](int i, int lanes) __attribute__((always_inline)) {
        auto in = [&](const float* a) __attribute__((always_inline)) {
            return lanes == kVectorLanes ? load<f32x16>(a + i) : load_first(a + i, lanes);
        };
        auto add = [&](float* a, f32x16 v) __attribute__((always_inline)) {
            if (lanes == kVectorLanes) store(a + i, load<f32x16>(a + i) + v);
            else store_first(a + i, lanes, load_first(a + i, lanes) + v);
        };
        Points16 p{in(P.px), in(P.py), in(P.pz), in(P.nx), in(P.ny), in(P.nz), {}, {}, {}};
        if constexpr (Spec != KernelSpecular::none) {
            p.vx = in(P.vx);
            p.vy = in(P.vy);
            p.vz = in(P.vz);
        }
        const Terms16 t = shade16<Kind, Spec, Attenuated, Mistaken>(L, p);
        if constexpr (Lambert)
            if (!Mistaken || out.lambert) add(out.lambert, t.n_dot_l);
        if constexpr (Diffuse) {
            if (!Mistaken || L.diffuse) {
                add(out.dr, L.kd_Ld[0] * t.diffuse);
                add(out.dg, L.kd_Ld[1] * t.diffuse);
                add(out.db, L.kd_Ld[2] * t.diffuse);
            }
        }
        if constexpr (Spec != KernelSpecular::none) {
            add(out.sr, L.ks_Ls[0] * t.specular);
            add(out.sg, L.ks_Ls[1] * t.specular);
            add(out.sb, L.ks_Ls[2] * t.specular);
            if constexpr (Mistaken) {
                // ks Ls * inf: NaN in a black channel (the others are +inf, or the capped power per vertex).
                if (L.overflow_nan) {
                    float* s[3] = {out.sr, out.sg, out.sb};
                    for (int c = 0; c < 3; ++c)
                        if (L.ks_Ls[c] == 0) add(s[c], t.overflow_nan);
                }
            }
        }
        if constexpr (Mistaken) {
            if (L.attenuated_ambient) {
                add(out.ar, L.ka_La[0] * t.ambient);
                add(out.ag, L.ka_La[1] * t.ambient);
                add(out.ab, L.ka_La[2] * t.ambient);
            }
        }
    };
    int i = 0;
    for (; i + kVectorLanes <= n; i += kVectorLanes) run(i, kVectorLanes);
    if (i < n) run(i, n - i);
}

using LoopFn = void (*)(const KernelLight&, const PointBatch&, int, const TermOutput&);

template <KernelLightKind K, KernelSpecular S, bool A, bool D>
LoopFn pick_lambert(bool lambert) {
    return lambert ? shade_loop<K, S, A, D, true> : shade_loop<K, S, A, D, false>;
}
template <KernelLightKind K, KernelSpecular S, bool A>
LoopFn pick_diffuse(bool diffuse, bool lambert) {
    return diffuse ? pick_lambert<K, S, A, true>(lambert) : pick_lambert<K, S, A, false>(lambert);
}
template <KernelLightKind K, KernelSpecular S>
LoopFn pick_attenuation(bool attenuated, bool diffuse, bool lambert) {
    if constexpr (K == KernelLightKind::directional) return pick_diffuse<K, S, false>(diffuse, lambert);
    else return attenuated ? pick_diffuse<K, S, true>(diffuse, lambert) : pick_diffuse<K, S, false>(diffuse, lambert);
}
template <KernelLightKind K>
LoopFn pick_specular(const KernelLight& L, bool lambert) {
    switch (L.specular) {
        case KernelSpecular::phong: return pick_attenuation<K, KernelSpecular::phong>(L.attenuated, L.diffuse, lambert);
        case KernelSpecular::blinn_phong:
            return pick_attenuation<K, KernelSpecular::blinn_phong>(L.attenuated, L.diffuse, lambert);
        default: return pick_attenuation<K, KernelSpecular::none>(L.attenuated, L.diffuse, lambert);
    }
}

template <KernelLightKind K, KernelSpecular S>
LoopFn pick_mistaken_attenuation(bool attenuated) {
    if constexpr (K == KernelLightKind::directional) return shade_loop<K, S, false, true, true, true>;
    else return attenuated ? shade_loop<K, S, true, true, true, true> : shade_loop<K, S, false, true, true, true>;
}
template <KernelLightKind K>
LoopFn pick_mistaken(const KernelLight& L) {
    switch (L.specular) {
        case KernelSpecular::phong: return pick_mistaken_attenuation<K, KernelSpecular::phong>(L.attenuated);
        case KernelSpecular::blinn_phong: return pick_mistaken_attenuation<K, KernelSpecular::blinn_phong>(L.attenuated);
        default: return pick_mistaken_attenuation<K, KernelSpecular::none>(L.attenuated);
    }
}

}  // namespace

void shade_batch(const KernelLight& L, const PointBatch& points, int n, const TermOutput& out) {
    LoopFn fn;
    if (L.mistaken()) {
        switch (L.kind) {
            case KernelLightKind::directional: fn = pick_mistaken<KernelLightKind::directional>(L); break;
            case KernelLightKind::spot: fn = pick_mistaken<KernelLightKind::spot>(L); break;
            default: fn = pick_mistaken<KernelLightKind::point>(L); break;
        }
        fn(L, points, n, out);
        return;
    }
    switch (L.kind) {
        case KernelLightKind::directional: fn = pick_specular<KernelLightKind::directional>(L, out.lambert); break;
        case KernelLightKind::spot: fn = pick_specular<KernelLightKind::spot>(L, out.lambert); break;
        default: fn = pick_specular<KernelLightKind::point>(L, out.lambert); break;
    }
    fn(L, points, n, out);
}

}  // namespace phongref
