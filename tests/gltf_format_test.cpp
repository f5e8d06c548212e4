// glTF 2.0 in and out (docs/convert.md): every reference scene round-trips native -> glTF -> native
// to the same model and a bit-identical render; the writer leaves out what a scene does not
// need; hand-written files check the metallic-roughness mapping against its closed form and each
// kind of bad input against its one-line error. Files from Blender's own exporter are in
// blender_gltf_test.cpp.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "gltf/gltf_export.h"
#include "raster/render.h"
#include "scene/import_gltf.h"
#include "scene/import_scene.h"
#include "scene/load_scene.h"
#include "scene/write_scene.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

Scene load_reference(const std::string& name) {
    auto s = load_scene_file(test::source_dir() + "/reference_scenes/" + name);
    if (!s) throw std::runtime_error(s.error().message);
    return std::move(*s);
}

std::vector<std::string> reference_names() {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(test::source_dir() + "/reference_scenes"))
        if (e.path().extension() == ".json") names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

// What glTF can hold of a scene: the parts any image depends on, mesh data as 32-bit floats.
Scene as_gltf_holds(const Scene& s) {
    Scene c = needed_parts(s);
    for (Object& o : c.objects)
        if (auto* m = std::get_if<TriangleMesh>(&o.shape)) {
            for (Vec3d& p : m->positions) p = cast<double>(cast<float>(p));
            for (Vec3d& n : m->normals) n = cast<double>(cast<float>(n));
        }
    return c;
}

// Field by field, so that a failure names what differs.
void expect_same_scene(const Scene& a, const Scene& b, const std::string& what) {
    EXPECT_EQ(a.description, b.description) << what;
    EXPECT_TRUE(a.camera == b.camera) << what << ": camera";
    EXPECT_TRUE(a.ambient == b.ambient) << what << ": ambient";
    EXPECT_EQ(a.shading, b.shading) << what;
    EXPECT_EQ(a.two_sided, b.two_sided) << what;
    EXPECT_TRUE(a.crossval == b.crossval) << what << ": crossval";
    ASSERT_EQ(a.lights.size(), b.lights.size()) << what;
    for (size_t i = 0; i < a.lights.size(); ++i) EXPECT_TRUE(a.lights[i] == b.lights[i]) << what << ": light " << i << " " << a.lights[i].name;
    ASSERT_EQ(a.materials.size(), b.materials.size()) << what;
    for (size_t i = 0; i < a.materials.size(); ++i) EXPECT_TRUE(a.materials[i] == b.materials[i]) << what << ": material " << a.materials[i].name;
    ASSERT_EQ(a.objects.size(), b.objects.size()) << what;
    for (size_t i = 0; i < a.objects.size(); ++i) {
        const Object &x = a.objects[i], &y = b.objects[i];
        EXPECT_EQ(x.name, y.name) << what << ": object " << i;
        EXPECT_EQ(x.material, y.material) << what << ": object " << x.name;
        EXPECT_TRUE(x.transform == y.transform) << what << ": object " << x.name << " transform";
        EXPECT_EQ(x.shape.index(), y.shape.index()) << what << ": object " << x.name << " shape kind";
        EXPECT_TRUE(x.shape == y.shape) << what << ": object " << x.name << " shape";
    }
    EXPECT_TRUE(a == b) << what;
}

void expect_identical_render(const Scene& a, const Scene& b, const std::string& what) {
    const RenderResult ra = render(a), rb = render(b);
    ASSERT_EQ(ra.color.size(), rb.color.size()) << what;
    size_t differ = 0;
    for (size_t i = 0; i < ra.color.size(); ++i) differ += std::memcmp(&ra.color.data()[i], &rb.color.data()[i], sizeof(float)) != 0;
    EXPECT_EQ(differ, 0u) << what << ": values that differ in some bit";
}

class GltfRoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(GltfRoundTrip, SameModelAndBitIdenticalRender) {
    const Scene original = load_reference(GetParam());
    const std::string dir = test::make_temp_dir("gltf-roundtrip");
    for (const char* ext : {".gltf", ".glb"}) {
        const std::string path = dir + "/scene" + ext;
        auto written = export_gltf_file(original, path);
        ASSERT_TRUE(written) << written.error().message;
        auto back = import_scene(path);
        ASSERT_TRUE(back) << back.error().message;
        EXPECT_TRUE(back->warnings.empty()) << GetParam() << ext << ": " << back->warnings.front();
        const Scene expected = as_gltf_holds(original);
        expect_same_scene(back->scene, expected, GetParam() + ext);
        expect_identical_render(back->scene, original, GetParam() + ext);
    }
}

INSTANTIATE_TEST_SUITE_P(All, GltfRoundTrip, ::testing::ValuesIn(reference_names()),
                         [](const auto& info) { return fs::path(info.param).stem().string(); });

// ---- Leave out what the scene does not need -------------------------------------------------

TEST(GltfExport, DiffuseOnlySceneWritesNoSpecularExtrasAndNoUnusedParts) {
    Scene s = load_reference("lambert_sphere.json");  // ks 0, its light's Ls 0
    Material unused;
    unused.name = "unused";
    unused.ks = {1, 1, 1};
    s.materials.push_back(unused);
    auto f = export_gltf(s, false);
    ASSERT_TRUE(f) << f.error().message;
    const json doc = json::parse(f->json);
    const std::string text = doc.dump();
    for (const char* key : {"\"ks\"", "\"shininess\"", "\"model\"", "\"Ls\""}) EXPECT_EQ(text.find(key), std::string::npos) << key;
    EXPECT_EQ(text.find("unused"), std::string::npos) << "an unused material was written";
    EXPECT_EQ(doc["materials"].size(), 1u);
    // Every byte a view covers is read by exactly one accessor that spans it.
    std::vector<int> readers(doc["bufferViews"].size(), 0);
    for (const json& a : doc["accessors"]) {
        const json& v = doc["bufferViews"][a["bufferView"].get<size_t>()];
        const size_t comps = a["type"] == "VEC3" ? 3 : 1, size = a["componentType"] == 5126 ? 4 : a["componentType"] == 5123 ? 2 : 4;
        EXPECT_EQ(a.value("byteOffset", 0u), 0u);
        EXPECT_EQ(v["byteLength"].get<size_t>(), a["count"].get<size_t>() * comps * size);
        ++readers[a["bufferView"].get<size_t>()];
    }
    for (int r : readers) EXPECT_EQ(r, 1);
    // No lights, no light extension.
    Scene dark = s;
    dark.lights.clear();
    auto g = export_gltf(dark, false);
    ASSERT_TRUE(g);
    EXPECT_EQ(g->json.find("KHR_lights_punctual"), std::string::npos);
    EXPECT_NE(f->json.find("KHR_lights_punctual"), std::string::npos);
}

// ---- Hand-written files ----------------------------------------------------------------------

// A one-triangle glTF (positions, indices) with its .bin; `edit` changes the JSON before writing.
struct Written {
    std::string dir, path;
};
Written write_gltf(const std::string& tag, const std::function<void(json&, std::vector<unsigned char>&)>& edit = {}) {
    Written w;
    w.dir = test::make_temp_dir(tag);
    w.path = w.dir + "/t.gltf";
    std::vector<unsigned char> bin(36 + 6 + 2);
    const float p[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint16_t idx[3] = {0, 1, 2};
    std::memcpy(bin.data(), p, 36);
    std::memcpy(bin.data() + 36, idx, 6);
    json doc = {
        {"asset", {{"version", "2.0"}}},
        {"scene", 0},
        {"scenes", {{{"nodes", {0}}}}},
        {"nodes", {{{"name", "tri"}, {"mesh", 0}}}},
        {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}, {"material", 0}}}}}}},
        {"materials", {{{"name", "gold"}, {"pbrMetallicRoughness", {{"baseColorFactor", {1.0, 0.8, 0.4, 1.0}}, {"metallicFactor", 0.25}, {"roughnessFactor", 0.5}}}}}},
        {"accessors", {{{"bufferView", 0}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"}, {"min", {0, 0, 0}}, {"max", {1, 1, 0}}},
                       {{"bufferView", 1}, {"componentType", 5123}, {"count", 3}, {"type", "SCALAR"}}}},
        {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 36}}, {{"buffer", 0}, {"byteOffset", 36}, {"byteLength", 6}}}},
        {"buffers", {{{"uri", "t.bin"}, {"byteLength", bin.size()}}}}};
    if (edit) edit(doc, bin);
    test::write_text(w.path, doc.dump(2));
    std::ofstream(w.dir + "/t.bin", std::ios::binary).write(reinterpret_cast<const char*>(bin.data()), std::streamsize(bin.size()));
    return w;
}

TEST(GltfImport, MetallicRoughnessMapsToTheDocumentedBlinnPhong) {
    const Written w = write_gltf("gltf-pbr");
    auto r = import_scene(w.path);
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_EQ(r->scene.materials.size(), 1u);
    const Material& m = r->scene.materials[0];
    // docs/convert.md: kd = base (1 - metallic), ks = 0.04 (1 - metallic) + base metallic,
    // n = 2 / alpha^2 - 2 with alpha = roughness^2 = 0.25: n = 30.
    const double base[3] = {1.0, 0.8, 0.4};
    for (int c = 0; c < 3; ++c) {
        EXPECT_DOUBLE_EQ(m.kd[c], base[c] * 0.75);
        EXPECT_DOUBLE_EQ(m.ks[c], 0.04 * 0.75 + base[c] * 0.25);
    }
    EXPECT_DOUBLE_EQ(m.shininess, 30);
    EXPECT_EQ(m.model, SpecularModel::blinn_phong);
    // One line per material says so; no camera and no light: the documented defaults, said too.
    int mapped = 0;
    for (const std::string& line : r->warnings) mapped += line.find("glTF material 'gold': metallic-roughness mapped") != std::string::npos;
    EXPECT_EQ(mapped, 1);
    EXPECT_EQ(r->scene.lights.size(), 1u);
    // The inverse written for other viewers: n = 30 back to roughness 0.5.
    EXPECT_NEAR(roughness_from_shininess(30), 0.5, 1e-15);
}

struct BadCase {
    const char* name;
    std::function<void(json&, std::vector<unsigned char>&)> edit;
    const char* says;
};

TEST(GltfImport, BadInputGetsOneLineWithThePlaceAndTheCause) {
    // A real buffer file outside every test folder: refusing it must not depend on its absence.
    const Written source = write_gltf("gltf-source");
    const std::string outside_bin = (fs::path(source.dir).parent_path() / ("phongref-outside-" + std::to_string(getpid()) + ".bin")).string();
    fs::copy_file(source.dir + "/t.bin", outside_bin, fs::copy_options::overwrite_existing);
    const std::vector<BadCase> cases = {
        {"view beyond buffer", [](json& d, auto&) { d["bufferViews"][1]["byteLength"] = 600; }, "/bufferViews/1"},
        {"accessor count", [](json& d, auto&) { d["accessors"][0]["count"] = 4000000000LL; }, "/accessors/0: count"},
        {"index out of range", [](json&, auto& bin) { bin[36] = 7; }, "index 7"},
        {"no such view", [](json& d, auto&) { d["accessors"][1]["bufferView"] = 9; }, "/accessors/1/bufferView: index 9 does not exist"},
        {"lines", [](json& d, auto&) { d["meshes"][0]["primitives"][0]["mode"] = 1; }, "/meshes/0/primitives/0: mode 1"},
        {"NaN position", [](json&, auto& bin) { const float nan = NAN; std::memcpy(bin.data() + 4, &nan, 4); }, "position 0 is not finite"},
        {"Inf position", [](json&, auto& bin) { const float inf = INFINITY; std::memcpy(bin.data() + 20, &inf, 4); }, "position 1 is not finite"},
        {"missing buffer", [](json& d, auto&) { d["buffers"][0]["uri"] = "nothere.bin"; }, "nothere.bin"},
        {"outside the folder", [&](json& d, auto&) { d["buffers"][0]["uri"] = "../" + fs::path(outside_bin).filename().string(); }, "outside the scene's folder"},
        {"absolute path", [&](json& d, auto&) { d["buffers"][0]["uri"] = outside_bin; }, "outside the scene's folder"},
        {"sparse accessor", [](json& d, auto&) { d["accessors"][0]["sparse"] = {{"count", 1}, {"indices", {{"bufferView", 1}, {"componentType", 5123}}}, {"values", {{"bufferView", 0}}}}; }, "sparse"},
        {"not triangles", [](json& d, auto&) { d["accessors"][1]["count"] = 2; d["bufferViews"][1]["byteLength"] = 4; }, "not a whole number of triangles"},
        {"node cycle", [](json& d, auto&) { d["nodes"][0]["children"] = {0}; }, "/nodes/0"},
    };
    for (const BadCase& c : cases) {
        const Written w = write_gltf("gltf-bad", c.edit);
        auto r = import_scene(w.path);
        ASSERT_FALSE(r) << c.name;
        const std::string& m = r.error().message;
        EXPECT_EQ(m.rfind(w.path + ": ", 0), 0u) << c.name << ": " << m;
        EXPECT_NE(m.find(c.says), std::string::npos) << c.name << ": " << m;
        EXPECT_EQ(m.find('\n'), std::string::npos) << c.name << ": " << m;
        // Through the CLI: exit 3 and nothing written.
        const auto cli = test::run("'" + test::cli_path() + "' convert '" + w.path + "' '" + w.dir + "/out.json'");
        EXPECT_EQ(cli.exit_code, 3) << c.name << ": " << cli.output;
        EXPECT_FALSE(fs::exists(w.dir + "/out.json")) << c.name;
    }
    // --allow-outside lets the buffer outside the folder be read.
    const Written outside = write_gltf("gltf-outside", [&](json& d, auto&) { d["buffers"][0]["uri"] = "../" + fs::path(outside_bin).filename().string(); });
    auto allowed = import_scene(outside.path, {.allow_outside = true});
    EXPECT_TRUE(allowed) << allowed.error().message;
    // A symlink out of the folder is refused like the path it leads to.
    const Written linked = write_gltf("gltf-symlink", [](json& d, auto&) { d["buffers"][0]["uri"] = "link.bin"; });
    fs::create_symlink(outside_bin, linked.dir + "/link.bin");
    auto refused = import_scene(linked.path);
    ASSERT_FALSE(refused);
    EXPECT_NE(refused.error().message.find("outside the scene's folder"), std::string::npos) << refused.error().message;
    fs::remove(outside_bin);
}

TEST(GltfImport, BrokenGlbHeadersAreRefused) {
    const std::string dir = test::make_temp_dir("glb-bad");
    Scene s = load_reference("lambert_sphere.json");
    auto f = export_gltf(s, true);
    ASSERT_TRUE(f);
    auto write = [&](const std::string& name, std::vector<unsigned char> bytes) {
        std::ofstream(dir + "/" + name, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
        return dir + "/" + name;
    };
    std::vector<unsigned char> truncated(f->bytes.begin(), f->bytes.begin() + long(f->bytes.size() / 2));
    std::vector<unsigned char> magic = f->bytes, version = f->bytes, tiny(f->bytes.begin(), f->bytes.begin() + 10);
    magic[0] = 'X';
    version[4] = 3;
    const std::pair<std::string, const char*> cases[] = {
        {write("truncated.glb", truncated), "truncated"}, {write("magic.glb", magic), "wrong magic"},
        {write("version.glb", version), "GLB version 3"}, {write("tiny.glb", tiny), "truncated"}};
    for (const auto& [path, says] : cases) {
        auto r = import_scene(path);
        ASSERT_FALSE(r) << path;
        EXPECT_NE(r.error().message.find(says), std::string::npos) << r.error().message;
    }
    EXPECT_TRUE(import_scene(write("good.glb", f->bytes))) << "the unbroken file loads";
}

}  // namespace
}  // namespace phongref
