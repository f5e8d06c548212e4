// Wavefront OBJ + MTL as a scene format. The importer against triangle counts and bounding boxes
// worked out here from the files' text (not with tinyobjloader, not with the importer); the
// exporter's files line by line; every reference scene through native -> OBJ/MTL + sidecar ->
// native, compared field by field with its world-space tessellation and rendered bit for bit;
// bad input, each one line naming the file and the place.
#include "scene/import_obj.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <numbers>
#include <set>
#include <sstream>

#include "obj/obj_export.h"
#include "raster/render.h"
#include "scene/load_scene.h"
#include "scene/write_scene.h"
#include "scene/tessellate.h"
#include "scenegen/random_scene.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

std::string mesh_path(const std::string& name) { return test::source_dir() + "/reference_scenes/meshes/" + name; }

// ---- expectations computed from the text, independently of the importer ----

struct TextMesh {
    size_t triangles = 0;                // sum over `f` lines of (corners - 2): any triangulation's count
    std::array<float, 3> lo{}, hi{};     // over the vertices some face uses, as strtof reads them
    bool every_corner_has_a_normal = true;
};

TextMesh read_text_mesh(const std::string& path) {
    std::istringstream in(test::read_text(path));
    std::vector<std::array<float, 3>> v;
    std::vector<long> used;
    TextMesh t;
    std::string line;
    while (std::getline(in, line)) {
        std::istringstream ls(line);
        std::string key;
        ls >> key;
        if (key == "v") {
            std::string x, y, z;
            ls >> x >> y >> z;
            v.push_back({std::strtof(x.c_str(), nullptr), std::strtof(y.c_str(), nullptr), std::strtof(z.c_str(), nullptr)});
        } else if (key == "f") {
            std::string corner;
            size_t n = 0;
            while (ls >> corner) {
                ++n;
                long idx = std::atol(corner.c_str());
                used.push_back(idx < 0 ? long(v.size()) + idx : idx - 1);
                if (std::count(corner.begin(), corner.end(), '/') != 2 || corner.back() == '/')
                    t.every_corner_has_a_normal = false;
            }
            t.triangles += n - 2;
        }
    }
    t.lo = {HUGE_VALF, HUGE_VALF, HUGE_VALF};
    t.hi = {-HUGE_VALF, -HUGE_VALF, -HUGE_VALF};
    for (long i : used)
        for (int k = 0; k < 3; ++k) t.lo[k] = std::min(t.lo[k], v[size_t(i)][k]), t.hi[k] = std::max(t.hi[k], v[size_t(i)][k]);
    return t;
}

const TriangleMesh& mesh_of(const Object& o) { return std::get<TriangleMesh>(o.shape); }

// ---- the expected result of a round trip, and where two scenes differ ----

// Every object replaced by its world-space tessellation (identity transform), as float values
// widened to double, keeping only the vertices some triangle uses, in their order.
Scene tessellated(const Scene& s) {
    Scene e = s;
    const std::vector<WorldMesh> meshes = tessellate(s);
    for (size_t i = 0; i < s.objects.size(); ++i) {
        const WorldMesh& w = meshes[i];
        std::vector<int64_t> number(w.positions.size(), -1);
        for (const auto& t : w.triangles)
            for (uint32_t k : t) number[k] = 0;
        TriangleMesh m;
        for (size_t k = 0; k < w.positions.size(); ++k)
            if (number[k] == 0) {
                number[k] = int64_t(m.positions.size());
                m.positions.push_back(cast<double>(w.positions[k]));
                m.normals.push_back(cast<double>(w.normals[k]));
            }
        for (const auto& t : w.triangles)
            m.triangles.push_back({uint32_t(number[t[0]]), uint32_t(number[t[1]]), uint32_t(number[t[2]])});
        e.objects[i].shape = std::move(m);
        e.objects[i].transform = Mat4{};
    }
    return e;
}

std::string show(double v) {
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", v);
    return b;
}
std::string show(Vec3d v) {
    std::string r = "(";  // appended piecewise: GCC 12 warns (-Wrestrict, falsely) about "(" + std::string
    r += show(v.x) + ", " + show(v.y) + ", " + show(v.z) + ")";
    return r;
}

template <class T>
std::string first_index_difference(const std::vector<T>& a, const std::vector<T>& b, const std::string& what) {
    if (a.size() != b.size()) return what + ": " + std::to_string(a.size()) + " vs " + std::to_string(b.size()) + " entries";
    for (size_t i = 0; i < a.size(); ++i)
        if (!(a[i] == b[i])) {
            if constexpr (std::is_same_v<T, Vec3d>) return what + "[" + std::to_string(i) + "]: " + show(a[i]) + " vs " + show(b[i]);
            else return what + "[" + std::to_string(i) + "] differs";
        }
    return "";
}

// "" when equal, else the first field that differs, with both values where they are numbers.
std::string first_difference(const Scene& a, const Scene& b) {
    if (a.description != b.description) return "description";
    const Camera &ca = a.camera, &cb = b.camera;
    if (ca.width != cb.width || ca.height != cb.height) return "camera image size";
    if (!(ca.eye == cb.eye)) return "camera.eye: " + show(ca.eye) + " vs " + show(cb.eye);
    if (!(ca.target == cb.target)) return "camera.target: " + show(ca.target) + " vs " + show(cb.target);
    if (!(ca.up == cb.up)) return "camera.up: " + show(ca.up) + " vs " + show(cb.up);
    if (!(ca.projection == cb.projection)) return "camera.projection";
    if (ca.near != cb.near || ca.far != cb.far) return "camera near/far";
    if (!(a.ambient == b.ambient)) return "ambient";
    if (a.shading != b.shading) return "shading";
    if (a.two_sided != b.two_sided) return "sides";
    if (!(a.crossval == b.crossval)) return "crossval";
    if (a.lights.size() != b.lights.size()) return "number of lights";
    for (size_t i = 0; i < a.lights.size(); ++i) {
        const Light &la = a.lights[i], &lb = b.lights[i];
        const std::string p = "lights[" + std::to_string(i) + "]";
        if (la.name != lb.name) return p + ".name";
        if (!(la.colours == lb.colours)) return p + ".colours";
        if (la.kind.index() != lb.kind.index()) return p + " kind";
        if (const auto* d = std::get_if<DirectionalLight>(&la.kind); d && !(d->direction == std::get<DirectionalLight>(lb.kind).direction))
            return p + ".direction: " + show(d->direction) + " vs " + show(std::get<DirectionalLight>(lb.kind).direction);
        if (const auto* s = std::get_if<SpotLight>(&la.kind); s && !(s->direction == std::get<SpotLight>(lb.kind).direction))
            return p + ".direction: " + show(s->direction) + " vs " + show(std::get<SpotLight>(lb.kind).direction);
        if (!(la.kind == lb.kind)) return p + " position, attenuation or cone";
    }
    if (a.materials.size() != b.materials.size()) return "number of materials";
    for (size_t i = 0; i < a.materials.size(); ++i) {
        const Material &ma = a.materials[i], &mb = b.materials[i];
        const std::string p = "materials[" + std::to_string(i) + "] '" + ma.name + "'";
        if (ma.name != mb.name) return p + ".name vs '" + mb.name + "'";
        if (!(ma.ka == mb.ka)) return p + ".ka";
        if (!(ma.kd == mb.kd)) return p + ".kd";
        if (!(ma.ks == mb.ks)) return p + ".ks";
        if (!(ma.ke == mb.ke)) return p + ".ke";
        if (ma.shininess != mb.shininess) return p + ".shininess: " + show(ma.shininess) + " vs " + show(mb.shininess);
        if (ma.model != mb.model) return p + ".model";
    }
    if (a.objects.size() != b.objects.size()) return "number of objects";
    for (size_t i = 0; i < a.objects.size(); ++i) {
        const Object &oa = a.objects[i], &ob = b.objects[i];
        const std::string p = "objects[" + std::to_string(i) + "] '" + oa.name + "'";
        if (oa.name != ob.name) return p + ".name vs '" + ob.name + "'";
        if (oa.material != ob.material) return p + ".material";
        if (!(oa.transform == ob.transform)) return p + ".transform";
        if (oa.shape.index() != ob.shape.index()) return p + " shape kind";
        if (const auto* ma = std::get_if<TriangleMesh>(&oa.shape)) {
            const TriangleMesh& mb = std::get<TriangleMesh>(ob.shape);
            for (const std::string& d : {first_index_difference(ma->positions, mb.positions, p + ".positions"),
                                         first_index_difference(ma->normals, mb.normals, p + ".normals"),
                                         first_index_difference(ma->triangles, mb.triangles, p + ".triangles")})
                if (!d.empty()) return d;
            if (ma->source != mb.source) return p + ".source: '" + ma->source + "' vs '" + mb.source + "'";
        } else if (!(oa.shape == ob.shape)) {
            return p + ".shape";
        }
    }
    return a == b ? "" : "operator== differs where no field check did";
}

// "" when bit-identical, else where the first pixel differs.
std::string image_difference(const Image& a, const Image& b) {
    if (a.width() != b.width() || a.height() != b.height() || a.channels() != b.channels()) return "image sizes differ";
    for (size_t i = 0; i < a.size(); ++i)
        if (std::memcmp(&a.data()[i], &b.data()[i], sizeof(float)) != 0) {
            size_t px = i / size_t(a.channels());
            return "pixel (" + std::to_string(px % size_t(a.width())) + ", " + std::to_string(px / size_t(a.width())) +
                   ") channel " + std::to_string(i % size_t(a.channels())) + ": " + show(a.data()[i]) + " vs " + show(b.data()[i]);
        }
    return "";
}

std::vector<std::string> reference_scenes() {
    std::vector<std::string> r;
    for (const auto& e : fs::directory_iterator(test::source_dir() + "/reference_scenes"))
        if (e.path().extension() == ".json") r.push_back(e.path().string());
    std::sort(r.begin(), r.end());
    return r;
}

std::vector<std::string> lines_of(const std::string& text) {
    std::vector<std::string> r;
    std::istringstream in(text);
    for (std::string l; std::getline(in, l);) r.push_back(l);
    return r;
}
bool has_line(const std::string& text, const std::string& line) {
    auto l = lines_of(text);
    return std::find(l.begin(), l.end(), line) != l.end();
}
size_t lines_starting(const std::string& text, const std::string& prefix) {
    size_t n = 0;
    for (const auto& l : lines_of(text)) n += l.rfind(prefix, 0) == 0;
    return n;
}
std::string joined(const std::vector<std::string>& lines) {
    std::string r;
    for (const auto& l : lines) r += l + "\n";
    return r;
}

// A native scene around one or more objects, for the exporter's tests.
Scene scene_from(const std::string& json) {
    auto s = load_scene_text(json, "test.json", ".");
    EXPECT_TRUE(s) << s.error().message;
    return s ? *s : Scene{};
}

// ---- the reference meshes as whole scenes ----

class ReferenceMesh : public ::testing::TestWithParam<const char*> {};

TEST_P(ReferenceMesh, TrianglesBoundingBoxAndDefaults) {
    const std::string file = mesh_path(GetParam());
    const TextMesh text = read_text_mesh(file);
    auto r = import_obj_scene(file, {});
    ASSERT_TRUE(r) << r.error().message;
    const Scene& s = r->scene;
    ASSERT_EQ(s.objects.size(), 1u);  // none of the four has o or g: one object, named after the file
    EXPECT_EQ(s.objects[0].name, fs::path(file).stem().string());
    const TriangleMesh& m = mesh_of(s.objects[0]);
    EXPECT_EQ(m.triangles.size(), text.triangles);
    std::array<float, 3> lo{HUGE_VALF, HUGE_VALF, HUGE_VALF}, hi{-HUGE_VALF, -HUGE_VALF, -HUGE_VALF};
    for (const Vec3d& p : m.positions)
        for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], float(p[k])), hi[k] = std::max(hi[k], float(p[k]));
    EXPECT_EQ(lo, text.lo);
    EXPECT_EQ(hi, text.hi);
    EXPECT_EQ(!m.normals.empty(), text.every_corner_has_a_normal);
    for (const auto& t : m.triangles)
        for (uint32_t i : t) ASSERT_LT(i, m.positions.size());

    // No sidecar beside these files: the documented defaults, and a warning saying so.
    ASSERT_FALSE(r->warnings.empty());
    EXPECT_NE(r->warnings.back().find("defaults used"), std::string::npos) << r->warnings.back();
    EXPECT_EQ(s.camera.width, 512);
    EXPECT_EQ(s.camera.height, 512);
    ASSERT_TRUE(std::holds_alternative<PerspectiveCamera>(s.camera.projection));
    EXPECT_EQ(std::get<PerspectiveCamera>(s.camera.projection).fov_y, 45);
    const Vec3d centre{(double(lo[0]) + hi[0]) / 2, (double(lo[1]) + hi[1]) / 2, (double(lo[2]) + hi[2]) / 2};
    EXPECT_EQ(s.camera.target, centre);
    EXPECT_EQ(s.camera.eye.x, centre.x);
    EXPECT_EQ(s.camera.eye.y, centre.y);
    EXPECT_GT(s.camera.eye.z, hi[2]);
    EXPECT_EQ(s.camera.up, (Vec3d{0, 1, 0}));
    ASSERT_EQ(s.lights.size(), 1u);
    ASSERT_TRUE(std::holds_alternative<PointLight>(s.lights[0].kind));
    EXPECT_EQ(std::get<PointLight>(s.lights[0].kind).position, s.camera.eye);
    EXPECT_EQ(s.lights[0].colours.Ld, (Rgbd{1, 1, 1}));
    EXPECT_EQ(s.lights[0].colours.Ls, (Rgbd{1, 1, 1}));
    ASSERT_EQ(s.materials.size(), 1u);
    EXPECT_EQ(s.materials[0].model, SpecularModel::blinn_phong);

    // Framed: every vertex inside the view cone and between near and far; the bounding sphere
    // touches the cone, so the mesh fills a good part of the image.
    const Vec3d f = normalize(s.camera.target - s.camera.eye);
    const double half = 22.5 * std::numbers::pi / 180;
    double widest = 0;
    for (const Vec3d& p : m.positions) {
        const Vec3d d = p - s.camera.eye;
        const double along = dot(d, f);
        EXPECT_GT(along, s.camera.near);
        EXPECT_LT(along, s.camera.far);
        const double angle = std::acos(std::min(1.0, along / length(d)));
        widest = std::max(widest, angle);
        ASSERT_LT(angle, half);
    }
    EXPECT_GT(widest, half / 3);

    // And the scene renders: something of the mesh is lit.
    Scene small = s;
    small.camera.width = small.camera.height = 64;
    RenderResult img = render(small);
    double sum = 0;
    for (size_t i = 0; i < img.color.size(); ++i) sum += img.color.data()[i];
    EXPECT_GT(sum, 0);
}

INSTANTIATE_TEST_SUITE_P(Meshes, ReferenceMesh,
                         ::testing::Values("teapot.obj", "spot.obj", "stanford-bunny.obj", "suzanne.obj"),
                         [](const auto& info) {
                             std::string n = fs::path(info.param).stem().string();
                             std::replace(n.begin(), n.end(), '-', '_');
                             return n;
                         });

// The same quads cut along the same diagonals as the native loader's `obj` objects
// (tinyobjloader): suzanne's 468 quads give the same set of triangles either way.
TEST(ObjImport, SuzanneIsCutLikeTheNativeObjObject) {
    auto r = import_obj_scene(mesh_path("suzanne.obj"), {});
    ASSERT_TRUE(r) << r.error().message;
    auto native = load_scene_text(R"({"image": {"width": 8, "height": 8}, "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 45},
        "materials": {"m": {}}, "objects": [{"type": "obj", "file": ")" + mesh_path("suzanne.obj") + R"("}]})",
                                  "suzanne.json", ".", {.allow_outside = true});
    ASSERT_TRUE(native) << native.error().message;
    using Tri = std::array<std::array<double, 3>, 3>;
    auto triangles = [](const TriangleMesh& m) {
        std::multiset<Tri> set;
        for (const auto& t : m.triangles) {
            Tri tri;
            for (int k = 0; k < 3; ++k) tri[k] = {m.positions[t[k]].x, m.positions[t[k]].y, m.positions[t[k]].z};
            // The same triangle may start at another corner: rotate its smallest corner first.
            std::rotate(tri.begin(), std::min_element(tri.begin(), tri.end()), tri.end());
            set.insert(tri);
        }
        return set;
    };
    EXPECT_EQ(triangles(mesh_of(r->scene.objects[0])), triangles(mesh_of(native->objects[0])));
}

// ---- the round trip of every reference scene ----

TEST(ObjRoundTrip, EveryReferenceSceneComesBackAsItsTessellation) {
    const std::string dir = test::make_temp_dir("obj-roundtrip");
    const auto scenes = reference_scenes();
    ASSERT_GE(scenes.size(), 28u);
    for (const std::string& path : scenes) {
        SCOPED_TRACE(path);
        auto original = load_scene_file(path);
        ASSERT_TRUE(original) << original.error().message;
        const std::string stem = fs::path(path).stem().string();
        const std::string obj = dir + "/" + stem + ".obj";
        auto exported = export_obj_scene(*original, obj);
        ASSERT_TRUE(exported) << exported.error().message;
        ASSERT_TRUE(fs::exists(dir + "/" + stem + ".mtl"));
        ASSERT_TRUE(fs::exists(dir + "/" + stem + ".scene.json"));
        auto back = import_obj_scene(obj, {});
        ASSERT_TRUE(back) << back.error().message;
        // The sidecar was found, so no defaults; the exported OBJ holds nothing left out.
        EXPECT_TRUE(back->warnings.empty()) << joined(back->warnings);
        const Scene expected = tessellated(*original);
        EXPECT_EQ(first_difference(back->scene, expected), "");
        const Image drawn = render(back->scene).color;
        EXPECT_EQ(image_difference(drawn, render(expected).color), "");
        // And against the original itself: the same picture, up to float rounding. Not bit for
        // bit, because tessellate() renormalises a mesh's normals in double, and a world normal
        // that was already rounded to float can come out of that one ulp away (8 of the 28
        // scenes, at most 1.1e-5 in phong_vs_blinn's sharp highlights).
        const Image first = render(*original).color;
        double worst = 0;
        for (size_t i = 0; i < first.size(); ++i)
            worst = std::max(worst, std::abs(double(first.data()[i]) - drawn.data()[i]) / std::max(1.0, double(first.data()[i])));
        EXPECT_LT(worst, 1e-4);
    }
    for (const auto& e : fs::directory_iterator(dir))
        EXPECT_EQ(e.path().filename().string().rfind(".", 0), std::string::npos) << "left behind: " << e.path();
}

// The same for generated scenes: every light kind, spot cones, orthographic cameras, rotated
// and mirrored objects, arbitrary directions (which the sidecar must give back unchanged).
TEST(ObjRoundTrip, GeneratedScenesComeBackAsTheirTessellation) {
    const std::string dir = test::make_temp_dir("obj-random");
    RandomSceneOptions options;
    options.mesh_dir = test::source_dir() + "/reference_scenes/meshes";
    for (uint64_t i = 0; i < 40; ++i) {
        SCOPED_TRACE("random scene " + std::to_string(i));
        auto original = load_scene_text(random_scene_json(11, i, options), "random.json", dir, {.allow_outside = true});
        ASSERT_TRUE(original) << original.error().message;
        const std::string obj = dir + "/r" + std::to_string(i) + ".obj";
        auto exported = export_obj_scene(*original, obj);
        ASSERT_TRUE(exported) << exported.error().message;
        auto back = import_obj_scene(obj, {});
        ASSERT_TRUE(back) << back.error().message;
        const Scene expected = tessellated(*original);
        EXPECT_EQ(first_difference(back->scene, expected), "");
        EXPECT_EQ(image_difference(render(back->scene).color, render(expected).color), "");
    }
}

// ---- the exporter's files ----

TEST(ObjExport, DiffuseOnlySceneWritesOnlyWhatItNeeds) {
    const Scene s = scene_from(R"({"image": {"width": 32, "height": 32}, "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 45},
        "materials": {"matte": {"kd": [0.5, 0.25, 0.125]}, "shiny": {"kd": 0.5, "ks": 0.5, "shininess": 20}},
        "objects": [{"type": "box", "name": "crate", "material": "matte", "min": [-1, -1, -1], "max": [1, 1, 1]}]})");
    const std::string dir = test::make_temp_dir("obj-diffuse");
    auto w = export_obj_scene(s, dir + "/crate.obj");
    ASSERT_TRUE(w) << w.error().message;
    const std::string mtl = test::read_text(dir + "/crate.mtl");
    EXPECT_EQ(lines_starting(mtl, "newmtl "), 1u) << mtl;  // 'shiny' is used by no object
    EXPECT_TRUE(has_line(mtl, "newmtl matte")) << mtl;
    EXPECT_TRUE(has_line(mtl, "Kd 0.5 0.25 0.125")) << mtl;
    EXPECT_TRUE(has_line(mtl, "illum 1")) << mtl;
    for (const char* absent : {"Ks ", "Ns ", "Ka ", "Ke ", "newmtl shiny"}) EXPECT_EQ(lines_starting(mtl, absent), 0u) << absent << "\n" << mtl;

    const std::string obj = test::read_text(dir + "/crate.obj");
    EXPECT_TRUE(has_line(obj, "mtllib crate.mtl")) << obj;
    EXPECT_TRUE(has_line(obj, "o crate"));
    EXPECT_TRUE(has_line(obj, "usemtl matte"));
    EXPECT_EQ(lines_starting(obj, "v "), 24u);  // a box: four vertices of its own per face
    EXPECT_EQ(lines_starting(obj, "vn "), 24u);
    EXPECT_EQ(lines_starting(obj, "f "), 12u);
    EXPECT_TRUE(has_line(obj, "v -1 -1 1") || has_line(obj, "v 1 -1 1")) << obj;

    // The sidecar keeps the unused material and the specular model; it is a native scene.
    auto side = load_scene_file(dir + "/crate.scene.json");
    ASSERT_TRUE(side) << side.error().message;
    ASSERT_EQ(side->materials.size(), 2u);
    EXPECT_EQ(side->materials[1].name, "shiny");
    EXPECT_EQ(side->materials[1].shininess, 20);
    EXPECT_TRUE(side->objects.empty());

    ASSERT_EQ(w->size(), 1u) << joined(*w);
    EXPECT_NE((*w)[0].find("'crate' (box)"), std::string::npos) << (*w)[0];
}

// Every threshold of a scene's crossval block (docs/scene-format.md lists six) comes back from
// the OBJ sidecar and from write_scene's JSON, each with its own value; and a material without
// ks keeps its shininess and model in the sidecar (MTL writes no Ns without Ks, and has no model).
TEST(ObjExport, SidecarKeepsEveryCrossvalThresholdAndMaterialField) {
    const Scene s = scene_from(R"({"image": {"width": 32, "height": 32}, "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 45},
        "materials": {"matte": {"kd": 0.5, "shininess": 7, "model": "phong"}},
        "objects": [{"type": "plane", "name": "floor", "normal": [0, 1, 0], "size": [2, 2]}],
        "crossval": {"rmse": 0.1, "max_abs": 0.2, "falloff_rel": 0.3, "highlight_px": 0.4, "highlight_width_rel": 0.5, "pixel_share": 0.6}})");
    const std::string dir = test::make_temp_dir("obj-thresholds");
    ASSERT_TRUE(export_obj_scene(s, dir + "/floor.obj"));
    auto back = import_obj_scene(dir + "/floor.obj", {});
    ASSERT_TRUE(back) << back.error().message;
    const CrossvalThresholds& t = back->scene.crossval;
    EXPECT_EQ(t.rmse, 0.1);
    EXPECT_EQ(t.max_abs, 0.2);
    EXPECT_EQ(t.falloff_rel, 0.3);
    EXPECT_EQ(t.highlight_px, 0.4);
    EXPECT_EQ(t.highlight_width_rel, 0.5);
    EXPECT_EQ(t.pixel_share, 0.6);
    ASSERT_EQ(back->scene.materials.size(), 1u);
    EXPECT_EQ(back->scene.materials[0].shininess, 7);
    EXPECT_EQ(back->scene.materials[0].model, SpecularModel::phong);
    auto written = load_scene_text(scene_to_json(s, dir).dump(), "written.json", dir);
    ASSERT_TRUE(written) << written.error().message;
    EXPECT_EQ(written->crossval, s.crossval);
}

TEST(ObjExport, SpecularAmbientAndEmissionLines) {
    const Scene s = scene_from(R"({"image": {"width": 32, "height": 32}, "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 45},
        "materials": {"glow": {"ka": 0.1, "kd": [0.2, 0.3, 0.4], "ks": [0.7, 0.7, 0.7], "shininess": 33.5, "ke": [0.1, 0, 0], "model": "phong"}},
        "objects": [{"type": "plane", "name": "floor", "normal": [0, 1, 0], "size": [2, 2]}]})");
    const std::string dir = test::make_temp_dir("obj-specular");
    ASSERT_TRUE(export_obj_scene(s, dir + "/floor.obj"));
    const std::string mtl = test::read_text(dir + "/floor.mtl");
    for (const char* line : {"newmtl glow", "Ka 0.1 0.1 0.1", "Kd 0.2 0.3 0.4", "Ks 0.7 0.7 0.7", "Ns 33.5", "Ke 0.1 0 0", "illum 2"})
        EXPECT_TRUE(has_line(mtl, line)) << line << "\n" << mtl;
    // MTL has no specular model: the sidecar keeps it, and the importer takes it from there.
    auto back = import_obj_scene(dir + "/floor.obj", {});
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(back->scene.materials[0].model, SpecularModel::phong);
    EXPECT_EQ(back->scene.materials[0].shininess, 33.5);
}

TEST(ObjExport, NamesAreMadeSafeAndDistinct) {
    const Scene s = scene_from(R"({"image": {"width": 32, "height": 32}, "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 45},
        "materials": {"my mat": {"kd": 0.5}, "my_mat": {"kd": 0.25}},
        "objects": [
          {"type": "sphere", "name": "a b", "material": "my mat", "segments": 3, "rings": 2},
          {"type": "sphere", "name": " lead#x", "material": "my_mat", "segments": 3, "rings": 2},
          {"type": "sphere", "name": "two\nlines\r", "material": "my mat", "segments": 3, "rings": 2},
          {"type": "sphere", "name": "a_b", "material": "my mat", "segments": 3, "rings": 2},
          {"type": "sphere", "name": "", "material": "my mat", "segments": 3, "rings": 2}]})");
    const std::string dir = test::make_temp_dir("obj-names");
    auto w = export_obj_scene(s, dir + "/names.obj");
    ASSERT_TRUE(w) << w.error().message;
    const std::string obj = test::read_text(dir + "/names.obj");
    for (const char* line : {"o a_b", "o _lead_x", "o two_lines_", "o a_b.2", "o object4", "usemtl my_mat", "usemtl my_mat.2"})
        EXPECT_TRUE(has_line(obj, line)) << line << "\n" << obj.substr(0, 400);
    const std::string mtl = test::read_text(dir + "/names.mtl");
    EXPECT_TRUE(has_line(mtl, "newmtl my_mat"));
    EXPECT_TRUE(has_line(mtl, "newmtl my_mat.2"));
    bool told = false;
    for (const auto& line : *w) told = told || line.find("'a b' -> 'a_b'") != std::string::npos;
    EXPECT_TRUE(told) << joined(*w);

    auto back = import_obj_scene(dir + "/names.obj", {});
    ASSERT_TRUE(back) << back.error().message;
    std::vector<std::string> names;
    for (const Object& o : back->scene.objects) names.push_back(o.name);
    EXPECT_EQ(names, (std::vector<std::string>{"a_b", "_lead_x", "two_lines_", "a_b.2", "object4"}));
    ASSERT_EQ(back->scene.materials.size(), 2u);
    EXPECT_EQ(back->scene.materials[1].kd, (Rgbd{0.25, 0.25, 0.25}));  // my_mat.2 is the old my_mat
    EXPECT_EQ(back->scene.objects[1].material, 1);
}

TEST(ObjExport, AFailedWriteLeavesNoFileBehind) {
    const Scene s = scene_from(R"({"image": {"width": 32, "height": 32}, "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 45},
        "materials": {"m": {"kd": 0.5}}, "objects": [{"type": "sphere", "segments": 3, "rings": 2}]})");
    // The MTL (written first) cannot replace a folder; the sidecar (second) neither.
    for (const char* blocked : {"out.mtl", "out.scene.json"}) {
        SCOPED_TRACE(blocked);
        const std::string dir = test::make_temp_dir("obj-fail");
        fs::create_directories(dir + "/" + blocked + "/inside");
        auto w = export_obj_scene(s, dir + "/out.obj");
        ASSERT_FALSE(w);
        EXPECT_EQ(w.error().message.find('\n'), std::string::npos);
        EXPECT_EQ(w.error().message.rfind(dir + "/" + blocked + ": ", 0), 0u) << w.error().message;
        std::vector<std::string> left;
        for (const auto& e : fs::directory_iterator(dir)) left.push_back(e.path().filename().string());
        EXPECT_EQ(left, (std::vector<std::string>{blocked})) << joined(left);
    }
    // No folder to write into; and a scene without objects has no OBJ.
    EXPECT_FALSE(export_obj_scene(s, test::make_temp_dir("obj-fail") + "/missing/out.obj"));
    Scene empty = s;
    empty.objects.clear();
    const std::string dir = test::make_temp_dir("obj-empty");
    auto none = export_obj_scene(empty, dir + "/out.obj");
    ASSERT_FALSE(none);
    EXPECT_TRUE(fs::is_empty(dir));
}

TEST(ObjExport, WarningsNameWhatOBJCannotHold) {
    const Scene s = scene_from(R"({"image": {"width": 32, "height": 32}, "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 45},
        "materials": {"m": {"kd": 0.5}},
        "objects": [{"type": "sphere", "name": "ball", "segments": 8, "rings": 4},
                    {"type": "mesh", "name": "tri", "positions": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "triangles": [[0, 1, 2]],
                     "transform": [{"translate": [0, 0, 1]}]}]})");
    const std::string dir = test::make_temp_dir("obj-warn");
    auto w = export_obj_scene(s, dir + "/w.obj", {.sidecar = false});
    ASSERT_TRUE(w) << w.error().message;
    ASSERT_EQ(w->size(), 3u) << joined(*w);
    EXPECT_NE((*w)[0].find("'ball' (sphere)"), std::string::npos) << (*w)[0];
    EXPECT_EQ((*w)[0].find("'tri'"), std::string::npos) << (*w)[0];
    EXPECT_NE((*w)[1].find("transforms of objects 'tri'"), std::string::npos) << (*w)[1];
    EXPECT_NE((*w)[2].find("no sidecar"), std::string::npos) << (*w)[2];
    for (const auto& line : *w) EXPECT_EQ(line.rfind(dir + "/w.obj: ", 0), 0u) << line;
    EXPECT_FALSE(fs::exists(dir + "/w.scene.json"));
    EXPECT_TRUE(has_line(test::read_text(dir + "/w.obj"), "v 0 0 1"));  // the transform applied
}

// ---- importing: materials, groups, polygons ----

struct Folder {
    std::string dir = test::make_temp_dir("obj-import");
    std::string put(const std::string& name, const std::string& text) const {
        test::write_text(dir + "/" + name, text);
        return dir + "/" + name;
    }
};

const Material& material(const Scene& s, const std::string& name) {
    for (const Material& m : s.materials)
        if (m.name == name) return m;
    throw std::runtime_error("no material " + name);
}

TEST(ObjImport, MtlStatementsMapToTheModel) {
    Folder f;
    f.put("m.mtl", "newmtl plain\nKa 0.1 0.2 0.3\nKd 0.4 0.5 0.6\nKs 0.7\nNs 50\nKe 0 0 0.5\nillum 2\n"
                   "newmtl matte\nKd 0.5 0.5 0.5\nKs 1 1 1\nillum 1\n"
                   "newmtl flat\nKd 0.9 0.1 0.1\nKa 1 1 1\nillum 0\n"
                   "newmtl bare\nKd 0.3 0.3 0.3\nd 1\nTr 0\nNi 1.45\n");
    const std::string obj = f.put("m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
                                           "usemtl plain\nf 1 2 3\nusemtl matte\nf 1 2 3\nusemtl flat\nf 1 2 3\nusemtl bare\nf 1 2 3\n");
    auto r = import_obj_scene(obj, {});
    ASSERT_TRUE(r) << r.error().message;
    const Scene& s = r->scene;
    ASSERT_EQ(s.materials.size(), 4u);
    const Material& plain = material(s, "plain");
    EXPECT_EQ(plain.ka, (Rgbd{0.1, 0.2, 0.3}));
    EXPECT_EQ(plain.kd, (Rgbd{0.4, 0.5, 0.6}));
    EXPECT_EQ(plain.ks, (Rgbd{0.7, 0.7, 0.7}));
    EXPECT_EQ(plain.ke, (Rgbd{0, 0, 0.5}));
    EXPECT_EQ(plain.shininess, 50);
    EXPECT_EQ(plain.model, SpecularModel::blinn_phong);
    EXPECT_EQ(material(s, "matte").ks, (Rgbd{0, 0, 0}));  // illum 1: no highlight
    const Material& flat = material(s, "flat");           // illum 0: the constant colour Kd
    EXPECT_EQ(flat.ke, (Rgbd{0.9, 0.1, 0.1}));
    EXPECT_EQ(flat.ka, (Rgbd{0, 0, 0}));
    EXPECT_EQ(flat.kd, (Rgbd{0, 0, 0}));
    EXPECT_EQ(flat.ks, (Rgbd{0, 0, 0}));
    const Material& bare = material(s, "bare");  // no Ks, no Ns, no illum: phongref's defaults
    EXPECT_EQ(bare.ks, (Rgbd{0, 0, 0}));
    EXPECT_EQ(bare.shininess, 1);
    // One group, four materials: an object per material.
    ASSERT_EQ(s.objects.size(), 4u);
    EXPECT_EQ(s.objects[0].name, "m/plain");
    EXPECT_EQ(s.objects[3].name, "m/bare");
    // Opaque d and Tr and the refraction index are no loss; Ks under illum 1 is.
    ASSERT_EQ(r->warnings.size(), 2u) << joined(r->warnings);
    EXPECT_EQ(r->warnings[0], f.dir + "/m.mtl:10: Ks ignored with illum 1 (no specular term); materials 'matte'");
    EXPECT_NE(r->warnings[1].find("defaults used"), std::string::npos);
}

TEST(ObjImport, TheSidecarSuppliesWhatMtlLacks) {
    Folder f;
    f.put("s.mtl", "newmtl shiny\nKd 0.5\nKs 0.5\nNs 10\nillum 2\n");
    const std::string obj = f.put("s.obj", "mtllib s.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\no tri\nusemtl shiny\nf 1 2 3\n");
    const std::string sidecar = R"({"image": {"width": 40, "height": 30}, "camera": {"eye": [0, 0, 3], "target": [0, 0, 0], "fov_y": 30},
        "lights": [{"type": "directional", "direction": [0, 0, -1]}],
        "materials": {"shiny": {"kd": 0.9, "ka": 0.2, "model": "phong", "shininess": 99}, "spare": {"kd": 0.1}},
        "objects": [{"type": "sphere", "name": "extra", "material": "spare", "center": [0, 0, -5]}]})";
    f.put("s.scene.json", sidecar);
    auto r = import_obj_scene(obj, {});
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_TRUE(r->warnings.empty()) << joined(r->warnings);
    const Scene& s = r->scene;
    EXPECT_EQ(s.camera.width, 40);
    ASSERT_EQ(s.lights.size(), 1u);
    const Material& shiny = material(s, "shiny");
    EXPECT_EQ(shiny.kd, (Rgbd{0.5, 0.5, 0.5}));  // the MTL's
    EXPECT_EQ(shiny.shininess, 10);               // the MTL's
    EXPECT_EQ(shiny.ka, (Rgbd{0.2, 0.2, 0.2}));  // the sidecar's: MTL has no Ka
    EXPECT_EQ(shiny.model, SpecularModel::phong);  // the sidecar's: MTL has no model
    ASSERT_EQ(s.objects.size(), 2u);
    EXPECT_EQ(s.objects[0].name, "tri");
    EXPECT_EQ(s.objects[1].name, "extra");  // the sidecar's own objects follow the OBJ's
    EXPECT_EQ(s.materials[size_t(s.objects[1].material)].name, "spare");

    // options.sidecar wins over the file beside the OBJ.
    f.put("other.json", std::string(sidecar).replace(sidecar.find("\"width\": 40"), 11, "\"width\": 50"));
    ImportOptions o;
    o.sidecar = f.dir + "/other.json";
    auto r2 = import_obj_scene(obj, o);
    ASSERT_TRUE(r2) << r2.error().message;
    EXPECT_EQ(r2->scene.camera.width, 50);
    // A bad sidecar is the native loader's one line.
    f.put("bad.json", "{\"image\": 3}");
    o.sidecar = f.dir + "/bad.json";
    auto r3 = import_obj_scene(obj, o);
    ASSERT_FALSE(r3);
    EXPECT_EQ(r3.error().message.rfind(f.dir + "/bad.json: /image: ", 0), 0u) << r3.error().message;
}

TEST(ObjImport, GroupsNamesAndIndices) {
    Folder f;
    f.put("g.mtl", "newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\n");
    const std::string obj = f.put("g.obj",
                                  "mtllib g.mtl\n"
                                  "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
                                  "f 1 2 3\n"                     // before any group: the file's stem, default material
                                  "g wing\nusemtl red\nf -4 -3 -2\n"   // negative: relative to the 4 vertices so far
                                  "g body part\nusemtl red\nf 2 4 3\n"  // the whole rest of the line is the name
                                  "g wing\nf 2 4 3\n"            // wing again: the same object
                                  "g body part\nusemtl blue\nf 1 2 3\n");
    auto r = import_obj_scene(obj, {});
    ASSERT_TRUE(r) << r.error().message;
    const Scene& s = r->scene;
    std::vector<std::string> names;
    for (const Object& o : s.objects) names.push_back(o.name);
    EXPECT_EQ(names, (std::vector<std::string>{"g", "wing", "body part/red", "body part/blue"}));
    EXPECT_EQ(s.materials[size_t(s.objects[0].material)].name, "default");
    EXPECT_EQ(s.materials[size_t(s.objects[0].material)].kd, (Rgbd{0.8, 0.8, 0.8}));
    EXPECT_EQ(mesh_of(s.objects[1]).triangles.size(), 2u);
    // Vertices numbered in the file's order of the positions each object uses.
    EXPECT_EQ(mesh_of(s.objects[1]).positions, (std::vector<Vec3d>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}));
    EXPECT_EQ(mesh_of(s.objects[2]).positions, (std::vector<Vec3d>{{1, 0, 0}, {0, 1, 0}, {1, 1, 0}}));
    EXPECT_EQ(mesh_of(s.objects[2]).triangles, (std::vector<std::array<uint32_t, 3>>{{0, 2, 1}}));
}

TEST(ObjImport, NormalsAsWrittenOrComputed) {
    Folder f;
    const std::string obj = f.put("n.obj",
                                  "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
                                  "vn 0.26726124 0.5345225 0.8017837\nvn 0 0 2\n"
                                  "o given\nf 1//1 2//1 3//2\n"
                                  "o partial\nf 1//1 2 3\n");
    auto r = import_obj_scene(obj, {});
    ASSERT_TRUE(r) << r.error().message;
    const TriangleMesh& given = mesh_of(r->scene.objects[0]);
    ASSERT_EQ(given.normals.size(), 3u);
    // A unit normal stays the float it was written as; another is divided by its length.
    EXPECT_EQ(given.normals[0], (Vec3d{0.26726124f, 0.5345225f, 0.8017837f}));
    EXPECT_EQ(given.normals[2], (Vec3d{0, 0, 1}));
    // One corner without a normal: smooth normals computed for the whole object (empty here).
    EXPECT_TRUE(mesh_of(r->scene.objects[1]).normals.empty());
}

TEST(ObjImport, LineEndingsCommentsAndContinuations) {
    Folder f;
    const std::string obj = f.put("c.obj", "# a comment\r\nv 0 0 0\r\nv 1 \\\r\n  0 0  # x \r\n\r\nv 0 +1 0\r\n"
                                           "s on\r\no  spaced name  \r\nf 1 2 3 # the face\r\n");
    auto r = import_obj_scene(obj, {});
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_EQ(r->scene.objects.size(), 1u);
    EXPECT_EQ(r->scene.objects[0].name, "spaced name");
    EXPECT_EQ(mesh_of(r->scene.objects[0]).positions, (std::vector<Vec3d>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}));
}

double area(const TriangleMesh& m) {
    double a = 0;
    for (const auto& t : m.triangles) {
        const Vec3d c = cross(m.positions[t[1]] - m.positions[t[0]], m.positions[t[2]] - m.positions[t[0]]);
        EXPECT_GT(c.z, 0) << "a triangle winds against its polygon or lies outside it";
        a += length(c) / 2;
    }
    return a;
}

TEST(ObjImport, PolygonsAreCutInside) {
    Folder f;
    // An L-shaped hexagon (area 3), a dart-shaped quad whose shorter diagonal lies outside
    // (area 0.75), a convex pentagon (the fan from its first corner).
    const std::string obj = f.put("p.obj",
                                  "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\n"
                                  "v 0 0 0\nv 2 -0.5 0\nv 1.5 0 0\nv 2 0.5 0\n"
                                  "v 0 0 0\nv 1 0 0\nv 1.5 1 0\nv 0.5 1.5 0\nv -0.5 1 0\n"
                                  "o L\nf 1 2 3 4 5 6\no dart\nf 7 8 9 10\no penta\nf 11 12 13 14 15\n");
    auto r = import_obj_scene(obj, {});
    ASSERT_TRUE(r) << r.error().message;
    const TriangleMesh& L = mesh_of(r->scene.objects[0]);
    ASSERT_EQ(L.triangles.size(), 4u);
    EXPECT_DOUBLE_EQ(area(L), 3);
    const TriangleMesh& dart = mesh_of(r->scene.objects[1]);
    ASSERT_EQ(dart.triangles.size(), 2u);
    EXPECT_DOUBLE_EQ(area(dart), 0.75);
    const TriangleMesh& penta = mesh_of(r->scene.objects[2]);
    EXPECT_EQ(penta.triangles, (std::vector<std::array<uint32_t, 3>>{{0, 1, 2}, {0, 2, 3}, {0, 3, 4}}));
    EXPECT_EQ(r->warnings.size(), 1u) << joined(r->warnings);  // only the defaults

    // A polygon beyond ear clipping's corner limit is a fan, and says so.
    std::string big = "o disc\n";
    for (int i = 0; i < 300; ++i) {
        big += "v ";
        big += std::to_string(std::cos(2 * std::numbers::pi * i / 300));
        big += ' ';
        big += std::to_string(std::sin(2 * std::numbers::pi * i / 300));
        big += " 0\n";
    }
    big += "f";
    for (int i = 1; i <= 300; ++i) {
        big += ' ';
        big += std::to_string(i);
    }
    const std::string disc = f.put("disc.obj", big + "\n");
    auto d = import_obj_scene(disc, {});
    ASSERT_TRUE(d) << d.error().message;
    EXPECT_EQ(mesh_of(d->scene.objects[0]).triangles.size(), 298u);
    ASSERT_EQ(d->warnings.size(), 2u) << joined(d->warnings);
    EXPECT_EQ(d->warnings[0].rfind("line 302: polygon of more than 256 corners cut as a fan", 0), 0u) << d->warnings[0];

    // A bent quad: a warning naming the line and the object.
    const std::string bent = f.put("bent.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0.5\nv 0 1 0\no sheet\nf 1 2 3 4\n");
    auto b = import_obj_scene(bent, {});
    ASSERT_TRUE(b) << b.error().message;
    ASSERT_EQ(b->warnings.size(), 2u) << joined(b->warnings);
    EXPECT_EQ(b->warnings[0].rfind("line 6: non-planar polygon", 0), 0u) << b->warnings[0];
    EXPECT_NE(b->warnings[0].find("objects 'sheet'"), std::string::npos) << b->warnings[0];
}

TEST(ObjImport, WhatPhongrefCannotHoldIsOneLinePerKind) {
    Folder f;
    f.put("t.mtl", "newmtl a\nKd 1 1 1\nmap_Kd a.png\nd 0.5\nfoo 1\nnewmtl b\nKd 1 1 1\nmap_Kd b.png\nillum 5\n");
    const std::string obj = f.put("t.obj", "mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\ng left\nusemtl a\nf 1 2 3\nl 1 2\n"
                                           "g right\nusemtl b\nf 1 2 3\nl 2 3\np 1\nvp 0.5\ncall other.obj\n");
    auto r = import_obj_scene(obj, {});
    ASSERT_TRUE(r) << r.error().message;
    const std::string o = f.dir + "/t.obj", m = f.dir + "/t.mtl";
    const std::vector<std::string> expected = {
        "line 8: line elements ('l') left out: phongref draws only faces (2 times, the first here); groups 'left', 'right'",
        "line 13: point elements ('p') left out: phongref draws only faces; groups 'right'",
        "line 14: free-form geometry statement 'vp' ignored: phongref reads polygons only",
        "line 15: unsupported OBJ statement 'call' ignored",
        m + ":3: texture map 'map_Kd' ignored: phongref has no textures (2 times, the first here); materials 'a', 'b'",
        m + ":4: transparency (d) ignored: phongref draws opaque surfaces; materials 'a'",
        m + ":5: unknown MTL statement 'foo' ignored; materials 'a'",
        m + ":9: illum 5 read as illum 2: its reflection, refraction or shadow terms need a ray tracer; materials 'b'",
    };
    ASSERT_EQ(r->warnings.size(), expected.size() + 1) << joined(r->warnings);
    for (size_t i = 0; i < expected.size(); ++i) EXPECT_EQ(r->warnings[i], expected[i]);

    // Strict: the first of them is the error, and there is no scene.
    ImportOptions strict;
    strict.strict = true;
    auto e = import_obj_scene(obj, strict);
    ASSERT_FALSE(e);
    EXPECT_EQ(e.error().message, o + ":8: line elements ('l') left out: phongref draws only faces (not allowed in a strict import)");
    const std::string unknown = f.put("u.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nbevel on\n");
    auto u = import_obj_scene(unknown, strict);
    ASSERT_FALSE(u);
    EXPECT_EQ(u.error().message, unknown + ":5: unsupported OBJ statement 'bevel' ignored (not allowed in a strict import)");
    f.put("x.mtl", "newmtl x\nKd 1 1 1\nmap_Kd x.png\n");
    const std::string textured = f.put("x.obj", "mtllib x.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl x\nf 1 2 3\n");
    auto x = import_obj_scene(textured, strict);
    ASSERT_FALSE(x);
    EXPECT_EQ(x.error().message.rfind(f.dir + "/x.mtl:3: texture map 'map_Kd'", 0), 0u) << x.error().message;
}

// ---- bad input: one line naming the file and the place, and no scene ----

void expect_error(const std::string& obj, const ImportOptions& options, const std::string& place, const std::string& cause) {
    auto r = import_obj_scene(obj, options);
    ASSERT_FALSE(r) << "accepted " << obj;
    const std::string& m = r.error().message;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    EXPECT_EQ(m.rfind(place + ": ", 0), 0u) << m;
    EXPECT_NE(m.find(cause), std::string::npos) << m;
}

TEST(ObjImport, BadInputIsOneLineWithThePlace) {
    Folder f;
    const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    auto bad = [&](const std::string& name, const std::string& text, size_t line, const std::string& cause) {
        SCOPED_TRACE(name);
        const std::string obj = f.put(name, text);
        expect_error(obj, {}, line ? obj + ":" + std::to_string(line) : obj, cause);
    };
    bad("missing_mtl.obj", "mtllib none.mtl\n" + tri + "f 1 2 3\n", 1, "does not exist");
    bad("range.obj", tri + "f 1 2 4\n", 4, "vertex index 4 out of range (file has 3 vertices)");
    bad("negative.obj", tri + "f 1 2 -4\n", 4, "vertex index -4 out of range");
    bad("normal_range.obj", tri + "vn 0 0 1\nf 1//1 2//1 3//2\n", 5, "normal index 2 out of range");
    bad("zero_index.obj", tri + "f 0 1 2\n", 4, "index 0 is invalid");
    bad("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", 2, "'nan' is not a finite number");
    bad("inf.obj", "v 0 0 0\nv 1 0 0\nv 0 -inf 0\nf 1 2 3\n", 3, "not a finite number");
    bad("huge.obj", "v 0 0 0\nv 1e13 0 0\nv 0 1 0\nf 1 2 3\n", 2, "beyond the supported magnitude 1e12");
    bad("overflow.obj", "v 0 0 0\nv 1e999 0 0\nv 0 1 0\nf 1 2 3\n", 2, "beyond the supported magnitude 1e12");
    bad("word.obj", "v 0 zero 0\n", 1, "'zero' is not a number");
    bad("zero_normal.obj", tri + "vn 0 0 0\nf 1//1 2//1 3//1\n", 4, "normal is zero-length");
    bad("two_corners.obj", tri + "f 1 2\n", 4, "face has 2 corners");
    bad("corner.obj", tri + "f 1/ 2 3\n", 4, "face corner '1/'");
    bad("no_faces.obj", tri, 0, "has no faces");
    bad("no_material.obj", tri + "usemtl ghost\nf 1 2 3\n", 4, "usemtl 'ghost': no such material");
    bad("far_negative.obj", tri + "f 1 2 -9223372036854775808\n", 4, "vertex index -9223372036854775808 out of range");
    bad("too_long.obj", tri + "f 1 2 99999999999999999999\n", 4, "vertex index '99999999999999999999' is not an integer");
    bad("far_away.obj", "v 1e12 1e12 1e12\nv -1e12 -1e12 -1e12\nv 0 1 0\nf 1 2 3\n", 0,
        "the default camera framing this geometry would stand beyond the supported magnitude 1e12");
    f.put("neg.mtl", "newmtl m\nKd 0.5 -0.5 0.5\n");
    expect_error(f.put("neg_colour.obj", "mtllib neg.mtl\n" + tri + "usemtl m\nf 1 2 3\n"), {}, f.dir + "/neg.mtl:2",
                 "Kd has a negative component");
    f.put("twice.mtl", "newmtl m\nKd 1 1 1\nnewmtl m\n");
    expect_error(f.put("twice.obj", "mtllib twice.mtl\n" + tri + "f 1 2 3\n"), {}, f.dir + "/twice.mtl:3",
                 "material 'm' is defined twice");
    expect_error(f.dir + "/none.obj", {}, f.dir + "/none.obj", "cannot open: file does not exist");
}

TEST(ObjImport, FilesOutsideTheObjsFolderAreRefusedUnlessAllowed) {
    const std::string root = test::make_temp_dir("obj-outside");
    fs::create_directories(root + "/scene");
    test::write_text(root + "/outside.mtl", "newmtl m\nKd 0.25 0.5 0.75\n");
    fs::create_symlink(root + "/outside.mtl", root + "/scene/link.mtl");
    const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n";
    ImportOptions allow;
    allow.allow_outside = true;
    for (const std::string& name : {std::string("../outside.mtl"), root + "/outside.mtl", std::string("link.mtl")}) {
        SCOPED_TRACE(name);
        const std::string obj = root + "/scene/a.obj";
        test::write_text(obj, "mtllib " + name + "\n" + tri);
        expect_error(obj, {}, obj + ":1", "lies outside the OBJ's folder");
        auto ok = import_obj_scene(obj, allow);
        ASSERT_TRUE(ok) << ok.error().message;
        EXPECT_EQ(ok->scene.materials[0].kd, (Rgbd{0.25, 0.5, 0.75}));
    }
    // The sidecar found beside the OBJ obeys the same rule.
    test::write_text(root + "/outside.json", R"({"image": {"width": 8, "height": 8},
        "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 45}, "objects": []})");
    test::write_text(root + "/scene/lit.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    fs::create_symlink(root + "/outside.json", root + "/scene/lit.scene.json");
    expect_error(root + "/scene/lit.obj", {}, root + "/scene/lit.obj", "sidecar 'lit.scene.json' lies outside");
    auto lit = import_obj_scene(root + "/scene/lit.obj", allow);
    ASSERT_TRUE(lit) << lit.error().message;
    EXPECT_EQ(lit->scene.camera.width, 8);

    // Inside, by a relative or an absolute path or through the folder's own symlink: accepted.
    fs::create_directories(root + "/scene/sub");
    test::write_text(root + "/scene/sub/in.mtl", "newmtl m\nKd 1 1 1\n");
    fs::create_directory_symlink(root + "/scene", root + "/alias");
    for (const std::string& name : {std::string("sub/in.mtl"), std::string("sub/../sub/in.mtl"), root + "/scene/sub/in.mtl"}) {
        test::write_text(root + "/scene/b.obj", "mtllib " + name + "\n" + tri);
        EXPECT_TRUE(import_obj_scene(root + "/scene/b.obj", {})) << name;
        EXPECT_TRUE(import_obj_scene(root + "/alias/b.obj", {})) << name;
    }
}

}  // namespace
}  // namespace phongref
