// The vertex stage (raster/vertex_stage.h): positions to clip space and the snapped screen,
// normals or per-vertex lighting into the attributes, and the plane values set-up interpolates.
// Not for: clipping, set-up or binning (raster/setup.cpp).
#include "raster/vertex_stage.h"

#include <algorithm>

#include "base/parallel.h"
#include "scene/camera.h"
#include "render_api/mistakes.h"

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

}  // namespace

// Fills s, reusing its buffers' capacity from an earlier frame.
void build_vertex_stream(const FrameContext& fc, const std::vector<WorldMesh>& meshes, const AttributeLayout& layout,
                         const Viewport& vp, int threads, VertexStream& s) {
    const Camera& cam = fc.scene->camera;
    const Mat4 view_projection = projection_matrix(cam) * view_matrix(cam);
    float m[16];
    for (int i = 0; i < 16; ++i) m[i] = float(view_projection.m[i]), s.view_projection[i] = view_projection.m[i];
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
    size_t vertices = 0, triangles = 0;
    for (const WorldMesh& mesh : meshes) {
        vertices += face_vertices(mesh) ? 3 * mesh.triangles.size() : mesh.positions.size();
        triangles += mesh.triangles.size();
    }
    s.world.resize(3 * vertices);
    s.screen.resize(vertices);
    const size_t values_per_vertex = size_t(kPlaneGroup) * plane_groups(layout.stride);
    s.plane_values.resize(values_per_vertex * vertices);
    s.attr.resize(size_t(s.stride) * vertices);  // every vertex's attributes are written below
    s.triangles.resize(3 * triangles);
    s.triangle_material.resize(triangles);

    size_t vbase = 0, tbase = 0;
    for (const WorldMesh& mesh : meshes) {
        // Positions the vertices of this mesh occupy in the stream: shared for smooth modes,
        // three per face for flat shading (and flat_normals).
        const bool per_face = face_vertices(mesh), face_normals = per_face && !flat;
        const size_t nv = per_face ? 3 * mesh.triangles.size() : mesh.positions.size();
        // The vertex normals the lighting takes: the tessellator's, or the student's under
        // normals_model_matrix.
        const Vec3* normals = mesh.normals.data();
        std::vector<Vec3> student_normals;
        if (fc.normals_model_matrix) {
            const Mat4& M = fc.scene->objects[size_t(mesh.object)].transform;
            if (!conformal_transform(M)) {
                student_normals = model_matrix_normals(M, mesh.normals, !layout.lit_per_fragment);
                normals = student_normals.data();
            }
        }
        auto position_of = [&](size_t i) -> const Vec3& {
            return per_face ? mesh.positions[mesh.triangles[i / 3][i % 3]] : mesh.positions[i];
        };
        // The geometric normal normalize((b - a) x (c - a)) of face t, as flat shading takes it.
        auto face_normal = [&](size_t t) {
            const auto& tri = mesh.triangles[t];
            const Vec3 &a = mesh.positions[tri[0]], &bb = mesh.positions[tri[1]], &c = mesh.positions[tri[2]];
            const Vec3 face = cross(bb - a, c - a);
            const float len = length(face);
            return len > 0 ? face / len : Vec3{0, 0, 0};
        };
        for (size_t t = 0; t < mesh.triangles.size(); ++t) {
            for (int k = 0; k < 3; ++k)
                s.triangles[3 * (tbase + t) + k] = uint32_t(vbase + (per_face ? 3 * t + k : mesh.triangles[t][k]));
            s.triangle_material[tbase + t] = mesh.material;
        }
        constexpr size_t kBlock = 1024;  // ten blocks for the 20k scene's 10k vertices: two threads stay balanced
        const int blocks = int((nv + kBlock - 1) / kBlock);
        parallel_for(blocks, threads, [&](int block, int) {
            const size_t first = block * kBlock, last = std::min(nv, first + kBlock);
            for (size_t i = first; i < last; ++i) {
                const Vec3& p = position_of(i);
                float* w = &s.world[3 * (vbase + i)];
                w[0] = p.x, w[1] = p.y, w[2] = p.z;
                float c[4];
                for (int r = 0; r < 4; ++r) c[r] = m[4 * r] * p.x + m[4 * r + 1] * p.y + m[4 * r + 2] * p.z + m[4 * r + 3];
                s.screen[vbase + i] = screen_vertex(c, vp);
            }
            float* attr = &s.attr[size_t(s.stride) * vbase];
            if (layout.lit_per_fragment && face_normals) {
                for (size_t i = first; i < last; ++i) {
                    float* a = attr + s.stride * i;
                    const Vec3 n = face_normal(i / 3);
                    a[kAttrPhongNormal] = n.x; a[kAttrPhongNormal + 1] = n.y; a[kAttrPhongNormal + 2] = n.z;
                }
            } else if (layout.lit_per_fragment) {
                for (size_t i = first; i < last; ++i) {
                    float* a = attr + s.stride * i;
                    const Vec3& n = normals[i];
                    a[kAttrPhongNormal] = n.x; a[kAttrPhongNormal + 1] = n.y; a[kAttrPhongNormal + 2] = n.z;
                }
            } else {
                // Gouraud: light every vertex; flat: light each face once at its centroid with the
                // face normal, and give its three vertices that one result.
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
                        nn = face_normal(i / 3);
                    } else if (face_normals) {
                        p = position_of(i);  // Gouraud with flat_normals: each face's own vertices
                        nn = face_normal(i / 3);
                    } else {
                        p = mesh.positions[i];
                        nn = normals[i];
                    }
                    b.px[j] = p.x; b.py[j] = p.y; b.pz[j] = p.z;
                    b.nx[j] = nn.x; b.ny[j] = nn.y; b.nz[j] = nn.z;
                }
                view_and_facing(fc, b, 0, n);
                if (fc.fixed_view) fix_view_vector(fc, b, 0, n);
                if (fc.view_from_origin) view_vector_from_origin(b, 0, n);
                light_points(fc, mesh.material, b, 0, n);
                for (int j = 0; j < n; ++j) {
                    float* a = attr + s.stride * (first + j);
                    a[kAttrDiffuse] = b.dr[j]; a[kAttrDiffuse + 1] = b.dg[j]; a[kAttrDiffuse + 2] = b.db[j];
                    a[kAttrSpecular] = b.sr[j]; a[kAttrSpecular + 1] = b.sg[j]; a[kAttrSpecular + 2] = b.sb[j];
                    a[kAttrNormal] = b.nx[j]; a[kAttrNormal + 1] = b.ny[j]; a[kAttrNormal + 2] = b.nz[j];
                    for (int L = 0; L < layout.per_light; ++L)
                        for (int k = 0; k < kPerLightFloats; ++k)
                            a[kAttrPerLight + kPerLightFloats * L + k] = b.light_array(L, k)[j];
                    if (layout.ambient >= 0) {
                        a[layout.ambient] = b.ar[j]; a[layout.ambient + 1] = b.ag[j]; a[layout.ambient + 2] = b.ab[j];
                    }
                }
            }
            for (size_t i = first; i < last; ++i)
                plane_values(s.screen[vbase + i], attr + s.stride * i, s.stride,
                             &s.plane_values[values_per_vertex * (vbase + i)]);
        });
        vbase += nv;
        tbase += mesh.triangles.size();
    }
}

}  // namespace phongref
