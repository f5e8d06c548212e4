// Real files nobody here wrote: Blender 3.4 builds a scene (a camera at a non-trivial
// pose, a point, a spot and a sun light, Suzanne and a UV sphere with Principled BSDF materials, a
// parented, rotated and non-uniformly scaled child) and exports it with its own glTF (.glb and
// .gltf + .bin) and OBJ exporters (tests/blender/build_and_export.py). phongref imports the files;
// the camera, the lights and the object transforms must match what Blender reports through bpy to
// 1e-5, and the scene must render and cross-validate against Blender in exact mode.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>

#include "crossval/subprocess.h"
#include "scene/import_scene.h"
#include "scene/tessellate.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// 1e-5: the tolerance. Blender holds its matrices in 32-bit floats (7 significant digits)
// and the exporters write floats, so values of magnitude ~10 carry ~1e-6 of rounding.
constexpr double kTolerance = 1e-5;

struct Exported {
    std::string dir;
    json facts;
};

const Exported& exported() {
    static const Exported e = [] {
        Exported x;
        x.dir = test::make_temp_dir("blender-files");
        const std::string blender = find_on_path("blender");
        const auto r = test::run("cd '" + x.dir + "' && HOME='" + x.dir + "' '" + blender +
                                 "' -b --factory-startup -noaudio --python-exit-code 1 --python '" + test::source_dir() +
                                 "/tests/blender/build_and_export.py' -- '" + x.dir + "'");
        if (r.exit_code != 0) throw std::runtime_error("Blender failed:\n" + r.output);
        x.facts = json::parse(test::read_text(x.dir + "/facts.json"));
        return x;
    }();
    return e;
}

// Blender is +Z up, glTF and Blender's OBJ export +Y up: (x, y, z) -> (x, z, -y).
Vec3d to_y_up(Vec3d b) { return {b.x, b.z, -b.y}; }
Vec3d column(const json& m, int c) { return {m[0][c].get<double>(), m[1][c].get<double>(), m[2][c].get<double>()}; }

void expect_near(Vec3d got, Vec3d want, const std::string& what) {
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(got[i], want[i], kTolerance) << what << " component " << i;
}

const Object* object_named(const Scene& s, const std::string& name) {
    for (const Object& o : s.objects)
        if (o.name == name) return &o;
    return nullptr;
}
const Light* light_named(const Scene& s, const std::string& name) {
    for (const Light& l : s.lights)
        if (l.name == name) return &l;
    return nullptr;
}

class BlenderGltf : public ::testing::TestWithParam<const char*> {};

TEST_P(BlenderGltf, CameraLightsAndTransformsMatchBpy) {
    const Exported& x = exported();
    auto imported = import_scene(x.dir + "/" + GetParam());
    ASSERT_TRUE(imported) << imported.error().message;
    const Scene& s = imported->scene;
    const json& f = x.facts;

    // Camera: eye, view direction, up, vertical field of view (Blender's own rule for the
    // landscape render: sensor fit AUTO spans the width).
    const json& cm = f["camera"]["matrix_world"];
    expect_near(s.camera.eye, to_y_up(column(cm, 3)), "camera eye");
    expect_near(normalize(s.camera.target - s.camera.eye), to_y_up(normalize(-column(cm, 2))), "camera direction");
    expect_near(s.camera.up, to_y_up(normalize(column(cm, 1))), "camera up");
    ASSERT_TRUE(std::holds_alternative<PerspectiveCamera>(s.camera.projection));
    EXPECT_NEAR(std::get<PerspectiveCamera>(s.camera.projection).fov_y, f["camera"]["yfov"].get<double>() * 180 / M_PI, kTolerance);
    EXPECT_NEAR(double(s.camera.width) / s.camera.height, 320.0 / 240.0, 1.0 / s.camera.height);

    // Lights: positions, directions, cone, and the intensity Blender holds (docs/convert.md:
    // colour * W / (4 pi^2) for point and spot, colour * strength / pi for a sun).
    for (const auto& [name, l] : f["lights"].items()) {
        const Light* p = light_named(s, name);
        ASSERT_NE(p, nullptr) << name;
        const json& m = l["matrix_world"];
        const Vec3d axis = to_y_up(normalize(-column(m, 2)));
        const std::string type = l["type"];
        const double energy = l["energy"].get<double>();
        const double k = type == "SUN" ? energy / M_PI : energy / (4 * M_PI * M_PI);
        for (int c = 0; c < 3; ++c) {
            EXPECT_NEAR(p->colours.Ld[c], l["color"][c].get<double>() * k, kTolerance * p->colours.Ld[c]) << name << " Ld";
            EXPECT_EQ(p->colours.Ld[c], p->colours.Ls[c]) << name;
        }
        if (type == "POINT") {
            ASSERT_TRUE(std::holds_alternative<PointLight>(p->kind)) << name;
            expect_near(std::get<PointLight>(p->kind).position, to_y_up(column(m, 3)), name + " position");
        } else if (type == "SPOT") {
            ASSERT_TRUE(std::holds_alternative<SpotLight>(p->kind)) << name;
            const SpotLight& sp = std::get<SpotLight>(p->kind);
            expect_near(sp.position, to_y_up(column(m, 3)), name + " position");
            expect_near(sp.direction, axis, name + " direction");
            EXPECT_NEAR(sp.cutoff, l["spot_size"].get<double>() / 2 * 180 / M_PI, kTolerance) << name;
        } else {
            ASSERT_TRUE(std::holds_alternative<DirectionalLight>(p->kind)) << name;
            expect_near(std::get<DirectionalLight>(p->kind).direction, axis, name + " direction");
        }
    }

    // Objects: the world transform (Y-up) of each, its triangles and its world bounding box.
    for (const auto& [name, o] : f["objects"].items()) {
        const Object* p = object_named(s, name);
        ASSERT_NE(p, nullptr) << name;
        const json& m = o["matrix_world"];
        // M_gltf = C M_blender C^T with C the axis change: columns map like vectors, the
        // translation like a point.
        for (int c = 0; c < 3; ++c) {
            const Vec3d want = to_y_up(column(m, c == 0 ? 0 : c == 1 ? 2 : 1)) * (c == 2 ? -1.0 : 1.0);
            expect_near({p->transform(0, c), p->transform(1, c), p->transform(2, c)}, want, name + " matrix column " + std::to_string(c));
        }
        expect_near({p->transform(0, 3), p->transform(1, 3), p->transform(2, 3)}, to_y_up(column(m, 3)), name + " translation");
        const TriangleMesh mesh = tessellate(p->shape);
        EXPECT_EQ(mesh.triangles.size(), o["triangles"].get<size_t>()) << name;
        Vec3d lo{INFINITY, INFINITY, INFINITY}, hi = -lo;
        for (const Vec3d& v : mesh.positions) {
            const Vec3d w = transform_point(p->transform, v);
            for (int i = 0; i < 3; ++i) lo[i] = std::min(lo[i], w[i]), hi[i] = std::max(hi[i], w[i]);
        }
        const Vec3d bmin{o["world_min"][0], o["world_min"][1], o["world_min"][2]}, bmax{o["world_max"][0], o["world_max"][1], o["world_max"][2]};
        expect_near(lo, {bmin.x, bmin.z, -bmax.y}, name + " bounding box min");
        expect_near(hi, {bmax.x, bmax.z, -bmin.y}, name + " bounding box max");
    }
    // Principled BSDF materials are mapped, one line each.
    int mapped = 0;
    for (const std::string& w : imported->warnings) mapped += w.find("metallic-roughness mapped") != std::string::npos;
    EXPECT_EQ(mapped, 3) << "one line per material";
}

INSTANTIATE_TEST_SUITE_P(Files, BlenderGltf, ::testing::Values("scene.glb", "scene.gltf"),
                         [](const auto& info) { return std::string(info.param) == "scene.glb" ? "glb" : "gltf"; });

// Blender's OBJ + MTL (no sidecar: the documented default camera and headlight): every object
// with its triangles and world bounding box, and the MTL's diffuse colour Blender wrote.
TEST(BlenderObj, ObjectsAndMaterialsMatchBpy) {
    const Exported& x = exported();
    auto imported = import_scene(x.dir + "/scene.obj");
    ASSERT_TRUE(imported) << imported.error().message;
    const Scene& s = imported->scene;
    for (const auto& [name, o] : x.facts["objects"].items()) {
        const Object* p = object_named(s, name);
        ASSERT_NE(p, nullptr) << name;
        const TriangleMesh mesh = tessellate(p->shape);
        EXPECT_EQ(mesh.triangles.size(), o["triangles"].get<size_t>()) << name;
        Vec3d lo{INFINITY, INFINITY, INFINITY}, hi = -lo;
        for (const Vec3d& v : mesh.positions) {
            const Vec3d w = transform_point(p->transform, v);
            for (int i = 0; i < 3; ++i) lo[i] = std::min(lo[i], w[i]), hi[i] = std::max(hi[i], w[i]);
        }
        const Vec3d bmin{o["world_min"][0], o["world_min"][1], o["world_min"][2]}, bmax{o["world_max"][0], o["world_max"][1], o["world_max"][2]};
        // The OBJ's six decimals: 5e-7 per coordinate.
        expect_near(lo, {bmin.x, bmin.z, -bmax.y}, name + " bounding box min");
        expect_near(hi, {bmax.x, bmax.z, -bmin.y}, name + " bounding box max");
        const Material& m = s.materials.at(size_t(p->material));
        const json& base = x.facts["materials"][o["material"].get<std::string>()]["base"];
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(m.kd[c], base[c].get<double>(), kTolerance) << name << " Kd";
    }
}

// The imported scene renders, and cross-validates against Blender in exact mode.
TEST(BlenderGltf, ImportedSceneCrossValidatesAgainstBlender) {
    const Exported& x = exported();
    const auto r = test::run("'" + test::cli_path() + "' crossval '" + x.dir + "/scene.glb' --with blender --exact --quiet --out '" +
                             x.dir + "/cv'");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    const auto png = test::run("'" + test::cli_path() + "' render '" + x.dir + "/scene.gltf' -o '" + x.dir + "/r.png'");
    EXPECT_EQ(png.exit_code, 0) << png.output;
    EXPECT_TRUE(fs::exists(x.dir + "/r.png"));
}

}  // namespace
}  // namespace phongref
