#include "raster/shade_kernels.h"

#include <algorithm>
#include <cmath>

#include "shading/phong.h"

namespace phongref {

// Everything constant per material and light is formed here once, in double, from phong.h,
// and rounded to float; the per-point formulas below are phong.h's, inlined into the loops.
KernelLight make_kernel_light(const Light& light, const Material& m) {
    KernelLight k;
    const Rgbd diffuse = kd_Ld(m, light), specular = ks_Ls(m, light);
    k.diffuse = !is_black(diffuse);
    if (!is_black(specular))
        k.specular = m.model == SpecularModel::phong ? KernelSpecular::phong : KernelSpecular::blinn_phong;
    for (int c = 0; c < 3; ++c) {
        k.kd_Ld[c] = float(diffuse[c]);
        k.ks_Ls[c] = float(specular[c]);
    }
    k.shininess = float(m.shininess);
    k.shininess_int = repeated_squaring_exponent(m.shininess);
    std::visit(
        [&](const auto& kind) {
            using K = std::decay_t<decltype(kind)>;
            if constexpr (std::is_same_v<K, DirectionalLight>) {
                k.kind = KernelLightKind::directional;
                for (int c = 0; c < 3; ++c) k.l[c] = float(-kind.direction[c]);
            } else {
                k.kind = std::is_same_v<K, SpotLight> ? KernelLightKind::spot : KernelLightKind::point;
                for (int c = 0; c < 3; ++c) k.position[c] = float(kind.position[c]);
                k.attenuated = !kind.attenuation.is_none();
                k.att_a = float(kind.attenuation.a);
                k.att_b = float(kind.attenuation.b);
                k.att_c = float(kind.attenuation.c);
                if constexpr (std::is_same_v<K, SpotLight>) {
                    for (int c = 0; c < 3; ++c) k.spot_axis[c] = float(kind.direction[c]);
                    k.cos_cutoff = float(cos_cutoff(kind));
                    k.spot_exponent = float(kind.exponent);
                    k.spot_power_int = repeated_squaring_exponent(kind.exponent);
                }
            }
        },
        light.kind);
    return k;
}

namespace {

// Sixteen points in vector registers, and their terms for one light.
struct Points16 {
    f32x16 px, py, pz, nx, ny, nz, vx, vy, vz;
};
struct Terms16 {
    f32x16 diffuse, specular, n_dot_l;  // att spot max(n.l, 0); att spot S; max(n.l, 0)
};

// Every `if constexpr` is decided at compile time for one instantiation, so a term the light
// and material do not have is not in the loop.
template <KernelLightKind Kind, KernelSpecular Spec, bool Attenuated>
[[gnu::always_inline]] inline Terms16 shade16(const KernelLight& L, const Points16& P) {
    const f32x16 zero = {}, one = zero + 1.0f;
    f32x16 lx, ly, lz, factor = one;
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
            factor = inside_spot_cone(cos_angle, L.cos_cutoff) ? factor * spot : zero;
        }
    }
    const f32x16 n_dot_l_raw = P.nx * lx + P.ny * ly + P.nz * lz;
    const auto lit = is_lit(n_dot_l_raw);
    Terms16 t;
    t.n_dot_l = lit ? n_dot_l_raw : zero;
    t.diffuse = factor * t.n_dot_l;
    if constexpr (Spec != KernelSpecular::none) {
        f32x16 c;
        if constexpr (Spec == KernelSpecular::phong) {
            const f32x16 n_dot_v = P.nx * P.vx + P.ny * P.vy + P.nz * P.vz;
            const f32x16 l_dot_v = lx * P.vx + ly * P.vy + lz * P.vz;
            c = phong_cosine(n_dot_l_raw, n_dot_v, l_dot_v);
        } else {
            // l + v = 0 gives 1/|l + v| = 0, so S = 0^alpha: phong.h's S = 0 but for alpha = 0, and
            // such a point is lit only where a one-sided normal faces away (n.v < 0).
            const f32x16 hx = lx + P.vx, hy = ly + P.vy, hz = lz + P.vz;
            const f32x16 h2 = hx * hx + hy * hy + hz * hz;
            const f32x16 inv_h = h2 > 0.0f ? one / sqrt(h2) : zero;
            c = blinn_phong_cosine(P.nx * hx + P.ny * hy + P.nz * hz, inv_h);
        }
        c = clamp_cosine(c);
        const f32x16 S = L.shininess_int >= 0 ? pow_int(c, uint32_t(L.shininess_int)) : fast_pow01(c, L.shininess);
        t.specular = lit ? factor * S : zero;
    } else {
        t.specular = zero;
    }
    return t;
}

template <KernelLightKind Kind, KernelSpecular Spec, bool Attenuated, bool Diffuse, bool Lambert>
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
        const Terms16 t = shade16<Kind, Spec, Attenuated>(L, p);
        if constexpr (Lambert) add(out.lambert, t.n_dot_l);
        if constexpr (Diffuse) {
            add(out.dr, L.kd_Ld[0] * t.diffuse);
            add(out.dg, L.kd_Ld[1] * t.diffuse);
            add(out.db, L.kd_Ld[2] * t.diffuse);
        }
        if constexpr (Spec != KernelSpecular::none) {
            add(out.sr, L.ks_Ls[0] * t.specular);
            add(out.sg, L.ks_Ls[1] * t.specular);
            add(out.sb, L.ks_Ls[2] * t.specular);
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

}  // namespace

void shade_batch(const KernelLight& L, const PointBatch& points, int n, const TermOutput& out) {
    LoopFn fn;
    switch (L.kind) {
        case KernelLightKind::directional: fn = pick_specular<KernelLightKind::directional>(L, out.lambert); break;
        case KernelLightKind::spot: fn = pick_specular<KernelLightKind::spot>(L, out.lambert); break;
        default: fn = pick_specular<KernelLightKind::point>(L, out.lambert); break;
    }
    fn(L, points, n, out);
}

}  // namespace phongref
