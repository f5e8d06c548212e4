// The assignment keys hidden-lights, hidden-objects and hidden-models (docs/shader-assignments.md):
// read and refused as the other keys are, and the hidden scenes drawn with them hold only the kinds
// they allow, checked on the scenes themselves. Not for: grading a shader class (llvmpipe_shader_grade_test).
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "grade/assignment.h"
#include "scene/load_scene.h"
#include "scenegen/random_scene.h"
#include "shader_grade/shader_grade.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

std::string assignment_text(const std::string& extra) {
    const std::string scenes = test::source_dir() + "/examples/assignment/scenes/";
    return "title = \"kinds\"\nsubmit = \"shaders\"\n" + extra +
           "width = 32\nheight = 32\n"
           "[shaders]\nvertex = \"student.vert\"\nfragment = \"student.frag\"\n"
           "[[scenes]]\nfile = \"" + scenes + "sphere.json\"\nimage = \"sphere.png\"\n"
           "[rubric]\noverall = 1\n";
}

Expected<Assignment> load(const std::string& dir, const std::string& extra) {
    test::write_text(dir + "/a.toml", assignment_text(extra));
    return load_assignment(dir + "/a.toml");
}

TEST(HiddenKinds, BadValuesNameTheKey) {
    const std::string dir = test::make_temp_dir("hidden_kinds");
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"hidden-lights = []\n", "hidden-lights"},                       // empty: would allow nothing
        {"hidden-lights = \"spot\"\n", "hidden-lights"},                 // not a list
        {"hidden-lights = [\"area\"]\n", "hidden-lights[0]"},            // unknown kind
        {"hidden-lights = [\"spot\", \"spot\"]\n", "hidden-lights[1]"},  // listed twice
        {"hidden-objects = [\"sphere\", \"mesh\"]\n", "hidden-objects[1]"},  // the generator makes no meshes here
        {"hidden-objects = [\"sphere\", 3]\n", "hidden-objects[1]"},
        {"hidden-models = [\"Phong\"]\n", "hidden-models[0]"},           // names are case-sensitive
        {"hidden-models = []\n", "hidden-models"},
        {"hidden-shading = [\"gouraud\"]\n", "hidden-shading"},  // one mode, not a list: one pair computes one
        {"hidden-shading = \"Gouraud\"\n", "hidden-shading"},    // case-sensitive, as the scene format's names
        {"hidden-shading = 1\n", "hidden-shading"},
        {"hidden-sides = \"both\"\n", "hidden-sides"},
    };
    for (const auto& [extra, place] : cases) {
        auto a = load(dir, "hidden-scenes = 2\nhidden-seed = 1\n" + extra);
        ASSERT_FALSE(a) << extra;
        EXPECT_NE(a.error().message.find(dir + "/a.toml: " + place + ": "), std::string::npos) << a.error().message;
        EXPECT_EQ(a.error().message.find('\n'), std::string::npos) << a.error().message;
    }
    // Not with image submissions.
    std::string images = assignment_text("hidden-models = [\"phong\"]\n");
    images.replace(images.find("submit = \"shaders\""), 18, "submit = \"images\"");
    images.erase(images.find("[shaders]"), images.find("[[scenes]]") - images.find("[shaders]"));
    test::write_text(dir + "/b.toml", images);
    auto b = load_assignment(dir + "/b.toml");
    ASSERT_FALSE(b);
    EXPECT_NE(b.error().message.find(": hidden-models: only with submit"), std::string::npos) << b.error().message;
    // Good values are read as listed.
    auto c = load(dir, "hidden-lights = [\"point\", \"spot\"]\nhidden-objects = [\"box\"]\nhidden-models = [\"blinn-phong\"]\n");
    ASSERT_TRUE(c) << c.error().message;
    EXPECT_EQ(c->hidden_kinds.lights, (std::vector<std::string>{"point", "spot"}));
    EXPECT_EQ(c->hidden_kinds.objects, (std::vector<std::string>{"box"}));
    EXPECT_EQ(c->hidden_kinds.models, (std::vector<std::string>{"blinn-phong"}));
    fs::remove_all(dir);
}

// Kinds read off the scene's own variants, not through the filter's names.
bool only_point_and_spot(const Scene& s) {
    for (const Light& l : s.lights)
        if (std::holds_alternative<DirectionalLight>(l.kind)) return false;
    return true;
}
bool only_spheres_and_boxes(const Scene& s) {
    for (const Object& o : s.objects)
        if (!std::holds_alternative<Sphere>(o.shape) && !std::holds_alternative<Box>(o.shape)) return false;
    return true;
}
bool only_phong(const Scene& s) {
    for (const Material& m : s.materials)
        if (m.model != SpecularModel::phong) return false;
    return true;
}

TEST(HiddenKinds, ScenesHoldOnlyTheAllowedKinds) {
    const std::string dir = test::make_temp_dir("hidden_kinds");
    const std::string base = "hidden-scenes = 6\nhidden-seed = 7\n";
    auto plain = load(dir, base);
    ASSERT_TRUE(plain) << plain.error().message;
    auto all = hidden_scenes(*plain);
    ASSERT_TRUE(all) << all.error().message;
    ASSERT_EQ(all->size(), 6u);
    // Without the keys the draw would hold other kinds too, so the keys below restrict something
    // (otherwise the filter's test could pass with no filter at all).
    bool any_directional = false, any_plane_or_mesh = false, any_blinn = false;
    for (const AssignmentScene& h : *all) {
        any_directional = any_directional || !only_point_and_spot(h.scene);
        any_plane_or_mesh = any_plane_or_mesh || !only_spheres_and_boxes(h.scene);
        any_blinn = any_blinn || !only_phong(h.scene);
    }
    EXPECT_TRUE(any_directional && any_plane_or_mesh && any_blinn);

    // One key at a time, then all three.
    const std::vector<std::pair<std::string, bool (*)(const Scene&)>> keys = {
        {"hidden-lights = [\"point\", \"spot\"]\n", only_point_and_spot},
        {"hidden-objects = [\"sphere\", \"box\"]\n", only_spheres_and_boxes},
        {"hidden-models = [\"phong\"]\n", only_phong},
    };
    std::string every;
    for (const auto& [key, holds] : keys) {
        every += key;
        auto a = load(dir, base + key);
        ASSERT_TRUE(a) << a.error().message;
        auto h = hidden_scenes(*a);
        ASSERT_TRUE(h) << key << h.error().message;
        ASSERT_EQ(h->size(), 6u) << key;
        for (const AssignmentScene& s : *h) EXPECT_TRUE(holds(s.scene)) << key << s.file;
    }
    auto a = load(dir, base + every);
    ASSERT_TRUE(a) << a.error().message;
    auto h = hidden_scenes(*a);
    ASSERT_TRUE(h) << h.error().message;
    ASSERT_EQ(h->size(), 6u);
    for (const AssignmentScene& s : *h)
        EXPECT_TRUE(only_point_and_spot(s.scene) && only_spheres_and_boxes(s.scene) && only_phong(s.scene)) << s.file;
    fs::remove_all(dir);
}

// No key: the generator's perspective scenes in index order, as before the keys existed (the
// documented rule, rebuilt here from the generator); every kind listed draws the same.
TEST(HiddenKinds, EveryKindListedDrawsTheScenesOfNoKey) {
    const std::string dir = test::make_temp_dir("hidden_kinds");
    const std::string base = "hidden-scenes = 5\nhidden-seed = 2026\n";
    auto plain = load(dir, base);
    auto listed = load(dir, base + "hidden-lights = [\"point\", \"directional\", \"spot\"]\n"
                                   "hidden-objects = [\"sphere\", \"box\", \"plane\"]\nhidden-models = [\"phong\", \"blinn-phong\"]\n");
    ASSERT_TRUE(plain && listed);
    auto p = hidden_scenes(*plain), l = hidden_scenes(*listed);
    ASSERT_TRUE(p && l);
    ASSERT_EQ(p->size(), 5u);
    ASSERT_EQ(l->size(), 5u);
    size_t k = 0;
    for (uint64_t i = 0; k < p->size() && i < 100; ++i) {
        auto s = load_scene_text(random_scene_json(2026, i), "scene " + std::to_string(i), "");
        ASSERT_TRUE(s) << s.error().message;
        if (!std::holds_alternative<PerspectiveCamera>(s->camera.projection)) continue;
        s->camera.width = s->camera.height = 32;
        s->shading = ShadingMode::phong;
        s->two_sided = true;
        EXPECT_TRUE((*p)[k].scene == *s) << "hidden scene " << k << " is not generator scene " << i;
        ++k;
    }
    EXPECT_EQ(k, p->size());
    for (size_t i = 0; i < p->size(); ++i) {
        EXPECT_EQ((*p)[i].file, (*l)[i].file);  // the same generator index
        EXPECT_TRUE((*p)[i].scene == (*l)[i].scene) << (*p)[i].file;
    }
    fs::remove_all(dir);
}

// hidden-shading and hidden-sides: "gouraud", "flat" and "one" draw the generator's own scenes of
// that mode, unchanged but for the size (rebuilt here from the generator); "phong" and "two" draw
// what no key draws. Fails before the keys existed: they were unknown keys.
TEST(HiddenKinds, ShadingAndSidesKeysDrawTheGeneratorsScenesOfThatMode) {
    const std::string dir = test::make_temp_dir("hidden_kinds");
    const std::string base = "hidden-scenes = 3\nhidden-seed = 2026\n";
    struct Case {
        std::string key;
        ShadingMode shading;
        bool two_sided;
        bool filters;  // false: forced on every perspective scene, as with no key
        bool by_shading;  // the key filters the shading mode (else it is forced to phong)
    };
    const std::vector<Case> cases = {{"hidden-shading = \"gouraud\"\n", ShadingMode::gouraud, true, true, true},
                                     {"hidden-shading = \"flat\"\n", ShadingMode::flat, true, true, true},
                                     {"hidden-sides = \"one\"\n", ShadingMode::phong, false, true, false},
                                     {"hidden-shading = \"phong\"\nhidden-sides = \"two\"\n", ShadingMode::phong, true, false, false}};
    for (const Case& c : cases) {
        auto a = load(dir, base + c.key);
        ASSERT_TRUE(a) << a.error().message;
        auto h = hidden_scenes(*a);
        ASSERT_TRUE(h) << c.key << h.error().message;
        ASSERT_EQ(h->size(), 3u) << c.key;
        size_t k = 0;
        // 400 draws: the grader's own bound for 3 scenes with a filtering key is 300, so the
        // scenes it drew lie within them.
        for (uint64_t i = 0; k < h->size() && i < 400; ++i) {
            auto s = load_scene_text(random_scene_json(2026, i), "scene " + std::to_string(i), "");
            ASSERT_TRUE(s) << s.error().message;
            if (!std::holds_alternative<PerspectiveCamera>(s->camera.projection)) continue;
            if (c.filters && ((c.by_shading && s->shading != c.shading) || s->two_sided != c.two_sided)) continue;
            s->camera.width = s->camera.height = 32;
            s->shading = c.shading;
            s->two_sided = c.two_sided;
            EXPECT_TRUE((*h)[k].scene == *s) << c.key << "hidden scene " << k << " is not generator scene " << i;
            ++k;
        }
        EXPECT_EQ(k, h->size()) << c.key;
    }
    fs::remove_all(dir);
}

// Kinds the generator rarely draws together: after 100 draws per hidden scene, one error naming the keys.
TEST(HiddenKinds, TooRareKindsAreOneErrorNamingTheKeys) {
    const std::string dir = test::make_temp_dir("hidden_kinds");
    // Directional lights only, boxes only (no ground), Phong only: every light, object and
    // material must come out so; the generator's scenes have several of each.
    auto a = load(dir, "hidden-scenes = 2\nhidden-seed = 1\nhidden-lights = [\"directional\"]\n"
                       "hidden-objects = [\"box\"]\nhidden-models = [\"phong\"]\n");
    ASSERT_TRUE(a) << a.error().message;
    auto h = hidden_scenes(*a);
    ASSERT_FALSE(h) << h->size() << " scenes drawn";
    const std::string& m = h.error().message;
    EXPECT_NE(m.find(dir + "/a.toml: hidden-lights, hidden-objects, hidden-models: 200 generated scenes drew only "),
              std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    fs::remove_all(dir);
}

}  // namespace
}  // namespace phongref
