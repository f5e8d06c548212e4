// What the rasteriser's stages share about one frame: the per-vertex attribute layout, the
// frame's camera, lights and mistakes, and the structure-of-arrays batches lighting runs on.
// Not for: code outside src/raster (the public interface is raster/render.h).
#pragma once
#include <algorithm>
#include <cmath>
#include <vector>

#include "raster/shade_kernels.h"
#include "scene/camera.h"
#include "scene/scene.h"
#include "shading/simd.h"

namespace phongref {

// What the fragment stage interpolates per vertex. Phong shading: the normal, lit per fragment.
// Gouraud and flat: the lit terms themselves (flat: constant over the face).
struct AttributeLayout {
    bool lit_per_fragment = true;
    int stride = 3;
    int per_light = 0;  // lights with per-light terms in the attributes (Gouraud/flat, per_light passes)
    int ambient = -1;   // Gouraud/flat with the attenuated_ambient mistake: offset of its 3 floats
};
// Gouraud/flat attribute offsets.
constexpr int kAttrDiffuse = 0, kAttrSpecular = 3, kAttrNormal = 6, kAttrPerLight = 9, kPerLightFloats = 7;
// Phong attribute offset: the normal is all it interpolates (positions come from the view ray).
constexpr int kAttrPhongNormal = 0;

// The view ray through the centre of sample (X, Y) is affine in X and Y. Perspective: from
// `origin` (the eye) along base + X dx + Y dy, scaled so its forward component is 1; then the
// point at clip w is origin + w (base + X dx + Y dy). Orthographic: from base + X dx + Y dy
// along `origin` (forward).
struct RayPlane {
    float origin[3], base[3], dx[3], dy[3];
};

struct FrameContext {
    const Scene* scene;
    ShadingMode mode;
    bool perspective;
    CameraFrame frame;
    Vec3 eye, view_dir;  // view_dir: -forward, the constant v of an orthographic camera
    RayPlane rays;       // in sample space (aa x aa samples per pixel)
    bool two_sided;
    int aa;
    bool want_passes, want_per_light;
    std::vector<Rgb> ambient;  // per material: ke + ka (La_global + sum La_i)
    std::vector<std::vector<KernelLight>> kernels;  // per material, per light
    double near, far;
    // Mistakes (docs/mistakes.md) outside the kernels, each set only where it changes something;
    // mistaken_fragment_inputs runs when `mistaken_inputs`.
    bool unnormalised_normal = false;  // Phong shading
    bool fixed_view = false;           // perspective cameras (orthographic ones have v fixed anyway)
    bool flat_normals = false;
    bool ambient_per_point = false;    // some kernel light has attenuated_ambient
    bool view_from_origin = false;     // v = normalize(-p)
    bool normals_model_matrix = false;
    bool undefined_terms = false;      // some kernel light may_be_undefined: blacken_undefined
    bool mistaken_inputs = false;
    bool gamma_missing = false, gamma_twice = false;
};

// Structure-of-arrays scratch for one batch of points.
struct Batch {
    LineVector<float> px, py, pz, nx, ny, nz, vx, vy, vz;
    LineVector<float> dr, dg, db, sr, sg, sb;
    LineVector<float> depth;  // eye-space distance along the view axis (fragments only)
    LineVector<float> light_terms;  // per light: lambert, diffuse rgb, specular rgb (7 arrays of capacity)
    LineVector<float> ar, ag, ab;   // ambient that varies per point (attenuated_ambient only, else empty)
    int capacity = 0;
    void resize(int n, int lights, bool ambient_per_point = false) {
        capacity = n;
        for (auto* a : {&px, &py, &pz, &nx, &ny, &nz, &vx, &vy, &vz, &dr, &dg, &db, &sr, &sg, &sb, &depth})
            a->assign(n, 0.0f);
        light_terms.assign(size_t(n) * kPerLightFloats * lights, 0.0f);
        for (auto* a : {&ar, &ag, &ab}) a->assign(ambient_per_point ? n : 0, 0.0f);
    }
    PointBatch points(int offset) const {
        return {px.data() + offset, py.data() + offset, pz.data() + offset, nx.data() + offset, ny.data() + offset,
                nz.data() + offset, vx.data() + offset, vy.data() + offset, vz.data() + offset};
    }
    TermOutput totals(int offset) {
        TermOutput t{dr.data() + offset, dg.data() + offset, db.data() + offset, sr.data() + offset, sg.data() + offset,
                     sb.data() + offset, nullptr};
        add_ambient(t, offset);
        return t;
    }
    void add_ambient(TermOutput& t, int offset) {
        if (ar.empty()) return;
        t.ar = ar.data() + offset;
        t.ag = ag.data() + offset;
        t.ab = ab.data() + offset;
    }
    float* light_array(int light, int k) { return light_terms.data() + (size_t(light) * kPerLightFloats + k) * capacity; }
    const float* light_array(int light, int k) const {
        return light_terms.data() + (size_t(light) * kPerLightFloats + k) * capacity;
    }
};

// Points [begin, end) of the batch share `material`: add every light's terms. With per-light
// output each light's terms land in their own arrays first and are then summed, so the totals
// are the same sums either way.
inline void light_points(const FrameContext& fc, int material, Batch& b, int begin, int end) {
    const int n = end - begin;
    if (n <= 0) return;
    const auto& lights = fc.kernels[material];
    for (size_t i = 0; i < lights.size(); ++i) {
        const KernelLight& L = lights[i];
        if (!fc.want_per_light) {
            if (L.contributes()) shade_batch(L, b.points(begin), n, b.totals(begin));
            continue;
        }
        float* lam = b.light_array(int(i), 0) + begin;
        float* d[3] = {b.light_array(int(i), 1) + begin, b.light_array(int(i), 2) + begin, b.light_array(int(i), 3) + begin};
        float* s[3] = {b.light_array(int(i), 4) + begin, b.light_array(int(i), 5) + begin, b.light_array(int(i), 6) + begin};
        for (int k = 0; k < 7; ++k) std::fill_n(b.light_array(int(i), k) + begin, n, 0.0f);
        TermOutput out{d[0], d[1], d[2], s[0], s[1], s[2], lam};
        b.add_ambient(out, begin);  // not per light: the ambient pass has no per-light images
        shade_batch(L, b.points(begin), n, out);
        for (int j = 0; j < n; ++j) {
            b.dr[begin + j] += d[0][j]; b.dg[begin + j] += d[1][j]; b.db[begin + j] += d[2][j];
            b.sr[begin + j] += s[0][j]; b.sg[begin + j] += s[1][j]; b.sb[begin + j] += s[2][j];
        }
    }
}

// Renormalises the interpolated n, fills v (unit, towards the eye) and flips n towards it where
// two-sided and n.v < 0. Opposite vertex normals can interpolate to zero: such a point keeps
// n = 0 (no diffuse or specular) rather than NaN.
inline void view_and_facing(const FrameContext& fc, Batch& b, int begin, int end) {
    const bool perspective = fc.perspective, two_sided = fc.two_sided;
    float* __restrict px = b.px.data();
    float* __restrict py = b.py.data();
    float* __restrict pz = b.pz.data();
    float* __restrict nx_ = b.nx.data();
    float* __restrict ny_ = b.ny.data();
    float* __restrict nz_ = b.nz.data();
    float* __restrict vx_ = b.vx.data();
    float* __restrict vy_ = b.vy.data();
    float* __restrict vz_ = b.vz.data();
    const float ex = fc.eye.x, ey = fc.eye.y, ez = fc.eye.z, dx = fc.view_dir.x, dy = fc.view_dir.y, dz = fc.view_dir.z;
#pragma omp simd
    for (int i = begin; i < end; ++i) {
        float vx = ex - px[i], vy = ey - py[i], vz = ez - pz[i];
        const float inv_v = 1.0f / std::sqrt(vx * vx + vy * vy + vz * vz);
        vx = perspective ? vx * inv_v : dx;
        vy = perspective ? vy * inv_v : dy;
        vz = perspective ? vz * inv_v : dz;
        vx_[i] = vx; vy_[i] = vy; vz_[i] = vz;
        const float len2 = nx_[i] * nx_[i] + ny_[i] * ny_[i] + nz_[i] * nz_[i];
        const float inv_n = len2 > 0.0f ? 1.0f / std::sqrt(len2) : 0.0f;
        const float nx = nx_[i] * inv_n, ny = ny_[i] * inv_n, nz = nz_[i] * inv_n;
        const float n_dot_v = nx * vx + ny * vy + nz * vz;
        const float flip = (two_sided && n_dot_v < 0.0f) ? -1.0f : 1.0f;
        nx_[i] = nx * flip; ny_[i] = ny * flip; nz_[i] = nz * flip;
    }
}

// fixed_view_vector (docs/mistakes.md): v becomes the camera's backward axis once the correct
// inputs are formed, so the facing test keeps the true v (a student's two-sided lighting flips by
// gl_FrontFacing, not by the v of the lighting) and the correct path stays as it is.
inline void fix_view_vector(const FrameContext& fc, Batch& b, int begin, int end) {
    std::fill(b.vx.data() + begin, b.vx.data() + end, fc.view_dir.x);
    std::fill(b.vy.data() + begin, b.vy.data() + end, fc.view_dir.y);
    std::fill(b.vz.data() + begin, b.vz.data() + end, fc.view_dir.z);
}

// view_from_origin (docs/mistakes.md): v = normalize(0 - p), the eye taken to be at the world
// origin; like fix_view_vector, after the facing test. A point at the origin keeps v = 0.
inline void view_vector_from_origin(Batch& b, int begin, int end) {
    for (int i = begin; i < end; ++i) {
        const float x = -b.px[i], y = -b.py[i], z = -b.pz[i];
        const float len2 = x * x + y * y + z * z;
        const float inv = len2 > 0.0f ? 1.0f / std::sqrt(len2) : 0.0f;
        b.vx[i] = x * inv; b.vy[i] = y * inv; b.vz[i] = z * inv;
    }
}

}  // namespace phongref
