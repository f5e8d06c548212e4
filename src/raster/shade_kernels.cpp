#include "raster/shade_kernels.h"

#include <algorithm>

namespace phongref {

KernelLight make_kernel_light(const Light& light, const Material& m) {
    KernelLight k;
    const Rgbd kd_Ld = m.kd * light.colours.Ld, ks_Ls = m.ks * light.colours.Ls;
    k.diffuse = !is_black(kd_Ld);
    if (!is_black(ks_Ls))
        k.specular = m.model == SpecularModel::phong ? KernelSpecular::phong : KernelSpecular::blinn_phong;
    for (int c = 0; c < 3; ++c) {
        k.kd_Ld[c] = float(kd_Ld[c]);
        k.ks_Ls[c] = float(ks_Ls[c]);
    }
    k.shininess = float(m.shininess);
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
                    k.cos_cutoff = float(std::cos(kind.cutoff * 3.14159265358979323846 / 180.0));
                    k.spot_exponent = float(kind.exponent);
                }
            }
        },
        light.kind);
    return k;
}

namespace {

// The loop body is branch-free (selects, not jumps) so GCC vectorises it; every `if constexpr`
// is decided at compile time for one instantiation.
template <KernelLightKind Kind, KernelSpecular Spec, bool Attenuated, bool Diffuse, bool Lambert>
void shade_loop(const KernelLight& L, const PointBatch& P, int n, const TermOutput& out) {
    const float* __restrict px = P.px;
    const float* __restrict py = P.py;
    const float* __restrict pz = P.pz;
    const float* __restrict nx = P.nx;
    const float* __restrict ny = P.ny;
    const float* __restrict nz = P.nz;
    const float* __restrict vx = P.vx;
    const float* __restrict vy = P.vy;
    const float* __restrict vz = P.vz;
    float* __restrict dr = out.dr;
    float* __restrict dg = out.dg;
    float* __restrict db = out.db;
    float* __restrict sr = out.sr;
    float* __restrict sg = out.sg;
    float* __restrict sb = out.sb;
    float* __restrict lambert = out.lambert;
    float* __restrict diffuse_factor = out.diffuse_factor;    // att spot max(n.l, 0)
    float* __restrict specular_factor = out.specular_factor;  // att spot S
    // Loop invariants in locals: GCC does not vectorise loads through L inside the loop.
    const float alpha = L.shininess;
    const float Lp0 = L.position[0], Lp1 = L.position[1], Lp2 = L.position[2];
    const float Ll0 = L.l[0], Ll1 = L.l[1], Ll2 = L.l[2];
    const float s0 = L.spot_axis[0], s1 = L.spot_axis[1], s2 = L.spot_axis[2];
    const float cos_cutoff = L.cos_cutoff, spot_exponent = L.spot_exponent;
    const float att_a = L.att_a, att_b = L.att_b, att_c = L.att_c;
    const float kdLd0 = L.kd_Ld[0], kdLd1 = L.kd_Ld[1], kdLd2 = L.kd_Ld[2];
    const float ksLs0 = L.ks_Ls[0], ksLs1 = L.ks_Ls[1], ksLs2 = L.ks_Ls[2];
#pragma omp simd
    for (int i = 0; i < n; ++i) {
        float lx, ly, lz, factor = 1.0f;
        if constexpr (Kind == KernelLightKind::directional) {
            lx = Ll0;
            ly = Ll1;
            lz = Ll2;
        } else {
            const float tx = Lp0 - px[i], ty = Lp1 - py[i], tz = Lp2 - pz[i];
            const float d2 = tx * tx + ty * ty + tz * tz;
            const float d = std::sqrt(d2);
            // A light exactly at the point has no direction: l = 0 makes n.l = 0, so it adds nothing.
            const float inv_d = d > 0.0f ? 1.0f / d : 0.0f;
            lx = tx * inv_d;
            ly = ty * inv_d;
            lz = tz * inv_d;
            // A light at the point with a = 0 would give 1/0 times n.l = 0: NaN. It adds nothing.
            if constexpr (Attenuated) factor = d > 0.0f ? 1.0f / (att_a + att_b * d + att_c * d2) : 0.0f;
            if constexpr (Kind == KernelLightKind::spot) {
                const float cos_angle = -(lx * s0 + ly * s1 + lz * s2);
                const float spot = fast_pow01(std::min(std::max(cos_angle, 0.0f), 1.0f), spot_exponent);
                factor *= cos_angle >= cos_cutoff ? spot : 0.0f;
            }
        }
        const float n_dot_l_raw = nx[i] * lx + ny[i] * ly + nz[i] * lz;
        const bool lit = n_dot_l_raw > 0.0f;
        const float n_dot_l = lit ? n_dot_l_raw : 0.0f;
        if constexpr (Lambert) lambert[i] += n_dot_l;
        if constexpr (Diffuse) diffuse_factor[i] = factor * n_dot_l;
        if constexpr (Spec != KernelSpecular::none) {
            float c;
            if constexpr (Spec == KernelSpecular::phong) {
                // r.v with r = 2(n.l)n - l, expanded: 2 (n.l)(n.v) - l.v
                const float n_dot_v = nx[i] * vx[i] + ny[i] * vy[i] + nz[i] * vz[i];
                const float l_dot_v = lx * vx[i] + ly * vy[i] + lz * vz[i];
                c = 2.0f * n_dot_l_raw * n_dot_v - l_dot_v;
            } else {
                // n.h with h = (l + v) / |l + v|
                const float hx = lx + vx[i], hy = ly + vy[i], hz = lz + vz[i];
                const float h2 = hx * hx + hy * hy + hz * hz;
                const float inv_h = h2 > 0.0f ? 1.0f / std::sqrt(h2) : 0.0f;
                c = (nx[i] * hx + ny[i] * hy + nz[i] * hz) * inv_h;
            }
            c = std::min(std::max(c, 0.0f), 1.0f);
            const float S = lit ? fast_pow01(c, alpha) : 0.0f;
            specular_factor[i] = factor * S;
        }
    }
    // The colours last, in loops of their own: with all six colour streams in the loop above,
    // GCC 12 gives up vectorising it.
    if constexpr (Diffuse)
        for (int i = 0; i < n; ++i) {
            dr[i] += kdLd0 * diffuse_factor[i];
            dg[i] += kdLd1 * diffuse_factor[i];
            db[i] += kdLd2 * diffuse_factor[i];
        }
    if constexpr (Spec != KernelSpecular::none)
        for (int i = 0; i < n; ++i) {
            sr[i] += ksLs0 * specular_factor[i];
            sg[i] += ksLs1 * specular_factor[i];
            sb[i] += ksLs2 * specular_factor[i];
        }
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
