// Orchestration of the rasteriser: vertex stage -> set-up and binning (raster/setup.cpp) ->
// per tile: coverage and depth (a visibility buffer of triangle ids) -> fragment attributes ->
// lighting (raster/shade_kernels.cpp) -> resolve of the N x N samples to pixels.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "raster/parallel.h"
#include "raster/render.h"
#include "raster/setup.h"
#include "raster/shade_kernels.h"
#include "scene/camera.h"
#include "scene/tessellate.h"
#include "shading/phong.h"

namespace phongref {

namespace {

// Input triangles per set-up chunk: large enough that per-chunk bins stay few, small enough to
// balance two threads on the 20k-triangle benchmark. Chunks depend only on the triangle count,
// never on the thread count.
constexpr size_t kChunkTriangles = 8192;

// What the fragment stage interpolates per vertex. Phong shading: position and normal, lit per
// fragment. Gouraud and flat: the lit terms themselves (flat: constant over the face).
struct AttributeLayout {
    bool lit_per_fragment = true;
    int stride = 6;
    int per_light = 0;  // lights with per-light terms in the attributes (Gouraud/flat, per_light passes)
};
// Gouraud/flat attribute offsets.
constexpr int kAttrDiffuse = 0, kAttrSpecular = 3, kAttrNormal = 6, kAttrPerLight = 9, kPerLightFloats = 7;
// Phong attribute offsets.
constexpr int kAttrPosition = 0, kAttrPhongNormal = 3;

struct FrameContext {
    const Scene* scene;
    ShadingMode mode;
    bool perspective;
    CameraFrame frame;
    Vec3 eye, view_dir;  // view_dir: -forward, the constant v of an orthographic camera
    bool two_sided;
    int aa;
    bool want_passes, want_per_light;
    std::vector<Rgb> ambient;  // per material: ke + ka (La_global + sum La_i)
    std::vector<std::vector<KernelLight>> kernels;  // per material, per light
    double near, far;
};

// Structure-of-arrays scratch for one batch of points.
struct Batch {
    std::vector<float> px, py, pz, nx, ny, nz, vx, vy, vz;
    std::vector<float> dr, dg, db, sr, sg, sb, diffuse_factor, specular_factor;
    std::vector<float> light_terms;  // per light: lambert, diffuse rgb, specular rgb (7 arrays of capacity)
    int capacity = 0;
    void resize(int n, int lights) {
        capacity = n;
        for (auto* a : {&px, &py, &pz, &nx, &ny, &nz, &vx, &vy, &vz, &dr, &dg, &db, &sr, &sg, &sb, &diffuse_factor, &specular_factor})
            a->assign(n, 0.0f);
        light_terms.assign(size_t(n) * kPerLightFloats * lights, 0.0f);
    }
    PointBatch points(int offset) const {
        return {px.data() + offset, py.data() + offset, pz.data() + offset, nx.data() + offset, ny.data() + offset,
                nz.data() + offset, vx.data() + offset, vy.data() + offset, vz.data() + offset};
    }
    TermOutput totals(int offset) {
        return {dr.data() + offset, dg.data() + offset, db.data() + offset, sr.data() + offset, sg.data() + offset,
                sb.data() + offset, nullptr, diffuse_factor.data() + offset, specular_factor.data() + offset};
    }
    float* light_array(int light, int k) { return light_terms.data() + (size_t(light) * kPerLightFloats + k) * capacity; }
};

// Points [begin, end) of the batch share `material`: add every light's terms. With per-light
// output each light's terms land in their own arrays first and are then summed, so the totals
// are the same sums either way.
void light_points(const FrameContext& fc, int material, Batch& b, int begin, int end) {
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
        shade_batch(L, b.points(begin), n,
                    {d[0], d[1], d[2], s[0], s[1], s[2], lam, b.diffuse_factor.data() + begin, b.specular_factor.data() + begin});
        for (int j = 0; j < n; ++j) {
            b.dr[begin + j] += d[0][j]; b.dg[begin + j] += d[1][j]; b.db[begin + j] += d[2][j];
            b.sr[begin + j] += s[0][j]; b.sg[begin + j] += s[1][j]; b.sb[begin + j] += s[2][j];
        }
    }
}

// Renormalises the interpolated n, fills v (unit, towards the eye) and flips n towards it where
// two-sided and n.v < 0. Opposite vertex normals can interpolate to zero: such a point keeps
// n = 0 (no diffuse or specular) rather than NaN.
void view_and_facing(const FrameContext& fc, Batch& b, int begin, int end) {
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

// ---------------------------------------------------------------------------------------------
// Vertex stage: world-space meshes -> clip positions and the attributes the fragments interpolate.

VertexStream build_vertex_stream(const FrameContext& fc, const std::vector<WorldMesh>& meshes, const AttributeLayout& layout,
                                 int threads) {
    const Camera& cam = fc.scene->camera;
    const Mat4 vp = projection_matrix(cam) * view_matrix(cam);
    float m[16];
    for (int i = 0; i < 16; ++i) m[i] = float(vp.m[i]);
    VertexStream s;
    s.stride = layout.stride;
    const bool flat = fc.mode == ShadingMode::flat;
    size_t vertices = 0, triangles = 0;
    for (const WorldMesh& mesh : meshes) {
        vertices += flat ? 3 * mesh.triangles.size() : mesh.positions.size();
        triangles += mesh.triangles.size();
    }
    s.clip.resize(4 * vertices);
    s.attr.assign(size_t(s.stride) * vertices, 0.0f);
    s.triangles.resize(3 * triangles);
    s.triangle_material.resize(triangles);

    size_t vbase = 0, tbase = 0;
    for (const WorldMesh& mesh : meshes) {
        // Positions the vertices of this mesh occupy in the stream: shared for smooth modes,
        // three per face for flat shading.
        const size_t nv = flat ? 3 * mesh.triangles.size() : mesh.positions.size();
        auto position_of = [&](size_t i) -> const Vec3& {
            return flat ? mesh.positions[mesh.triangles[i / 3][i % 3]] : mesh.positions[i];
        };
        for (size_t t = 0; t < mesh.triangles.size(); ++t) {
            for (int k = 0; k < 3; ++k)
                s.triangles[3 * (tbase + t) + k] = uint32_t(vbase + (flat ? 3 * t + k : mesh.triangles[t][k]));
            s.triangle_material[tbase + t] = mesh.material;
        }
        constexpr size_t kBlock = 4096;
        const int blocks = int((nv + kBlock - 1) / kBlock);
        parallel_for(blocks, threads, [&](int block, int) {
            const size_t first = block * kBlock, last = std::min(nv, first + kBlock);
            for (size_t i = first; i < last; ++i) {
                const Vec3& p = position_of(i);
                float* c = &s.clip[4 * (vbase + i)];
                for (int r = 0; r < 4; ++r) c[r] = m[4 * r] * p.x + m[4 * r + 1] * p.y + m[4 * r + 2] * p.z + m[4 * r + 3];
            }
            float* attr = &s.attr[size_t(s.stride) * vbase];
            if (layout.lit_per_fragment) {
                for (size_t i = first; i < last; ++i) {
                    float* a = attr + s.stride * i;
                    const Vec3& p = mesh.positions[i];
                    const Vec3& n = mesh.normals[i];
                    a[kAttrPosition] = p.x; a[kAttrPosition + 1] = p.y; a[kAttrPosition + 2] = p.z;
                    a[kAttrPhongNormal] = n.x; a[kAttrPhongNormal + 1] = n.y; a[kAttrPhongNormal + 2] = n.z;
                }
                return;
            }
            // Gouraud: light every vertex; flat: light each face once at its centroid with the
            // face normal, and give its three vertices that one result.
            const int n = int(last - first);
            Batch b;
            b.resize(n, layout.per_light);
            for (int j = 0; j < n; ++j) {
                const size_t i = first + j;
                Vec3 p, nn;
                if (flat) {
                    const auto& tri = mesh.triangles[i / 3];
                    const Vec3 &a = mesh.positions[tri[0]], &bb = mesh.positions[tri[1]], &c = mesh.positions[tri[2]];
                    p = (a + bb + c) * (1.0f / 3.0f);
                    const Vec3 face = cross(bb - a, c - a);
                    const float len = length(face);
                    nn = len > 0 ? face / len : Vec3{0, 0, 0};
                } else {
                    p = mesh.positions[i];
                    nn = mesh.normals[i];
                }
                b.px[j] = p.x; b.py[j] = p.y; b.pz[j] = p.z;
                b.nx[j] = nn.x; b.ny[j] = nn.y; b.nz[j] = nn.z;
            }
            view_and_facing(fc, b, 0, n);
            light_points(fc, mesh.material, b, 0, n);
            for (int j = 0; j < n; ++j) {
                float* a = attr + s.stride * (first + j);
                a[kAttrDiffuse] = b.dr[j]; a[kAttrDiffuse + 1] = b.dg[j]; a[kAttrDiffuse + 2] = b.db[j];
                a[kAttrSpecular] = b.sr[j]; a[kAttrSpecular + 1] = b.sg[j]; a[kAttrSpecular + 2] = b.sb[j];
                a[kAttrNormal] = b.nx[j]; a[kAttrNormal + 1] = b.ny[j]; a[kAttrNormal + 2] = b.nz[j];
                for (int L = 0; L < layout.per_light; ++L)
                    for (int k = 0; k < kPerLightFloats; ++k)
                        a[kAttrPerLight + kPerLightFloats * L + k] = b.light_array(L, k)[j];
            }
        });
        vbase += nv;
        tbase += mesh.triangles.size();
    }
    return s;
}

// ---------------------------------------------------------------------------------------------
// Per-tile work: coverage and depth, then fragments.

struct SampleTargets {
    Image color, ambient, diffuse, specular, normal, depth, coverage;
    std::vector<Image> diffuse_light, specular_light, lambert_light;
};

struct TileScratch {
    std::vector<float> depth;
    std::vector<uint32_t> id;
    std::vector<float> edge0, edge2;  // E_0 and E_2 of the visible triangle at each sample
    std::vector<uint16_t> coverage;
    std::vector<int32_t> fragment_pixel;
    std::vector<float> fragment_depth;
    std::vector<int> material_count;
    Batch batch;
};

inline uint32_t triangle_id(uint32_t chunk, uint32_t local, int local_bits) { return (chunk << local_bits) | local; }

struct TileJob {
    const FrameContext* fc;
    const AttributeLayout* layout;
    const VertexStream* stream;
    const std::vector<SetupChunk>* chunks;
    const Viewport* vp;
    int local_bits;
    SampleTargets* out;
    // Per chunk, its triangles and its clip-made vertices' attributes: one indirection per lookup.
    std::vector<const SetupTriangle*> chunk_triangles;
    std::vector<const float*> chunk_extra_attr;
};

const float* vertex_attr(const TileJob& job, uint32_t chunk, uint32_t ref) {
    if (ref & kExtraVertexBit) return job.chunk_extra_attr[chunk] + size_t(job.layout->stride) * (ref & ~kExtraVertexBit);
    return &job.stream->attr[size_t(job.layout->stride) * ref];
}

void rasterize_tile(const TileJob& job, int tile, TileScratch& ts) {
    const Viewport& vp = *job.vp;
    const int tx0 = (tile % vp.tiles_x) * kTileSize, ty0 = (tile / vp.tiles_x) * kTileSize;
    const int tx1 = std::min(tx0 + kTileSize, vp.width) - 1, ty1 = std::min(ty0 + kTileSize, vp.height) - 1;
    const int tw = tx1 - tx0 + 1, th = ty1 - ty0 + 1;
    ts.depth.assign(size_t(kTileSize) * kTileSize, INFINITY);
    ts.id.assign(size_t(kTileSize) * kTileSize, kNoTriangle);
    ts.edge0.resize(size_t(kTileSize) * kTileSize);
    ts.edge2.resize(size_t(kTileSize) * kTileSize);
    const bool count_coverage = job.fc->want_passes;
    if (count_coverage) ts.coverage.assign(size_t(kTileSize) * kTileSize, 0);
    const int64_t half = kSubpixelOne / 2;

    // Coverage and depth test, triangles in input order; the strict z < depth keeps the first
    // of two equal depths, whatever thread runs the tile.
    for (uint32_t c = 0; c < job.chunks->size(); ++c) {
        const SetupChunk& chunk = (*job.chunks)[c];
        for (uint32_t k = chunk.bin_begin[tile]; k < chunk.bin_begin[tile + 1]; ++k) {
            const uint32_t local = chunk.bin_items[k];
            const SetupTriangle& t = chunk.triangles[local];
            const int x0 = std::max(t.min_x, tx0), x1 = std::min(t.max_x, tx1);
            const int y0 = std::max(t.min_y, ty0), y1 = std::min(t.max_y, ty1);
            if (x0 > x1 || y0 > y1) continue;
            const int64_t X = int64_t(x0) * kSubpixelOne + half, Y = int64_t(y0) * kSubpixelOne + half;
            int64_t row[3], step_x[3], step_y[3];
            for (int e = 0; e < 3; ++e) {
                const int j = (e + 1) % 3;
                const int64_t ex = int64_t(t.x[j]) - t.x[e], ey = int64_t(t.y[j]) - t.y[e];
                row[e] = ex * (Y - t.y[e]) - ey * (X - t.x[e]) + t.bias[e];
                step_x[e] = -ey * kSubpixelOne;
                step_y[e] = ex * kSubpixelOne;
            }
            const uint32_t id = triangle_id(c, local, job.local_bits);
            for (int y = y0; y <= y1; ++y) {
                int64_t e0 = row[0], e1 = row[1], e2 = row[2];
                float* depth = &ts.depth[size_t(y - ty0) * kTileSize - tx0];
                uint32_t* ids = &ts.id[size_t(y - ty0) * kTileSize - tx0];
                float* e2s = &ts.edge2[size_t(y - ty0) * kTileSize - tx0];
                float* e0s = &ts.edge0[size_t(y - ty0) * kTileSize - tx0];
                for (int x = x0; x <= x1; ++x) {
                    if ((e0 | e1 | e2) >= 0) {
                        // The bias (0 or -1) is part of e; remove it for the exact weights.
                        const float z = t.z0 + t.dz1 * float(e2 - t.bias[2]) + t.dz2 * float(e0 - t.bias[0]);
                        if (z < depth[x]) {
                            depth[x] = z;
                            ids[x] = id;
                            // The exact edge values at the sample (bias removed): the fragment
                            // stage turns them into weights without evaluating edges again.
                            e2s[x] = float(e2 - t.bias[2]);
                            e0s[x] = float(e0 - t.bias[0]);
                        }
                        if (count_coverage) ++ts.coverage[size_t(y - ty0) * kTileSize + (x - tx0)];
                    }
                    e0 += step_x[0]; e1 += step_x[1]; e2 += step_x[2];
                }
                row[0] += step_y[0]; row[1] += step_y[1]; row[2] += step_y[2];
            }
        }
    }

    // Fragments: one per covered sample, grouped by material so each group runs one set of
    // specialised lighting loops.
    const FrameContext& fc = *job.fc;
    const int materials = int(fc.ambient.size());
    ts.material_count.assign(materials + 1, 0);
    const uint32_t local_mask = (1u << job.local_bits) - 1;
    auto triangle_of = [&](uint32_t id) -> const SetupTriangle& {
        return job.chunk_triangles[id >> job.local_bits][id & local_mask];
    };
    if (materials == 1) {
        for (int y = 0; y < th; ++y)
            for (int x = 0; x < tw; ++x) ts.material_count[1] += ts.id[size_t(y) * kTileSize + x] != kNoTriangle;
    } else {
        for (int y = 0; y < th; ++y)
            for (int x = 0; x < tw; ++x) {
                const uint32_t id = ts.id[size_t(y) * kTileSize + x];
                if (id != kNoTriangle) ++ts.material_count[triangle_of(id).material + 1];
            }
    }
    for (int m = 0; m < materials; ++m) ts.material_count[m + 1] += ts.material_count[m];
    const int fragments = ts.material_count[materials];
    Batch& b = ts.batch;
    const AttributeLayout& layout = *job.layout;
    if (b.capacity < kTileSize * kTileSize) b.resize(kTileSize * kTileSize, fc.want_per_light ? int(fc.scene->lights.size()) : 0);
    ts.fragment_pixel.resize(kTileSize * kTileSize);
    ts.fragment_depth.resize(kTileSize * kTileSize);
    std::vector<int> slot(ts.material_count.begin(), ts.material_count.end() - 1);
    for (int y = 0; y < th; ++y)
        for (int x = 0; x < tw; ++x) {
            const uint32_t id = ts.id[size_t(y) * kTileSize + x];
            if (id == kNoTriangle) continue;
            const SetupTriangle& t = triangle_of(id);
            const int f = slot[t.material]++;
            ts.fragment_pixel[f] = (ty0 + y) * vp.width + (tx0 + x);
            // The exact edge functions at the sample centre give the screen-space weights
            // lambda_{k+2} = E_k / area2; dividing by w and renormalising makes them
            // perspective-correct (beta_i = (lambda_i / w_i) / sum_j lambda_j / w_j).
            const size_t at = size_t(y) * kTileSize + x;
            const float lambda1 = ts.edge2[at] * t.inv_area2, lambda2 = ts.edge0[at] * t.inv_area2;
            const float lambda0 = 1.0f - lambda1 - lambda2;
            const float q0 = lambda0 * t.inv_w[0], q1 = lambda1 * t.inv_w[1], q2 = lambda2 * t.inv_w[2];
            const float sum_q = q0 + q1 + q2;
            const float inv = 1.0f / sum_q;
            const float w0 = q0 * inv, w1 = q1 * inv, w2 = q2 * inv;
            const uint32_t c = id >> job.local_bits;
            const float* a0 = vertex_attr(job, c, t.v[0]);
            const float* a1 = vertex_attr(job, c, t.v[1]);
            const float* a2 = vertex_attr(job, c, t.v[2]);
            auto lerp = [&](int k) { return w0 * a0[k] + w1 * a1[k] + w2 * a2[k]; };
            if (fc.want_passes) {
                const float z_ndc = ts.depth[size_t(y) * kTileSize + x];
                ts.fragment_depth[f] = fc.perspective ? 1.0f / sum_q
                                                      : float(0.5 * ((fc.far - fc.near) * z_ndc + (fc.far + fc.near)));
            }
            if (layout.lit_per_fragment) {
                b.px[f] = lerp(kAttrPosition); b.py[f] = lerp(kAttrPosition + 1); b.pz[f] = lerp(kAttrPosition + 2);
                b.nx[f] = lerp(kAttrPhongNormal); b.ny[f] = lerp(kAttrPhongNormal + 1); b.nz[f] = lerp(kAttrPhongNormal + 2);
                b.dr[f] = b.dg[f] = b.db[f] = b.sr[f] = b.sg[f] = b.sb[f] = 0.0f;
            } else {
                b.dr[f] = lerp(kAttrDiffuse); b.dg[f] = lerp(kAttrDiffuse + 1); b.db[f] = lerp(kAttrDiffuse + 2);
                b.sr[f] = lerp(kAttrSpecular); b.sg[f] = lerp(kAttrSpecular + 1); b.sb[f] = lerp(kAttrSpecular + 2);
                b.nx[f] = lerp(kAttrNormal); b.ny[f] = lerp(kAttrNormal + 1); b.nz[f] = lerp(kAttrNormal + 2);
                for (int L = 0; L < layout.per_light; ++L)
                    for (int k = 0; k < kPerLightFloats; ++k)
                        b.light_array(L, k)[f] = lerp(kAttrPerLight + kPerLightFloats * L + k);
            }
        }

    if (layout.lit_per_fragment) {
        view_and_facing(fc, b, 0, fragments);
        for (int m = 0; m < materials; ++m) light_points(fc, m, b, ts.material_count[m], ts.material_count[m + 1]);
    }

    SampleTargets& o = *job.out;
    for (int m = 0; m < materials; ++m) {
        const Rgb amb = fc.ambient[m];
        for (int f = ts.material_count[m]; f < ts.material_count[m + 1]; ++f) {
            float* px = o.color.data() + size_t(ts.fragment_pixel[f]) * 3;
            px[0] = amb.r + b.dr[f] + b.sr[f];
            px[1] = amb.g + b.dg[f] + b.sg[f];
            px[2] = amb.b + b.db[f] + b.sb[f];
        }
        if (!fc.want_passes) continue;
        for (int f = ts.material_count[m]; f < ts.material_count[m + 1]; ++f) {
            const size_t p = size_t(ts.fragment_pixel[f]);
            float* a = o.ambient.data() + 3 * p; a[0] = amb.r; a[1] = amb.g; a[2] = amb.b;
            float* d = o.diffuse.data() + 3 * p; d[0] = b.dr[f]; d[1] = b.dg[f]; d[2] = b.db[f];
            float* s = o.specular.data() + 3 * p; s[0] = b.sr[f]; s[1] = b.sg[f]; s[2] = b.sb[f];
            float* n = o.normal.data() + 3 * p; n[0] = b.nx[f]; n[1] = b.ny[f]; n[2] = b.nz[f];
            o.depth.data()[p] = ts.fragment_depth[f];
            for (size_t L = 0; fc.want_per_light && L < fc.scene->lights.size(); ++L) {
                o.lambert_light[L].data()[p] = b.light_array(int(L), 0)[f];
                float* dl = o.diffuse_light[L].data() + 3 * p;
                float* sl = o.specular_light[L].data() + 3 * p;
                for (int k = 0; k < 3; ++k) {
                    dl[k] = b.light_array(int(L), 1 + k)[f];
                    sl[k] = b.light_array(int(L), 4 + k)[f];
                }
            }
        }
    }
    if (fc.want_passes)
        for (int y = 0; y < th; ++y)
            for (int x = 0; x < tw; ++x)
                o.coverage.data()[size_t(ty0 + y) * vp.width + tx0 + x] = float(ts.coverage[size_t(y) * kTileSize + x]);
}

// Box filter of aa x aa samples into one pixel (depth: the nearest sample).
Image resolve(Image& samples, int aa, int threads, bool nearest = false) {
    if (aa == 1) return std::move(samples);
    const int w = samples.width() / aa, h = samples.height() / aa, ch = samples.channels();
    Image out(w, h, ch);
    const float inv = 1.0f / float(aa * aa);
    parallel_for(h, threads, [&](int y, int) {
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < ch; ++c) {
                float acc = nearest ? INFINITY : 0.0f;
                for (int j = 0; j < aa; ++j)
                    for (int i = 0; i < aa; ++i) {
                        const float v = samples.at(x * aa + i, y * aa + j, c);
                        acc = nearest ? std::min(acc, v) : acc + v;
                    }
                out.at(x, y, c) = nearest ? acc : acc * inv;
            }
    });
    return out;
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
    for (const Material& m : scene.materials) {
        fc.ambient.push_back(cast<float>(ambient_term(scene, m)));
        std::vector<KernelLight> ks;
        for (const Light& light : scene.lights) ks.push_back(make_kernel_light(light, m));
        fc.kernels.push_back(std::move(ks));
    }
    return fc;
}

}  // namespace

RenderResult render(const Scene& scene, const RenderOptions& options) {
    const auto start = std::chrono::steady_clock::now();
    const std::vector<WorldMesh> meshes = tessellate(scene);
    const double tessellate_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    RenderResult result = render(scene, meshes, options);
    result.stats.tessellate_seconds = tessellate_seconds;
    result.stats.seconds += tessellate_seconds;
    return result;
}

RenderResult render(const Scene& scene, const std::vector<WorldMesh>& meshes, const RenderOptions& options) {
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
    layout.stride = layout.lit_per_fragment ? 6 : kAttrPerLight + kPerLightFloats * layout.per_light;
    const VertexStream stream = build_vertex_stream(fc, meshes, layout, threads);
    result.stats.vertex_seconds = lap();

    Viewport vp;
    vp.width = scene.camera.width * fc.aa;
    vp.height = scene.camera.height * fc.aa;
    vp.tiles_x = (vp.width + kTileSize - 1) / kTileSize;
    vp.tiles_y = (vp.height + kTileSize - 1) / kTileSize;

    const size_t triangles = stream.triangle_material.size();
    const size_t chunk_count = std::max<size_t>(1, (triangles + kChunkTriangles - 1) / kChunkTriangles);
    std::vector<SetupChunk> chunks(chunk_count);
    parallel_for(int(chunk_count), threads, [&](int c, int) {
        setup_chunk(stream, vp, !scene.two_sided, size_t(c) * kChunkTriangles,
                    std::min(triangles, size_t(c + 1) * kChunkTriangles), chunks[c]);
    });
    result.stats.setup_seconds = lap();
    // Triangle ids pack (chunk, index in chunk); clipping makes at most 7 triangles of one.
    int local_bits = 1;
    while ((size_t(1) << local_bits) < kChunkTriangles * 7) ++local_bits;

    SampleTargets targets;
    targets.color = Image(vp.width, vp.height, 3, 0.0f);
    if (fc.want_passes) {
        targets.ambient = targets.diffuse = targets.specular = targets.normal = Image(vp.width, vp.height, 3, 0.0f);
        targets.depth = Image(vp.width, vp.height, 1, INFINITY);
        targets.coverage = Image(vp.width, vp.height, 1, 0.0f);
        if (fc.want_per_light)
            for (size_t L = 0; L < scene.lights.size(); ++L) {
                targets.diffuse_light.emplace_back(vp.width, vp.height, 3, 0.0f);
                targets.specular_light.emplace_back(vp.width, vp.height, 3, 0.0f);
                targets.lambert_light.emplace_back(vp.width, vp.height, 1, 0.0f);
            }
    }
    TileJob job{&fc, &layout, &stream, &chunks, &vp, local_bits, &targets, {}, {}};
    for (const SetupChunk& c : chunks) {
        job.chunk_triangles.push_back(c.triangles.data());
        job.chunk_extra_attr.push_back(c.extra_attr.data());
    }
    std::vector<TileScratch> scratch(threads);
    parallel_for(vp.tiles_x * vp.tiles_y, threads, [&](int tile, int worker) { rasterize_tile(job, tile, scratch[worker]); });

    result.stats.tiles_seconds = lap();
    result.color = resolve(targets.color, fc.aa, threads);
    if (fc.want_passes) {
        RenderPasses& p = result.passes;
        p.ambient = resolve(targets.ambient, fc.aa, threads);
        p.diffuse = resolve(targets.diffuse, fc.aa, threads);
        p.specular = resolve(targets.specular, fc.aa, threads);
        p.normal = resolve(targets.normal, fc.aa, threads);
        p.depth = resolve(targets.depth, fc.aa, threads, true);
        p.coverage = resolve(targets.coverage, fc.aa, threads);
        for (size_t L = 0; L < targets.diffuse_light.size(); ++L) {
            p.diffuse_light.push_back(resolve(targets.diffuse_light[L], fc.aa, threads));
            p.specular_light.push_back(resolve(targets.specular_light[L], fc.aa, threads));
            p.lambert_light.push_back(resolve(targets.lambert_light[L], fc.aa, threads));
        }
    }
    result.stats.resolve_seconds = lap();
    result.stats.triangles_in = triangles;
    for (const SetupChunk& c : chunks) result.stats.triangles_drawn += c.triangles.size();
    result.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
}

}  // namespace phongref
