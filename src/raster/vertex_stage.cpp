// The vertex stage (raster/vertex_stage.h): positions to clip space and the snapped screen,
// normals or per-vertex lighting into the attributes, and the plane values set-up interpolates.
// Not for: clipping, set-up or binning (raster/setup.cpp).
#include "raster/vertex_stage.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "base/parallel.h"
#include "render_api/mistakes.h"
#include "scene/camera.h"

namespace phongref {

namespace {

// normals_model_matrix: the normals a student gets from mat3(model) * n_object. The tessellator's
// n = normalize(M^-T n_object) gives the unit n_object = M^T n / |M^T n|, so the student's vertex
// normal is M M^T n / |M^T n|. It is left unnormalised, as the student's vertex shader leaves it
// (vNormal = mat3(model) * aNormal; normalize(vNormal) per fragment): its length varies over a
// non-uniformly scaled mesh, and that weights the interpolation. unit: normalised, for lighting
// per vertex (Gouraud), where the student's normalize() comes before the lighting.
// Only for a transform that is not conformal (mistakes.h).
std::vector<Vec3> model_matrix_normals(const Mat4& M, const std::vector<Vec3>& normals, bool unit) {
    double A[3][3];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            A[i][j] = 0;
            for (int k = 0; k < 3; ++k) A[i][j] += M(i, k) * M(j, k);
        }
    std::vector<Vec3> out;
    out.reserve(normals.size());
    for (const Vec3& n : normals) {
        const Vec3d d = cast<double>(n);
        const Vec3d t{A[0][0] * d.x + A[0][1] * d.y + A[0][2] * d.z, A[1][0] * d.x + A[1][1] * d.y + A[1][2] * d.z,
                      A[2][0] * d.x + A[2][1] * d.y + A[2][2] * d.z};
        const Vec3d MTn{M(0, 0) * d.x + M(1, 0) * d.y + M(2, 0) * d.z, M(0, 1) * d.x + M(1, 1) * d.y + M(2, 1) * d.z,
                        M(0, 2) * d.x + M(1, 2) * d.y + M(2, 2) * d.z};
        const double len = unit ? length(t) : length(MTn);
        out.push_back(cast<float>(len > 0 ? t / len : Vec3d{0, 0, 0}));
    }
    return out;
}

using f64x8 = double __attribute__((vector_size(64)));
using i32x8 = int32_t __attribute__((vector_size(32)));
using f32x8 = float __attribute__((vector_size(32)));

// setup.cpp's bound on a snapped coordinate (2^28, where its edge functions stay exact).
constexpr double kMaxSnapped = double(int64_t(1) << 28);

// Vertices per block of the vertex stage (a multiple of 16) and triangles per block of its index
// copy: ten vertex blocks for the 20k scene's 10k vertices, so two threads stay balanced.
constexpr size_t kVertexBlock = 1024, kTriangleBlock = 4096;

// setup.cpp's snap, eight lanes at a time: the nearest 1/256 of a sample, clamped to
// +-kMaxSnapped before the conversion (a NaN becomes -kMaxSnapped, as there).
inline i32x8 snap8(f64x8 v) {
    f64x8 s = v * double(kSubpixelOne) + 0.5;
    for (int i = 0; i < 8; ++i) s[i] = std::floor(s[i]);
    const f64x8 lo = f64x8{} - kMaxSnapped, hi = f64x8{} + kMaxSnapped;
    s = s >= lo ? s : lo;
    s = s <= hi ? s : hi;
    return __builtin_convertvector(s, i32x8);
}

// Up to 16 vertices after the transform, before they go to the stream: the stream's part of
// their ScreenVertex (x, y, outcode) and its z and 1/w (0 where the outcode is not).
struct Group {
    float world[3 * kVectorLanes];
    StreamVertex point[kVectorLanes];
    float z[kVectorLanes], inv_w[kVectorLanes];
    ScreenVertex screen(int l) const { return {point[l].x, point[l].y, z[l], inv_w[l], point[l].outcode}; }
};

// screen_vertex (setup.cpp) of 16 clip positions, lane by lane the same operations: the
// outcode in float, then the divide, viewport transform and snap in double.
void screen16(const f32x16 c[4], const Viewport& vp, Group& g, int lanes) {
    const float gx = float(kGuardBandSamples / vp.width), gy = float(kGuardBandSamples / vp.height);
    const f32x16 distance[6] = {c[2] + c[3],      c[3] - c[2],      gx * c[3] + c[0],
                                gx * c[3] - c[0], gy * c[3] + c[1], gy * c[3] - c[1]};
    i32x16 code = {};
    for (int p = 0; p < 6; ++p) code |= ~(distance[p] >= 0.0f) & (1 << p);
    int32_t x[16], y[16];
    float z[16], inv_w[16];
    for (int h = 0; h < 2; ++h) {  // lanes 8h .. 8h + 7
        auto half = [h](f32x16 v) {  // GCC makes this one conversion of a register half
            f64x8 d;
            for (int i = 0; i < 8; ++i) d[i] = double(v[8 * h + i]);
            return d;
        };
        const f64x8 cx = half(c[0]), cy = half(c[1]), cz = half(c[2]), w = 1.0 / half(c[3]);
        const i32x8 sx = snap8((cx * w * 0.5 + 0.5) * double(vp.width));
        const i32x8 sy = snap8((0.5 - cy * w * 0.5) * double(vp.height));
        const auto sz = __builtin_convertvector(cz * w, f32x8);
        const auto sw = __builtin_convertvector(w, f32x8);
        std::memcpy(x + 8 * h, &sx, sizeof sx);
        std::memcpy(y + 8 * h, &sy, sizeof sy);
        std::memcpy(z + 8 * h, &sz, sizeof sz);
        std::memcpy(inv_w + 8 * h, &sw, sizeof sw);
    }
    for (int l = 0; l < lanes; ++l) {
        const bool inside = code[l] == 0;
        g.point[l] = inside ? StreamVertex(ScreenVertex{x[l], y[l], 0, 0, 0})
                            : StreamVertex(ScreenVertex{0, 0, 0, 0, uint32_t(code[l])});
        g.z[l] = inside ? z[l] : 0.0f;
        g.inv_w[l] = inside ? inv_w[l] : 0.0f;
    }
}

// `lanes` items of Bytes each from a group to the stream; a whole group with a constant size, so
// the copy is inline rather than a call to memcpy.
template <size_t Bytes>
[[gnu::always_inline]] inline void copy_lanes(void* to, const void* from, int lanes) {
    if (lanes == kVectorLanes) std::memcpy(to, from, Bytes * kVectorLanes);
    else std::memcpy(to, from, Bytes * size_t(lanes));
}

// World and screen positions of vertices [i, i + lanes) of a mesh: clip = M p in float as the
// scalar row-by-row sum m0 x + m1 y + m2 z + m3, then screen16. position(i) is the mesh
// position of stream vertex i.
template <class Position>
[[gnu::always_inline]] inline void transform_group(const float* m, Position position, size_t i, int lanes,
                                                   const Viewport& vp, Group& g) {
    f32x16 p[3] = {};  // lanes past `lanes` stay 0: w = m[15], computed and not stored
    for (int l = 0; l < lanes; ++l) {
        const Vec3& v = position(i + l);
        p[0][l] = v.x, p[1][l] = v.y, p[2][l] = v.z;
        g.world[3 * l] = v.x, g.world[3 * l + 1] = v.y, g.world[3 * l + 2] = v.z;
    }
    f32x16 c[4];
    for (int r = 0; r < 4; ++r) c[r] = m[4 * r] * p[0] + m[4 * r + 1] * p[1] + m[4 * r + 2] * p[2] + m[4 * r + 3];
    screen16(c, vp, g, lanes);
}

// Vertices [first, last): world positions to world + 3 i (if not null), the stream's part of
// their ScreenVertex to points + i (if not null), the whole ScreenVertex to full + (i - first).
template <class Position>
void transform_block(const float* m, Position position, size_t first, size_t last, const Viewport& vp, float* world,
                     StreamVertex* points, ScreenVertex* full) {
    Group g;
    for (size_t i = first; i < last; i += kVectorLanes) {
        const int lanes = int(std::min<size_t>(kVectorLanes, last - i));
        transform_group(m, position, i, lanes, vp, g);
        if (world) copy_lanes<3 * sizeof(float)>(world + 3 * i, g.world, lanes);
        if (points) copy_lanes<sizeof(StreamVertex)>(points + i, g.point, lanes);
        if (full)
            for (int l = 0; l < lanes; ++l) full[i - first + size_t(l)] = g.screen(l);
    }
}

}  // namespace

void transform_vertices(const float* m, const Vec3* positions, size_t n, const Viewport& vp, float* world,
                        ScreenVertex* screen) {
    transform_block(m, [positions](size_t i) -> const Vec3& { return positions[i]; }, 0, n, vp, world, nullptr, screen);
}

namespace {

// One mesh's place in the stream and what its vertices take.
struct MeshPart {
    const WorldMesh* mesh;
    bool per_face, face_normals;
    const Vec3* normals;             // the tessellator's, or the student's under normals_model_matrix
    std::vector<Vec3> student_normals;
    size_t vbase, tbase, nv;
    size_t own_base;                 // per face: its first triangle in the stream's own indices
    int vertex_blocks, triangle_blocks;
};

struct StreamJob {
    const FrameContext* fc;
    const AttributeLayout* layout;
    const Viewport* vp;
    float m[16];
    VertexStream* s;
    // The stream's own buffers, written for stream vertices from world_viewed and attr_viewed on
    // (the earlier ones are the first mesh's own, VertexStream); triangles: the indices of the
    // meshes drawn per face (the others are viewed in place).
    float* world = nullptr;
    float* attr = nullptr;
    uint32_t* triangles = nullptr;
    size_t world_viewed = 0, attr_viewed = 0;
    bool fill_materials = true;  // false: triangle_material holds this frame's already
};

// The geometric normal normalize((b - a) x (c - a)) of face t, as flat shading takes it.
Vec3 face_normal(const WorldMesh& mesh, size_t t) {
    const auto& tri = mesh.triangles[t];
    const Vec3 &a = mesh.positions[tri[0]], &bb = mesh.positions[tri[1]], &c = mesh.positions[tri[2]];
    const Vec3 face = cross(bb - a, c - a);
    const float len = length(face);
    return len > 0 ? face / len : Vec3{0, 0, 0};
}

// Gouraud: light every vertex; flat: light each face once at its centroid with the face normal,
// and give its three vertices that one result.
void light_vertices(const StreamJob& job, const MeshPart& part, size_t first, size_t last, float* attr) {
    const FrameContext& fc = *job.fc;
    const AttributeLayout& layout = *job.layout;
    const WorldMesh& mesh = *part.mesh;
    const bool flat = fc.mode == ShadingMode::flat;
    const int stride = layout.stride;
    const int n = int(last - first);
    Batch b;
    b.resize(n, layout.per_light, layout.ambient >= 0);
    for (int j = 0; j < n; ++j) {
        const size_t i = first + j;
        Vec3 p, nn;
        if (flat) {
            const auto& tri = mesh.triangles[i / 3];
            const Vec3 &a = mesh.positions[tri[0]], &bb = mesh.positions[tri[1]], &c = mesh.positions[tri[2]];
            p = (a + bb + c) * (1.0f / 3.0f);
            nn = face_normal(mesh, i / 3);
        } else if (part.face_normals) {
            p = mesh.positions[mesh.triangles[i / 3][i % 3]];  // Gouraud with flat_normals: each face's own vertices
            nn = face_normal(mesh, i / 3);
        } else {
            p = mesh.positions[i];
            nn = part.normals[i];
        }
        b.px[j] = p.x; b.py[j] = p.y; b.pz[j] = p.z;
        b.nx[j] = nn.x; b.ny[j] = nn.y; b.nz[j] = nn.z;
    }
    view_and_facing(fc, b, 0, n);
    if (fc.fixed_view) fix_view_vector(fc, b, 0, n);
    if (fc.view_from_origin) view_vector_from_origin(b, 0, n);
    light_points(fc, mesh.material, b, 0, n);
    for (int j = 0; j < n; ++j) {
        float* a = attr + stride * (first + j);
        a[kAttrDiffuse] = b.dr[j]; a[kAttrDiffuse + 1] = b.dg[j]; a[kAttrDiffuse + 2] = b.db[j];
        a[kAttrSpecular] = b.sr[j]; a[kAttrSpecular + 1] = b.sg[j]; a[kAttrSpecular + 2] = b.sb[j];
        a[kAttrNormal] = b.nx[j]; a[kAttrNormal + 1] = b.ny[j]; a[kAttrNormal + 2] = b.nz[j];
        for (int L = 0; L < layout.per_light; ++L)
            for (int k = 0; k < kPerLightFloats; ++k) a[kAttrPerLight + kPerLightFloats * L + k] = b.light_array(L, k)[j];
        if (layout.ambient >= 0) {
            a[layout.ambient] = b.ar[j]; a[layout.ambient + 1] = b.ag[j]; a[layout.ambient + 2] = b.ab[j];
        }
    }
}

// Phong shading on shared vertices (the benchmarks' case), fused per group of 16: positions, the
// normal as the attributes and the one group of plane values go out together, each written once.
void phong_block(const StreamJob& job, const MeshPart& part, size_t first, size_t last) {
    VertexStream& s = *job.s;
    const WorldMesh& mesh = *part.mesh;
    float* world = part.vbase < job.world_viewed ? nullptr : job.world + 3 * part.vbase;
    StreamVertex* screen = &s.screen[part.vbase];
    float* attr = part.vbase < job.attr_viewed ? nullptr : job.attr + 3 * part.vbase;
    float* values = &s.plane_values[size_t(kPlaneGroup) * part.vbase];
    Group g;
    float normal[3 * kVectorLanes];
    float group_values[kPlaneGroup * kVectorLanes] = {};  // planes 5..7 stay 0 (plane_values' padding)
    static_assert(kPlaneFirstAttribute + 3 <= kPlaneGroup);
    for (size_t i = first; i < last; i += kVectorLanes) {
        const int lanes = int(std::min<size_t>(kVectorLanes, last - i));
        transform_group(job.m, [&mesh](size_t k) -> const Vec3& { return mesh.positions[k]; }, i, lanes, *job.vp, g);
        for (int l = 0; l < lanes; ++l) {
            const Vec3& n = part.normals[i + l];
            const float inv_w = g.inv_w[l];
            normal[3 * l] = n.x, normal[3 * l + 1] = n.y, normal[3 * l + 2] = n.z;
            float* out = group_values + kPlaneGroup * l;  // as plane_values (setup.cpp) fills them
            out[kPlaneDepth] = g.z[l];
            out[kPlaneInvW] = inv_w;
            out[kPlaneFirstAttribute] = n.x * inv_w;
            out[kPlaneFirstAttribute + 1] = n.y * inv_w;
            out[kPlaneFirstAttribute + 2] = n.z * inv_w;
        }
        if (world) copy_lanes<3 * sizeof(float)>(world + 3 * i, g.world, lanes);
        copy_lanes<sizeof(StreamVertex)>(screen + i, g.point, lanes);
        if (attr) copy_lanes<3 * sizeof(float)>(attr + 3 * i, normal, lanes);
        copy_lanes<kPlaneGroup * sizeof(float)>(values + kPlaneGroup * i, group_values, lanes);
    }
}

// Vertices [first, last) of a mesh: positions, attributes, plane values.
void vertex_block(const StreamJob& job, const MeshPart& part, size_t first, size_t last) {
    VertexStream& s = *job.s;
    const WorldMesh& mesh = *part.mesh;
    const int stride = s.stride;
    if (job.layout->lit_per_fragment && !part.per_face) return phong_block(job, part, first, last);
    float* world = part.vbase < job.world_viewed ? nullptr : job.world + 3 * part.vbase;
    StreamVertex* points = &s.screen[part.vbase];
    ScreenVertex screen[kVertexBlock];  // z and 1/w for the plane values below; vertex first + i at i
    if (part.per_face)
        transform_block(
            job.m, [&mesh](size_t i) -> const Vec3& { return mesh.positions[mesh.triangles[i / 3][i % 3]]; }, first,
            last, *job.vp, world, points, screen);
    else
        transform_block(
            job.m, [&mesh](size_t i) -> const Vec3& { return mesh.positions[i]; }, first, last, *job.vp, world, points,
            screen);
    float* attr = job.attr + size_t(stride) * part.vbase;  // owned: these attributes are not the mesh's
    if (job.layout->lit_per_fragment) {  // per face: flat_normals
        for (size_t i = first; i < last; ++i) {
            const Vec3 n = face_normal(mesh, i / 3);
            float* a = attr + stride * i;
            a[kAttrPhongNormal] = n.x; a[kAttrPhongNormal + 1] = n.y; a[kAttrPhongNormal + 2] = n.z;
        }
    } else {
        light_vertices(job, part, first, last, attr);
    }
    const size_t values_per_vertex = size_t(kPlaneGroup) * plane_groups(stride);
    float* values = &s.plane_values[values_per_vertex * part.vbase];
    for (size_t i = first; i < last; ++i)
        plane_values(screen[i - first], attr + stride * i, stride, values + values_per_vertex * i);
}

// Triangles [first, last) of a mesh: their material, and their stream vertex indices where the
// mesh is drawn per face (a mesh with shared vertices is read in place, TriangleIndices).
void triangle_block(const StreamJob& job, const MeshPart& part, size_t first, size_t last) {
    VertexStream& s = *job.s;
    const WorldMesh& mesh = *part.mesh;
    if (part.per_face) {
        uint32_t* out = job.triangles + 3 * part.own_base;
        const uint32_t vbase = uint32_t(part.vbase);
        for (size_t t = first; t < last; ++t)
            for (int k = 0; k < 3; ++k) out[3 * t + k] = vbase + uint32_t(3 * t + k);
    }
    if (job.fill_materials)
        std::fill(&s.triangle_material[part.tbase + first], &s.triangle_material[part.tbase] + last,
                  int32_t(mesh.material));
}

}  // namespace

// Fills s, reusing its buffers' capacity from an earlier frame. One job over the pool for the
// whole stream: blocks of vertices and blocks of triangles of every mesh.
void build_vertex_stream(const FrameContext& fc, const std::vector<WorldMesh>& meshes, const AttributeLayout& layout,
                         const Viewport& vp, int threads, VertexStream& s) {
    const Camera& cam = fc.scene->camera;
    const Mat4 view_projection = projection_matrix(cam) * view_matrix(cam);
    StreamJob job{&fc, &layout, &vp, {}, &s};
    for (int i = 0; i < 16; ++i) job.m[i] = float(view_projection.m[i]), s.view_projection[i] = view_projection.m[i];
    s.stride = layout.stride;
    const bool flat = fc.mode == ShadingMode::flat;
    // Three vertices per face: flat shading's, and the flat_normals mistake's on meshes whose
    // vertex normals are not their face normals already (quads and boxes are drawn with theirs).
    auto face_vertices = [&](const WorldMesh& mesh) {
        if (flat) return true;
        if (!fc.flat_normals) return false;
        const Shape& shape = fc.scene->objects[size_t(mesh.object)].shape;
        return std::holds_alternative<Sphere>(shape) || std::holds_alternative<TriangleMesh>(shape);
    };
    // The materials repeat the last frame's when its meshes had the same triangle counts and
    // materials (a renderer drawing one scene frame after frame): on the 1M-triangle frame 4 MB
    // of writes less, and as much read for ownership.
    size_t triangles = 0;
    std::vector<std::pair<size_t, int>> runs(meshes.size());
    for (size_t k = 0; k < meshes.size(); ++k) {
        runs[k] = {meshes[k].triangles.size(), meshes[k].material};
        triangles += meshes[k].triangles.size();
    }
    job.fill_materials = s.triangle_material.size() != triangles || runs != s.material_runs;
    s.triangle_material.resize(triangles);
    s.material_runs = std::move(runs);

    std::vector<MeshPart> parts(meshes.size());
    std::vector<int> first_item(meshes.size() + 1, 0);  // the job's items: each part's blocks in turn
    size_t vertices = 0, own_triangles = 0, first_triangle = 0;
    for (size_t k = 0; k < meshes.size(); ++k) {
        const WorldMesh& mesh = meshes[k];
        MeshPart& part = parts[k];
        part.mesh = &mesh;
        part.per_face = face_vertices(mesh);
        part.face_normals = part.per_face && !flat;
        part.nv = part.per_face ? 3 * mesh.triangles.size() : mesh.positions.size();
        part.normals = mesh.normals.data();
        if (fc.normals_model_matrix) {
            const Mat4& M = fc.scene->objects[size_t(mesh.object)].transform;
            if (!conformal_transform(M)) {
                part.student_normals = model_matrix_normals(M, mesh.normals, !layout.lit_per_fragment);
                part.normals = part.student_normals.data();
            }
        }
        part.vbase = vertices;
        part.tbase = first_triangle;
        part.own_base = own_triangles;
        if (part.per_face) own_triangles += mesh.triangles.size();
        part.vertex_blocks = int((part.nv + kVertexBlock - 1) / kVertexBlock);
        // Triangle blocks only where they have something to write: items that do nothing would
        // still count in each worker's share of the job (base/parallel.h) and unbalance it.
        part.triangle_blocks = part.per_face || job.fill_materials
                                   ? int((mesh.triangles.size() + kTriangleBlock - 1) / kTriangleBlock)
                                   : 0;
        first_item[k + 1] = first_item[k] + part.vertex_blocks + part.triangle_blocks;
        vertices += part.nv;
        first_triangle += mesh.triangles.size();
    }
    s.screen.resize(vertices);
    s.plane_values.resize(size_t(kPlaneGroup) * plane_groups(layout.stride) * vertices);
    // The first mesh's stream vertex i is its vertex i when its vertices are shared, so the
    // stream views its positions (and, lit per fragment with the mesh's own normals, its normals)
    // rather than copy them, and every mesh with shared vertices its indices. The copies are writes, and
    // the stage's writes bound it on two threads (bench/README.md). Every other item is written
    // into the stream's own buffers below.
    static_assert(sizeof(Vec3) == 3 * sizeof(float) && sizeof(meshes[0].triangles[0]) == 3 * sizeof(uint32_t));
    const bool first_shared = !parts.empty() && !parts[0].per_face;
    s.world.view = first_shared ? reinterpret_cast<const float*>(meshes[0].positions.data()) : nullptr;
    s.world.viewed = first_shared ? 3 * parts[0].nv : 0;
    const bool normals_viewed = first_shared && layout.lit_per_fragment && parts[0].normals == meshes[0].normals.data();
    s.attr.view = normals_viewed ? reinterpret_cast<const float*>(meshes[0].normals.data()) : nullptr;
    s.attr.viewed = normals_viewed ? 3 * parts[0].nv : 0;
    s.triangles.own.resize(3 * own_triangles);
    s.triangles.runs.resize(parts.size());
    for (size_t k = 0; k < parts.size(); ++k) {
        const MeshPart& part = parts[k];
        s.triangles.runs[k] = part.per_face
                                  ? IndexRun{part.tbase, s.triangles.own.data() + 3 * part.own_base, 0}
                                  : IndexRun{part.tbase, reinterpret_cast<const uint32_t*>(part.mesh->triangles.data()),
                                             uint32_t(part.vbase)};
    }
    // Owned buffers span the whole stream; their viewed part is never written (nor touched).
    s.world.own.resize(3 * vertices);
    s.attr.own.resize(size_t(s.stride) * vertices);
    job.world = s.world.own.data();
    job.attr = s.attr.own.data();
    job.triangles = s.triangles.own.data();
    job.world_viewed = s.world.viewed / 3;
    job.attr_viewed = s.attr.viewed / 3;

    parallel_for(first_item.back(), threads, [&](int item, int) {
        const size_t k = size_t(std::upper_bound(first_item.begin(), first_item.end(), item) - first_item.begin()) - 1;
        const MeshPart& part = parts[k];
        const int block = item - first_item[k];
        if (block < part.vertex_blocks) {
            const size_t first = size_t(block) * kVertexBlock;
            vertex_block(job, part, first, std::min(part.nv, first + kVertexBlock));
        } else {
            const size_t first = size_t(block - part.vertex_blocks) * kTriangleBlock;
            triangle_block(job, part, first, std::min(part.mesh->triangles.size(), first + kTriangleBlock));
        }
    });
}

}  // namespace phongref
