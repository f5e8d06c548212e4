// Turns the scene's objects into world-space triangle meshes: the exact vertices, normals and
// triangles that the rasteriser draws and that the exporters write out. Not for: clipping,
// projection or anything per pixel.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "base/error.h"
#include "scene/scene.h"

namespace phongref {

struct WorldMesh {
    int object = 0;    // index into Scene::objects
    int material = 0;  // index into Scene::materials
    std::vector<Vec3> positions;  // world space
    std::vector<Vec3> normals;    // world space, unit, one per position
    std::vector<std::array<uint32_t, 3>> triangles;  // counter-clockwise seen from outside
};

// Object-space tessellation of one shape (normals unit; computed where the shape has none).
TriangleMesh tessellate(const Shape& shape);
// The sphere as an icosphere instead of its UV tessellation: the icosahedron with each face split
// into 4^subdivisions triangles (20 * 4^subdivisions in all), vertices on the sphere, normals the
// exact directions. What a student may draw where an assignment allows it (docs/grading.md).
TriangleMesh icosphere(const Sphere& sphere, int subdivisions);
inline constexpr int kMaxIcosphereLevel = 8;  // 1,310,720 triangles
// The level whose triangle count is nearest, in ratio, the sphere's UV tessellation's.
int icosphere_level_matching(const Sphere& sphere);
// Area-weighted smooth vertex normals; degenerate triangles contribute nothing, and a vertex
// touched only by degenerate triangles gets (0, 1, 0) rather than NaN.
std::vector<Vec3d> smooth_normals(const std::vector<Vec3d>& positions,
                                  const std::vector<std::array<uint32_t, 3>>& triangles);
// Every object of the scene in world space, in scene order.
std::vector<WorldMesh> tessellate(const Scene& scene);
size_t triangle_count(const std::vector<WorldMesh>& meshes);

// The most triangles a scene may tessellate to (docs/cli.md, "Limits"): 2^25, one sphere at the
// loader's largest tessellation (2 * 4096 * 4095 = 33,546,240) and no more. Measured at one such
// sphere (2 shared cores): `info` peaks at 1.6 GB, `render` at 3.0 GB, `export --to
// blender` at 4.5 GB, so every command's memory stays below 8 GiB; eight such spheres in a 1.2 KB
// scene asked for 268M triangles and ended in std::bad_alloc.
inline constexpr int64_t kMaxSceneTriangles = int64_t(1) << 25;
// Triangles tessellate(scene) will make, counted from the shapes without tessellating any.
int64_t scene_triangle_count(const Scene& scene);
// Error "<label>: the objects tessellate to N triangles, more than the limit of M (lower ...)"
// naming the objects with the most triangles; what every command checks before tessellating.
Expected<bool> check_scene_size(const Scene& scene, const std::string& label);

// The eye-space depth (along the view axis, as phongref's depth pass) up to which the exporters'
// coverage passes encode depth in their blue channel as depth / range: the farthest vertex, at
// most the far plane, at least the near plane. What a renderer shows lies in [0, range].
double coverage_depth_range(const Camera& camera, const std::vector<WorldMesh>& meshes);

}  // namespace phongref
