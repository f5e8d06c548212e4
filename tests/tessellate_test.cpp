// Tessellation against closed forms: triangle counts, points on the sphere, outward
// counter-clockwise winding, closed surfaces, transformed normals, degenerate input.
#include "scene/tessellate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>

#include "scene/load_scene.h"
#include "support.h"

namespace phongref {
namespace {

// Positions are computed in double from sin/cos of exact multiples of pi/n; each coordinate
// carries a few ulp of error, so |p - c| = r holds to a few ulp of r: 1e-14 relative is ~50 ulp.
constexpr double kOnSphereRel = 1e-14;
// World meshes are float: a unit normal's components carry half an ulp of float (6e-8) each.
constexpr double kFloatUnit = 1e-6;

template <class V>
V face_normal(const V& p0, const V& p1, const V& p2) {
    return cross(p1 - p0, p2 - p0);
}

// Counter-clockwise from outside: the face normal (p1-p0)x(p2-p0) has positive dot with
// every vertex normal of the triangle (the vertex normals point outward).
template <class Mesh>
void expect_ccw_from_outside(const Mesh& m, const std::string& what) {
    size_t bad = 0;
    for (size_t t = 0; t < m.triangles.size(); ++t) {
        const auto& tri = m.triangles[t];
        auto fn = face_normal(m.positions[tri[0]], m.positions[tri[1]], m.positions[tri[2]]);
        for (uint32_t i : tri)
            if (!(dot(fn, m.normals[i]) > 0)) {
                if (bad++ < 5) ADD_FAILURE() << what << ": triangle " << t << " is not counter-clockwise from outside";
            }
    }
    EXPECT_EQ(bad, 0u) << what;
}

// Divergence theorem: for a closed surface wound outward, V = sum over triangles of p0.(p1 x p2) / 6.
template <class Mesh>
double signed_volume(const Mesh& m) {
    double v = 0;
    for (const auto& t : m.triangles) {
        auto p0 = cast<double>(m.positions[t[0]]), p1 = cast<double>(m.positions[t[1]]), p2 = cast<double>(m.positions[t[2]]);
        v += dot(p0, cross(p1, p2)) / 6;
    }
    return v;
}

// Closed and consistently oriented: every directed edge (a, b) occurs exactly once and its
// reverse (b, a) exactly once too. Vertices are identified by exact position (so unshared box
// corners count as the same point).
template <class Mesh>
void expect_closed(const Mesh& m, const std::string& what) {
    using P = std::array<double, 3>;
    auto key = [&](uint32_t i) { return P{double(m.positions[i].x), double(m.positions[i].y), double(m.positions[i].z)}; };
    std::map<std::pair<P, P>, int> directed;
    for (const auto& t : m.triangles)
        for (int k = 0; k < 3; ++k) ++directed[{key(t[k]), key(t[(k + 1) % 3])}];
    for (const auto& [edge, count] : directed) {
        EXPECT_EQ(count, 1) << what << ": a directed edge is used " << count << " times";
        auto rev = directed.find({edge.second, edge.first});
        EXPECT_TRUE(rev != directed.end() && rev->second == 1) << what << ": an edge has no opposite partner";
    }
    EXPECT_EQ(directed.size(), m.triangles.size() * 3);
}

TEST(Tessellate, SphereCountsFollowTheFormula) {
    for (auto [s, r] : std::initializer_list<std::pair<int, int>>{{3, 2}, {4, 3}, {12, 6}, {64, 32}, {142, 71}}) {
        TriangleMesh m = tessellate(Shape{Sphere{{0, 0, 0}, 1, s, r}});
        EXPECT_EQ(m.triangles.size(), size_t(2) * s * (r - 1)) << s << "x" << r;
        // Two poles plus `segments` vertices on each of the rings - 1 latitude circles.
        EXPECT_EQ(m.positions.size(), size_t(2) + size_t(s) * (r - 1)) << s << "x" << r;
        EXPECT_EQ(m.normals.size(), m.positions.size());
    }
    EXPECT_EQ(tessellate(Shape{Sphere{{0, 0, 0}, 1, 142, 71}}).triangles.size(), 19880u);
}

TEST(Tessellate, BenchmarkScenesHaveTheDocumentedTriangleCounts) {
    auto small = load_scene_file(test::source_dir() + "/reference_scenes/bench/sphere.json");
    ASSERT_TRUE(small) << small.error().message;
    auto meshes = tessellate(*small);
    ASSERT_EQ(meshes.size(), 2u);
    EXPECT_EQ(meshes[0].triangles.size(), 19880u);
    EXPECT_EQ(triangle_count(meshes), 19880u + 2u);  // plus the ground quad

    // The 1M scene: check the formula on the loaded parameters, then build it once.
    auto big = load_scene_file(test::source_dir() + "/reference_scenes/bench/sphere_1m.json");
    ASSERT_TRUE(big) << big.error().message;
    const Sphere& s = std::get<Sphere>(big->objects.at(0).shape);
    EXPECT_EQ(2 * s.segments * (s.rings - 1), 1000000);
    EXPECT_EQ(tessellate(big->objects[0].shape).triangles.size(), 1000000u);
}

TEST(Tessellate, SphereVerticesLieOnTheSphereWithExactNormals) {
    const Sphere sphere{{1, -2, 3}, 2.5, 24, 13};
    TriangleMesh m = tessellate(Shape{sphere});
    for (size_t i = 0; i < m.positions.size(); ++i) {
        Vec3d d = m.positions[i] - sphere.center;
        EXPECT_NEAR(length(d), sphere.radius, kOnSphereRel * sphere.radius) << "vertex " << i;
        Vec3d expected = d / sphere.radius;
        EXPECT_NEAR(m.normals[i].x, expected.x, kOnSphereRel) << "vertex " << i;
        EXPECT_NEAR(m.normals[i].y, expected.y, kOnSphereRel) << "vertex " << i;
        EXPECT_NEAR(m.normals[i].z, expected.z, kOnSphereRel) << "vertex " << i;
    }
    // The poles are on the object +Y axis.
    EXPECT_EQ(m.positions.front(), (sphere.center + Vec3d{0, sphere.radius, 0}));
    EXPECT_EQ(m.positions.back(), (sphere.center - Vec3d{0, sphere.radius, 0}));
    // Latitude ring i sits at height r cos(pi i / rings).
    for (int j = 0; j < sphere.segments; ++j)
        EXPECT_NEAR(m.positions[1 + j].y - sphere.center.y, sphere.radius * std::cos(std::numbers::pi / sphere.rings), 1e-14);
}

TEST(Tessellate, SphereIsClosedAndWoundOutward) {
    for (auto [s, r] : std::initializer_list<std::pair<int, int>>{{3, 2}, {5, 4}, {12, 6}, {64, 32}}) {
        const std::string what = "sphere " + std::to_string(s) + "x" + std::to_string(r);
        TriangleMesh m = tessellate(Shape{Sphere{{0.5, 0, -1}, 1.5, s, r}});
        expect_ccw_from_outside(m, what);
        expect_closed(m, what);
        // An inscribed polyhedron: positive (outward) volume, below the sphere's 4/3 pi r^3.
        double v = signed_volume(m);
        EXPECT_GT(v, 0) << what;
        EXPECT_LT(v, 4.0 / 3.0 * std::numbers::pi * 1.5 * 1.5 * 1.5) << what;
    }
}

// The icosphere: 20 * 4^L triangles, closed and wound outward, vertices on the sphere with their
// exact directions as normals, and its volume approaching the sphere's from below. An inscribed
// polyhedron whose edges halve at each level loses volume as the square of the edge length, so
// the deficit falls by 4 per level in the limit (3.5 to 4.5 allowed from level 2, where the
// projection of midpoints onto the sphere has settled the edge lengths to within 10%).
TEST(Tessellate, IcosphereIsClosedOnTheSphereAndConverges) {
    const Sphere sphere{{0.5, -1, 2}, 1.5, 8, 4};
    const double exact = 4.0 / 3.0 * std::numbers::pi * 1.5 * 1.5 * 1.5;
    double last_deficit = 0;
    for (int level = 0; level <= 5; ++level) {
        const std::string what = "icosphere level " + std::to_string(level);
        const TriangleMesh m = icosphere(sphere, level);
        EXPECT_EQ(m.triangles.size(), size_t(20) << (2 * level)) << what;
        // Euler: V - E + F = 2 with E = 3F / 2.
        EXPECT_EQ(m.positions.size(), m.triangles.size() / 2 + 2) << what;
        expect_ccw_from_outside(m, what);
        expect_closed(m, what);
        for (size_t i = 0; i < m.positions.size(); ++i) {
            const Vec3d d = m.positions[i] - sphere.center;
            EXPECT_NEAR(length(d), sphere.radius, kOnSphereRel * sphere.radius) << what;
            EXPECT_NEAR(length(m.normals[i] - d / sphere.radius), 0, kOnSphereRel) << what;
        }
        const double deficit = exact - signed_volume(m);
        EXPECT_GT(deficit, 0) << what;
        if (level >= 2) {
            EXPECT_GT(last_deficit / deficit, 3.5) << what;
            EXPECT_LT(last_deficit / deficit, 4.5) << what;
        }
        last_deficit = deficit;
    }
    // Nearest in ratio: 8 x 4 is 48 triangles (level 1: 80; level 0: 20, 2.4x off against 1.7x),
    // 64 x 32 is 3968 (level 4: 5120, 1.29x; level 3: 1280, 3.1x), 10 x 5 is 80 (level 1 exactly).
    EXPECT_EQ(icosphere_level_matching(sphere), 1);
    EXPECT_EQ(icosphere_level_matching(Sphere{{0, 0, 0}, 1, 64, 32}), 4);
    EXPECT_EQ(icosphere_level_matching(Sphere{{0, 0, 0}, 1, 10, 5}), 1);
}

TEST(Tessellate, QuadIsTwoTrianglesWithTheGivenFrame) {
    const Quad q{{1, 2, 3}, {0, 0, 1}, {0, 1, 0}, {4, 2}};  // u = +Y, so v = n x u = -X
    TriangleMesh m = tessellate(Shape{q});
    ASSERT_EQ(m.triangles.size(), 2u);
    ASSERT_EQ(m.positions.size(), 4u);
    for (const Vec3d& n : m.normals) EXPECT_EQ(n, (Vec3d{0, 0, 1}));
    expect_ccw_from_outside(m, "quad");
    // Corners c +- 2 u +- 1 v: x in {0, 2}, y in {0, 4}, z = 3.
    for (const Vec3d& p : m.positions) {
        EXPECT_TRUE(p.x == 0 || p.x == 2) << p.x;
        EXPECT_TRUE(p.y == 0 || p.y == 4) << p.y;
        EXPECT_EQ(p.z, 3);
    }
    double area = 0;
    for (const auto& t : m.triangles) area += length(face_normal(m.positions[t[0]], m.positions[t[1]], m.positions[t[2]])) / 2;
    EXPECT_DOUBLE_EQ(area, 8);
}

TEST(Tessellate, BoxIsClosedWithFlatOutwardFaces) {
    const Box b{{-1, 0, 2}, {3, 0.5, 5}};
    TriangleMesh m = tessellate(Shape{b});
    EXPECT_EQ(m.triangles.size(), 12u);
    EXPECT_EQ(m.positions.size(), 24u);  // four unshared corners per face
    expect_ccw_from_outside(m, "box");
    expect_closed(m, "box");
    EXPECT_DOUBLE_EQ(signed_volume(m), 4 * 0.5 * 3);
    // Each vertex normal is the unit axis of its face, and all three corners of a triangle share it.
    for (const auto& t : m.triangles) {
        Vec3d n = m.normals[t[0]];
        EXPECT_EQ(std::abs(n.x) + std::abs(n.y) + std::abs(n.z), 1);
        EXPECT_EQ(m.normals[t[1]], n);
        EXPECT_EQ(m.normals[t[2]], n);
        Vec3d fn = normalize(face_normal(m.positions[t[0]], m.positions[t[1]], m.positions[t[2]]));
        EXPECT_NEAR(dot(fn, n), 1, 1e-15);
    }
}

TEST(Tessellate, SmoothNormalsAreAreaWeighted) {
    // Triangle A has normal +z and area 1; B has normal +x and area 3; they share the edge
    // v0-v1, so n(v0) = normalize(2 (0,0,1) + 6 (1,0,0)) = (3, 0, 1) / sqrt(10).
    std::vector<Vec3d> p = {{0, 0, 0}, {0, 1, 0}, {2, 0, 0}, {0, 0, 6}};
    std::vector<std::array<uint32_t, 3>> t = {{0, 2, 1}, {0, 1, 3}};
    auto n = smooth_normals(p, t);
    const double s = std::sqrt(10.0);
    EXPECT_NEAR(n[0].x, 3 / s, 1e-15);
    EXPECT_NEAR(n[0].y, 0, 1e-15);
    EXPECT_NEAR(n[0].z, 1 / s, 1e-15);
    EXPECT_EQ(n[2], (Vec3d{0, 0, 1}));
    EXPECT_EQ(n[3], (Vec3d{1, 0, 0}));
}

TEST(Tessellate, SmoothNormalsIgnoreDegenerateTriangles) {
    // A unit square in z = 0 plus a zero-area sliver (collinear points) and a triangle that
    // repeats one vertex; vertex 5 is touched only by degenerate triangles.
    std::vector<Vec3d> p = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {2, 0, 0}, {3, 3, 3}};
    std::vector<std::array<uint32_t, 3>> t = {{0, 1, 2}, {0, 2, 3}, {0, 1, 4}, {5, 5, 2}};
    auto n = smooth_normals(p, t);
    ASSERT_EQ(n.size(), p.size());
    for (size_t i = 0; i < 4; ++i) EXPECT_EQ(n[i], (Vec3d{0, 0, 1})) << i;
    for (const Vec3d& v : n) EXPECT_TRUE(is_finite(v));
    EXPECT_EQ(n[4], (Vec3d{0, 1, 0}));  // only in the sliver
    EXPECT_EQ(n[5], (Vec3d{0, 1, 0}));  // only in the repeated-vertex triangle
}

TEST(Tessellate, MeshKeepsGivenNormalsAndComputesMissingOnes) {
    TriangleMesh given;
    given.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    given.normals = {{0, 0, 2}, {0, 1, 1}, {0, 0, 1}};
    given.triangles = {{0, 1, 2}};
    TriangleMesh m = tessellate(Shape{given});
    EXPECT_EQ(m.triangles, given.triangles);
    EXPECT_EQ(m.normals[0], (Vec3d{0, 0, 1}));
    EXPECT_NEAR(m.normals[1].y, std::sqrt(0.5), 1e-15);
    given.normals.clear();
    m = tessellate(Shape{given});
    ASSERT_EQ(m.normals.size(), 3u);
    for (const Vec3d& n : m.normals) EXPECT_EQ(n, (Vec3d{0, 0, 1}));
}

Scene one_object_scene(Shape shape, Mat4 transform) {
    Scene s;
    s.materials.push_back(Material{});
    s.materials.push_back(Material{});
    s.objects.push_back(Object{"thing", std::move(shape), 1, transform});
    return s;
}

TEST(Tessellate, MirroringTransformKeepsOutwardWinding) {
    for (const Mat4& mirror : {scale({-1, 1, 1}), scale({1, 1, -2}), rotate({1, 2, 3}, 40) * scale({2, -1, 0.5})}) {
        ASSERT_LT(determinant3(mirror), 0);
        for (const Shape& shape : {Shape{Sphere{{0, 0, 0}, 1, 16, 8}}, Shape{Box{}}}) {
            auto meshes = tessellate(one_object_scene(shape, mirror));
            ASSERT_EQ(meshes.size(), 1u);
            expect_ccw_from_outside(meshes[0], "mirrored shape");
            EXPECT_GT(signed_volume(meshes[0]), 0);
        }
    }
}

TEST(Tessellate, NormalsTransformByTheInverseTranspose) {
    // The unit sphere scaled by (2, 1, 1) is the ellipsoid x^2/4 + y^2 + z^2 = 1, whose normal
    // at (x, y, z) is the gradient direction (x/4, y, z), not the scaled sphere normal (2x, y, z).
    Mat4 t = translate({0, 1, 0}) * scale({2, 1, 1});
    auto meshes = tessellate(one_object_scene(Sphere{{0, 0, 0}, 1, 32, 16}, t));
    ASSERT_EQ(meshes.size(), 1u);
    const WorldMesh& w = meshes[0];
    EXPECT_EQ(w.object, 0);
    EXPECT_EQ(w.material, 1);
    for (size_t i = 0; i < w.positions.size(); ++i) {
        Vec3d p = cast<double>(w.positions[i]) - Vec3d{0, 1, 0};
        Vec3d expected = normalize(Vec3d{p.x / 4, p.y, p.z});
        Vec3d n = cast<double>(w.normals[i]);
        EXPECT_NEAR(length(n), 1, kFloatUnit);
        EXPECT_NEAR(n.x, expected.x, kFloatUnit) << i;
        EXPECT_NEAR(n.y, expected.y, kFloatUnit) << i;
        EXPECT_NEAR(n.z, expected.z, kFloatUnit) << i;
    }
    expect_ccw_from_outside(w, "scaled sphere");
}

TEST(Tessellate, EveryReferenceSceneTessellatesOutward) {
    for (const char* name : {"shading_flat", "two_lights", "directional_light", "obj_mesh", "orthographic_box", "phong_vs_blinn"}) {
        auto s = load_scene_file(test::source_dir() + "/reference_scenes/" + name + ".json");
        ASSERT_TRUE(s) << s.error().message;
        auto meshes = tessellate(*s);
        ASSERT_EQ(meshes.size(), s->objects.size()) << name;
        for (const WorldMesh& w : meshes) {
            EXPECT_EQ(w.normals.size(), w.positions.size());
            expect_ccw_from_outside(w, name);
        }
    }
}

Expected<Scene> scene_with_mesh(const std::string& file) {
    const std::string text = R"({"image": {"width": 8, "height": 8},
        "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 45},
        "materials": {"m": {"kd": 0.5}},
        "objects": [{"type": "obj", "file": ")" + file + R"("}]})";
    return load_scene_text(text, "mesh.json", test::source_dir() + "/reference_scenes");
}

TEST(Tessellate, SpotMeshLoadsWithComputedNormals) {
    auto s = scene_with_mesh("meshes/spot.obj");
    ASSERT_TRUE(s) << s.error().message;
    const TriangleMesh& m = std::get<TriangleMesh>(s->objects[0].shape);
    EXPECT_EQ(m.triangles.size(), 5856u);
    EXPECT_EQ(m.positions.size(), 2930u);  // texture seams do not split vertices: keyed by position
    EXPECT_TRUE(m.normals.empty());
    auto meshes = tessellate(*s);
    const WorldMesh& w = meshes.at(0);
    ASSERT_EQ(w.normals.size(), w.positions.size());
    for (const Vec3& n : w.normals) EXPECT_NEAR(length(cast<double>(n)), 1, kFloatUnit);
    // spot is closed and manifold, so the outward winding shows as positive volume.
    EXPECT_GT(signed_volume(w), 0);
    expect_closed(m, "spot");
}

TEST(Tessellate, SuzanneQuadsAreTriangulatedWithFileNormals) {
    auto s = scene_with_mesh("meshes/suzanne.obj");
    ASSERT_TRUE(s) << s.error().message;
    const TriangleMesh& m = std::get<TriangleMesh>(s->objects[0].shape);
    EXPECT_EQ(m.triangles.size(), 968u);  // 468 quads x 2 + 32 triangles
    ASSERT_EQ(m.normals.size(), m.positions.size());
    for (const Vec3d& n : m.normals) EXPECT_NEAR(length(n), 1, 1e-12);
    auto meshes = tessellate(*s);
    EXPECT_EQ(triangle_count(meshes), 968u);
}

}  // namespace
}  // namespace phongref
