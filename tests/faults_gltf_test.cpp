// Hostile glTF files (docs/convert.md) and the idempotence of conversion: the GLB
// container checked before tinygltf reads it, the native loader's bounds on every imported
// scene with the glTF pointer of the culprit, `convert` refusing what it could not read back,
// indices that tinygltf reads into an int, and a second round trip that changes no bit.
// Not for: the glTF mapping itself (gltf_format_test.cpp, blender_gltf_test.cpp).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>

#include "gltf/gltf_export.h"
#include "raster/render.h"
#include "scene/import_scene.h"
#include "scene/load_scene.h"
#include "scene/text_sanitize.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string read_bytes(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
}
void write_bytes(const std::string& path, const std::string& bytes) {
    std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
}
uint32_t u32(const std::string& b, size_t at) {
    uint32_t v = 0;
    for (int k = 0; k < 4; ++k) v |= uint32_t(static_cast<unsigned char>(b[at + size_t(k)])) << (8 * k);
    return v;
}
void put_u32(std::string& b, size_t at, uint32_t v) {
    for (int k = 0; k < 4; ++k) b[at + size_t(k)] = char((v >> (8 * k)) & 0xff);
}

// `phongref convert IN OUT`: its exit code and output, and whether OUT exists afterwards.
struct Converted {
    int exit_code;
    std::string output;
    bool wrote;
};
Converted convert(const std::string& in, const std::string& out) {
    std::error_code ec;
    fs::remove(out, ec);
    const auto r = test::run("'" + test::cli_path() + "' convert '" + in + "' '" + out + "'");
    return {r.exit_code, r.output, fs::exists(out)};
}

// ---- Item 6: the GLB container -------------------------------------------------------------

// A phongref .glb with a BIN chunk (the spot light scene's ground plane is tessellated into it).
std::string glb_with_bin() {
    auto s = load_scene_file(test::source_dir() + "/reference_scenes/spot_light.json");
    if (!s) throw std::runtime_error(s.error().message);
    auto f = export_gltf(*s, true);
    if (!f) throw std::runtime_error(f.error().message);
    return std::string(f->bytes.begin(), f->bytes.end());
}

TEST(FaultsGltf, GlbContainerIsCheckedAgainstTheBytesReadBeforeTinygltf) {
    const std::string dir = test::make_temp_dir("faults-glb");
    const std::string good = glb_with_bin();
    const size_t bin = 20 + u32(good, 12);  // the BIN chunk's header
    ASSERT_EQ(u32(good, bin + 4), 0x004E4942u) << "the export has a BIN chunk second";
    struct Case {
        const char* name;
        std::function<void(std::string&)> edit;
        std::string says;  // the offset and the cause
    };
    const std::vector<Case> cases = {
        // The case: tinygltf 2.7 compared the BIN length with the file without the
        // chunk's 8-byte header, and read 8 bytes past the buffer.
        {"BIN chunk 8 bytes past the end", [&](std::string& b) { put_u32(b, bin, u32(b, bin) + 8); },
         "offset " + std::to_string(bin) + ": chunk 1: " + std::to_string(u32(good, bin) + 8) + " bytes"},
        {"BIN chunk 4 bytes past the end", [&](std::string& b) { put_u32(b, bin, u32(b, bin) + 4); }, "offset " + std::to_string(bin) + ": chunk 1"},
        {"BIN length not a multiple of 4", [&](std::string& b) { put_u32(b, bin, u32(b, bin) - 1); }, "offset " + std::to_string(bin) + ": chunk 1: length"},
        {"JSON length not a multiple of 4", [&](std::string& b) { put_u32(b, 12, u32(b, 12) - 2); }, "offset 12: chunk 0: length"},
        {"JSON chunk past the end", [&](std::string& b) { put_u32(b, 12, u32(b, 12) + 4096); }, "offset 12: chunk 0"},
        {"half a chunk header after BIN", [&](std::string& b) { b += std::string(4, '\0'); put_u32(b, 8, uint32_t(b.size())); },
         "offset " + std::to_string(good.size()) + ": chunk 2: its 8-byte header has only 4 bytes"},
        {"a second JSON chunk", [&](std::string& b) { b += std::string("\4\0\0\0JSON{}  ", 12); put_u32(b, 8, uint32_t(b.size())); },
         "offset " + std::to_string(good.size() + 4) + ": chunk 2 is a second JSON chunk"},
        {"header length short of the file", [&](std::string& b) { put_u32(b, 8, u32(b, 8) - 4); }, "offset 8: the header says"},
    };
    for (const Case& c : cases) {
        std::string bytes = good;
        c.edit(bytes);
        const std::string path = dir + "/bad.glb";
        write_bytes(path, bytes);
        auto r = import_scene(path);
        if (r) {  // each case on its own: one that loads does not hide the others
            ADD_FAILURE() << c.name << ": loaded";
            continue;
        }
        EXPECT_NE(r.error().message.find(path + ": " + c.says), std::string::npos) << c.name << ": " << r.error().message;
        const Converted cli = convert(path, dir + "/out.json");
        EXPECT_EQ(cli.exit_code, 3) << c.name << ": " << cli.output;
        EXPECT_FALSE(cli.wrote) << c.name;
        // One line: the error and nothing else.
        EXPECT_EQ(std::count(cli.output.begin(), cli.output.end(), '\n'), 1) << c.name << ": " << cli.output;
    }
    // glTF 2.0, 4.4.3.1: chunks of unknown types after JSON and BIN are skipped, and the
    // scene is the one without them.
    std::string extra = good + std::string("\x08\0\0\0XTRA12345678", 16);
    put_u32(extra, 8, uint32_t(extra.size()));
    write_bytes(dir + "/good.glb", good);
    write_bytes(dir + "/extra.glb", extra);
    auto a = import_scene(dir + "/good.glb"), b = import_scene(dir + "/extra.glb");
    ASSERT_TRUE(a) << a.error().message;
    ASSERT_TRUE(b) << b.error().message;
    EXPECT_TRUE(a->scene == b->scene);
}

// ---- Items 7 and 16: a small glTF to break -----------------------------------------------------

// One triangle (3 float positions, 3 uint16 indices) in t.bin, on node 0 under node 1, with a
// camera on node 2, a light on node 3 and one material; `edit` changes the JSON before writing.
std::string write_gltf(const std::string& dir, const std::function<void(json&)>& edit) {
    std::string bin(44, '\0');
    const float p[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    std::memcpy(bin.data(), p, sizeof p);
    const uint16_t idx[3] = {0, 1, 2};
    std::memcpy(bin.data() + 36, idx, sizeof idx);
    write_bytes(dir + "/t.bin", bin);
    json d = {
        {"asset", {{"version", "2.0"}}},
        {"scene", 0},
        {"scenes", {{{"nodes", {1, 2, 3}}}}},
        {"nodes", {{{"mesh", 0}}, {{"children", {0}}}, {{"camera", 0}, {"translation", {0.3, 0.3, 3}}},
                   {{"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}, {"translation", {0, 0, 2}}}}},
        {"cameras", {{{"type", "perspective"}, {"perspective", {{"yfov", 0.8}, {"znear", 0.1}, {"zfar", 100}}}}}},
        {"extensionsUsed", {"KHR_lights_punctual"}},
        {"extensions", {{"KHR_lights_punctual", {{"lights", {{{"type", "point"}, {"intensity", 100}}}}}}}},
        {"materials", {{{"pbrMetallicRoughness", {{"baseColorFactor", {0.8, 0.2, 0.2, 1}}, {"metallicFactor", 0}, {"roughnessFactor", 0.5}}}}}},
        {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}, {"material", 0}}}}}}},
        {"accessors", {{{"bufferView", 0}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"}},
                       {{"bufferView", 1}, {"componentType", 5123}, {"count", 3}, {"type", "SCALAR"}}}},
        {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 36}}, {{"buffer", 0}, {"byteOffset", 36}, {"byteLength", 6}}}},
        {"buffers", {{{"uri", "t.bin"}, {"byteLength", 44}}}},
    };
    edit(d);
    write_bytes(dir + "/t.gltf", d.dump());
    return dir + "/t.gltf";
}

struct Refused {
    const char* name;
    std::function<void(json&)> edit;
    std::string says;  // the place (the glTF pointer), and what the cause must hold
    std::string cause;
};

// Each case: import_scene refuses it with "<file>: <place>...: ...<cause>" on one line, and
// `convert` to .json exits 3 and writes nothing.
void expect_refused(const std::vector<Refused>& cases, const std::string& tag) {
    for (const Refused& c : cases) {
        const std::string dir = test::make_temp_dir(tag);
        const std::string path = write_gltf(dir, c.edit);
        auto r = import_scene(path);
        if (r) {
            ADD_FAILURE() << c.name << ": loaded";
            continue;
        }
        const std::string& m = r.error().message;
        EXPECT_EQ(m.rfind(path + ": " + c.says, 0), 0u) << c.name << ": " << m;
        EXPECT_NE(m.find(c.cause), std::string::npos) << c.name << ": " << m;
        EXPECT_EQ(m.find('\n'), std::string::npos) << c.name << ": " << m;
        const Converted cli = convert(path, dir + "/out.json");
        EXPECT_EQ(cli.exit_code, 3) << c.name << ": " << cli.output;
        EXPECT_FALSE(cli.wrote) << c.name;
    }
}

TEST(FaultsGltf, TheUnbrokenFileLoads) {
    // The cases below break one thing each in a file that is otherwise fine.
    const std::string dir = test::make_temp_dir("faults-gltf-good");
    auto r = import_scene(write_gltf(dir, [](json&) {}));
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_EQ(r->scene.objects.size(), 1u);
    const Converted cli = convert(dir + "/t.gltf", dir + "/out.json");
    EXPECT_EQ(cli.exit_code, 0) << cli.output;
    EXPECT_TRUE(load_scene_file(dir + "/out.json"));
}

// Item 7: the native loader's rules, after import, naming the glTF culprit.
TEST(FaultsGltf, ImportedValuesAreHeldToTheNativeLoadersBounds) {
    expect_refused(
        {
            // Nested scales of 1e200 gave a camera eye of (inf, inf, nan) and exit 0.
            {"scale 1e200 twice", [](json& d) { d["nodes"][0]["scale"] = {1e200, 1e200, 1e200}; d["nodes"][1]["scale"] = {1e200, 1e200, 1e200}; },
             "/nodes/1/scale", "scale[0] is 1e+200, beyond the supported magnitude 1e12"},
            {"scale 1e30", [](json& d) { d["nodes"][0]["scale"] = {1, 1e30, 1}; }, "/nodes/0/scale", "scale[1] is 1e+30"},
            {"translation 2e12", [](json& d) { d["nodes"][2]["translation"] = {0, 0, 2e12}; }, "/nodes/2/translation", "translation[2] is 2e+12"},
            // Each number within 1e12, their product 1e18: the world position is out of bounds.
            {"scales 1e6 on two nodes", [](json& d) { d["nodes"][0]["scale"] = {1e6, 1e6, 1e6}; d["nodes"][1]["scale"] = {1e9, 1e9, 1e9}; },
             "/nodes/0", "reaches 1e+15 in world space after its transform, beyond the supported magnitude 1e12"},
            // ks = baseColor * metallic.
            {"ks 1e308", [](json& d) { d["materials"][0]["pbrMetallicRoughness"] = {{"baseColorFactor", {1e308, 1, 1, 1}}, {"metallicFactor", 1}}; },
             "/materials/0", "ks[0] is 1e+308"},
            {"intensity 1e300", [](json& d) { d["extensions"]["KHR_lights_punctual"]["lights"][0]["intensity"] = 1e300; },
             "/extensions/KHR_lights_punctual/lights/0", "beyond the supported magnitude 1e12"},
            {"zfar 1e15", [](json& d) { d["cameras"][0]["perspective"]["zfar"] = 1e15; }, "/cameras/0/perspective/zfar", "far is 1e+15"},
            {"the light's node far away", [](json& d) { d["nodes"][3]["scale"] = {1e7, 1e7, 1e7}; d["nodes"][3]["translation"] = {0, 0, 1e12}; d["nodes"][3]["children"] = {4}; d["nodes"][3].erase("extensions");
                                                         d["nodes"].push_back({{"translation", {0, 0, 1e6}}, {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}}); },
             "/nodes/4", "position"},
        },
        "faults-gltf-bounds");
}

// Item 7 for OBJ, through the same check: without a sidecar the camera framing a mesh 9.9e11
// deep stands within 1e12 (at z 8e11) but its far plane, set to reach the far side, does not
// (3.6e12). The OBJ loaded, and `convert` to .json wrote a scene the native loader refused.
TEST(FaultsGltf, ObjScenesAreHeldToTheNativeRulesToo) {
    const std::string dir = test::make_temp_dir("faults-obj-far");
    test::write_text(dir + "/far.obj", "v 0 0 -990000000000\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    auto r = import_scene(dir + "/far.obj");
    ASSERT_FALSE(r) << "loaded";
    EXPECT_EQ(r.error().message.rfind(dir + "/far.obj (the defaults without a sidecar, docs/convert.md) (phongref's /camera/far): far is ", 0), 0u)
        << r.error().message;
    const Converted cli = convert(dir + "/far.obj", dir + "/out.json");
    EXPECT_EQ(cli.exit_code, 3) << cli.output;
    EXPECT_FALSE(cli.wrote);
    // A mesh a tenth as deep is fine, and its .json loads.
    test::write_text(dir + "/near.obj", "v 0 0 -99000000000\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const Converted near = convert(dir + "/near.obj", dir + "/near.json");
    EXPECT_EQ(near.exit_code, 0) << near.output;
    EXPECT_TRUE(load_scene_file(dir + "/near.json"));
}

// Found by fuzz_run's obj target: an MTL name that is not UTF-8 (Latin-1, as older exporters
// write) made the after-import check's JSON writer throw (an internal error). Names are made
// valid UTF-8 on import; two names that differ only in their bad bytes stay distinct.
TEST(FaultsGltf, ObjNamesThatAreNotUtf8AreImportedAsValidUtf8) {
    const std::string dir = test::make_temp_dir("faults-obj-latin1");
    test::write_text(dir + "/m.mtl", "newmtl mat\xe9riau\nKd 1 0 0\nnewmtl mat\xe8riau\nKd 0 1 0\n");
    test::write_text(dir + "/m.obj", "mtllib m.mtl\nv 0 0 -3\nv 1 0 -3\nv 0 1 -3\nv 1 1 -3\no \xffpart\n"
                                     "usemtl mat\xe9riau\nf 1 2 3\nusemtl mat\xe8riau\nf 2 4 3\n");
    auto r = import_scene(dir + "/m.obj");
    ASSERT_TRUE(r) << r.error().message;
    std::set<std::string> names;
    for (const Material& m : r->scene.materials) {
        EXPECT_EQ(valid_utf8(m.name), m.name) << "not UTF-8: " << m.name;
        names.insert(m.name);
    }
    EXPECT_EQ(names.size(), r->scene.materials.size()) << "two materials got one name";
    for (const Object& o : r->scene.objects) EXPECT_EQ(valid_utf8(o.name), o.name);
    // And the scene converts to native JSON that loads (before the fix: exit 4, internal error).
    const Converted cli = convert(dir + "/m.obj", dir + "/m.json");
    EXPECT_EQ(cli.exit_code, 0) << cli.output;
    EXPECT_TRUE(load_scene_file(dir + "/m.json"));
}

// Item 16: what tinygltf 2.7 reads into an int, checked in the JSON; the node forest.
TEST(FaultsGltf, IndicesOffsetsAndTheNodeHierarchyAreChecked) {
    expect_refused(
        {
            // Without `scenes`, the roots are the nodes no other names: a cycle has none, and
            // its mesh was silently left out.
            {"cycle without scenes", [](json& d) { d.erase("scenes"); d.erase("scene"); d["nodes"][0]["children"] = {1}; },
             "/nodes/", "the node hierarchy is not a tree"},
            {"cycle with scenes", [](json& d) { d["nodes"][0]["children"] = {1}; }, "/nodes/", "the node hierarchy is not a tree"},
            {"a node with two parents", [](json& d) { d["nodes"][2]["children"] = {0}; }, "/nodes/0", "a child of both /nodes/1 and /nodes/2"},
            {"negative byteOffset", [](json& d) { d["bufferViews"][1]["byteOffset"] = -36; }, "/bufferViews/1/byteOffset", "-36 is not an integer >= 0"},
            {"negative indices", [](json& d) { d["meshes"][0]["primitives"][0]["indices"] = -1; }, "/meshes/0/primitives/0/indices", "-1 is not an index"},
            {"negative scene", [](json& d) { d["scene"] = -1; }, "/scene", "-1 is not an index"},
            {"a string light index", [](json& d) { d["nodes"][3]["extensions"]["KHR_lights_punctual"]["light"] = "0"; },
             "/nodes/3/extensions/KHR_lights_punctual/light", "\"0\" is not an index"},
            {"a fractional mesh index", [](json& d) { d["nodes"][0]["mesh"] = 0.5; }, "/nodes/0/mesh", "0.5 is not an index"},
            // Beyond int: tinygltf's int made it -2147483648 in the message.
            {"mesh 3000000000", [](json& d) { d["nodes"][0]["mesh"] = 3000000000LL; }, "/nodes/0/mesh", "index 3000000000 does not exist (/meshes has 1)"},
            {"light 7", [](json& d) { d["nodes"][3]["extensions"]["KHR_lights_punctual"]["light"] = 7; },
             "/nodes/3/extensions/KHR_lights_punctual/light", "index 7 does not exist (/extensions/KHR_lights_punctual/lights has 1)"},
            {"accessor 2^31", [](json& d) { d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 2147483648LL; },
             "/meshes/0/primitives/0/attributes/POSITION", "index 2147483648 does not exist"},
        },
        "faults-gltf-indices");
}

// Item 7: convert reads back what it wrote. A phongref glTF names the OBJ file a mesh came from
// in its extras; a .json target names that file instead of holding the mesh, so a file naming
// one that does not exist converted (exit 0) into a scene the loader refuses.
TEST(FaultsGltf, ConvertRefusesAnOutputItCouldNotReadBack) {
    const std::string dir = test::make_temp_dir("faults-gltf-reload");
    auto s = load_scene_file(test::source_dir() + "/reference_scenes/obj_mesh.json");
    ASSERT_TRUE(s) << s.error().message;
    auto f = export_gltf(*s, false, "t.bin");
    ASSERT_TRUE(f) << f.error().message;
    json d = json::parse(f->json);
    bool named = false;
    for (json& n : d["nodes"])
        if (n.contains("extras") && n["extras"]["phongref"].value("type", "") == "mesh") n["extras"]["phongref"]["source"] = "missing.obj", named = true;
    ASSERT_TRUE(named) << "the export names the mesh's OBJ file";
    write_bytes(dir + "/t.gltf", d.dump());
    write_bytes(dir + "/t.bin", std::string(f->bytes.begin(), f->bytes.end()));
    ASSERT_TRUE(import_scene(dir + "/t.gltf")) << "the glTF itself loads: its mesh is in its buffers";
    const Converted cli = convert(dir + "/t.gltf", dir + "/out.json");
    EXPECT_EQ(cli.exit_code, 3) << cli.output;
    EXPECT_FALSE(cli.wrote);
    EXPECT_NE(cli.output.find("would not load back"), std::string::npos) << cli.output;
    EXPECT_NE(cli.output.find("missing.obj"), std::string::npos) << cli.output;
    // The same file to a target that holds the mesh itself is fine.
    const Converted glb = convert(dir + "/t.gltf", dir + "/out.glb");
    EXPECT_EQ(glb.exit_code, 0) << glb.output;
}

// ---- Also: a second round trip changes nothing ------------------------------------------------

void expect_identical_render(const std::string& a, const std::string& b) {
    auto sa = import_scene(a), sb = import_scene(b);
    ASSERT_TRUE(sa) << sa.error().message;
    ASSERT_TRUE(sb) << sb.error().message;
    const RenderResult ra = render(sa->scene), rb = render(sb->scene);
    ASSERT_EQ(ra.color.size(), rb.color.size());
    size_t differ = 0;
    for (size_t i = 0; i < ra.color.size(); ++i) differ += std::memcmp(&ra.color.data()[i], &rb.color.data()[i], sizeof(float)) != 0;
    EXPECT_EQ(differ, 0u) << a << " and " << b << ": values that differ in some bit";
}

// Blender 3.4's own .glb (tests/fuzz/corpus/gltf, made by blender_small_seeds.py): its float
// normals, renormalised by the loader and stored as float again, moved in the last bit from the
// first .json to the second. The first conversion now makes them fixed points
// (docs/convert.md, "Normals"), so every later file of each format is the same bytes.
TEST(FaultsGltf, ConversionOfABlenderGlbIsIdempotentFromTheFirstRoundTrip) {
    const std::string dir = test::make_temp_dir("faults-gltf-idempotent");
    const std::string blender = test::source_dir() + "/tests/fuzz/corpus/gltf/blender_scene.glb";
    const std::vector<std::string> chain = {blender, dir + "/a.json", dir + "/b.glb", dir + "/c.json", dir + "/d.glb", dir + "/e.json"};
    for (size_t i = 1; i < chain.size(); ++i) {
        const Converted c = convert(chain[i - 1], chain[i]);
        ASSERT_EQ(c.exit_code, 0) << chain[i] << ": " << c.output;
    }
    auto source = import_scene(blender);
    ASSERT_TRUE(source) << source.error().message;
    size_t normals = 0;
    for (const Object& o : source->scene.objects)
        if (const auto* m = std::get_if<TriangleMesh>(&o.shape)) normals += m->normals.size();
    ASSERT_GT(normals, 100u) << "the file has normals to move";
    EXPECT_EQ(read_bytes(dir + "/a.json"), read_bytes(dir + "/c.json")) << "the first .json is the second";
    EXPECT_EQ(read_bytes(dir + "/c.json"), read_bytes(dir + "/e.json")) << "the second .json is the third";
    EXPECT_EQ(read_bytes(dir + "/b.glb"), read_bytes(dir + "/d.glb")) << "the first .glb is the second";
    expect_identical_render(dir + "/a.json", dir + "/e.json");
    expect_identical_render(dir + "/b.glb", dir + "/d.glb");
}

}  // namespace
}  // namespace phongref
