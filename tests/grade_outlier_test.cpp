// The outliers criterion (docs/grading.md, "outliers"): a few pixels grossly wrong away from every
// silhouette fail it with their place in the feedback and on the report page, while correct
// renders of many scenes, sampled as other correct renderers sample, never do.
// Not for: the overall share or the diagnosis (grade_test.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "grade/grade.h"
#include "raster/render.h"
#include "grade/grade_report.h"
#include "scene/load_scene.h"
#include "scenegen/random_scene.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

void write_png(const std::string& path, const Image& image) {
    fs::create_directories(fs::path(path).parent_path());
    auto w = write_image(path, image);
    ASSERT_TRUE(w) << w.error().message;
}

// The scene sampled at (i + 0.5 + dx, j + 0.5 + dy) for pixel (i, j), with dx, dy multiples of
// half a pixel in [-1, 1]: rendered on a grid twice as fine and 5 sub-pixels larger (the field of
// view or orthographic height widened so that a sub-pixel stays half a pixel), whose sub-pixel k
// is centred at (k - 2) / 2 in pixel units; every second sub-pixel is picked. (-0.5, -0.5) is the
// convention of samples at integer coordinates; (1, 0) a shift by one pixel.
Image sampled_at(const Scene& scene, double dx, double dy) {
    Scene big = scene;
    const int w = scene.camera.width, h = scene.camera.height;
    big.camera.width = 2 * w + 5;
    big.camera.height = 2 * h + 5;
    const double grow = double(2 * h + 5) / double(2 * h);
    if (auto* p = std::get_if<PerspectiveCamera>(&big.camera.projection)) {
        p->fov_y = std::atan(std::tan(p->fov_y * M_PI / 360) * grow) * 360 / M_PI;
    } else if (auto* o = std::get_if<OrthographicCamera>(&big.camera.projection)) {
        o->height *= grow;
    }
    const Image full = render(big).color;
    const int ox = int(std::lround(2 * dx)) + 3, oy = int(std::lround(2 * dy)) + 3;
    Image out(w, h, 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) out.at(x, y, c) = full.at(2 * x + ox, 2 * y + oy, c);
    return out;
}

// Correct drawings of a scene: 1 sample, 2 x 2 and 4 x 4 samples (4 and 16, as MSAA counts them),
// shifted by one pixel in x and in y, sampled at integer coordinates, and by half a pixel.
std::vector<std::pair<std::string, Image>> correct_drawings(const Scene& s) {
    std::vector<std::pair<std::string, Image>> out;
    out.push_back({"one-sample", render(s).color});
    for (int n : {2, 4}) {
        RenderOptions o;
        o.aa = n;
        out.push_back({"samples-" + std::to_string(n * n), render(s, o).color});
    }
    out.push_back({"shift-x", sampled_at(s, 1, 0)});
    out.push_back({"shift-y", sampled_at(s, 0, -1)});
    out.push_back({"integer-centres", sampled_at(s, -0.5, -0.5)});
    out.push_back({"half-pixel-x", sampled_at(s, 0.5, 0)});
    return out;
}

const CriterionResult* outliers_of(const SceneGrade& g) {
    for (const CriterionResult& c : g.criteria)
        if (c.kind == CriterionKind::outliers) return &c;
    return nullptr;
}

// The example's four scenes and generated ones (OUTLIER_SCENES=N for more than 12), each drawn
// the seven correct ways: no outliers point is lost, nor any other.
TEST(GradeOutliers, CorrectRendersOfManyScenesLoseNoPoint) {
    const std::string dir = test::make_temp_dir("grade-outliers-correct");
    auto example = load_assignment(test::source_dir() + "/examples/assignment/assignment.toml");
    ASSERT_TRUE(example) << example.error().message;
    Assignment a = every_criterion_assignment(dir + "/scenes.json", 192, 192);
    for (AssignmentScene s : example->scenes) {
        s.scene.camera.width = a.width, s.scene.camera.height = a.height;
        a.scenes.push_back(s);
    }
    RandomSceneOptions ro;
    ro.mesh_dir = test::source_dir() + "/reference_scenes/meshes";
    const uint64_t count = getenv("OUTLIER_SCENES") ? std::strtoull(getenv("OUTLIER_SCENES"), nullptr, 10) : 12;
    for (uint64_t i = 0; i < count; ++i) {
        LoadOptions lo;
        lo.allow_outside = true;  // the generator names the repository's meshes by absolute path
        auto scene = load_scene_text(random_scene_json(20261223, i, ro), "generated " + std::to_string(i), dir, lo);
        ASSERT_TRUE(scene) << scene.error().message;
        AssignmentScene s{"g" + std::to_string(i), "", "g" + std::to_string(i) + ".png", *scene};
        s.scene.camera.width = a.width, s.scene.camera.height = a.height;
        a.scenes.push_back(s);
    }
    for (const AssignmentScene& s : a.scenes)
        for (const auto& [who, image] : correct_drawings(s.scene)) write_png(dir + "/class/" + who + "/" + s.image, image);
    auto c = grade_class(a, dir + "/class");
    ASSERT_TRUE(c) << c.error().message;
    ASSERT_EQ(c->students.size(), 7u);
    double farthest = 0;
    int measured = 0;
    for (const StudentGrade& st : c->students)
        for (const SceneGrade& g : st.scenes) {
            for (const CriterionResult& r : g.criteria)
                EXPECT_NE(r.verdict, Verdict::fail) << st.id << " " << g.scene << " " << criterion_name(r.kind) << ": " << r.reason;
            EXPECT_DOUBLE_EQ(g.score, g.possible) << st.id << " " << g.scene;
            const CriterionResult* o = outliers_of(g);
            ASSERT_NE(o, nullptr);
            if (o->verdict == Verdict::pass) ++measured, farthest = std::max(farthest, o->figure);
            if (o->figure > 0.5) std::printf("%s %s: %s\n", st.id.c_str(), g.scene.c_str(), o->detail.c_str());
        }
    // Every scene has pixels away from its silhouettes, so the criterion is measured on each.
    EXPECT_EQ(measured, int(7 * a.scenes.size()));
    std::printf("correct drawings of %zu scenes: the farthest compared pixel lies %.3g band widths outside the band\n",
                a.scenes.size(), farthest);
    ::testing::Test::RecordProperty("farthest_band_widths", std::to_string(farthest));
}

// The correct drawings that first failed the criterion in a run over 204 generated scenes
// (docs/grading.md, "outliers"): scene 55 sampled at integer coordinates, where a glint of
// shininess 1828 between the pixel centres lay 42 steps outside the band; scene 110, where a
// flat-shaded facet smaller than a pixel showed in a channel clipped at 1 in both of the band's
// renders; scenes 50 and 15 shifted by a pixel, which brings in at the frame an object that lies
// just beyond it. None may fail: the unresolved detail and the frame are left out.
TEST(GradeOutliers, GlintsFacetsAndTheFrameAreNotOutliers) {
    const std::string dir = test::make_temp_dir("grade-outliers-found");
    RandomSceneOptions ro;
    ro.mesh_dir = test::source_dir() + "/reference_scenes/meshes";
    const Criterion criterion{CriterionKind::outliers, 1, default_tolerance(CriterionKind::outliers)};
    struct Case {
        uint64_t index;
        double dx, dy;
    };
    for (const Case& k : {Case{55, -0.5, -0.5}, Case{110, -0.5, -0.5}, Case{50, 1, 0}, Case{15, 0, -1}}) {
        LoadOptions lo;
        lo.allow_outside = true;  // the generator names the repository's meshes by absolute path
        auto scene = load_scene_text(random_scene_json(20261223, k.index, ro), "generated", dir, lo);
        ASSERT_TRUE(scene) << scene.error().message;
        AssignmentScene s{"g" + std::to_string(k.index), "", "g.png", *scene};
        s.scene.camera.width = s.scene.camera.height = 192;
        const SceneReference ref = make_reference(s, Encoding::srgb_png);
        const CriterionResult r = measure_criterion(ref, handed_in(sampled_at(s.scene, k.dx, k.dy), Encoding::srgb_png), criterion);
        EXPECT_EQ(r.verdict, Verdict::pass) << s.name << ": " << r.detail << "; " << r.reason;
    }
}

// A disc of surface pixels (compared and covered) where the band is narrow: every pixel of it
// and its 1-pixel ring is compared, and each channel's band spans at most 4 8-bit codes there,
// so that moving a code by 128 (an 8-bit value wrapped around) puts it more than 120 codes
// outside the band. In linear units that is more than 10 band widths wherever the band lies: 4
// codes and the two half steps beyond them are at most 0.06 wide (at the top of the sRGB
// curve, where a code is 0.012), and 120 codes from there are at least 0.7 away; lower on the
// curve a code is narrower and the ratio larger. The detail the band's samples leave unresolved
// (SceneReference::unresolved), which the criterion allows beyond the band, is at most one width
// there, so every wrapped pixel is gross at the default 4 widths. Returns false when the scene
// has no such disc.
bool find_flat_disc(const SceneReference& ref, int radius, int avoid_x, int avoid_y, int& cx, int& cy) {
    const int w = ref.compared.width(), h = ref.compared.height();
    for (int y = radius + 1; y < h - radius - 1; y += 3)
        for (int x = radius + 1; x < w - radius - 1; x += 3) {
            if (std::abs(x - avoid_x) < 40 && std::abs(y - avoid_y) < 40) continue;
            bool ok = true;
            for (int dy = -radius - 1; dy <= radius + 1 && ok; ++dy)
                for (int dx = -radius - 1; dx <= radius + 1 && ok; ++dx) {
                    ok = ref.compared.at(x + dx, y + dy) != 0 && ref.surface.at(x + dx, y + dy) != 0;
                    for (int c = 0; c < 3 && ok; ++c) {
                        const int lo = srgb_encode_8bit(ref.band.lo.at(x + dx, y + dy, c));
                        const int hi = srgb_encode_8bit(ref.band.hi.at(x + dx, y + dy, c));
                        ok = hi - lo <= 4 && ref.unresolved.at(x + dx, y + dy) <= ref.band.hi.at(x + dx, y + dy, c) -
                                                                                            ref.band.lo.at(x + dx, y + dy, c);
                    }
                }
            if (ok) {
                cx = x, cy = y;
                return true;
            }
        }
    return false;
}

struct Disc {
    int cx, cy, radius;
    int x0() const { return cx - radius; }
    int x1() const { return cx + radius; }
    int pixels() const {
        int n = 0;
        for (int dy = -radius; dy <= radius; ++dy)
            for (int dx = -radius; dx <= radius; ++dx) n += dx * dx + dy * dy <= radius * radius;
        return n;
    }
};

// The 8-bit codes of the disc's pixels moved by 128, as a value above 1 stored in 8 bits without
// a clamp wraps around.
void wrap_disc(Image& image, const Disc& d) {
    for (int dy = -d.radius; dy <= d.radius; ++dy)
        for (int dx = -d.radius; dx <= d.radius; ++dx) {
            if (dx * dx + dy * dy > d.radius * d.radius) continue;
            for (int c = 0; c < 3; ++c) {
                float& v = image.at(d.cx + dx, d.cy + dy, c);
                v = srgb_decode_8bit((srgb_encode_8bit(v) + 128) % 256);
            }
        }
}

std::string box_words(const Disc& d) {
    char b[128];
    std::snprintf(b, sizeof b, "%d pixels within x %d to %d, y %d to %d", d.pixels(), d.x0(), d.x1(), d.cy - d.radius, d.cy + d.radius);
    return b;
}

// The example's scenes with a few hundred pixels (a disc of radius 10: 317) and a few dozen (radius
// 3: 29) wrapped around, away from every silhouette: less than the 1% of the surface `overall`
// allows, so without the outliers criterion these images keep every point; with it they fail
// it, and the feedback and the report page give both discs' places.
TEST(GradeOutliers, WrappedPixelsFailWithTheirPlace) {
    const std::string dir = test::make_temp_dir("grade-outliers-wrapped");
    auto loaded = load_assignment(test::source_dir() + "/examples/assignment/assignment.toml");
    ASSERT_TRUE(loaded) << loaded.error().message;
    Assignment a = *loaded;
    // One point at the default tolerance, whatever the example gives it.
    std::erase_if(a.rubric, [](const Criterion& c) { return c.kind == CriterionKind::outliers; });
    a.rubric.push_back({CriterionKind::outliers, 1, default_tolerance(CriterionKind::outliers)});
    std::vector<std::pair<Disc, Disc>> discs(a.scenes.size(), {{-1, -1, 10}, {-1, -1, 3}});
    int placed = 0;
    for (size_t si = 0; si < a.scenes.size(); ++si) {
        const AssignmentScene& s = a.scenes[si];
        const SceneReference ref = make_reference(s, a.encoding);
        auto& [big, small] = discs[si];
        if (!find_flat_disc(ref, big.radius, -100, -100, big.cx, big.cy)) continue;
        if (!find_flat_disc(ref, small.radius, big.cx, big.cy, small.cx, small.cy)) continue;
        ++placed;
        Image both = handed_in(render(s.scene).color, a.encoding), few = both;
        wrap_disc(both, big);
        wrap_disc(both, small);
        wrap_disc(few, small);
        write_png(dir + "/class/hundreds/" + s.image, both);
        write_png(dir + "/class/dozens/" + s.image, few);
        // The discs stay within overall's share: what let such an image keep every point.
        ASSERT_LT(double(big.pixels() + small.pixels()), 0.01 * double(ref.compared_pixels)) << s.name;
    }
    // The example's scenes have flat regions (a sphere's dark side, the floor, the background):
    // fewer than 3 of 4 with both discs would leave the test nearly empty.
    ASSERT_GE(placed, 3);

    auto c = grade_class(a, dir + "/class", {.images_dir = dir + "/out/images"});
    ASSERT_TRUE(c) << c.error().message;
    int kept_the_rest = 0;  // images of the hundreds that every other criterion passes
    for (const StudentGrade& st : c->students)
        for (size_t si = 0; si < a.scenes.size(); ++si) {
            const auto& [big, small] = discs[si];
            if (big.cx < 0 || small.cx < 0) continue;
            const SceneGrade& g = st.scenes[si];
            bool rest = true;
            for (const CriterionResult& r : g.criteria)
                if (r.kind != CriterionKind::outliers) rest = rest && r.verdict != Verdict::fail;
            // 29 pixels move no other criterion's figure beyond its tolerance: without the
            // outliers criterion such an image keeps every point.
            if (st.id == "dozens") EXPECT_TRUE(rest) << g.scene;
            else kept_the_rest += rest;
            const CriterionResult* o = outliers_of(g);
            ASSERT_NE(o, nullptr);
            EXPECT_EQ(o->verdict, Verdict::fail) << st.id << " " << g.scene << ": " << o->detail;
            if (rest) EXPECT_EQ(g.score, g.possible - 1) << st.id << " " << g.scene;
            // Where: one region per disc, the larger first, each the disc's own box and count.
            std::vector<Disc> want = {small};
            if (st.id == "hundreds") want.insert(want.begin(), big);
            ASSERT_EQ(o->regions.size(), want.size()) << st.id << " " << g.scene << ": " << o->reason;
            std::string feedback;  // the outliers line
            for (const std::string& line : g.feedback)
                if (line.rfind("outliers: ", 0) == 0) feedback += line + "\n";
            if (st.id == "hundreds" && si == 1) std::printf("%s", feedback.c_str());  // docs/grading.md quotes it
            for (size_t k = 0; k < want.size(); ++k) {
                EXPECT_EQ(o->regions[k].pixels, want[k].pixels()) << st.id << " " << g.scene;
                EXPECT_EQ(o->regions[k].x0, want[k].x0()) << st.id << " " << g.scene;
                EXPECT_EQ(o->regions[k].y1, want[k].cy + want[k].radius) << st.id << " " << g.scene;
                // Wrapped by 128 codes, at most 4 codes of band crossed: more than 120 steps outside.
                EXPECT_GT(o->regions[k].outside, 120) << st.id << " " << g.scene;
                EXPECT_NE(feedback.find(box_words(want[k])), std::string::npos) << feedback;
            }
            // The feedback states figures and places, and names no cause.
            EXPECT_EQ(feedback.find("wrap"), std::string::npos) << feedback;
            EXPECT_EQ(feedback.find("clamp"), std::string::npos) << feedback;
        }
    // A disc of 317 pixels may land where another criterion samples (the floor's lamp-lit
    // pixels, whose falloff it makes uncertain); on most scenes it moves nothing else.
    EXPECT_GE(kept_the_rest, placed - 1);
    // The page draws the regions over the difference image, one box per region.
    auto w = write_class_outputs(class_doc(a, *c, 0, 1), dir + "/out");
    ASSERT_TRUE(w) << w.error().message;
    const std::string page = test::read_text(dir + "/out/index.html");
    size_t boxes = 0;
    for (size_t at = page.find("stroke='#00e000'"); at != std::string::npos; at = page.find("stroke='#00e000'", at + 1)) ++boxes;
    EXPECT_EQ(boxes, size_t(3 * placed)) << "two discs on each of the hundreds' scenes, one on the dozens'";
}

// The rubric key: validated as every criterion's, one clear line for a bad value.
TEST(GradeOutliers, RubricKeyIsReadAndValidated) {
    const std::string dir = test::make_temp_dir("grade-outliers-rubric");
    const std::string scene = test::source_dir() + "/examples/assignment/scenes/sphere.json";
    auto write = [&](const std::string& rubric) {
        const std::string path = dir + "/a.toml";
        test::write_text(path, "[[scenes]]\nfile = \"" + scene + "\"\nimage = \"sphere.png\"\n[rubric]\noverall = 4\n" + rubric + "\n");
        return load_assignment(path);
    };
    auto plain = write("outliers = 2");
    ASSERT_TRUE(plain) << plain.error().message;
    ASSERT_EQ(plain->rubric.size(), 2u);
    EXPECT_EQ(plain->rubric[1].kind, CriterionKind::outliers);
    EXPECT_EQ(plain->rubric[1].points, 2);
    EXPECT_EQ(plain->rubric[1].tolerance, 4);  // docs/grading.md's default: 4 band widths
    auto tuned = write("outliers = { points = 1, tolerance = 8 }");
    ASSERT_TRUE(tuned) << tuned.error().message;
    EXPECT_EQ(tuned->rubric[1].tolerance, 8);
    for (const auto& [rubric, message] : std::vector<std::pair<std::string, std::string>>{
             {"outliers = { points = 1, tolerance = 0 }", "rubric.outliers.tolerance: expected a number in (0, 1e9]"},
             {"outliers = \"all\"", "rubric.outliers: expected points, or a table with points and tolerance"},
             {"outliers = { points = 1, widths = 4 }", "rubric.outliers.widths: unknown key"},
             {"outlier = 1", "rubric.outlier: unknown criterion"}}) {
        auto bad = write(rubric);
        ASSERT_FALSE(bad) << rubric;
        EXPECT_EQ(bad.error().message.find('\n'), std::string::npos) << bad.error().message;
        EXPECT_NE(bad.error().message.find(message), std::string::npos) << bad.error().message;
    }
}

}  // namespace
}  // namespace phongref
