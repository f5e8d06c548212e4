// The POV-Ray exporter's text: what it leaves out, how it decomposes what one file cannot say,
// attenuation mappings, names that cannot break out of a comment, numbers that round-trip.
// Rendering the exports is povray_crossval_test.cpp's job.
#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <limits>
#include <regex>

#include "povray/povray_export.h"
#include "scene/camera.h"
#include "scene/load_scene.h"
#include "scene/tessellate.h"
#include "support.h"

namespace phongref {
namespace {

Scene load(const std::string& json) {
    auto s = load_scene_text(json, "inline.json", test::source_dir());
    if (!s) ADD_FAILURE() << s.error().message;
    return s ? *s : Scene{};
}

Scene load_reference(const std::string& name) {
    auto s = load_scene_file(test::source_dir() + "/reference_scenes/" + name);
    if (!s) ADD_FAILURE() << s.error().message;
    return s ? *s : Scene{};
}

PovrayExport exported(const Scene& s, PovrayOptions o = {}) {
    auto e = export_povray(s, o);
    if (!e) {
        ADD_FAILURE() << e.error().message;
        return {};
    }
    return *e;
}

bool contains(const std::string& text, const std::string& what) { return text.find(what) != std::string::npos; }
int count(const std::string& text, const std::string& what) {
    int n = 0;
    for (size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
    return n;
}
// The SDL with // comments removed: what POV-Ray parses.
std::string code_of(const std::string& sdl) { return std::regex_replace(sdl, std::regex("//[^\n]*"), ""); }

constexpr const char* kDiffuseOnly = R"({
  "image": {"width": 64, "height": 48},
  "camera": {"type": "perspective", "eye": [0, 0, 4], "target": [0, 0, 0], "fov_y": 40},
  "lights": [{"type": "point", "name": "key", "position": [2, 3, 4], "Ld": [1, 1, 1], "Ls": [0, 0, 0]}],
  "materials": {"white": {"kd": [0.8, 0.8, 0.8]}},
  "objects": [{"type": "sphere", "name": "ball", "material": "white", "segments": 8, "rings": 4}]
})";

TEST(PovrayExport, DiffuseOnlySceneHasNothingElse) {
    const PovrayExport e = exported(load(kDiffuseOnly));
    ASSERT_EQ(e.passes.size(), 1u);
    EXPECT_TRUE(e.notes.empty());
    const std::string code = code_of(e.passes[0].sdl);
    for (const char* absent : {"phong", "specular", "roughness", "phong_size", "#include", "#declare", "emission",
                               "ambient rgb", "ambient_light rgb", "fade_distance", "spotlight", "parallel",
                               "shadowless", "metallic", "reflection", "brilliance", "look_at"})
        EXPECT_FALSE(contains(code, absent)) << "unexpected '" << absent << "' in\n" << e.passes[0].sdl;
    EXPECT_EQ(count(code, "light_source"), 1);
    EXPECT_EQ(count(code, "mesh2"), 1);
    EXPECT_EQ(count(code, "no_shadow"), 1);  // shadows off per object, never `shadowless` lights
    // Linear light needs both of these in the file (and File_Gamma=1.0 on the command line).
    EXPECT_TRUE(contains(code, "#version 3.7;"));
    EXPECT_TRUE(contains(code, "assumed_gamma 1.0"));
    // POV-Ray's default finish has ambient 0.1 and diffuse 0.6: both must be overridden.
    EXPECT_TRUE(contains(code, "ambient_light 0"));
    EXPECT_TRUE(contains(code, "diffuse 1"));
}

// For every reference scene, each optional keyword appears exactly when the scene uses what it
// expresses (in the whole export: all passes together).
TEST(PovrayExport, ReferenceScenesUseOnlyWhatTheyNeed) {
    std::vector<std::string> names;
    for (const auto& entry : std::filesystem::directory_iterator(test::source_dir() + "/reference_scenes"))
        if (entry.path().extension() == ".json") names.push_back(entry.path().filename().string());
    // reference_scenes/ holds 28 scenes: fewer means some were lost, and an empty loop would pass.
    ASSERT_GE(names.size(), 28u);
    for (const std::string& name : names) {
        const Scene s = load_reference(name);
        std::string code;
        for (const PovrayPass& p : exported(s).passes) code += code_of(p.sdl);
        bool spot = false, directional = false, fade = false, phong = false, blinn = false, emission = false;
        Rgbd la = s.ambient;
        for (const Light& l : s.lights) {
            la += l.colours.La;
            spot |= std::holds_alternative<SpotLight>(l.kind);
            directional |= std::holds_alternative<DirectionalLight>(l.kind);
            if (const auto* p = std::get_if<PointLight>(&l.kind)) fade |= !p->attenuation.is_none() && p->attenuation.b + p->attenuation.c > 0;
            if (const auto* p = std::get_if<SpotLight>(&l.kind)) fade |= !p->attenuation.is_none() && p->attenuation.b + p->attenuation.c > 0;
        }
        bool ambient = false, any_ls = false;
        for (const Light& l : s.lights) any_ls |= !is_black(l.colours.Ls);
        for (const Object& o : s.objects) {
            const Material& m = s.materials[o.material];
            const bool lit = !is_black(m.ks) && any_ls;
            phong |= lit && m.model == SpecularModel::phong;
            blinn |= lit && m.model == SpecularModel::blinn_phong;
            emission |= !is_black(m.ke);
            ambient |= !is_black(m.ka * la);
        }
        EXPECT_EQ(contains(code, "spotlight"), spot) << name;
        EXPECT_EQ(contains(code, "parallel"), directional) << name;
        EXPECT_EQ(contains(code, "fade_distance"), fade) << name;
        EXPECT_EQ(contains(code, "phong_size"), phong) << name;
        EXPECT_EQ(contains(code, "roughness"), blinn) << name;
        EXPECT_EQ(contains(code, "emission"), emission) << name;
        EXPECT_EQ(contains(code, "ambient_light rgb"), ambient) << name;
        EXPECT_EQ(contains(code, "normal_vectors"), s.shading != ShadingMode::flat) << name;
        for (const char* never : {"#include", "#declare", "shadowless", "look_at", "metallic", "reflection"})
            EXPECT_FALSE(contains(code, never)) << name << ": " << never;
    }
}

TEST(PovrayExport, SpecularKeywordsOnlyForTheModelUsed) {
    const std::string code = code_of(exported(load_reference("phong_vs_blinn.json")).passes.back().sdl);
    EXPECT_EQ(count(code, "phong_size 32"), 1);
    EXPECT_EQ(count(code, "roughness 0.03125"), 1);  // 1/32, exactly representable
    const std::string blinn_only = code_of(exported(load_reference("shininess_blinn_10.json")).passes.back().sdl);
    EXPECT_FALSE(contains(blinn_only, "phong"));
    EXPECT_TRUE(contains(blinn_only, "roughness 0.1"));
}

TEST(PovrayExport, MeshIsTheRasterisersTessellation) {
    const Scene s = load(kDiffuseOnly);
    const auto meshes = tessellate(s);
    const std::string sdl = exported(s).passes[0].sdl;
    EXPECT_TRUE(contains(sdl, "vertex_vectors { " + std::to_string(meshes[0].positions.size()) + ","));
    EXPECT_TRUE(contains(sdl, "normal_vectors { " + std::to_string(meshes[0].normals.size()) + ","));
    EXPECT_TRUE(contains(sdl, "face_indices { " + std::to_string(meshes[0].triangles.size()) + ","));
    // Every vertex in shortest round-trip float form.
    const Vec3 p = meshes[0].positions[3];
    std::string text = "<";
    text += sdl_number(p.x);
    text += ',';
    text += sdl_number(p.y);
    text += ',';
    text += sdl_number(p.z);
    text += '>';
    EXPECT_TRUE(contains(sdl, text)) << text;
    // Flat shading: the face normal, so no normal_vectors.
    Scene flat = s;
    flat.shading = ShadingMode::flat;
    EXPECT_FALSE(contains(exported(flat).passes[0].sdl, "normal_vectors"));
}

TEST(PovrayExport, CameraUsesHorizontalAngleAndUnmirroredBasis) {
    const Scene s = load(kDiffuseOnly);
    const std::string sdl = exported(s).passes[0].sdl;
    const double h = horizontal_fov(s.camera, std::get<PerspectiveCamera>(s.camera.projection));
    EXPECT_TRUE(contains(sdl, "angle " + sdl_number(h))) << sdl;
    // right = forward x up, times the aspect ratio: +x for a camera looking down -z.
    EXPECT_TRUE(contains(sdl, "right <" + sdl_number(64.0 / 48.0) + ", 0, 0>")) << sdl;
    EXPECT_TRUE(contains(sdl, "up <0, 1, 0>"));
    EXPECT_TRUE(contains(sdl, "direction <0, 0, -1>"));
}

TEST(PovrayExport, NamesCannotBreakOutOfComments) {
    Scene s = load(kDiffuseOnly);
    const std::string evil = "x\n#include \"/etc/passwd\"\r\n/* */ // \\ \"\x01\xff";
    s.description = evil;
    s.lights[0].name = evil;
    s.objects[0].name = evil;
    s.materials[0].name = evil;
    const std::string sdl = exported(s).passes[0].sdl;
    EXPECT_FALSE(contains(sdl, "/etc/passwd\""));
    EXPECT_FALSE(contains(sdl, "#include"));
    EXPECT_FALSE(contains(sdl, "/*"));
    EXPECT_FALSE(contains(sdl, "\r"));
    // Each name stays on its comment line: every line holding the name's escaped text starts with //.
    std::stringstream lines(sdl);
    for (std::string line; std::getline(lines, line);) {
        if (contains(line, "etc")) {
            EXPECT_EQ(line.rfind("//", 0), 0u) << line;
        }
    }
    EXPECT_EQ(sdl_comment_text("a/b*c\"d#e\\f\ng"), "a\\x2Fb\\x2Ac\\x22d\\x23e\\x5Cf\\x0Ag");
}

TEST(PovrayExport, NumbersRoundTrip) {
    for (double v : {0.1, 1.0 / 3.0, 1e-300, 123456789.125, -2.5e-7}) {
        const std::string t = sdl_number(v);
        double back = 0;
        std::from_chars(t.data(), t.data() + t.size(), back);
        EXPECT_EQ(back, v) << t;
    }
    EXPECT_EQ(sdl_number(0.1), "0.1");
    EXPECT_EQ(sdl_number(-0.0), "0");
    EXPECT_EQ(sdl_number(0.1f), "0.1");
}

// 1/(a + b d + c d^2) against the mapped fade sum over the range it was made for.
double mapping_error(const Attenuation& k, double lo, double hi) {
    const FadeMapping m = map_attenuation(k, lo, hi);
    double worst = 0;
    for (int i = 0; i <= 1000; ++i) {
        const double d = lo + (hi - lo) * i / 1000;
        worst = std::max(worst, std::abs(evaluate_fade(m, d) * (k.a + k.b * d + k.c * d * d) - 1));
    }
    return worst;
}

TEST(PovrayExport, AttenuationMappings) {
    // Exact cases (docs/povray.md, "Attenuation") to rounding: 1e-12 relative.
    constexpr double kExact = 1e-12;
    EXPECT_LT(mapping_error({2, 0, 0}, 0.5, 20), kExact);
    EXPECT_LT(mapping_error({1, 0.7, 0}, 0.5, 20), kExact);
    EXPECT_LT(mapping_error({1, 0, 0.3}, 0.5, 20), kExact);
    EXPECT_LT(mapping_error({1, 3, 2}, 0.5, 20), kExact);  // real roots -1, -2: two lights
    EXPECT_EQ(map_attenuation({1, 3, 2}, 0.5, 20).terms.size(), 2u);
    // a = 0 uses a tiny fade distance f: relative error about (f/d)^p, stated, and below 1e-7
    // (f is at least 1e-8, above POV-Ray's 1e-10 "no fade" guard).
    for (Attenuation k : {Attenuation{0, 0, 1}, Attenuation{0, 1, 0}, Attenuation{0, 1, 1}}) {
        const FadeMapping m = map_attenuation(k, 0.5, 20);
        EXPECT_LT(m.max_relative_error, 1e-7) << m.method;
        // The stated (f/d_min)^p is the exact error, reached at d_min (a grid point): measured
        // within 3e-8 of it, the rounding of |v - 1| (~1e-16) on an error of ~1e-9. 1% covers that.
        EXPECT_LE(mapping_error(k, 0.5, 20), 1.01 * m.max_relative_error) << m.method;
    }
    // Complex and double roots: approximated, and the stated error is the real one.
    for (Attenuation k : {Attenuation{1, 0.5, 0.25}, Attenuation{1, 2, 1}, Attenuation{1, 0.1, 1}}) {
        const FadeMapping m = map_attenuation(k, 1.5, 3.2);
        EXPECT_GT(m.max_relative_error, 0);
        EXPECT_LT(m.max_relative_error, 1e-3) << m.method;
        // The stated error is measured on a 2049-point grid, this one on 1001 points: measured
        // agreement within 4e-12 relative. 10% still says "the stated error is the real one" (not
        // off by a factor); 1e-9 is absolute slack for a stated error near rounding level.
        EXPECT_NEAR(mapping_error(k, 1.5, 3.2), m.max_relative_error, 0.1 * m.max_relative_error + 1e-9) << m.method;
    }
}

// Every case the exporter decomposes (tests/scenes/decompositions.json, shared with
// povray_crossval_test, which renders it).
const std::string kDecompositions = test::read_text(test::source_dir() + "/tests/scenes/decompositions.json");

TEST(PovrayExport, DecomposesWhatOneFileCannotSay) {
    const PovrayExport e = exported(load(kDecompositions));
    std::vector<std::string> names;
    for (const PovrayPass& p : e.passes) names.push_back(p.name);
    EXPECT_EQ(names, (std::vector<std::string>{"main", "ambient", "specular_r", "specular_g", "specular_b"}));
    EXPECT_EQ(e.passes[2].channel, 0);
    EXPECT_EQ(e.passes[4].channel, 2);
    // The main pass keeps diffuse only; the ambient pass has a white pigment and no lights.
    EXPECT_FALSE(contains(code_of(e.passes[0].sdl), "phong"));
    EXPECT_FALSE(contains(code_of(e.passes[0].sdl), "ambient rgb"));
    EXPECT_FALSE(contains(code_of(e.passes[1].sdl), "light_source"));
    EXPECT_TRUE(contains(e.passes[1].sdl, "ambient_light rgb <0.1, 0.2, 0.3>"));
    // Every case is stated; the approximation with its error.
    std::string notes;
    for (const std::string& n : e.notes) notes += n + "\n";
    EXPECT_TRUE(contains(notes, "not grey")) << notes;
    EXPECT_TRUE(contains(notes, "kd channel 1 = 0")) << notes;
    EXPECT_TRUE(contains(notes, "complex roots")) << notes;
    EXPECT_TRUE(contains(notes, "largest relative error")) << notes;
    EXPECT_TRUE(contains(notes, "real roots")) << notes;
    EXPECT_GT(e.max_relative_error, 0);
    EXPECT_LT(e.max_relative_error, 1e-3);
    // The first file says what else to sum.
    EXPECT_TRUE(contains(e.passes[0].sdl, "//   specular_g (channel G only)"));
    // A negative light for the partial fractions of the real-root attenuation.
    EXPECT_TRUE(std::regex_search(e.passes[0].sdl, std::regex("color rgb -[0-9]")));
}

TEST(PovrayExport, LsDifferentFromLdGetsASpecularPass) {
    const PovrayExport e = exported(load_reference("coloured_lights.json"));
    ASSERT_EQ(e.passes.size(), 2u);
    EXPECT_EQ(e.passes[1].name, "specular");
    EXPECT_EQ(e.passes[1].channel, -1);
    // Ls proportional to Ld for every light with one factor: one file.
    Scene s = load_reference("two_lights.json");
    for (Light& l : s.lights) l.colours.Ls = l.colours.Ld * 0.5;
    const PovrayExport one = exported(s);
    EXPECT_EQ(one.passes.size(), 1u);
}

TEST(PovrayExport, TermsForTheRunner) {
    const Scene s = load(kDecompositions);
    for (PovrayTerms t : {PovrayTerms::ambient, PovrayTerms::diffuse, PovrayTerms::coverage}) {
        PovrayOptions o;
        o.terms = t;
        EXPECT_EQ(exported(s, o).passes.size(), 1u) << to_string(t);
    }
    PovrayOptions o;
    o.terms = PovrayTerms::diffuse;
    o.light = 1;
    const std::string one_light = exported(s, o).passes[0].sdl;
    EXPECT_TRUE(contains(one_light, "spotlight"));
    EXPECT_FALSE(contains(one_light, "// light 0"));
    o.light = 7;
    EXPECT_FALSE(export_povray(s, o));
    o.light = -2;  // -1 is every light; anything lower is no light at all
    EXPECT_FALSE(export_povray(s, o));
}

// A non-finite value never reaches the SDL: the export fails, naming it on one line.
TEST(PovrayExport, RejectsNonFiniteValues) {
    Scene s = load(kDecompositions);
    s.materials[0].kd.g = std::numeric_limits<double>::quiet_NaN();
    auto e = export_povray(s);
    ASSERT_FALSE(e);
    EXPECT_TRUE(contains(e.error().message, "material 0 kd")) << e.error().message;
    EXPECT_TRUE(contains(e.error().message, "not finite")) << e.error().message;
    EXPECT_FALSE(contains(e.error().message, "\n")) << e.error().message;
    Scene l = load(kDecompositions);
    l.lights[0].colours.Ld.r = std::numeric_limits<double>::infinity();
    e = export_povray(l);
    ASSERT_FALSE(e);
    EXPECT_TRUE(contains(e.error().message, "light 0 Ld")) << e.error().message;
}

TEST(PovrayExport, AnalyticShapes) {
    PovrayOptions o;
    o.analytic = true;
    const std::string sdl = exported(load_reference("directional_light.json"), o).passes[0].sdl;
    EXPECT_EQ(count(sdl, "sphere {"), 1);
    EXPECT_EQ(count(sdl, "polygon { 4"), 1);
    EXPECT_FALSE(contains(sdl, "mesh2"));
    EXPECT_FALSE(export_povray(load_reference("obj_mesh.json"), o));
}

TEST(PovrayExport, OneSidedScenesLeaveOutBackFaces) {
    Scene s = load(kDiffuseOnly);
    s.two_sided = false;
    const auto meshes = tessellate(s);
    const std::string sdl = exported(s).passes[0].sdl;
    const std::smatch m = [&] {
        std::smatch r;
        std::regex_search(sdl, r, std::regex("face_indices \\{ ([0-9]+),"));
        return r;
    }();
    ASSERT_EQ(m.size(), 2u);
    const size_t kept = std::stoul(m[1]);
    EXPECT_LT(kept, meshes[0].triangles.size());
    EXPECT_GT(kept, meshes[0].triangles.size() / 4);
}

TEST(PovrayExport, WritesPassFilesNextToTheMainFile) {
    const std::string dir = test::make_temp_dir("povray-export");
    const std::string out = dir + "/scene.pov";
    auto ok = export_scene_povray(load(kDecompositions), out);
    ASSERT_TRUE(ok) << ok.error().message;
    for (const char* f : {"scene.pov", "scene.ambient.pov", "scene.specular_r.pov", "scene.specular_g.pov",
                          "scene.specular_b.pov"})
        EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
    EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), std::filesystem::directory_iterator()), 5);
    EXPECT_FALSE(export_scene_povray(load(kDiffuseOnly), dir + "/missing/folder/x.pov"));
}

TEST(PovrayExport, CommandLineWritesEveryPassAndStatesTheNotes) {
    const std::string dir = test::make_temp_dir("povray-export-cli");
    test::write_text(dir + "/decompositions.json", kDecompositions);
    const auto r = test::run(test::cli_path() + " export " + dir + "/decompositions.json --to povray -o " + dir + "/out.pov");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_TRUE(contains(r.output, "complex roots")) << r.output;
    EXPECT_TRUE(std::filesystem::exists(dir + "/out.pov"));
    EXPECT_TRUE(std::filesystem::exists(dir + "/out.specular_b.pov"));
    EXPECT_EQ(test::read_text(dir + "/out.pov"), exported(load(kDecompositions)).passes[0].sdl);
}

}  // namespace
}  // namespace phongref
