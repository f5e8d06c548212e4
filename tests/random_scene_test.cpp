// The random scene generator and the scene mutations held to their contracts: every scene
// loads, the text is deterministic, every feature turns up, scenes show lit geometry, and each
// mutation changes exactly its documented field by its documented factor.
#include <gtest/gtest.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validation_results.hpp>
#include <valijson/validator.hpp>

#include "masks/checkable.h"
#include "crossval/core.h"
#include "crossval/phongref_adapter.h"
#include "crossval/povray_adapter.h"
#include "raster/render.h"
#include "scene/load_scene.h"
#include "scene/tessellate.h"
#include "scenegen/mutate.h"
#include "scenegen/random_scene.h"
#include "support.h"

namespace phongref {
namespace {

RandomSceneOptions mesh_options() {
    RandomSceneOptions o;
    o.mesh_dir = PHONGREF_SOURCE_DIR "/reference_scenes/meshes";
    return o;
}

// A rejected scene is a generator bug: fail with the text and the loader's one-line reason.
std::optional<Scene> load_generated(uint64_t seed, uint64_t index) {
    const std::string text = random_scene_json(seed, index, mesh_options());
    auto s = load_scene_text(text, "random_scene_" + std::to_string(seed) + "_" + std::to_string(index) + ".json",
                             test::source_dir());
    if (!s) {
        ADD_FAILURE() << "seed " << seed << " index " << index << " rejected: " << s.error().message << "\n" << text;
        return std::nullopt;
    }
    return std::move(s).value();
}

// The scenes of the coverage, render and mutation tests, loaded once (OBJ parsing dominates).
constexpr uint64_t kCoverageSeed = 11;
constexpr int kCoverageScenes = 400;
const std::vector<Scene>& coverage_scenes() {
    static const std::vector<Scene> scenes = [] {
        std::vector<Scene> v;
        for (int i = 0; i < kCoverageScenes; ++i)
            if (auto s = load_generated(kCoverageSeed, i)) v.push_back(std::move(*s));
        return v;
    }();
    return scenes;
}

struct Bounds {
    Vec3d lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
             std::numeric_limits<double>::infinity()};
    Vec3d hi{-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
             -std::numeric_limits<double>::infinity()};
    void add(Vec3 p) {
        for (int i = 0; i < 3; ++i) lo[i] = std::min(lo[i], double(p[i])), hi[i] = std::max(hi[i], double(p[i]));
    }
    double diagonal() const { return length(hi - lo); }
};
Bounds bounds_of(const WorldMesh& m) {
    Bounds b;
    for (Vec3 p : m.positions) b.add(p);
    return b;
}

// ---- loading and determinism ---------------------------------------------------------------------

TEST(RandomScene, ThousandScenesFromFourSeedsAllLoad) {
    // 4 x 250: enough draws that a rare branch (a mirrored sheared box, an exact-90 spot below
    // the ground, ...) comes up many times; each draw that the loader rejects fails here.
    for (uint64_t seed : {1u, 2u, 3u, 2024u})
        for (uint64_t i = 0; i < 250; ++i) load_generated(seed, i);
    // Without a mesh folder no scene names an OBJ file.
    for (uint64_t i = 0; i < 100; ++i) {
        std::string text = random_scene_json(5, i);
        EXPECT_EQ(text.find("\"obj\""), std::string::npos) << text;
        EXPECT_TRUE(load_scene_text(text, "no_meshes.json", ".")) << text;
    }
}

TEST(RandomScene, ScenesMatchTheJsonSchema) {
    // Other tools read scene files through docs/scene.schema.json; generated scenes must pass it
    // as the reference scenes do (tests/scene_load_test.cpp).
    using nlohmann::json;
    const json schema_json = json::parse(test::read_text(PHONGREF_SCHEMA_PATH));
    valijson::Schema schema;
    valijson::SchemaParser parser(valijson::SchemaParser::kDraft7);
    valijson::adapters::NlohmannJsonAdapter schema_adapter(schema_json);
    parser.populateSchema(schema_adapter, schema);
    for (uint64_t i = 0; i < 100; ++i) {
        const std::string text = random_scene_json(6, i, mesh_options());
        const json doc = json::parse(text);
        valijson::Validator validator;
        valijson::ValidationResults results;
        valijson::adapters::NlohmannJsonAdapter adapter(doc);
        if (validator.validate(schema, adapter, &results)) continue;
        std::string why;
        valijson::ValidationResults::Error e;
        while (results.popError(e)) {
            for (const auto& part : e.context) why += part;
            why += ": " + e.description + "\n";
        }
        ADD_FAILURE() << "scene 6/" << i << " fails the schema:\n" << why << text;
    }
}

TEST(RandomScene, SameSeedAndIndexGiveTheSameTextAndOthersDiffer) {
    std::set<std::string> seen;
    for (uint64_t i = 0; i < 50; ++i) {
        std::string a = random_scene_json(7, i, mesh_options()), b = random_scene_json(7, i, mesh_options());
        EXPECT_EQ(a, b) << "index " << i;
        EXPECT_TRUE(seen.insert(a).second) << "index " << i << " repeats an earlier scene";
        EXPECT_NE(a, random_scene_json(8, i, mesh_options())) << "seeds 7 and 8 agree at index " << i;
    }
    // Scene 37 drawn on its own is scene 37 of a stream drawn in order: no hidden state.
    std::string in_order;
    for (uint64_t i = 0; i <= 37; ++i) in_order = random_scene_json(3, i);
    EXPECT_EQ(in_order, random_scene_json(3, 37));
}

// FNV-1a over the text of the first draws of scenes 0..99 of seed 1 (no mesh folder, so no
// machine-specific path). This pins the drawing: a different value on another machine or
// compiler means the text is not portable (see the top of random_scene.cpp). A deliberate
// change to the drawing changes it too; the failure message prints the new value to put here.
// (Draw 0 is pinned rather than random_scene_json's choice among the draws, which the
// checkability rule makes on phongref's float render: random_scene.h.) The value is the one
// random_scene_json's text had before the rule existed: draw 0 is that stream, unchanged.
constexpr uint64_t kGoldenHash = 15269627993843065008ULL;
TEST(RandomScene, TextIsPinned) {
    uint64_t h = 1469598103934665603ULL;
    for (uint64_t i = 0; i < 100; ++i)
        for (unsigned char ch : random_scene_draw(1, i, 0)) h = (h ^ ch) * 1099511628211ULL;
    EXPECT_EQ(h, kGoldenHash) << "FNV-1a of seed 1 scenes 0..99, draw 0";
}

TEST(RandomScene, NumbersAreWrittenShort) {
    // Every number has at most 6 significant digits (short_number's form), except the exact
    // double-root attenuation coefficients, whose b^2 = 4ac must survive the text bit for bit.
    const std::regex number(R"(-?\d+(\.\d+)?([eE][-+]?\d+)?)");
    for (uint64_t i = 0; i < 100; ++i) {
        std::string text = random_scene_json(4, i, mesh_options());
        std::istringstream lines(text);
        for (std::string line; std::getline(lines, line);) {
            if (line.find("\"description\"") != std::string::npos) continue;
            std::string rest = line;
            // The attenuation array of each light, if any, is skipped.
            for (size_t at; (at = rest.find("\"attenuation\": [")) != std::string::npos;)
                rest.erase(at, rest.find(']', at) - at + 1);
            for (auto it = std::sregex_iterator(rest.begin(), rest.end(), number); it != std::sregex_iterator(); ++it) {
                std::string tok = it->str();
                double x = 0;
                std::from_chars(tok.data(), tok.data() + tok.size(), x);
                EXPECT_EQ(short_number(x), tok) << "scene 4/" << i << ": " << line;
            }
        }
    }
    EXPECT_EQ(short_number(0.1), "0.1");
    EXPECT_EQ(short_number(1234567), "1234570");
    EXPECT_EQ(short_number(-0.0), "0");
    EXPECT_EQ(short_number(1.0 / 3), "0.333333");
}

// ---- coverage --------------------------------------------------------------------------------------

std::string attenuation_case(const Attenuation& a) {
    if (a.is_none()) return "none";
    if (a.b == 0 && a.c == 0) return "constant";
    if (a.a == 0) return a.c == 0 ? "a=0, b only" : a.b == 0 ? "a=0, c only" : "a=0, b and c";
    if (a.c == 0) return "linear a+bd";
    if (a.b == 0) return "quadratic a+cd^2";
    double bb = a.b * a.b, four_ac = 4 * a.a * a.c;
    return bb > four_ac ? "real distinct roots" : bb == four_ac ? "double root" : "complex roots";
}
bool grey(Rgbd c) { return c.r == c.g && c.g == c.b; }
bool uniform_scale(const Mat4& m) {
    double l0 = std::hypot(m(0, 0), m(1, 0), m(2, 0)), l1 = std::hypot(m(0, 1), m(1, 1), m(2, 1)),
           l2 = std::hypot(m(0, 2), m(1, 2), m(2, 2));
    return std::abs(l0 - l1) < 1e-6 * l0 && std::abs(l0 - l2) < 1e-6 * l0;
}

TEST(RandomScene, EveryFeatureAppearsInManyScenes) {
    const auto& scenes = coverage_scenes();
    ASSERT_EQ(scenes.size(), size_t(kCoverageScenes));
    // Counted once per scene that has the feature (so the counts read as "in n of 400 scenes").
    std::map<std::string, int> count;
    size_t max_triangles = 0;
    for (const Scene& s : scenes) {
        std::set<std::string> f;
        f.insert("lights: " + std::to_string(s.lights.size()));
        f.insert("objects: " + std::to_string(s.objects.size()));
        if (!is_black(s.ambient)) f.insert("global ambient != 0");
        else f.insert("global ambient = 0");
        for (const Light& l : s.lights) {
            const char* kinds[] = {"light: point", "light: directional", "light: spot"};
            f.insert(kinds[l.kind.index()]);
            if (!is_black(l.colours.La)) f.insert("La != 0");
            if (l.colours.Ld != l.colours.Ls) f.insert("Ld != Ls");
            if (is_black(l.colours.Ls)) f.insert("Ls = 0");
            if (is_black(l.colours.Ld)) f.insert("Ld = 0");
            if (!grey(l.colours.Ld) || !grey(l.colours.Ls)) f.insert("light colour not grey");
            if (auto* p = std::get_if<PointLight>(&l.kind)) f.insert("attenuation: " + attenuation_case(p->attenuation));
            if (auto* sp = std::get_if<SpotLight>(&l.kind)) {
                f.insert("attenuation: " + attenuation_case(sp->attenuation));
                f.insert(sp->exponent == 0 ? "spot exponent 0" : "spot exponent > 0");
                if (sp->exponent >= 20) f.insert("spot exponent >= 20");
                f.insert(sp->cutoff == 90 ? "spot cutoff 90" : "spot cutoff < 90");
                if (sp->cutoff <= 15) f.insert("spot cutoff <= 15");
            }
        }
        std::set<int> used;
        for (const Object& o : s.objects) used.insert(o.material);
        for (int i : used) {
            const Material& m = s.materials[i];
            f.insert(m.model == SpecularModel::phong ? "model phong" : "model blinn-phong");
            if (m.shininess < 2) f.insert("shininess < 2");
            if (m.shininess > 1000) f.insert("shininess > 1000");
            if (!grey(m.ks)) f.insert("ks not grey");
            if (is_black(m.ks)) f.insert("ks = 0");
            if (!is_black(m.ka)) f.insert("ka != 0");
            if (!is_black(m.ke)) f.insert("ke != 0");
            if (!is_black(m.kd) && (m.kd.r == 0 || m.kd.g == 0 || m.kd.b == 0)) f.insert("kd with a zero channel");
        }
        if (used.size() < s.objects.size()) f.insert("a material shared by objects");
        double smallest = std::numeric_limits<double>::infinity(), largest = 0;
        const auto meshes = tessellate(s);
        max_triangles = std::max(max_triangles, triangle_count(meshes));
        for (const Object& o : s.objects) {
            const WorldMesh& wm = meshes[&o - s.objects.data()];
            const double diag = bounds_of(wm).diagonal();
            if (auto* q = std::get_if<Quad>(&o.shape)) {
                // A ground plane: horizontal, untransformed and far larger than the rest.
                bool is_ground = std::abs(q->normal.y) == 1 && o.transform == Mat4{} && o.name == "ground";
                f.insert(is_ground ? "shape: ground plane" : "shape: small plane");
                if (is_ground && s.camera.eye.y < q->center.y) f.insert("camera below the ground");
                if (is_ground) continue;  // not part of the objects' scale
            }
            smallest = std::min(smallest, diag);
            largest = std::max(largest, diag);
            if (std::holds_alternative<Sphere>(o.shape)) f.insert("shape: sphere");
            if (std::holds_alternative<Box>(o.shape)) f.insert("shape: box");
            if (auto* m = std::get_if<TriangleMesh>(&o.shape)) {
                for (const char* name : {"octahedron", "suzanne", "spot"})
                    if (m->source.find(std::string("/") + name + ".obj") != std::string::npos)
                        f.insert(std::string("shape: obj ") + name);
            }
            if (o.transform != Mat4{}) f.insert("transformed object");
            if (!uniform_scale(o.transform)) f.insert("non-uniform scale");
            if (determinant3(o.transform) < 0) f.insert("mirroring transform");
        }
        for (size_t i = 0; i < meshes.size(); ++i)
            for (size_t k = i + 1; k < meshes.size(); ++k) {
                Bounds a = bounds_of(meshes[i]), b = bounds_of(meshes[k]);
                bool apart = false;
                for (int c = 0; c < 3; ++c) apart = apart || a.hi[c] < b.lo[c] || b.hi[c] < a.lo[c];
                if (!apart && s.objects[i].name != "ground" && s.objects[k].name != "ground")
                    f.insert("objects with overlapping boxes");
            }
        if (largest < 1e-2) f.insert("scene scale < 1e-2 (every object under 1 cm)");
        if (smallest > 10) f.insert("scene scale > 10 (every object over 10 units)");
        f.insert(std::holds_alternative<PerspectiveCamera>(s.camera.projection) ? "camera perspective" : "camera orthographic");
        if (auto* p = std::get_if<PerspectiveCamera>(&s.camera.projection); p && p->fov_y < 20) f.insert("fov_y < 20");
        if (s.camera.up != Vec3d{0, 1, 0}) f.insert("up not +Y");
        f.insert(s.two_sided ? "sides two" : "sides one");
        const char* modes[] = {"shading flat", "shading gouraud", "shading phong"};
        f.insert(modes[int(s.shading)]);
        for (const std::string& k : f) ++count[k];
    }

    std::cout << "feature frequencies over " << scenes.size() << " scenes (seed " << kCoverageSeed << "):\n";
    for (const auto& [k, n] : count) std::printf("  %-48s %4d\n", k.c_str(), n);
    std::cout << "  largest triangle count: " << max_triangles << "\n";

    // Each feature must turn up in at least this many of the 400 scenes: 8 (2 %) is small enough
    // for the rarest branches (a light below the ground, a mirrored object) drawn a few % of the
    // time, and large enough that a branch the generator lost shows up as a failure.
    constexpr int kAtLeast = 8;
    const char* required[] = {
        "lights: 1", "lights: 2", "lights: 3", "lights: 4", "objects: 1", "objects: 2", "objects: 3", "objects: 4",
        "objects: 5", "global ambient != 0", "global ambient = 0", "light: point", "light: directional",
        "light: spot", "La != 0", "Ld != Ls", "Ls = 0", "Ld = 0", "light colour not grey",
        "attenuation: none", "attenuation: constant", "attenuation: linear a+bd", "attenuation: quadratic a+cd^2",
        "attenuation: a=0, b only", "attenuation: a=0, c only", "attenuation: a=0, b and c",
        "attenuation: real distinct roots", "attenuation: double root", "attenuation: complex roots",
        "spot exponent 0", "spot exponent > 0", "spot exponent >= 20", "spot cutoff 90", "spot cutoff < 90",
        "spot cutoff <= 15", "model phong", "model blinn-phong", "shininess < 2", "shininess > 1000", "ks not grey",
        "ks = 0", "ka != 0", "ke != 0", "kd with a zero channel", "a material shared by objects",
        "shape: sphere", "shape: box", "shape: small plane", "shape: ground plane", "shape: obj octahedron",
        "shape: obj suzanne", "shape: obj spot", "transformed object", "non-uniform scale", "mirroring transform",
        "objects with overlapping boxes", "scene scale < 1e-2 (every object under 1 cm)",
        "scene scale > 10 (every object over 10 units)", "camera perspective", "camera orthographic", "fov_y < 20",
        "up not +Y", "sides two", "sides one", "shading flat", "shading gouraud", "shading phong"};
    for (const char* k : required) EXPECT_GE(count[k], kAtLeast) << k;
    // No view from below the ground is emitted any more: the generator still draws them, but
    // every one hides something from the comparison (two-sided, the ground's underside hides
    // every object above it; one-sided, the ground is a back face and culled), so the
    // checkability rule refuses them all. Getting them back needs drawing differently (objects
    // hanging under the ground, every light below it); this fails when that is done, so that
    // the feature goes back into the list above.
    EXPECT_EQ(count["camera below the ground"], 0);
    // The render cost stays moderate: every scene under 60k triangles.
    EXPECT_LT(max_triangles, 60000u);
}

TEST(RandomScene, ObjectsRestOnTheGroundWithoutSinkingIntoIt) {
    // With a ground plane at y = 0 every other object's lowest vertex is at y >= 0 (resting or
    // lifted): the generator's mesh bounds and object boxes are right. Float vertices carry
    // relative rounding of ~6e-8 of their magnitude; 1e-5 of the scene's extent is far above it.
    int grounded = 0;
    for (const Scene& s : coverage_scenes()) {
        const auto meshes = tessellate(s);
        int g = -1;
        for (size_t i = 0; i < s.objects.size(); ++i)
            if (s.objects[i].name == "ground") g = int(i);
        if (g < 0) continue;
        ++grounded;
        Bounds all;
        for (const WorldMesh& m : meshes)
            if (m.object != g)
                for (Vec3 p : m.positions) all.add(p);
        EXPECT_GE(all.lo.y, -1e-5 * all.diagonal()) << s.description;
    }
    EXPECT_GT(grounded, 80);  // about 40 % of the scenes have a ground
}

// ---- meaningful images -------------------------------------------------------------------------

TEST(RandomScene, ScenesShowLitGeometryInASaneRange) {
    const auto& scenes = coverage_scenes();
    constexpr int kRendered = 50;
    int well_covered = 0, sane_peak = 0, lights = 0, lights_seen = 0;
    std::vector<double> shares, peaks;
    for (int i = 0; i < kRendered; ++i) {
        const Scene& s = scenes[i];
        RenderOptions o;
        o.passes = true;
        o.per_light = true;
        const RenderResult r = render(s, o);
        // A light counts as seen when its diffuse or specular pass lights some pixel.
        for (size_t l = 0; l < s.lights.size(); ++l) {
            ++lights;
            const Image& dl = r.passes.diffuse_light[l];
            const Image& sl = r.passes.specular_light[l];
            bool seen = false;
            for (size_t k = 0; k < dl.size() && !seen; ++k) seen = dl.data()[k] > 0 || sl.data()[k] > 0;
            if (seen) ++lights_seen;
            else std::cout << "scene " << i << " light " << l << " lights nothing in view: " << s.description << "\n";
        }
        const int n = r.color.width() * r.color.height();
        int covered = 0;
        std::vector<float> values;
        for (int y = 0; y < r.color.height(); ++y)
            for (int x = 0; x < r.color.width(); ++x) {
                if (r.passes.coverage.at(x, y) > 0) ++covered;
                values.push_back(std::max({r.color.at(x, y, 0), r.color.at(x, y, 1), r.color.at(x, y, 2)}));
            }
        // The peak is the 99.9th percentile of the brightest channel: one sliver of a 5000-shininess
        // highlight must not decide it.
        std::sort(values.begin(), values.end());
        const double peak = values[size_t(0.999 * (values.size() - 1))];
        const double share = double(covered) / n;
        shares.push_back(share), peaks.push_back(peak);
        // 10 % of the frame: enough pixels for the cross-validation's image statistics.
        if (share >= 0.10) ++well_covered;
        else std::cout << "scene " << i << " covers " << share << " of the frame: " << s.description << "\n";
        // 0.05..3: bright enough that the comparison's absolute tolerances are small against it,
        // not so bright that highlights clip in an 8-bit PNG export beyond recognition.
        if (peak >= 0.05 && peak <= 3) ++sane_peak;
        else std::cout << "scene " << i << " peaks at " << peak << ": " << s.description << "\n";
        // Never black (a lost camera or unlit scene) or absurd (1e6: a blown-up attenuation).
        EXPECT_GT(peak, 0.01) << s.description;
        EXPECT_LT(peak, 20) << s.description;
        EXPECT_GT(share, 0.0) << s.description;
    }
    std::sort(shares.begin(), shares.end());
    std::sort(peaks.begin(), peaks.end());
    std::cout << "coverage share min " << shares.front() << " median " << shares[kRendered / 2] << "; peak min "
              << peaks.front() << " median " << peaks[kRendered / 2] << " max " << peaks.back() << "\n";
    // 90 % of the scenes: a scene seen from far off or along a card's edge may show little, and
    // that is a valid scene too, but most must give the comparison something to compare.
    EXPECT_GE(well_covered, kRendered * 9 / 10);
    EXPECT_GE(sane_peak, kRendered * 9 / 10);
    // Lights are aimed at the objects from the camera's side, mostly: 90 % of them must light
    // something the camera sees (a rim light from behind, or a spot whose cone falls on hidden
    // faces, may not, and that is a valid scene).
    std::cout << lights_seen << " of " << lights << " lights light something in view\n";
    EXPECT_GE(lights_seen, lights * 9 / 10);
}

// ---- checkability ------------------------------------------------------------------------------

Scene load_text(const std::string& text) {
    auto s = load_scene_text(text, "checkability.json", "", {.allow_outside = true});
    EXPECT_TRUE(s) << (s ? "" : s.error().message) << "\n" << text;
    return s ? std::move(*s) : Scene{};
}

TEST(RandomScene, EveryEmittedSceneIsCheckable) {
    // 50 seeds x 20 scenes (generation and phongref's own renders only): every scene
    // random_scene_json emits meets the rule, and it is the first of its draws that does (so
    // the generator neither emits a refused draw nor skips an accepted one).
    int redrawn = 0;
    uint64_t most_draws = 0;
    std::map<std::string, int> refusals;  // by the rule's first unmet condition: "object" or "light"
    for (uint64_t seed = 100; seed < 150; ++seed)
        for (uint64_t i = 0; i < 20; ++i) {
            const std::string text = random_scene_json(seed, i, mesh_options());
            uint64_t draw = 0;
            for (; draw < kMaxRandomSceneDraws; ++draw) {
                const std::string d = random_scene_draw(seed, i, draw, mesh_options());
                const Scene scene = load_text(d);
                const auto c = checkability(scene);
                if (d == text) {
                    EXPECT_TRUE(c.checkable()) << "scene " << seed << "/" << i << ": " << c.reason;
                    for (int64_t n : c.object_pixels) EXPECT_GE(n, kMinCheckablePixels);
                    for (int64_t n : c.light_pixels) EXPECT_TRUE(n < 0 || n >= kMinCheckablePixels);
                    break;
                }
                EXPECT_FALSE(c.checkable()) << "scene " << seed << "/" << i << " draw " << draw << " was skipped but meets the rule";
                ++refusals[c.reason.substr(0, c.reason.find(' '))];
                if (getenv("SHOW_REFUSALS"))  // SHOW_REFUSALS=1: every refused draw and why
                    std::printf("%llu/%llu draw %llu: %s\n", (unsigned long long)seed, (unsigned long long)i, (unsigned long long)draw, c.reason.c_str());
            }
            ASSERT_LT(draw, kMaxRandomSceneDraws) << "scene " << seed << "/" << i << " is none of its draws";
            redrawn += draw > 0;
            most_draws = std::max(most_draws, draw + 1);
        }
    std::printf("%d of 1000 scenes redrawn, at most %llu draws; refused draws:", redrawn, (unsigned long long)most_draws);
    for (const auto& [what, n] : refusals) std::printf(" %d by the %s condition,", n, what.c_str());
    std::printf("\n");
    // The rule redraws some scenes, not most: were most refused, the scenes would be the
    // rule's choice rather than the generator's. (Measured 230 of 1000, mostly an object
    // showing no pixel at all: hidden behind another, or a view from below the ground, whose
    // two-sided underside hides everything above it.)
    EXPECT_LT(redrawn, 500);
    // Far below the cap: the cap's fallback (an unchecked draw) is never reached.
    EXPECT_LT(most_draws, kMaxRandomSceneDraws / 4);
}

// A 160 x 160 perspective view along -z from (0, 0, 10) with fov_y 40: at z = 0 one unit is
// 160 / (2 * 10 * tan 20) = 21.98 px, the image centre is the pixel corner (80, 80), and a
// pixel is covered when its centre is (one sample per pixel).
std::string one_plane_scene(double width, double height, const std::string& lights) {
    return R"({"image": {"width": 160, "height": 160},
  "camera": {"type": "perspective", "eye": [0, 0, 10], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 40,
             "near": 1, "far": 100},
  "lights": [)" + lights + R"(],
  "materials": {"m": {"kd": [0.5, 0.5, 0.5], "ks": 0.3, "shininess": 20}},
  "objects": [{"type": "plane", "name": "card", "material": "m", "center": [0, 0, 0], "normal": [0, 0, 1],
               "u": [1, 0, 0], "size": [)" + std::to_string(width) + ", " + std::to_string(height) + "]}]}";
}
const char* const kFrontLight = R"({"type": "point", "name": "front", "position": [0, 0, 10], "Ld": [1, 1, 1], "Ls": [1, 1, 1]})";

TEST(RandomScene, RuleRefusesAPlaneSeenOnlyAtItsSilhouette) {
    // Like random-s7-8's plane (55 pixels, all at its silhouette): 0.1 x 0.9 units is 2.2 x
    // 19.8 px, centred on the pixel corner: two columns of pixel centres (79.5 and 80.5) inside,
    // each next to an empty column, so the 1 px silhouette margin (kErodePx) leaves none.
    const auto thin = checkability(load_text(one_plane_scene(0.1, 0.9, kFrontLight)));
    EXPECT_FALSE(thin.checkable());
    EXPECT_EQ(thin.object_pixels, std::vector<int64_t>{0});
    EXPECT_NE(thin.reason.find("\"card\" shows 0 compared pixel(s)"), std::string::npos) << thin.reason;
    // 1 x 1 unit, 21.98 px: centres 69.5 .. 90.5 inside (22 columns and rows). The 1 px margin
    // takes the edge pixels 69 and 90 out; the fold mask takes their inner neighbours too
    // (1/depth drops to 0 beyond the edge, a kink at pixels 68-69 and 90-91, each left out with
    // its 8 neighbours): 71 .. 88, 18 x 18.
    const auto square = checkability(load_text(one_plane_scene(1, 1, kFrontLight)));
    EXPECT_TRUE(square.checkable()) << square.reason;
    EXPECT_EQ(square.object_pixels, std::vector<int64_t>{324});
    // The front light: n.l = 10 / sqrt(100 + r^2) >= 0.999 on the card, and its diffuse value
    // varies by far less than the floor share: every compared pixel counts.
    EXPECT_EQ(square.light_pixels, std::vector<int64_t>{324});
}

TEST(RandomScene, RuleRefusesALightThatReachesNothingCompared) {
    // A point light behind the card: two-sided shading turns the normal to the viewer, so
    // n.l < 0 on every pixel and the light is in no check. A spot in front aimed away from the
    // card: its cone misses it.
    const std::string back = R"({"type": "point", "name": "back", "position": [0, 0, -10], "Ld": [1, 1, 1], "Ls": [1, 1, 1]})";
    const std::string away = R"({"type": "spot", "name": "away", "position": [0, 0, 10], "direction": [0, 1, 0], "cutoff": 20, "Ld": [1, 1, 1], "Ls": [1, 1, 1]})";
    for (const std::string& extra : {back, away}) {
        const auto c = checkability(load_text(one_plane_scene(1, 1, std::string(kFrontLight) + ", " + extra)));
        EXPECT_FALSE(c.checkable());
        EXPECT_EQ(c.light_pixels, (std::vector<int64_t>{324, 0})) << extra;
        EXPECT_NE(c.reason.find("lights 0 compared pixel(s)"), std::string::npos) << c.reason;
    }
}

TEST(RandomScene, TheIssuesUncheckableSceneIsRedrawn) {
    // `crossval --random 100 --seed 7` failed scene 8 (docs/crossval-report.md), "nothing to compare". Its draw 0
    // is that scene; the rule refuses it, so random_scene_json emits another draw.
    const std::string first = random_scene_draw(7, 8, 0, mesh_options());
    const auto c = checkability(load_text(first));
    EXPECT_FALSE(c.checkable());
    std::printf("seed 7 scene 8, draw 0: %s\n", c.reason.c_str());
    EXPECT_NE(random_scene_json(7, 8, mesh_options()), first);
}

TEST(RandomScene, CheckableScenesLeaveSomethingToCompare) {
    // The rule against the comparison itself: phongref's render as the external one (POV-Ray's
    // checks, thresholds, sampling offset and output precision), so that only the scene decides
    // what is measurable. Seed 7 scenes 0..19 (scene 8 was the issue's "nothing to compare"):
    // every report passes and measures something.
    const Adapter adapter = phongref_adapter(povray_adapter());
    std::vector<CrossvalCase> cases;
    for (uint64_t i = 0; i < 20; ++i)
        cases.push_back({load_text(random_scene_json(7, i, mesh_options())), std::nullopt, "random-s7-" + std::to_string(i),
                         "random-s7-" + std::to_string(i), ""});
    // And the issue's scene as it was drawn: the comparison finds nothing to compare in it.
    cases.push_back({load_text(random_scene_draw(7, 8, 0, mesh_options())), std::nullopt, "random-s7-8 draw 0", "s7-8-0", ""});
    const std::vector<Report> reports = crossval(adapter, cases);
    ASSERT_EQ(reports.size(), cases.size());
    for (size_t i = 0; i + 1 < reports.size(); ++i) {
        const Report& r = reports[i];
        EXPECT_TRUE(r.passed) << report_summary(r);
        for (const std::string& f : r.failures) EXPECT_EQ(f.find(kNothingToCompare), std::string::npos) << f;
    }
    bool nothing = false;
    for (const std::string& f : reports.back().failures) nothing = nothing || f.find(kNothingToCompare) != std::string::npos;
    EXPECT_TRUE(nothing) << report_summary(reports.back());
}

// ---- mutations -----------------------------------------------------------------------------------

std::optional<Vec3d> objects_centre(const Scene& s) {
    Bounds b;
    bool any = false;
    for (const WorldMesh& m : tessellate(s))
        for (Vec3 p : m.positions) b.add(p), any = true;
    if (!any) return std::nullopt;
    return (b.lo + b.hi) * 0.5;
}
const Vec3d* light_position(const Light& l) {
    if (auto* p = std::get_if<PointLight>(&l.kind)) return &p->position;
    if (auto* s = std::get_if<SpotLight>(&l.kind)) return &s->position;
    return nullptr;
}
Attenuation light_attenuation(const Light& l) {
    if (auto* p = std::get_if<PointLight>(&l.kind)) return p->attenuation;
    if (auto* s = std::get_if<SpotLight>(&l.kind)) return s->attenuation;
    return {};
}

// Whether a mutation has any target, decided here independently of mutate.cpp.
bool applies(const Scene& s, Mutation m) {
    std::set<int> used;
    for (const Object& o : s.objects) used.insert(o.material);
    auto some_material = [&](auto pred) {
        for (int i : used)
            if (pred(s.materials[i])) return true;
        return false;
    };
    auto some_light = [&](auto pred) { return std::any_of(s.lights.begin(), s.lights.end(), pred); };
    switch (m) {
        case Mutation::light_moved: {
            auto c = objects_centre(s);
            return some_light([&](const Light& l) {
                const Vec3d* p = light_position(l);
                return !p || (c && *p != *c);
            });
        }
        case Mutation::shininess:
            return some_material([](const Material& x) { return !is_black(x.ks) && x.shininess > 0; });
        case Mutation::kd: return some_material([](const Material& x) { return !is_black(x.kd); });
        case Mutation::ks:
        case Mutation::specular_model: return some_material([](const Material& x) { return !is_black(x.ks); });
        case Mutation::attenuation_distance:
            return some_light([](const Light& l) {
                Attenuation a = light_attenuation(l);
                return light_position(l) && (a.b != 0 || a.c != 0);
            });
        case Mutation::spot_exponent:
            return some_light([](const Light& l) {
                auto* sp = std::get_if<SpotLight>(&l.kind);
                return sp && sp->exponent > 0;
            });
        case Mutation::light_channel_swap:
            return some_light([](const Light& l) { return !grey(l.colours.Ld) || !grey(l.colours.Ls); });
    }
    return false;
}

// Checks that `mutated` differs from `original` in exactly the documented field of one target,
// by the documented factor, by restoring that field and comparing the whole scenes.
void expect_documented_change(const Scene& original, const MutatedScene& mutated, Mutation m) {
    Scene restored = mutated.scene;
    EXPECT_FALSE(mutated.what.empty());
    EXPECT_EQ(mutated.what.find('\n'), std::string::npos) << mutated.what;
    int changed = 0;
    switch (m) {
        case Mutation::light_moved:
        case Mutation::attenuation_distance:
        case Mutation::spot_exponent:
        case Mutation::light_channel_swap:
            for (size_t i = 0; i < original.lights.size(); ++i) {
                const Light& a = original.lights[i];
                Light& b = restored.lights[i];
                if (a == b) continue;
                ++changed;
                if (m == Mutation::light_moved) {
                    if (auto* d = std::get_if<DirectionalLight>(&b.kind)) {
                        const Vec3d d0 = std::get<DirectionalLight>(a.kind).direction;
                        // Turned by 0.02 rad, still unit: acos is well conditioned at 0.02
                        // (1/sin 0.02 = 50), so 1e-9 leaves room for the rotation's rounding.
                        EXPECT_NEAR(length(d->direction), 1, 1e-12);
                        EXPECT_NEAR(std::acos(std::clamp(dot(d0, d->direction), -1.0, 1.0)), 0.02, 1e-9);
                        d->direction = d0;
                    } else {
                        const Vec3d p0 = *light_position(a);
                        Vec3d& p = *const_cast<Vec3d*>(light_position(b));
                        const Vec3d to = p0 - *objects_centre(original), step = p - p0;
                        // 2 % of the distance, perpendicular to the line to the centre; relative
                        // 1e-9 is ~1e7 ulp, room for the centre's float vertices and the sums.
                        EXPECT_NEAR(length(step), 0.02 * length(to), 1e-9 * length(to));
                        EXPECT_NEAR(dot(step, to) / (length(step) * length(to)), 0, 1e-9);
                        p = p0;
                    }
                } else if (m == Mutation::attenuation_distance) {
                    const Attenuation a0 = light_attenuation(a);
                    Attenuation& a1 = std::holds_alternative<PointLight>(b.kind) ? std::get<PointLight>(b.kind).attenuation
                                                                                 : std::get<SpotLight>(b.kind).attenuation;
                    EXPECT_TRUE(a0.b != 0 || a0.c != 0);
                    // att(1.05 d): exactly these products, so compared exactly.
                    EXPECT_EQ(a1.b, a0.b * 1.05);
                    EXPECT_EQ(a1.c, a0.c * (1.05 * 1.05));
                    a1 = a0;
                } else if (m == Mutation::spot_exponent) {
                    const SpotLight& s0 = std::get<SpotLight>(a.kind);
                    SpotLight& s1 = std::get<SpotLight>(b.kind);
                    EXPECT_GT(s0.exponent, 0);
                    EXPECT_EQ(s1.exponent, s0.exponent * 1.2);
                    s1.exponent = s0.exponent;
                } else {
                    // One row (Ld or Ls) has two different channels exchanged.
                    int rows = 0;
                    for (auto [r0, r1] : {std::pair{a.colours.Ld, &b.colours.Ld}, std::pair{a.colours.Ls, &b.colours.Ls}}) {
                        if (r0 == *r1) continue;
                        ++rows;
                        int diff = 0;
                        for (int c = 0; c < 3; ++c) diff += r0[c] != (*r1)[c];
                        EXPECT_EQ(diff, 2);
                        Rgbd sorted0 = r0, sorted1 = *r1;
                        std::sort(&sorted0.r, &sorted0.r + 3);
                        std::sort(&sorted1.r, &sorted1.r + 3);
                        EXPECT_EQ(sorted0, sorted1);  // a permutation of the same values
                        *r1 = r0;
                    }
                    EXPECT_EQ(rows, 1);
                }
            }
            break;
        case Mutation::shininess:
        case Mutation::kd:
        case Mutation::ks:
        case Mutation::specular_model:
            for (size_t i = 0; i < original.materials.size(); ++i) {
                const Material& a = original.materials[i];
                Material& b = restored.materials[i];
                if (a == b) continue;
                ++changed;
                EXPECT_TRUE(std::any_of(original.objects.begin(), original.objects.end(),
                                        [&](const Object& o) { return o.material == int(i); }))
                    << "material " << i << " is used by no object";
                if (m == Mutation::shininess) {
                    EXPECT_FALSE(is_black(a.ks));
                    EXPECT_EQ(b.shininess, a.shininess * 0.8);
                    b.shininess = a.shininess;
                } else if (m == Mutation::kd) {
                    EXPECT_FALSE(is_black(a.kd));
                    EXPECT_EQ(b.kd, a.kd * 1.01);
                    b.kd = a.kd;
                } else if (m == Mutation::ks) {
                    EXPECT_FALSE(is_black(a.ks));
                    EXPECT_EQ(b.ks, a.ks * 1.01);
                    b.ks = a.ks;
                } else {
                    EXPECT_FALSE(is_black(a.ks));
                    EXPECT_NE(a.model, b.model);
                    b.model = a.model;
                }
            }
            break;
    }
    EXPECT_EQ(changed, 1) << to_string(m) << ": " << mutated.what;
    EXPECT_TRUE(restored == original) << to_string(m) << " changed more than its field: " << mutated.what;
}

TEST(Mutate, NamesRoundTrip) {
    std::set<std::string> names;
    for (Mutation m : kAllMutations) {
        names.insert(to_string(m));
        EXPECT_EQ(mutation_from_string(to_string(m)), m);
    }
    EXPECT_EQ(names.size(), std::size(kAllMutations));
    EXPECT_EQ(std::string(to_string(Mutation::light_channel_swap)), "light_channel_swap");
    EXPECT_FALSE(mutation_from_string("light-moved"));
    EXPECT_FALSE(mutation_from_string(""));
}

TEST(Mutate, EachChangesExactlyItsFieldAndAppliesWhereItShould) {
    const auto& scenes = coverage_scenes();
    constexpr int kScenes = 200;
    for (Mutation m : kAllMutations) {
        int applied = 0;
        for (int i = 0; i < kScenes; ++i) {
            const Scene& s = scenes[i];
            auto r = mutate(s, m, 1000 + i);
            ASSERT_EQ(r.has_value(), applies(s, m)) << to_string(m) << " on " << s.description;
            if (!r) continue;
            ++applied;
            expect_documented_change(s, *r, m);
            // The same seed gives the same mutation.
            auto again = mutate(s, m, 1000 + i);
            EXPECT_TRUE(again && again->scene == r->scene && again->what == r->what);
        }
        std::cout << to_string(m) << " applies to " << applied << " of " << kScenes << " scenes\n";
        // The shares each mutation must reach, from how often the generator draws its targets
        // (measured on these 200 scenes, with margin): a spot light with exponent > 0 is in 43 %
        // of them, an attenuated point or spot light in 75 %, every other target in 98..100 %.
        const std::map<Mutation, double> min_share = {
            {Mutation::light_moved, 0.99},  {Mutation::shininess, 0.8}, {Mutation::kd, 0.9},
            {Mutation::ks, 0.8},            {Mutation::attenuation_distance, 0.4},
            {Mutation::specular_model, 0.8}, {Mutation::spot_exponent, 0.25},
            {Mutation::light_channel_swap, 0.9}};
        EXPECT_GE(applied, min_share.at(m) * kScenes) << to_string(m);
    }
}

TEST(Mutate, NothingToChangeGivesNullopt) {
    // A grey directional light and a black material: only light_moved has a target.
    auto s = load_scene_text(R"({"image": {"width": 8, "height": 8},
      "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 40},
      "lights": [{"type": "directional", "direction": [0, 0, -1], "Ld": 0.5, "Ls": 0.5},
                 {"type": "point", "position": [0, 3, 3], "attenuation": [2, 0, 0], "colour": 1}],
      "materials": {"black": {}, "unused": {"kd": [1, 0, 0], "ks": [1, 0.5, 0], "shininess": 8}},
      "objects": [{"type": "box", "material": "black", "min": [-1, -1, -1], "max": [1, 1, 1]}]})",
                             "nothing.json", ".");
    ASSERT_TRUE(s) << s.error().message;
    for (Mutation m : kAllMutations) {
        auto r = mutate(*s, m, 1);
        EXPECT_EQ(r.has_value(), m == Mutation::light_moved) << to_string(m);
    }
    // No lights: nothing to move either.
    Scene dark = *s;
    dark.lights.clear();
    EXPECT_FALSE(mutate(dark, Mutation::light_moved, 1));
    // A point light at the very centre of the objects has no line to move across.
    Scene centred = *s;
    centred.lights = {centred.lights[1]};
    std::get<PointLight>(centred.lights[0].kind).position = {0, 0, 0};
    EXPECT_FALSE(mutate(centred, Mutation::light_moved, 1));
}

}  // namespace
}  // namespace phongref
