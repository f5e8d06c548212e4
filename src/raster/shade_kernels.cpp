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
template <KernelLightKind Kind, KernelSpecular Spec, bool Attenuated, bool Diffuse>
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
    const float alpha = L.shininess;
    for (int i = 0; i < n; ++i) {
        float lx, ly, lz, factor = 1.0f;
        if constexpr (Kind == KernelLightKind::directional) {
            lx = L.l[0];
            ly = L.l[1];
            lz = L.l[2];
        } else {
            const float tx = L.position[0] - px[i], ty = L.position[1] - py[i], tz = L.position[2] - pz[i];
            const float d2 = tx * tx + ty * ty + tz * tz;
            const float d = std::sqrt(d2);
            // A light exactly at the point has no direction: l = 0 makes n.l = 0, so it adds nothing.
            const float inv_d = d > 0.0f ? 1.0f / d : 0.0f;
            lx = tx * inv_d;
            ly = ty * inv_d;
            lz = tz * inv_d;
            if constexpr (Attenuated) factor = 1.0f / (L.att_a + L.att_b * d + L.att_c * d2);
            if constexpr (Kind == KernelLightKind::spot) {
                const float cos_angle = -(lx * L.spot_axis[0] + ly * L.spot_axis[1] + lz * L.spot_axis[2]);
                const float spot = fast_pow01(std::min(std::max(cos_angle, 0.0f), 1.0f), L.spot_exponent);
                factor *= cos_angle >= L.cos_cutoff ? spot : 0.0f;
            }
        }
        const float n_dot_l_raw = nx[i] * lx + ny[i] * ly + nz[i] * lz;
        const bool lit = n_dot_l_raw > 0.0f;
        const float n_dot_l = lit ? n_dot_l_raw : 0.0f;
        if (lambert) lambert[i] += n_dot_l;
        if constexpr (Diffuse) {
            const float f = factor * n_dot_l;
            dr[i] += L.kd_Ld[0] * f;
            dg[i] += L.kd_Ld[1] * f;
            db[i] += L.kd_Ld[2] * f;
        }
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
            const float f = factor * S;
            sr[i] += L.ks_Ls[0] * f;
            sg[i] += L.ks_Ls[1] * f;
            sb[i] += L.ks_Ls[2] * f;
        }
    }
}

using LoopFn = void (*)(const KernelLight&, const PointBatch&, int, const TermOutput&);

template <KernelLightKind K, KernelSpecular S, bool A>
LoopFn pick_diffuse(bool diffuse) {
    return diffuse ? shade_loop<K, S, A, true> : shade_loop<K, S, A, false>;
}
template <KernelLightKind K, KernelSpecular S>
LoopFn pick_attenuation(bool attenuated, bool diffuse) {
    if constexpr (K == KernelLightKind::directional) return pick_diffuse<K, S, false>(diffuse);
    else return attenuated ? pick_diffuse<K, S, true>(diffuse) : pick_diffuse<K, S, false>(diffuse);
}
template <KernelLightKind K>
LoopFn pick_specular(const KernelLight& L) {
    switch (L.specular) {
        case KernelSpecular::phong: return pick_attenuation<K, KernelSpecular::phong>(L.attenuated, L.diffuse);
        case KernelSpecular::blinn_phong:
            return pick_attenuation<K, KernelSpecular::blinn_phong>(L.attenuated, L.diffuse);
        default: return pick_attenuation<K, KernelSpecular::none>(L.attenuated, L.diffuse);
    }
}

}  // namespace

void shade_batch(const KernelLight& L, const PointBatch& points, int n, const TermOutput& out) {
    LoopFn fn;
    switch (L.kind) {
        case KernelLightKind::directional: fn = pick_specular<KernelLightKind::directional>(L); break;
        case KernelLightKind::spot: fn = pick_specular<KernelLightKind::spot>(L); break;
        default: fn = pick_specular<KernelLightKind::point>(L); break;
    }
    fn(L, points, n, out);
}

}  // namespace phongref
