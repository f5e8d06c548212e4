// Orchestration of the rasteriser: vertex stage -> set-up, planes and binning (raster/setup.cpp)
// -> per tile: coverage, depth and plane evaluation -> per tile row: fragment inputs, lighting
// (raster/shade_kernels.cpp), colour -> resolve of the N x N samples to pixels.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>

#include "base/parallel.h"
#include "base/platform.h"  // the SIMD intrinsics on x86
#include "raster/frame_context.h"
#include "raster/render.h"
#include "raster/setup.h"
#include "raster/shade_kernels.h"
#include "raster/vertex_stage.h"
#include "scene/camera.h"
#include "scene/tessellate.h"
#include "shading/phong.h"
#include "shading/simd.h"

namespace phongref {

namespace {

// Input triangles per set-up chunk: large enough that per-chunk bins stay few, small enough to
// balance two threads on the 20k-triangle benchmark. Chunks depend only on the triangle count,
// never on the thread count.
constexpr size_t kChunkTriangles = 2048;
// Above kLargeFrameTriangles, chunks of kLargeChunkTriangles: each tile visits every chunk's bin,
// and the 1M-triangle frame's 489 chunks made 250,000 bin look-ups.
constexpr size_t kLargeFrameTriangles = 262144, kLargeChunkTriangles = 8192;

// ---------------------------------------------------------------------------------------------
// Per-tile work. Coverage and depth run triangle by triangle over 8-sample runs of a tile row
// (GCC vector types: one AVX-512 or two AVX2 registers per run); a sample that passes the depth
// test takes the triangle's material and its interpolation planes evaluated there, so the
// fragment stage that follows reads every fragment's inputs from contiguous tile rows and
// never looks a triangle up.

using i64x8 = int64_t __attribute__((vector_size(64)));
using i32x8 = int32_t __attribute__((vector_size(32)));
using f32x8 = float __attribute__((vector_size(32)));
constexpr int kLanes = 8;
constexpr int32_t kNoMaterial = -1;

// Whether some lane of a comparison's result is set.
[[gnu::always_inline]] inline bool any_lane(i32x8 m) {
#ifdef __AVX__
    return !_mm256_testz_si256(__m256i(m), __m256i(m));
#else
    for (int i = 0; i < kLanes; ++i)
        if (m[i]) return true;
    return false;
#endif
}

// Interleaves 16 lanes of r, g and b into rgbrgb... and stores the first n pixels of them;
// `stream`: to memory that is not read again while rendering.
inline void store_rgb(float* out, int n, f32x16 r, f32x16 g, f32x16 b, [[maybe_unused]] bool stream) {
    // Output vector k holds floats 16k .. 16k + 15, float i being channel i % 3 of pixel i / 3:
    // the first shuffle places r and g, the second b.
    const f32x16 v[3] = {
        shuffle<0, 1, 16, 3, 4, 17, 6, 7, 18, 9, 10, 19, 12, 13, 20, 15>(
            shuffle<0, 16, 0, 1, 17, 0, 2, 18, 0, 3, 19, 0, 4, 20, 0, 5>(r, g), b),
        shuffle<0, 21, 2, 3, 22, 5, 6, 23, 8, 9, 24, 11, 12, 25, 14, 15>(
            shuffle<21, 0, 6, 22, 0, 7, 23, 0, 8, 24, 0, 9, 25, 0, 10, 26>(r, g), b),
        shuffle<26, 1, 2, 27, 4, 5, 28, 7, 8, 29, 10, 11, 30, 13, 14, 31>(
            shuffle<0, 11, 27, 0, 12, 28, 0, 13, 29, 0, 14, 30, 0, 15, 31, 0>(r, g), b)};
    if (n == 16) {
#ifdef __AVX512F__
        // The image is written once and not read while rendering: streaming stores skip
        // fetching its lines, which the other core may hold from the previous frame
        // (interleaved A/B on two threads: 1080p frame -9%, 512x512 -4%).
        if (stream && (reinterpret_cast<uintptr_t>(out) & 63) == 0) {
            for (int k = 0; k < 3; ++k) _mm512_stream_ps(out + 16 * k, __m512(v[k]));
            return;
        }
#endif
        for (int k = 0; k < 3; ++k) store(out + 16 * k, v[k]);
    } else {
        std::memcpy(out, v, sizeof(float) * 3 * size_t(n));
    }
}

// Smallest and largest material among lanes [0, tw) of a tile row that something covers;
// hi == kNoMaterial for an empty row.
inline void material_range(const int32_t* material, int tw, int& lo, int& hi) {
    const i32x16 lane = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
    i32x16 vlo = i32x16{} + INT32_MAX, vhi = i32x16{} + kNoMaterial;
    for (int x = 0; x < tw; x += 16) {
        const i32x16 m = load<i32x16>(material + x);
        const i32x16 valid = (lane + x < tw) & (m != kNoMaterial);
        vlo = valid && m < vlo ? m : vlo;
        vhi = valid && m > vhi ? m : vhi;
    }
    // Fold the 16 lanes in halves: 4 shuffle steps instead of 16 scalar ones per row.
    auto fold = [&](auto swap) __attribute__((always_inline)) {
        const i32x16 other_lo = swap(vlo), other_hi = swap(vhi);
        vlo = other_lo < vlo ? other_lo : vlo;
        vhi = other_hi > vhi ? other_hi : vhi;
    };
    fold([](i32x16 v) { return shuffle<8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7>(v, v); });
    fold([](i32x16 v) { return shuffle<4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11>(v, v); });
    fold([](i32x16 v) { return shuffle<2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13>(v, v); });
    fold([](i32x16 v) { return shuffle<1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14>(v, v); });
    lo = vlo[0];
    hi = vhi[0];
}


struct SampleTargets {
    Image color, ambient, diffuse, specular, normal, depth, coverage;
    std::vector<Image> diffuse_light, specular_light, lambert_light;
};

constexpr int kTileSamples = kTileSize * kTileSize;

struct TileScratch {
    LineVector<float> depth;        // z_ndc of the nearest fragment so far
    LineVector<int32_t> material;   // its material, kNoMaterial where nothing covers the sample
    LineVector<float> planes;       // planes 1.. of the layout evaluated there, one tile each
    LineVector<int32_t> coverage;   // fragments that passed the coverage test (passes only)
    Batch row, work, mixed;          // one tile row of fragments; `mixed` merges materials
    LineVector<float> ambient;      // 3 x kTileSize: ke + ka (...) per fragment of the row
    int lights = -1;                 // per-light terms the batches have room for
    bool ambient_per_point = false;  // whether the batches have the ar, ag, ab arrays
    // With N x N samples per pixel: the tile's samples, resolved into pixels at its end.
    SampleTargets samples;
    bool samples_have_passes = false;
};

struct TileJob {
    const FrameContext* fc;
    const AttributeLayout* layout;
    const std::vector<SetupChunk>* chunks;
    const Viewport* vp;
    SampleTargets* out;
};

// Coverage, depth test and plane evaluation of one triangle over the part of its bounding box
// inside the tile. Planes is the number of planes after depth (a compile-time constant for
// Phong shading's four, 0 for "given at run time").
template <int Planes, bool CountCoverage>
void cover_triangle(const SetupTriangle& t, const float* planes, int runtime_planes, int tx0, int ty0, int tx1, int ty1,
                    TileScratch& ts) {
    const int plane_n = Planes > 0 ? Planes : runtime_planes;
    const int x0 = std::max(t.min_x, tx0), x1 = std::min(t.max_x, tx1);
    const int y0 = std::max(t.min_y, ty0), y1 = std::min(t.max_y, ty1);
    if (x0 > x1 || y0 > y1) return;
    // Runs start at x0, or as far left as keeps the last one inside the tile row: a box up to 8
    // samples wide takes one run per row wherever it lies (aligned runs took 1.3 per row at
    // 512 x 512). Lanes left of x0 or right of x1 are tested too: the edge functions are exact
    // everywhere, so they cover only what the triangle covers.
    const int runs = (x1 - x0) / kLanes + 1;
    const int run0 = std::min(x0 - tx0, kTileSize - kLanes * runs), run1 = run0 + kLanes * (runs - 1);
    const int64_t half = kSubpixelOne / 2;
    const int64_t X = int64_t(tx0 + run0) * kSubpixelOne + half, Y = int64_t(y0) * kSubpixelOne + half;
    const i64x8 lane = {0, 1, 2, 3, 4, 5, 6, 7};
    int64_t row[3];
    i64x8 lane_step[3];
    int64_t run_step[3], step_y[3];
    for (int e = 0; e < 3; ++e) {
        const int j = (e + 1) % 3;
        const int64_t ex = int64_t(t.x[j]) - t.x[e], ey = int64_t(t.y[j]) - t.y[e];
        row[e] = ex * (Y - t.y[e]) - ey * (X - t.x[e]) + t.bias[e];
        lane_step[e] = lane * (-ey * kSubpixelOne);
        run_step[e] = -ey * kSubpixelOne * kLanes;
        step_y[e] = ex * kSubpixelOne;
    }
    // Plane k at a sample: c + gx (X - min_x) + gy (Y - min_y).
    const f32x8 lane_f = {0, 1, 2, 3, 4, 5, 6, 7};
    const f32x8 dx0 = lane_f + float(tx0 + run0 - t.min_x);
    const i32x8 material = i32x8{} + t.material;
    // Depth and, for a compile-time plane count, every plane: value at the start of the row
    // and step along X, in locals. A run-time count reads its planes in the run loop.
    constexpr int kHeld = 1 + Planes;
    float row_c[kHeld], step_x[kHeld];
    for (int k = 0; k < kHeld; ++k) step_x[k] = plane_at(planes, k)[kPlaneGroup];
    // The held planes lie in the first group, so their row values are one vector multiply-add,
    // lane for lane the scalar c + gy dy (the same expression, contracted or not alike).
    static_assert(kHeld <= kPlaneGroup);
    f32x8 c_group, gy_group;
    __builtin_memcpy(&c_group, plane_at(planes, 0), sizeof c_group);
    __builtin_memcpy(&gy_group, plane_at(planes, 0) + 2 * kPlaneGroup, sizeof gy_group);
    for (int y = y0; y <= y1; ++y) {
        const float dy = float(y - t.min_y);
        const f32x8 row_group = c_group + gy_group * dy;
        for (int k = 0; k < kHeld; ++k) row_c[k] = row_group[k];
        i64x8 e0 = row[0] + lane_step[0], e1 = row[1] + lane_step[1], e2 = row[2] + lane_step[2];
        f32x8 dx = dx0;
        const size_t at_row = size_t(y - ty0) * kTileSize;
        for (int r = run0; r <= run1; r += kLanes) {
            const size_t at = at_row + r;
            const f32x8 z = row_c[0] + step_x[0] * dx;
            auto value = [&](int k) __attribute__((always_inline)) {
                if constexpr (Planes > 0) {
                    return row_c[1 + k] + step_x[1 + k] * dx;
                } else {
                    const float* q = plane_at(planes, 1 + k);
                    return (q[0] + q[2 * kPlaneGroup] * dy) + q[kPlaneGroup] * dx;
                }
            };
            auto next_run = [&]() __attribute__((always_inline)) {
                e0 += run_step[0]; e1 += run_step[1]; e2 += run_step[2];
                dx += float(kLanes);
            };
            // Most runs write nothing (512 x 512: 73%; a sphere's far side behind its near side,
            // lanes of the run outside the triangle), so the stores are skipped where no lane passes.
#ifdef __AVX512VL__
            if constexpr (!CountCoverage) {
                // In mask registers, with stores of the passing lanes only: no blends, and no
                // load of the materials (512 x 512 tiles -4% against blended stores).
                const __mmask8 pass = _mm512_cmpge_epi64_mask(__m512i(e0 | e1 | e2), _mm512_setzero_si512()) &
                                      _mm256_cmp_ps_mask(__m256(z), _mm256_loadu_ps(&ts.depth[at]), _CMP_LT_OQ);
                if (pass) {
                    _mm256_mask_storeu_ps(&ts.depth[at], pass, __m256(z));
                    _mm256_mask_storeu_epi32(&ts.material[at], pass, __m256i(material));
                    for (int k = 0; k < plane_n; ++k)
                        _mm256_mask_storeu_ps(&ts.planes[size_t(k) * kTileSamples + at], pass, __m256(value(k)));
                }
                next_run();
                continue;
            }
#endif
            const i32x8 inside = __builtin_convertvector((e0 | e1 | e2) >= 0, i32x8);
            if constexpr (CountCoverage) store(&ts.coverage[at], load<i32x8>(&ts.coverage[at]) - inside);
            const f32x8 depth = load<f32x8>(&ts.depth[at]);
            const i32x8 pass = inside & (z < depth);
            if (any_lane(pass)) {
                store(&ts.depth[at], pass ? z : depth);
                store(&ts.material[at], pass ? material : load<i32x8>(&ts.material[at]));
                for (int k = 0; k < plane_n; ++k) {
                    float* buffer = &ts.planes[size_t(k) * kTileSamples + at];
                    store(buffer, pass ? value(k) : load<f32x8>(buffer));
                }
            }
            next_run();
        }
        row[0] += step_y[0]; row[1] += step_y[1]; row[2] += step_y[2];
    }
}

// The fragments of tile row y (lanes [0, tw)) as the lighting loops take them: Phong shading
// turns 1/w and n/w into the world position on the view ray and the unit normal facing the
// viewer; Gouraud and flat divide their lit terms by 1/w.
void fragment_inputs(const FrameContext& fc, const AttributeLayout& layout, const TileScratch& ts, int tx0, int ty0,
                     int y, int tw, Batch& b) {
    const size_t at = size_t(y) * kTileSize;
    const float* inv_w = &ts.planes[size_t(kPlaneInvW - 1) * kTileSamples + at];
    auto attribute = [&](int j) { return &ts.planes[size_t(kPlaneFirstAttribute - 1 + j) * kTileSamples + at]; };
    const float* depth = &ts.depth[at];
    const float Y = float(ty0 + y);
    const float near = float(fc.near), far = float(fc.far);
    if (!layout.lit_per_fragment) {
        for (int x = 0; x < tw; ++x) {
            const float w = 1.0f / inv_w[x];
            b.dr[x] = attribute(kAttrDiffuse)[x] * w; b.dg[x] = attribute(kAttrDiffuse + 1)[x] * w;
            b.db[x] = attribute(kAttrDiffuse + 2)[x] * w;
            b.sr[x] = attribute(kAttrSpecular)[x] * w; b.sg[x] = attribute(kAttrSpecular + 1)[x] * w;
            b.sb[x] = attribute(kAttrSpecular + 2)[x] * w;
            b.nx[x] = attribute(kAttrNormal)[x] * w; b.ny[x] = attribute(kAttrNormal + 1)[x] * w;
            b.nz[x] = attribute(kAttrNormal + 2)[x] * w;
            b.depth[x] = fc.perspective ? w : 0.5f * ((far - near) * depth[x] + (far + near));
        }
        for (int L = 0; L < layout.per_light; ++L)
            for (int k = 0; k < kPerLightFloats; ++k) {
                const float* a = attribute(kAttrPerLight + kPerLightFloats * L + k);
                float* out = b.light_array(L, k);
                for (int x = 0; x < tw; ++x) out[x] = a[x] / inv_w[x];
            }
        return;
    }
    // A sample's world position: perspective, eye + w dir(X, Y) with dir's forward component 1
    // (w_clip is the distance along the view axis), and v = -dir / |dir|; orthographic,
    // origin(X, Y) + depth forward, and v = -forward. Then n = (n/w) / |n/w| (the 1/w cancels),
    // flipped towards v where two-sided. Opposite vertex normals can interpolate to zero: such
    // a point keeps n = 0 (no diffuse or specular) rather than NaN.
    // Whole 16-lane runs: lanes past tw read finite leftovers and are discarded.
    const float* nwx = attribute(kAttrPhongNormal);
    const float* nwy = attribute(kAttrPhongNormal + 1);
    const float* nwz = attribute(kAttrPhongNormal + 2);
    const RayPlane& R = fc.rays;
    const float bx = R.base[0] + Y * R.dy[0], by = R.base[1] + Y * R.dy[1], bz = R.base[2] + Y * R.dy[2];
    const float ox = R.origin[0], oy = R.origin[1], oz = R.origin[2];
    const f32x16 lane = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
    const f32x16 zero = {}, one = zero + 1.0f;
    for (int x = 0; x < tw; x += 16) {
        const f32x16 X = lane + float(tx0 + x);
        const f32x16 dx = bx + X * R.dx[0], dy = by + X * R.dx[1], dz = bz + X * R.dx[2];
        f32x16 px, py, pz, vx, vy, vz, s;
        if (fc.perspective) {
            s = one / load<f32x16>(inv_w + x);
            px = ox + s * dx; py = oy + s * dy; pz = oz + s * dz;
            const f32x16 inv_len = one / sqrt(dx * dx + dy * dy + dz * dz);
            vx = -dx * inv_len; vy = -dy * inv_len; vz = -dz * inv_len;
        } else {
            s = 0.5f * ((far - near) * load<f32x16>(depth + x) + (far + near));
            px = dx + s * ox; py = dy + s * oy; pz = dz + s * oz;
            vx = zero - ox; vy = zero - oy; vz = zero - oz;
        }
        f32x16 nx = load<f32x16>(nwx + x), ny = load<f32x16>(nwy + x), nz = load<f32x16>(nwz + x);
        const f32x16 len2 = nx * nx + ny * ny + nz * nz;
        f32x16 inv_n = len2 > 0.0f ? one / sqrt(len2) : zero;
        if (fc.two_sided) inv_n = (nx * vx + ny * vy + nz * vz) < 0.0f ? -inv_n : inv_n;
        nx *= inv_n; ny *= inv_n; nz *= inv_n;
        store(&b.px[x], px); store(&b.py[x], py); store(&b.pz[x], pz);
        store(&b.vx[x], vx); store(&b.vy[x], vy); store(&b.vz[x], vz);
        store(&b.nx[x], nx); store(&b.ny[x], ny); store(&b.nz[x], nz);
        store(&b.depth[x], s);
        store(&b.dr[x], zero); store(&b.dg[x], zero); store(&b.db[x], zero);
        store(&b.sr[x], zero); store(&b.sg[x], zero); store(&b.sb[x], zero);
    }
}

// The mistakes' changes to a tile row's fragment inputs (docs/mistakes.md), made after
// fragment_inputs so that the correct path stays as it is and what a mistake leaves alone keeps
// its exact value.
void mistaken_fragment_inputs(const FrameContext& fc, const AttributeLayout& layout, const TileScratch& ts, int y, int tw,
                              Batch& b) {
    const size_t at = size_t(y) * kTileSize;
    const float* inv_w = &ts.planes[size_t(kPlaneInvW - 1) * kTileSamples + at];
    auto attribute = [&](int j) { return &ts.planes[size_t(kPlaneFirstAttribute - 1 + j) * kTileSamples + at]; };
    if (!layout.lit_per_fragment) {
        if (layout.ambient >= 0)  // attenuated_ambient: its interpolated per-vertex share
            for (int k = 0; k < 3; ++k) {
                const float* a = attribute(layout.ambient + k);
                float* out = (k == 0 ? b.ar : k == 1 ? b.ag : b.ab).data();
                for (int x = 0; x < tw; ++x) out[x] = a[x] / inv_w[x];
            }
        return;
    }
    if (fc.unnormalised_normal) {
        // n = (n/w) / (1/w): the perspective-correct interpolation of the vertex normals, shorter
        // than 1 inside a face of a curved mesh; the facing flip as fragment_inputs decided it.
        const float* nwx = attribute(kAttrPhongNormal);
        const float* nwy = attribute(kAttrPhongNormal + 1);
        const float* nwz = attribute(kAttrPhongNormal + 2);
        for (int x = 0; x < tw; ++x) {
            const float w = 1.0f / inv_w[x];
            const float flip = b.nx[x] * nwx[x] + b.ny[x] * nwy[x] + b.nz[x] * nwz[x] < 0.0f ? -w : w;
            b.nx[x] = nwx[x] * flip; b.ny[x] = nwy[x] * flip; b.nz[x] = nwz[x] * flip;
        }
    }
    if (fc.fixed_view) fix_view_vector(fc, b, 0, tw);
    if (fc.view_from_origin) view_vector_from_origin(b, 0, tw);
    if (fc.ambient_per_point)
        for (auto* a : {&b.ar, &b.ag, &b.ab}) std::fill_n(a->data(), tw, 0.0f);
}

// Where a lit term is NaN, GL's conversion to an 8-bit unorm writes 0 (docs/mistakes.md): that
// channel of the pixel is 0, and so are its ambient, diffuse and specular passes, total and per
// light, so that they still sum to the colour. specular_unclamped (a pow of a negative base)
// makes every channel NaN, the pixel black; the unnormalised half vector's power past float's
// range only the channels whose ks Ls is black (ks Ls * inf).
void blacken_undefined(Batch& b, float* amb, int tw, int lights) {
    LineVector<float>* diffuse[3] = {&b.dr, &b.dg, &b.db};
    LineVector<float>* specular[3] = {&b.sr, &b.sg, &b.sb};
    for (int x = 0; x < tw; ++x)
        for (int c = 0; c < 3; ++c) {
            if (!std::isnan((*diffuse[c])[x] + (*specular[c])[x])) continue;
            amb[c * kTileSize + x] = 0.0f;
            (*diffuse[c])[x] = (*specular[c])[x] = 0.0f;
            for (int L = 0; L < lights; ++L) b.light_array(L, 1 + c)[x] = b.light_array(L, 4 + c)[x] = 0.0f;
        }
}

// Lanes of `from` where material == m replace those of `to`: terms, normal and per-light terms.
void merge_material(const Batch& from, const int32_t* material, int m, int tw, int lights, Batch& to) {
    auto take = [&](const LineVector<float>& src, LineVector<float>& dst) {
        for (int x = 0; x < tw; ++x) dst[x] = material[x] == m ? src[x] : dst[x];
    };
    take(from.dr, to.dr); take(from.dg, to.dg); take(from.db, to.db);
    take(from.sr, to.sr); take(from.sg, to.sg); take(from.sb, to.sb);
    take(from.nx, to.nx); take(from.ny, to.ny); take(from.nz, to.nz);
    take(from.depth, to.depth);
    if (!from.ar.empty()) {
        take(from.ar, to.ar); take(from.ag, to.ag); take(from.ab, to.ab);
    }
    for (int L = 0; L < lights; ++L)
        for (int k = 0; k < kPerLightFloats; ++k) {
            const float* src = from.light_array(L, k);
            float* dst = to.light_array(L, k);
            for (int x = 0; x < tw; ++x) dst[x] = material[x] == m ? src[x] : dst[x];
        }
}

// Box filter of the aa x aa samples of each of the tile's pixels (depth: the nearest sample),
// summed in row order, from the tile's sample images into the frame's pixel images.
void resolve_block(const Image& samples, int aa, int px0, int py0, int pw, int ph, bool nearest, Image& pixels) {
    const int ch = samples.channels();
    const float inv = 1.0f / float(aa * aa);
    for (int y = 0; y < ph; ++y)
        for (int x = 0; x < pw; ++x)
            for (int c = 0; c < ch; ++c) {
                float acc = nearest ? INFINITY : 0.0f;
                for (int j = 0; j < aa; ++j)
                    for (int i = 0; i < aa; ++i) {
                        const float v = samples.at(x * aa + i, y * aa + j, c);
                        acc = nearest ? std::min(acc, v) : acc + v;
                    }
                pixels.at(px0 + x, py0 + y, c) = nearest ? acc : acc * inv;
            }
}

void resolve_tile(const SampleTargets& s, int aa, int tx0, int ty0, int tw, int th, SampleTargets& out) {
    const int px0 = tx0 / aa, py0 = ty0 / aa, pw = tw / aa, ph = th / aa;
    resolve_block(s.color, aa, px0, py0, pw, ph, false, out.color);
    if (out.ambient.width() == 0) return;
    for (auto [from, to] : {std::pair{&s.ambient, &out.ambient}, {&s.diffuse, &out.diffuse}, {&s.specular, &out.specular},
                            {&s.normal, &out.normal}, {&s.coverage, &out.coverage}})
        resolve_block(*from, aa, px0, py0, pw, ph, false, *to);
    resolve_block(s.depth, aa, px0, py0, pw, ph, true, out.depth);
    for (size_t L = 0; L < out.diffuse_light.size(); ++L) {
        resolve_block(s.diffuse_light[L], aa, px0, py0, pw, ph, false, out.diffuse_light[L]);
        resolve_block(s.specular_light[L], aa, px0, py0, pw, ph, false, out.specular_light[L]);
        resolve_block(s.lambert_light[L], aa, px0, py0, pw, ph, false, out.lambert_light[L]);
    }
}

void rasterize_tile(const TileJob& job, int tile, TileScratch& ts) {
    const Viewport& vp = *job.vp;
    const FrameContext& fc = *job.fc;
    const AttributeLayout& layout = *job.layout;
    const int tx0 = (tile % vp.tiles_x) * vp.tile, ty0 = (tile / vp.tiles_x) * vp.tile;
    const int tx1 = std::min(tx0 + vp.tile, vp.width) - 1, ty1 = std::min(ty0 + vp.tile, vp.height) - 1;
    const int tw = tx1 - tx0 + 1, th = ty1 - ty0 + 1;
    const int planes_after_depth = plane_count(layout.stride) - 1;
    const int lights = fc.want_per_light ? int(fc.scene->lights.size()) : 0;
    if (ts.planes.size() != size_t(planes_after_depth) * kTileSamples || ts.lights != lights ||
        ts.ambient_per_point != fc.ambient_per_point) {
        // First use, or a frame with another layout than this scratch's last one.
        ts.lights = lights;
        ts.ambient_per_point = fc.ambient_per_point;
        ts.depth.resize(kTileSamples);
        ts.material.resize(kTileSamples);
        // Samples nothing covers keep finite values from earlier tiles: the fragment stage runs
        // over whole rows and discards them, and finite inputs keep its arithmetic defined.
        ts.planes.assign(size_t(planes_after_depth) * kTileSamples, 1.0f);
        ts.row.resize(kTileSize, lights, fc.ambient_per_point);
        ts.work.resize(kTileSize, lights, fc.ambient_per_point);
        ts.mixed.resize(kTileSize, lights, fc.ambient_per_point);
        ts.ambient.resize(3 * kTileSize);
    }
    // One sample per pixel: the tile writes straight into the frame's images. Otherwise into
    // its own 64 x 64 sample images, which it then resolves into the frame's pixels.
    const int aa = fc.aa;
    if (aa > 1 && (ts.samples.color.width() == 0 || ts.samples_have_passes != fc.want_passes ||
                   ts.samples.diffuse_light.size() != size_t(lights))) {
        SampleTargets& t = ts.samples;
        t = SampleTargets{};
        t.color = Image(kTileSize, kTileSize, 3, 0.0f);
        if (fc.want_passes) {
            t.ambient = t.diffuse = t.specular = t.normal = Image(kTileSize, kTileSize, 3, 0.0f);
            t.depth = t.coverage = Image(kTileSize, kTileSize, 1, 0.0f);
            for (int L = 0; L < lights; ++L) {
                t.diffuse_light.emplace_back(kTileSize, kTileSize, 3, 0.0f);
                t.specular_light.emplace_back(kTileSize, kTileSize, 3, 0.0f);
                t.lambert_light.emplace_back(kTileSize, kTileSize, 1, 0.0f);
            }
        }
        ts.samples_have_passes = fc.want_passes;
    }
    if (aa > 1 && fc.want_passes) {
        // Passes are written where a sample is covered only; the rest must read as empty.
        SampleTargets& t = ts.samples;
        for (Image* image : {&t.ambient, &t.diffuse, &t.specular, &t.normal})
            std::fill(image->data(), image->data() + image->size(), 0.0f);
        std::fill(t.depth.data(), t.depth.data() + t.depth.size(), INFINITY);
        for (int L = 0; L < lights; ++L)
            for (Image* image : {&t.diffuse_light[L], &t.specular_light[L], &t.lambert_light[L]})
                std::fill(image->data(), image->data() + image->size(), 0.0f);
    }
    SampleTargets& o = aa == 1 ? *job.out : ts.samples;
    const int stride = aa == 1 ? vp.width : kTileSize;  // of o's rows, in samples
    const int ox = aa == 1 ? tx0 : 0, oy = aa == 1 ? ty0 : 0;  // the tile's origin in o
    std::fill(ts.depth.begin(), ts.depth.end(), INFINITY);
    std::fill(ts.material.begin(), ts.material.end(), kNoMaterial);
    const bool count_coverage = fc.want_passes;
    if (count_coverage) ts.coverage.assign(kTileSamples, 0);

    // Coverage and depth test, triangles in input order; the strict z < depth keeps the first
    // of two equal depths, whatever thread runs the tile.
    const bool phong4 = layout.lit_per_fragment && planes_after_depth == 4;
    const int floats_per_triangle = plane_floats(layout.stride);
    for (const SetupChunk& chunk : *job.chunks) {
        for (uint32_t k = chunk.bin_begin[tile]; k < chunk.bin_begin[tile + 1]; ++k) {
            const uint32_t local = chunk.bin_items[k];
            const SetupTriangle& t = chunk.triangles[local];
            const float* planes = &chunk.planes[size_t(local) * floats_per_triangle];
            if (count_coverage) cover_triangle<0, true>(t, planes, planes_after_depth, tx0, ty0, tx1, ty1, ts);
            else if (phong4) cover_triangle<4, false>(t, planes, 4, tx0, ty0, tx1, ty1, ts);
            else cover_triangle<0, false>(t, planes, planes_after_depth, tx0, ty0, tx1, ty1, ts);
        }
    }

    // Fragments, a tile row at a time: inputs, lighting (one set of specialised loops per
    // material in the row), then colour and passes.
    for (int y = 0; y < th; ++y) {
        const int32_t* material = &ts.material[size_t(y) * kTileSize];
        const size_t p0 = size_t(oy + y) * stride + ox;
        float* color = o.color.data() + 3 * p0;
        int lo, hi;
        material_range(material, tw, lo, hi);
        if (hi == kNoMaterial) {
            std::fill_n(color, 3 * tw, 0.0f);
            continue;
        }
        fragment_inputs(fc, layout, ts, tx0, ty0, y, tw, ts.row);
        if (fc.mistaken_inputs) mistaken_fragment_inputs(fc, layout, ts, y, tw, ts.row);
        if (layout.lit_per_fragment) {
            if (lo == hi) {
                light_points(fc, lo, ts.row, 0, tw);
            } else {
                // Several materials in one row: light the row once per material and keep each
                // lane's own. Rare (material borders), so simple beats fast here.
                for (int m = lo; m <= hi; ++m) {
                    if (std::find(material, material + tw, m) == material + tw) continue;
                    ts.work = ts.row;
                    light_points(fc, m, ts.work, 0, tw);
                    merge_material(ts.work, material, m, tw, lights, ts.mixed);
                }
                std::swap(ts.row, ts.mixed);
            }
        }
        Batch& b = ts.row;
        float* amb = ts.ambient.data();  // 3 planes of kTileSize
        if (lo == hi) {
            const Rgb a = fc.ambient[lo];
            std::fill_n(amb, kTileSize, a.r);
            std::fill_n(amb + kTileSize, kTileSize, a.g);
            std::fill_n(amb + 2 * kTileSize, kTileSize, a.b);
        } else {
            for (int x = 0; x < tw; ++x) {
                const Rgb a = material[x] == kNoMaterial ? Rgb{0, 0, 0} : fc.ambient[material[x]];
                amb[x] = a.r; amb[kTileSize + x] = a.g; amb[2 * kTileSize + x] = a.b;
            }
        }
        if (fc.ambient_per_point)  // attenuated_ambient: the lights' attenuated share, per point
            for (int x = 0; x < tw; ++x) {
                amb[x] += b.ar[x]; amb[kTileSize + x] += b.ag[x]; amb[2 * kTileSize + x] += b.ab[x];
            }
        if (fc.undefined_terms) blacken_undefined(b, amb, tw, lights);
        for (int x = 0; x < tw; x += 16) {
            const i32x16 covered = load<i32x16>(material + x) != kNoMaterial;
            const f32x16 zero = {};
            const f32x16 r = covered ? load<f32x16>(amb + x) + load<f32x16>(&b.dr[x]) + load<f32x16>(&b.sr[x]) : zero;
            const f32x16 g = covered ? load<f32x16>(amb + kTileSize + x) + load<f32x16>(&b.dg[x]) + load<f32x16>(&b.sg[x]) : zero;
            const f32x16 bl = covered ? load<f32x16>(amb + 2 * kTileSize + x) + load<f32x16>(&b.db[x]) + load<f32x16>(&b.sb[x]) : zero;
            store_rgb(color + 3 * x, std::min(16, tw - x), r, g, bl, aa == 1);
        }
        if (!fc.want_passes) continue;
        for (int x = 0; x < tw; ++x) {
            if (material[x] == kNoMaterial) continue;
            const size_t p = p0 + x;
            float* a = o.ambient.data() + 3 * p; a[0] = amb[x]; a[1] = amb[kTileSize + x]; a[2] = amb[2 * kTileSize + x];
            float* d = o.diffuse.data() + 3 * p; d[0] = b.dr[x]; d[1] = b.dg[x]; d[2] = b.db[x];
            float* s = o.specular.data() + 3 * p; s[0] = b.sr[x]; s[1] = b.sg[x]; s[2] = b.sb[x];
            float* n = o.normal.data() + 3 * p; n[0] = b.nx[x]; n[1] = b.ny[x]; n[2] = b.nz[x];
            o.depth.data()[p] = b.depth[x];
            for (int L = 0; L < lights; ++L) {
                o.lambert_light[L].data()[p] = b.light_array(L, 0)[x];
                float* dl = o.diffuse_light[L].data() + 3 * p;
                float* sl = o.specular_light[L].data() + 3 * p;
                for (int k = 0; k < 3; ++k) {
                    dl[k] = b.light_array(L, 1 + k)[x];
                    sl[k] = b.light_array(L, 4 + k)[x];
                }
            }
        }
    }
    if (fc.want_passes)
        for (int y = 0; y < th; ++y)
            for (int x = 0; x < tw; ++x)
                o.coverage.data()[size_t(oy + y) * stride + ox + x] = float(ts.coverage[size_t(y) * kTileSize + x]);
    if (aa > 1) resolve_tile(ts.samples, aa, tx0, ty0, tw, th, *job.out);
    streaming_store_fence();  // the tile's streamed pixels are in memory before the frame is handed back
}

FrameContext make_context(const Scene& scene, const RenderOptions& options) {
    FrameContext fc;
    fc.scene = &scene;
    fc.mode = options.shading.value_or(scene.shading);
    fc.perspective = std::holds_alternative<PerspectiveCamera>(scene.camera.projection);
    fc.frame = camera_frame(scene.camera);
    fc.eye = cast<float>(fc.frame.eye);
    fc.view_dir = cast<float>(-fc.frame.forward);
    fc.two_sided = scene.two_sided;
    fc.aa = std::max(1, options.aa);
    fc.want_passes = options.passes || options.per_light;
    fc.want_per_light = options.per_light;
    fc.near = scene.camera.near;
    fc.far = scene.camera.far;
    {
        const Camera& c = scene.camera;
        const CameraFrame& f = fc.frame;
        const double ws = double(c.width) * fc.aa, hs = double(c.height) * fc.aa, aspect = aspect_ratio(c);
        // x_ndc = 2 (X + 1/2) / ws - 1, y_ndc = 1 - 2 (Y + 1/2) / hs (camera.h's sample positions).
        double sx, sy;  // NDC to the right and up vectors' lengths
        Vec3d origin, base;
        if (const auto* p = std::get_if<PerspectiveCamera>(&c.projection)) {
            const double t = std::tan(0.5 * p->fov_y * 3.14159265358979323846 / 180.0);
            sx = t * aspect;
            sy = t;
            origin = f.eye;
            base = f.forward;
        } else {
            const double half_h = 0.5 * std::get<OrthographicCamera>(c.projection).height;
            sx = half_h * aspect;
            sy = half_h;
            origin = f.forward;
            base = f.eye;
        }
        const Vec3d b = base + ((1.0 / ws - 1.0) * sx) * f.right + ((1.0 - 1.0 / hs) * sy) * f.up;
        const Vec3d dx = (2.0 / ws * sx) * f.right, dy = (-2.0 / hs * sy) * f.up;
        for (int k = 0; k < 3; ++k) {
            fc.rays.origin[k] = float(origin[k]);
            fc.rays.base[k] = float(b[k]);
            fc.rays.dx[k] = float(dx[k]);
            fc.rays.dy[k] = float(dy[k]);
        }
    }
    // The per-draw constants of shading/phong.h: ke + ka La per material, and per material and
    // light the kernels' folded colours and cone (make_kernel_light).
    const Mistakes& mistakes = options.mistakes;
    if (mistakes.empty()) {
        const Rgbd La = la_total(scene);
        for (const Material& m : scene.materials) {
            fc.ambient.push_back(cast<float>(ambient_term(m, La)));
            std::vector<KernelLight> ks;
            for (const Light& light : scene.lights) ks.push_back(make_kernel_light(light, m));
            fc.kernels.push_back(std::move(ks));
        }
        return fc;
    }
    // per_vertex_lighting: the student's Phong shading is Gouraud's, so every later decision
    // (layout, unnormalised_normal) sees Gouraud.
    if (mistakes.has(Mistake::per_vertex_lighting) && fc.mode == ShadingMode::phong) fc.mode = ShadingMode::gouraud;
    // light_in_view_space: the light is put where the student's shader sees it, its position and
    // directions in eye space, while the points stay in world space.
    std::vector<Light> lights = scene.lights;
    if (mistakes.has(Mistake::light_in_view_space)) {
        const Mat4 view = view_matrix(scene.camera);
        for (Light& light : lights)
            std::visit(
                [&](auto& k) {
                    using K = std::decay_t<decltype(k)>;
                    if constexpr (std::is_same_v<K, DirectionalLight>) {
                        k.direction = transform_vector(view, k.direction);
                    } else {
                        k.position = transform_point(view, k.position);
                        if constexpr (std::is_same_v<K, SpotLight>) k.direction = transform_vector(view, k.direction);
                    }
                },
                light.kind);
    }
    // eye_space_world_lights: the student's points and normals are in eye space and the lights'
    // world coordinates are read as eye coordinates. Lighting is the same in any rigid frame, so
    // phongref keeps world space and puts each light where those eye coordinates are in the
    // world: p -> eye + x right + y up - z forward (the inverse of the view matrix).
    if (mistakes.has(Mistake::eye_space_world_lights)) {
        const CameraFrame& f = fc.frame;
        auto direction = [&](const Vec3d& d) { return d.x * f.right + d.y * f.up - d.z * f.forward; };
        for (Light& light : lights)
            std::visit(
                [&](auto& k) {
                    using K = std::decay_t<decltype(k)>;
                    if constexpr (std::is_same_v<K, DirectionalLight>) {
                        k.direction = direction(k.direction);
                    } else {
                        k.position = f.eye + direction(k.position);
                        if constexpr (std::is_same_v<K, SpotLight>) k.direction = direction(k.direction);
                    }
                },
                light.kind);
    }
    // ambient_per_light: each light's La_i is taken to be La_global, and La_global is not added
    // on its own: La = n_lights La_global (attenuated_ambient then scales each share).
    const bool per_light_ambient = mistakes.has(Mistake::ambient_per_light);
    if (per_light_ambient)
        for (Light& light : lights) light.colours.La = scene.ambient;
    for (const Material& scene_material : scene.materials) {
        Material m = scene_material;
        if (mistakes.has(Mistake::emission_missing)) m.ke = {0, 0, 0};
        std::vector<KernelLight> ks;
        for (const Light& light : lights) {
            ks.push_back(make_kernel_light(light, m, mistakes));
            ks.back().cap_overflow = fc.mode != ShadingMode::phong;
            if (ks.back().attenuated_ambient) fc.ambient_per_point = true;
            if (ks.back().may_be_undefined()) fc.undefined_terms = true;
        }
        // attenuated_ambient: a light whose kernel adds ka La_i att_i spot_i per point leaves
        // the constant sum.
        const Rgbd La = la_total(per_light_ambient ? Rgbd{0, 0, 0} : scene.ambient, lights,
                                 [&](size_t i) { return !ks[i].attenuated_ambient; });
        fc.ambient.push_back(cast<float>(ambient_term(m, La)));
        fc.kernels.push_back(std::move(ks));
    }
    fc.unnormalised_normal = mistakes.has(Mistake::unnormalised_normal) && fc.mode == ShadingMode::phong;
    fc.fixed_view = mistakes.has(Mistake::fixed_view_vector) && fc.perspective;
    fc.flat_normals = mistakes.has(Mistake::flat_normals) && fc.mode != ShadingMode::flat;
    // view_from_origin: a perspective eye at the origin has v = normalize(-p) already.
    fc.view_from_origin = mistakes.has(Mistake::view_from_origin) && !(fc.perspective && scene.camera.eye == Vec3d{0, 0, 0});
    fc.normals_model_matrix = mistakes.has(Mistake::normals_model_matrix);
    fc.mistaken_inputs = fc.unnormalised_normal || fc.fixed_view || fc.ambient_per_point || fc.view_from_origin;
    fc.gamma_missing = mistakes.has(Mistake::gamma_missing);
    fc.gamma_twice = mistakes.has(Mistake::gamma_twice);
    return fc;
}

// gamma_missing and gamma_twice: what a grader reading the student's 8-bit sRGB file back sees,
// clamped as the file clamped it (NaN -> 0, as write_image). Missing: the linear value stored
// as if encoded, so decoding gives decode(c). Twice: the student's c^(1/2.2) encoded again by
// the framebuffer, decoded once, c^(1/2.2). Both: c^(1/2.2) stored as if encoded, decoded,
// decode(c^(1/2.2)): a 2.2 power law where sRGB is asked, within a few 8-bit steps of c. By rows on the
// workers: each is a std::pow per channel (a 1080p frame took 80 ms on one thread).
void apply_gamma_mistakes(const FrameContext& fc, int threads, Image& color) {
    if (!fc.gamma_missing && !fc.gamma_twice) return;
    const size_t row = size_t(color.width()) * color.channels();
    parallel_for(color.height(), threads, [&](int y, int) {
        float* c = color.data() + row * size_t(y);
        for (size_t i = 0; i < row; ++i) {
            // gamma_twice alone keeps a colour above 1: the shader's pow(c, 1/2.2) does, and a linear
            // EXR stores it (an 8-bit file clamps it to 1 either way, as its encoder does). An
            // 8-bit file with gamma_missing stores the clamped power, so that pair clamps first.
            const float hi = fc.gamma_missing ? 1.0f : INFINITY;
            float v = std::isnan(c[i]) ? 0.0f : std::clamp(c[i], 0.0f, hi);
            if (fc.gamma_twice) v = std::pow(v, 1.0f / 2.2f);
            if (fc.gamma_missing) v = srgb_decode(v);
            c[i] = v;
        }
    });
}

}  // namespace

// A RenderContext's buffers (render.h); defined outside the anonymous namespace because the
// public RenderContext names it.
struct FrameBuffers {
    VertexStream stream;
    std::vector<SetupChunk> chunks;
    // Per worker, each allocated by the worker that uses it, so that its structure and arrays
    // come from that thread's heap and share no cache line with another worker's.
    std::vector<std::unique_ptr<TileScratch>> scratch;
};

RenderContext::RenderContext() = default;
RenderContext::~RenderContext() = default;
RenderContext::RenderContext(RenderContext&&) noexcept = default;
RenderContext& RenderContext::operator=(RenderContext&&) noexcept = default;

namespace {

template <class V>
size_t capacity_bytes(const V& v) {
    return v.capacity() * sizeof(typename V::value_type);
}

size_t held_bytes(const Batch& b) {
    size_t n = 0;
    for (const auto* a : {&b.px, &b.py, &b.pz, &b.nx, &b.ny, &b.nz, &b.vx, &b.vy, &b.vz, &b.dr, &b.dg, &b.db, &b.sr, &b.sg,
                          &b.sb, &b.depth, &b.light_terms, &b.ar, &b.ag, &b.ab})
        n += capacity_bytes(*a);
    return n;
}

size_t held_bytes(const SampleTargets& t) {
    size_t n = 0;
    for (const Image* im : {&t.color, &t.ambient, &t.diffuse, &t.specular, &t.normal, &t.depth, &t.coverage})
        n += im->size() * sizeof(float);
    for (const std::vector<Image>* v : {&t.diffuse_light, &t.specular_light, &t.lambert_light})
        for (const Image& im : *v) n += im.size() * sizeof(float);
    return n;
}

}  // namespace

size_t held_bytes(const RenderContext& context) {
    if (!context.buffers) return 0;
    const FrameBuffers& b = *context.buffers;
    const VertexStream& s = b.stream;
    size_t n = capacity_bytes(s.world) + capacity_bytes(s.screen) + capacity_bytes(s.attr) + capacity_bytes(s.plane_values) +
               capacity_bytes(s.triangles) + capacity_bytes(s.triangle_material) + capacity_bytes(b.chunks) +
               capacity_bytes(b.scratch);
    for (const SetupChunk& c : b.chunks)
        n += capacity_bytes(c.triangles) + capacity_bytes(c.planes) + capacity_bytes(c.bin_begin) + capacity_bytes(c.bin_items);
    for (const std::unique_ptr<TileScratch>& t : b.scratch) {
        if (!t) continue;
        n += sizeof(TileScratch) + capacity_bytes(t->depth) + capacity_bytes(t->material) + capacity_bytes(t->planes) +
             capacity_bytes(t->coverage) + capacity_bytes(t->ambient) + held_bytes(t->row) + held_bytes(t->work) +
             held_bytes(t->mixed) + held_bytes(t->samples);
    }
    return n;
}

RenderResult render(const Scene& scene, const RenderOptions& options) {
    RenderContext context;
    return render(scene, options, context);
}

RenderResult render(const Scene& scene, const RenderOptions& options, RenderContext& context) {
    const auto start = std::chrono::steady_clock::now();
    const std::vector<WorldMesh> meshes = tessellate(scene);
    const double tessellate_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    RenderResult result = render(scene, meshes, options, context);
    result.stats.tessellate_seconds = tessellate_seconds;
    result.stats.seconds += tessellate_seconds;
    return result;
}

RenderResult render(const Scene& scene, const std::vector<WorldMesh>& meshes, const RenderOptions& options) {
    RenderContext context;
    return render(scene, meshes, options, context);
}

RenderResult render(const Scene& scene, const std::vector<WorldMesh>& meshes, const RenderOptions& options,
                    RenderContext& context) {
    const auto start = std::chrono::steady_clock::now();
    const int threads = resolve_thread_count(options.threads);
    const FrameContext fc = make_context(scene, options);
    auto lap = [last = start]() mutable {
        const auto now = std::chrono::steady_clock::now();
        const double seconds = std::chrono::duration<double>(now - last).count();
        last = now;
        return seconds;
    };
    RenderResult result;

    AttributeLayout layout;
    layout.lit_per_fragment = fc.mode == ShadingMode::phong;
    layout.per_light = (!layout.lit_per_fragment && fc.want_per_light) ? int(scene.lights.size()) : 0;
    layout.stride = layout.lit_per_fragment ? 3 : kAttrPerLight + kPerLightFloats * layout.per_light;
    if (!layout.lit_per_fragment && fc.ambient_per_point) {
        layout.ambient = layout.stride;
        layout.stride += 3;
    }
    Viewport vp;
    vp.width = scene.camera.width * fc.aa;
    vp.height = scene.camera.height * fc.aa;
    vp.tile = kTileSize / fc.aa * fc.aa;
    vp.tiles_x = (vp.width + vp.tile - 1) / vp.tile;
    vp.tiles_y = (vp.height + vp.tile - 1) / vp.tile;
    // The caller's buffers, kept from its last frame (RenderContext, render.h).
    if (!context.buffers) context.buffers = std::make_unique<FrameBuffers>();
    FrameBuffers& buffers = *context.buffers;
    VertexStream& stream = buffers.stream;
    build_vertex_stream(fc, meshes, layout, vp, threads, stream);
    result.stats.vertex_seconds = lap();

    const size_t triangles = stream.triangle_material.size();
    const size_t chunk_triangles = triangles > kLargeFrameTriangles ? kLargeChunkTriangles : kChunkTriangles;
    const size_t chunk_count = std::max<size_t>(1, (triangles + chunk_triangles - 1) / chunk_triangles);
    std::vector<SetupChunk>& chunks = buffers.chunks;
    chunks.resize(chunk_count);
    parallel_for(int(chunk_count), threads, [&](int c, int) {
        setup_chunk(stream, vp, !scene.two_sided, size_t(c) * chunk_triangles,
                    std::min(triangles, size_t(c + 1) * chunk_triangles), chunks[c]);
    });
    result.stats.setup_seconds = lap();

    // The frame's images, at pixel resolution: each tile resolves its own pixels.
    const int W = scene.camera.width, H = scene.camera.height;
    SampleTargets targets;
    targets.color = Image::uninitialized(W, H, 3);  // every tile writes all its pixels
    if (fc.want_passes) {
        targets.ambient = targets.diffuse = targets.specular = targets.normal = Image(W, H, 3, 0.0f);
        targets.depth = Image(W, H, 1, INFINITY);
        targets.coverage = Image(W, H, 1, 0.0f);
        if (fc.want_per_light)
            for (size_t L = 0; L < scene.lights.size(); ++L) {
                targets.diffuse_light.emplace_back(W, H, 3, 0.0f);
                targets.specular_light.emplace_back(W, H, 3, 0.0f);
                targets.lambert_light.emplace_back(W, H, 1, 0.0f);
            }
    }
    const TileJob job{&fc, &layout, &chunks, &vp, &targets};
    std::vector<std::unique_ptr<TileScratch>>& scratch = buffers.scratch;
    if (int(scratch.size()) < threads) scratch.resize(threads);
    parallel_for(vp.tiles_x * vp.tiles_y, threads, [&](int tile, int worker) {
        if (!scratch[worker]) scratch[worker] = std::make_unique<TileScratch>();
        rasterize_tile(job, tile, *scratch[worker]);
    });

    result.stats.tiles_seconds = lap();
    result.color = std::move(targets.color);
    apply_gamma_mistakes(fc, threads, result.color);
    if (fc.want_passes) {
        RenderPasses& p = result.passes;
        p.ambient = std::move(targets.ambient);
        p.diffuse = std::move(targets.diffuse);
        p.specular = std::move(targets.specular);
        p.normal = std::move(targets.normal);
        p.depth = std::move(targets.depth);
        p.coverage = std::move(targets.coverage);
        p.diffuse_light = std::move(targets.diffuse_light);
        p.specular_light = std::move(targets.specular_light);
        p.lambert_light = std::move(targets.lambert_light);
    }
    result.stats.triangles_in = triangles;
    for (const SetupChunk& c : chunks) result.stats.triangles_drawn += c.triangles.size();
    result.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
}

}  // namespace phongref
