// Shape -> triangles. Every triangle is counter-clockwise seen from outside, i.e.
// (p1 - p0) x (p2 - p0) points along the outward normal; tessellate_test checks this per shape.
#include "scene/tessellate.h"

#include <cmath>
#include <map>
#include <numbers>
#include <utility>

namespace phongref {
namespace {

// UV sphere as scene.h documents it. Vertex directions
//   d(theta, phi) = (sin theta cos phi, cos theta, sin theta sin phi),
// theta = pi i / rings from the +Y pole (i = 1 .. rings-1 are the latitude rings; the poles are
// single vertices), phi = 2 pi j / segments. Position c + r d, normal d (exact, unit).
// With this parametrisation t_phi x t_theta = d (outward), so a triangle whose second vertex
// steps in +phi and third in +theta from the first is counter-clockwise from outside.
TriangleMesh uv_sphere(const Sphere& s) {
    const int S = s.segments, R = s.rings;
    TriangleMesh m;
    m.positions.reserve(size_t(S) * (R - 1) + 2);
    auto add = [&](Vec3d d) {
        m.positions.push_back(s.center + s.radius * d);
        m.normals.push_back(d);
    };
    add({0, 1, 0});  // north pole, index 0
    for (int i = 1; i < R; ++i) {
        double theta = std::numbers::pi * i / R;
        for (int j = 0; j < S; ++j) {
            double phi = 2 * std::numbers::pi * j / S;
            add({std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi)});
        }
    }
    add({0, -1, 0});  // south pole, last index
    const uint32_t south = uint32_t(m.positions.size() - 1);
    auto ring = [&](int i, int j) { return uint32_t(1 + (i - 1) * S + (j % S)); };  // i in [1, R-1]

    m.triangles.reserve(size_t(2) * S * (R - 1));
    // North fan: pole, then +phi neighbour, then the vertex (the pole lies at -theta of the ring).
    for (int j = 0; j < S; ++j) m.triangles.push_back({0, ring(1, j + 1), ring(1, j)});
    // Bands between latitude rings i (upper) and i+1 (lower): two triangles per quad.
    for (int i = 1; i + 1 < R; ++i)
        for (int j = 0; j < S; ++j) {
            m.triangles.push_back({ring(i, j), ring(i, j + 1), ring(i + 1, j)});
            m.triangles.push_back({ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)});
        }
    // South fan: ring vertex, +phi neighbour, pole (at +theta).
    for (int j = 0; j < S; ++j) m.triangles.push_back({ring(R - 1, j), ring(R - 1, j + 1), south});
    return m;
}

}  // namespace

// The regular icosahedron's 12 vertices are the cyclic permutations of (0, +-1, +-phi), phi the
// golden ratio; each of its 20 faces is split into 4^subdivisions triangles by halving edges, and
// every new vertex is pushed out to the sphere. Shared edges share their midpoints, so the mesh
// is closed and its normals (the exact directions) are continuous.
TriangleMesh icosphere(const Sphere& s, int subdivisions) {
    const double phi = (1 + std::sqrt(5.0)) / 2;
    std::vector<Vec3d> d = {{-1, phi, 0}, {1, phi, 0}, {-1, -phi, 0}, {1, -phi, 0},
                            {0, -1, phi}, {0, 1, phi}, {0, -1, -phi}, {0, 1, -phi},
                            {phi, 0, -1}, {phi, 0, 1}, {-phi, 0, -1}, {-phi, 0, 1}};
    for (Vec3d& v : d) v = normalize(v);
    std::vector<std::array<uint32_t, 3>> faces = {
        {0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
        {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
        {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
    for (int level = 0; level < subdivisions; ++level) {
        std::map<std::pair<uint32_t, uint32_t>, uint32_t> midpoint;
        auto mid = [&](uint32_t a, uint32_t b) {
            const auto key = std::minmax(a, b);
            auto [it, fresh] = midpoint.try_emplace(key, uint32_t(d.size()));
            if (fresh) d.push_back(normalize(d[a] + d[b]));
            return it->second;
        };
        std::vector<std::array<uint32_t, 3>> finer;
        finer.reserve(faces.size() * 4);
        for (const auto& f : faces) {
            const uint32_t ab = mid(f[0], f[1]), bc = mid(f[1], f[2]), ca = mid(f[2], f[0]);
            finer.push_back({f[0], ab, ca});
            finer.push_back({f[1], bc, ab});
            finer.push_back({f[2], ca, bc});
            finer.push_back({ab, bc, ca});
        }
        faces = std::move(finer);
    }
    TriangleMesh m;
    for (const Vec3d& v : d) {
        m.positions.push_back(s.center + s.radius * v);
        m.normals.push_back(v);
    }
    m.triangles = std::move(faces);
    return m;
}

int icosphere_level_matching(const Sphere& s) {
    // Nearest in ratio: |ln(20 4^L / T)| smallest.
    const double uv = 2.0 * s.segments * (s.rings - 1);
    int best = 0;
    for (int level = 1; level <= kMaxIcosphereLevel; ++level)
        if (std::abs(std::log(20 * std::pow(4.0, level) / uv)) < std::abs(std::log(20 * std::pow(4.0, best) / uv))) best = level;
    return best;
}

namespace {

// Rectangle c +- (w/2) u +- (h/2) v with v = n x u, so (u, v, n) is right-handed and the
// corners in the order (-,-), (+,-), (+,+), (-,+) wind counter-clockwise about n.
TriangleMesh quad(const Quad& q) {
    Vec3d n = normalize(q.normal);
    Vec3d u = normalize(q.u - dot(q.u, n) * n);
    Vec3d v = cross(n, u);
    Vec3d a = u * (q.size[0] / 2), b = v * (q.size[1] / 2);
    TriangleMesh m;
    m.positions = {q.center - a - b, q.center + a - b, q.center + a + b, q.center - a + b};
    m.normals = {n, n, n, n};
    m.triangles = {{0, 1, 2}, {0, 2, 3}};
    return m;
}

// Six faces with their own four vertices each (so normals stay flat), every face a quad as above
// with tangents (u, v) chosen so that u x v is the outward axis.
TriangleMesh box(const Box& b) {
    struct Face {
        int axis;
        double sign;
        int u, v;
    };
    // X x Y = Z, Y x Z = X, Z x X = Y, and swapping u and v flips the normal for the minus faces.
    static constexpr Face faces[6] = {{0, +1, 1, 2}, {0, -1, 2, 1}, {1, +1, 2, 0},
                                      {1, -1, 0, 2}, {2, +1, 0, 1}, {2, -1, 1, 0}};
    Vec3d c = (b.min + b.max) * 0.5, h = (b.max - b.min) * 0.5;
    TriangleMesh m;
    for (const Face& f : faces) {
        Vec3d n{0, 0, 0}, du{0, 0, 0}, dv{0, 0, 0};
        n[f.axis] = f.sign;
        du[f.u] = h[f.u];
        dv[f.v] = h[f.v];
        Vec3d fc = c;
        fc[f.axis] += f.sign * h[f.axis];
        uint32_t base = uint32_t(m.positions.size());
        for (Vec3d p : {fc - du - dv, fc + du - dv, fc + du + dv, fc - du + dv}) {
            m.positions.push_back(p);
            m.normals.push_back(n);
        }
        m.triangles.push_back({base, base + 1, base + 2});
        m.triangles.push_back({base, base + 2, base + 3});
    }
    return m;
}

TriangleMesh mesh(const TriangleMesh& in) {
    TriangleMesh m = in;
    if (m.normals.empty()) {
        m.normals = smooth_normals(m.positions, m.triangles);
    } else {
        for (Vec3d& n : m.normals) n = normalize(n);
    }
    return m;
}

}  // namespace

TriangleMesh tessellate(const Shape& shape) {
    return std::visit(
        [](const auto& s) -> TriangleMesh {
            using T = std::decay_t<decltype(s)>;
            if constexpr (std::is_same_v<T, Sphere>) return uv_sphere(s);
            else if constexpr (std::is_same_v<T, Quad>) return quad(s);
            else if constexpr (std::is_same_v<T, Box>) return box(s);
            else return mesh(s);
        },
        shape);
}

// n_v = normalize(sum over triangles touching v of (p1 - p0) x (p2 - p0)); the cross product's
// length is twice the triangle's area, which gives the area weighting for free and makes a
// degenerate (zero-area) triangle contribute exactly nothing.
std::vector<Vec3d> smooth_normals(const std::vector<Vec3d>& positions,
                                  const std::vector<std::array<uint32_t, 3>>& triangles) {
    std::vector<Vec3d> sum(positions.size(), Vec3d{0, 0, 0});
    for (const auto& t : triangles) {
        Vec3d c = cross(positions[t[1]] - positions[t[0]], positions[t[2]] - positions[t[0]]);
        if (!is_finite(c)) continue;
        for (uint32_t i : t) sum[i] += c;
    }
    for (Vec3d& n : sum) {
        double len = length(n);
        // A vertex with no (non-degenerate) triangle gets a fixed up vector instead of 0/0 = NaN.
        n = (len > 0 && std::isfinite(len)) ? n / len : Vec3d{0, 1, 0};
    }
    return sum;
}

std::vector<WorldMesh> tessellate(const Scene& scene) {
    std::vector<WorldMesh> out;
    out.reserve(scene.objects.size());
    for (size_t i = 0; i < scene.objects.size(); ++i) {
        const Object& o = scene.objects[i];
        TriangleMesh m = tessellate(o.shape);
        const Mat4 nm = normal_matrix(o.transform);
        // A mirroring transform (negative determinant) reverses the orientation of every
        // triangle; swap two corners so the winding is counter-clockwise from outside again.
        const bool flip = determinant3(o.transform) < 0;
        WorldMesh w;
        w.object = int(i);
        w.material = o.material;
        w.positions.reserve(m.positions.size());
        w.normals.reserve(m.normals.size());
        for (const Vec3d& p : m.positions) w.positions.push_back(cast<float>(transform_point(o.transform, p)));
        // Normals transform by the inverse transpose (normal_matrix) and are renormalised in double.
        for (const Vec3d& n : m.normals) w.normals.push_back(cast<float>(normalize(transform_vector(nm, n))));
        w.triangles = std::move(m.triangles);
        if (flip)
            for (auto& t : w.triangles) std::swap(t[1], t[2]);
        out.push_back(std::move(w));
    }
    return out;
}

double coverage_depth_range(const Camera& camera, const std::vector<WorldMesh>& meshes) {
    const Vec3d eye = camera.eye, forward = normalize(camera.target - camera.eye);
    double far = camera.near;
    for (const WorldMesh& m : meshes)
        for (const Vec3& p : m.positions) far = std::max(far, dot(cast<double>(p) - eye, forward));
    return std::min(far, camera.far);
}

namespace {

int64_t shape_triangles(const Shape& shape) {
    if (const auto* s = std::get_if<Sphere>(&shape)) return int64_t(2) * s->segments * (s->rings - 1);
    if (std::holds_alternative<Quad>(shape)) return 2;
    if (std::holds_alternative<Box>(shape)) return 12;
    return int64_t(std::get<TriangleMesh>(shape).triangles.size());
}

}  // namespace

int64_t scene_triangle_count(const Scene& scene) {
    int64_t n = 0;
    for (const Object& o : scene.objects) n += shape_triangles(o.shape);
    return n;
}

Expected<bool> check_scene_size(const Scene& scene, const std::string& label) {
    const int64_t n = scene_triangle_count(scene);
    if (n <= kMaxSceneTriangles) return true;
    size_t biggest = 0;
    for (size_t i = 1; i < scene.objects.size(); ++i)
        if (shape_triangles(scene.objects[i].shape) > shape_triangles(scene.objects[biggest].shape)) biggest = i;
    const Object& o = scene.objects[biggest];
    return Error{label + ": the " + std::to_string(scene.objects.size()) + " object(s) tessellate to " + std::to_string(n) +
                 " triangles, more than the limit of " + std::to_string(kMaxSceneTriangles) +
                 " (lower the spheres' segments and rings or the mesh sizes; the largest is object " +
                 std::to_string(biggest) + " " + quote_input(o.name) + " with " + std::to_string(shape_triangles(o.shape)) +
                 ")"};
}

size_t triangle_count(const std::vector<WorldMesh>& meshes) {
    size_t n = 0;
    for (const auto& m : meshes) n += m.triangles.size();
    return n;
}

}  // namespace phongref
