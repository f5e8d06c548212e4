// The scene model every stage shares: camera, lights, materials and objects, as loaded from a
// scene file and validated. Plain data only; no rendering, no file formats.
// Units: positions in world units, angles in degrees, colours linear RGB. Right-handed, +Y up.
#pragma once
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "math/vec.h"

namespace phongref {

// Largest image the loader accepts (per side, and in total samples after --aa), so that
// a typo such as 192000 fails at load time instead of asking for tens of GB; also keeps
// fixed-point screen coordinates well inside the 64-bit edge-function bound (raster/setup.h).
inline constexpr int kMaxImageSide = 16384;
inline constexpr int64_t kMaxImagePixels = int64_t(1) << 26;  // 67M samples, 0.8 GB of float RGB+depth
// The float images of one render (colour and the passes asked for, per pixel): 8 GiB.
inline constexpr int64_t kMaxRenderBytes = int64_t(8) << 30;

struct PerspectiveCamera {
    double fov_y = 45;  // vertical field of view in degrees, in (0, 180)
    friend bool operator==(const PerspectiveCamera&, const PerspectiveCamera&) = default;
};
struct OrthographicCamera {
    double height = 2;  // height of the view volume in world units
    friend bool operator==(const OrthographicCamera&, const OrthographicCamera&) = default;
};

struct Camera {
    Vec3d eye{0, 0, 5}, target{0, 0, 0}, up{0, 1, 0};
    std::variant<PerspectiveCamera, OrthographicCamera> projection = PerspectiveCamera{};
    double near = 0.1, far = 1000;
    int width = 512, height = 512;
    friend bool operator==(const Camera&, const Camera&) = default;
};

// OpenGL attenuation att = 1 / (a + b d + c d^2).
struct Attenuation {
    double a = 1, b = 0, c = 0;
    bool is_none() const { return a == 1 && b == 0 && c == 0; }
    friend bool operator==(const Attenuation&, const Attenuation&) = default;
};

// Each light carries its 3x3 colour matrix L_i (docs/shading.md) as three RGB rows La, Ld, Ls.
struct LightColours {
    Rgbd La{0, 0, 0}, Ld{1, 1, 1}, Ls{1, 1, 1};
    friend bool operator==(const LightColours&, const LightColours&) = default;
};
struct PointLight {
    Vec3d position;
    Attenuation attenuation;
    friend bool operator==(const PointLight&, const PointLight&) = default;
};
struct DirectionalLight {
    Vec3d direction{0, -1, 0};  // unit; the direction the light travels, so l = -direction
    friend bool operator==(const DirectionalLight&, const DirectionalLight&) = default;
};
struct SpotLight {
    Vec3d position;
    Vec3d direction{0, -1, 0};  // unit spot axis s, pointing away from the light
    double cutoff = 30;         // half-angle in degrees, in (0, 90]
    double exponent = 0;        // spot = max(-l.s, 0)^exponent inside the cone
    Attenuation attenuation;
    friend bool operator==(const SpotLight&, const SpotLight&) = default;
};
using LightKind = std::variant<PointLight, DirectionalLight, SpotLight>;
struct Light {
    std::string name;
    LightKind kind;
    LightColours colours;
    friend bool operator==(const Light&, const Light&) = default;
};

enum class SpecularModel { phong, blinn_phong };

struct Material {
    std::string name;
    Rgbd ka{0, 0, 0}, kd{0, 0, 0}, ks{0, 0, 0}, ke{0, 0, 0};
    double shininess = 1;  // alpha >= 0
    SpecularModel model = SpecularModel::blinn_phong;
    friend bool operator==(const Material&, const Material&) = default;
};

enum class ShadingMode { flat, gouraud, phong };

// Geometry in object space; the object's transform takes it to world space.
struct Sphere {
    Vec3d center{0, 0, 0};
    double radius = 1;
    // UV tessellation for the rasteriser: `segments` slices around the polar (object +Y) axis
    // and `rings` stacks from pole to pole, the pole stacks as triangle fans, so
    // triangles = 2 * segments * (rings - 1). 142 x 71 gives the benchmark's 19,880.
    int segments = 64;
    int rings = 32;
    friend bool operator==(const Sphere&, const Sphere&) = default;
};
// A finite plane: the rectangle centred on `center`, with unit normal `normal`, edge lengths
// size[0] along `u` and size[1] along normal x u. Two triangles for the rasteriser.
struct Quad {
    Vec3d center{0, 0, 0}, normal{0, 1, 0}, u{1, 0, 0};
    double size[2] = {1, 1};
    friend bool operator==(const Quad&, const Quad&) = default;
};
struct Box {
    Vec3d min{-0.5, -0.5, -0.5}, max{0.5, 0.5, 0.5};
    friend bool operator==(const Box&, const Box&) = default;
};
// Inline or loaded triangle mesh. normals either empty (computed: area-weighted smooth
// normals, degenerate faces contribute nothing) or one per position.
struct TriangleMesh {
    std::vector<Vec3d> positions;
    std::vector<Vec3d> normals;
    std::vector<std::array<uint32_t, 3>> triangles;
    std::string source;  // file the mesh came from, empty for inline meshes
    friend bool operator==(const TriangleMesh&, const TriangleMesh&) = default;
};
using Shape = std::variant<Sphere, Quad, Box, TriangleMesh>;

struct Object {
    std::string name;
    Shape shape;
    int material = 0;  // index into Scene::materials
    Mat4 transform;    // object to world
    friend bool operator==(const Object&, const Object&) = default;
};

// Per-scene cross-validation thresholds (optional "crossval" block). Unset means the default.
struct CrossvalThresholds {
    std::optional<double> rmse, max_abs, falloff_rel, highlight_px, highlight_width_rel, pixel_share;
    friend bool operator==(const CrossvalThresholds&, const CrossvalThresholds&) = default;
};

// The crossval block's fields, listed once: the key in a scene file and the member it sets. The
// loader, the writer (write_scene.h, and so the OBJ sidecar) and the cross-validation's
// apply_scene_thresholds all walk this table, so a new threshold is one row here.
struct CrossvalThresholdField {
    const char* key;
    std::optional<double> CrossvalThresholds::*member;
};
inline constexpr CrossvalThresholdField kCrossvalThresholdFields[] = {
    {"rmse", &CrossvalThresholds::rmse},
    {"max_abs", &CrossvalThresholds::max_abs},
    {"falloff_rel", &CrossvalThresholds::falloff_rel},
    {"highlight_px", &CrossvalThresholds::highlight_px},
    {"highlight_width_rel", &CrossvalThresholds::highlight_width_rel},
    {"pixel_share", &CrossvalThresholds::pixel_share},
};

struct Scene {
    std::string description;
    Camera camera;
    Rgbd ambient{0, 0, 0};  // La_global
    std::vector<Light> lights;
    std::vector<Material> materials;
    std::vector<Object> objects;
    ShadingMode shading = ShadingMode::phong;
    bool two_sided = true;  // false: one-sided shading with back-face culling
    CrossvalThresholds crossval;
    friend bool operator==(const Scene&, const Scene&) = default;
};

}  // namespace phongref
