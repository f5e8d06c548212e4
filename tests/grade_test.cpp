// The grader against classes of synthetic submissions whose truth is known by construction:
// phongref's own renders, renders shifted by a pixel and supersampled 4x4 (all must score full
// marks), every injected mistake (must lose points on a criterion that mistake affects and be
// diagnosed as itself), and broken files (each a named problem of that image while the rest of
// the class is graded). The example assignment and generated scenes (scenegen) both serve.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <cmath>
#include "grade/grade.h"
#include "raster/render.h"
#include "grade/grade_report.h"
#include "runreport/html_page.h"
#include "scene/load_scene.h"
#include "scene/tessellate.h"
#include "scenegen/random_scene.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string example() { return test::source_dir() + "/examples/assignment/assignment.toml"; }

Assignment load_example() {
    auto a = load_assignment(example());
    EXPECT_TRUE(a) << a.error().message;
    return std::move(*a);
}

void write_png(const std::string& path, const Image& image) {
    fs::create_directories(fs::path(path).parent_path());
    auto w = write_image(path, image);
    ASSERT_TRUE(w) << w.error().message;
}

Image render_with(const Scene& scene, const RenderOptions& o) { return render(scene, o).color; }

// The image with its sampling grid moved by exactly (dx, dy) pixels, dx, dy in {-1, 0, 1}: the
// scene rendered two pixels larger each way with the same pixel size (the field of view or the
// orthographic height widened to match), then cropped.
Image shifted_render(const Scene& scene, int dx, int dy) {
    Scene big = scene;
    const int w = scene.camera.width, h = scene.camera.height;
    big.camera.width = w + 2;
    big.camera.height = h + 2;
    if (auto* p = std::get_if<PerspectiveCamera>(&big.camera.projection)) {
        const double t = std::tan(p->fov_y * M_PI / 360) * double(h + 2) / double(h);
        p->fov_y = std::atan(t) * 360 / M_PI;
    } else if (auto* o = std::get_if<OrthographicCamera>(&big.camera.projection)) {
        o->height *= double(h + 2) / double(h);
    }
    const Image full = render(big).color;
    Image out(w, h, 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) out.at(x, y, c) = full.at(x + 1 + dx, y + 1 + dy, c);
    return out;
}

// Every criterion that can be measured passed, and so every point that can be had was given.
void expect_full_marks(const StudentGrade& s) {
    for (const SceneGrade& g : s.scenes) {
        EXPECT_TRUE(g.graded) << s.id << " " << g.scene;
        for (const CriterionResult& c : g.criteria)
            EXPECT_NE(c.verdict, Verdict::fail) << s.id << " " << g.scene << " " << criterion_name(c.kind) << ": " << c.detail << " "
                                                << c.reason;
        EXPECT_DOUBLE_EQ(g.score, g.possible) << s.id << " " << g.scene;
    }
}

const StudentGrade& student(const ClassGrade& c, const std::string& id) {
    if (const StudentGrade* s = find_student(c, id)) return *s;
    ADD_FAILURE() << "no student " << id;
    static StudentGrade none;
    return none;
}

// The criteria a mistake changes by construction (docs/mistakes.md says what each one does),
// besides overall, which every visible mistake may fail.
std::set<CriterionKind> specific(Mistake m) {
    using C = CriterionKind;
    switch (m) {
        case Mistake::unnormalised_normal: return {C::overall, C::falloff, C::highlight_position, C::highlight_size, C::term_colours};
        case Mistake::swapped_model: return {C::specular_model, C::highlight_position, C::highlight_size};
        case Mistake::unnormalised_half_vector: return {C::highlight_position, C::highlight_size, C::specular_model, C::term_colours};
        case Mistake::unclamped_n_dot_l: return {C::ambient, C::overall, C::falloff, C::term_colours};
        case Mistake::highlight_behind: return {};  // a glow on the unlit side: only the image as a whole shows it
        case Mistake::reversed_light: return {C::falloff, C::highlight_position, C::ambient, C::overall};
        case Mistake::fixed_view_vector: return {C::highlight_position, C::highlight_size, C::specular_model};
        case Mistake::light_in_view_space: return {C::highlight_position, C::falloff, C::overall};
        case Mistake::no_attenuation: return {C::attenuation, C::falloff, C::term_colours, C::overall};
        case Mistake::attenuated_ambient: return {C::ambient, C::overall};
        case Mistake::flat_normals: return {C::overall, C::highlight_position, C::highlight_size, C::falloff};
        case Mistake::gamma_missing:
        case Mistake::gamma_twice: return {C::overall, C::ambient, C::term_colours, C::highlight_size};
        case Mistake::shininess_scaled: return {C::highlight_size};
        case Mistake::ld_ls_swapped: return {C::term_colours};
        case Mistake::reflect_wrong_sign:
        case Mistake::half_vector_minus_view:
        case Mistake::view_from_origin: return {C::highlight_position, C::highlight_size, C::specular_model};
        case Mistake::per_vertex_lighting: return {C::overall, C::highlight_position, C::highlight_size, C::falloff};
        case Mistake::eye_space_world_lights: return {C::highlight_position, C::falloff, C::overall};
        case Mistake::normals_model_matrix: return {C::falloff, C::highlight_position, C::highlight_size, C::overall};
        // Ls where ks Ls belongs: term-colours measures the rows' channel ratios, which a grey ks
        // (every material of the example) leaves as they are, so only the image as a whole shows it.
        case Mistake::ks_ignored: return {};
        case Mistake::spot_exponent_ignored:
        case Mistake::cutoff_as_angle: return {};  // the spot's cone and falloff: no criterion of its own
        case Mistake::specular_unclamped: return {C::outliers, C::overall, C::highlight_size};
        case Mistake::emission_missing:
        case Mistake::ambient_per_light: return {C::ambient, C::overall, C::term_colours};
    }
    return {};
}

// Whether an image lies outside the correct render's tolerance band anywhere: a mistake the
// scene cannot show (its image inside the band) is indistinguishable from a correct render.
bool visible(const SceneReference& ref, const Image& image) {
    const Image e = band_excess(image, ref.band);
    for (size_t i = 0; i < e.size(); ++i)
        if (ref.compared.data()[i] != 0 && e.data()[i] > 0) return true;
    return false;
}

struct Injected {
    std::string id;
    Mistakes mistakes;
    Mistake main;
};

std::vector<Injected> every_mistake() {
    std::vector<Injected> out;
    for (Mistake m : kAllMistakes) {
        if (m == Mistake::shininess_scaled) {
            for (double f : {0.5, 2.0}) {
                Injected i{std::string(mistake_name(m)) + (f < 1 ? "-half" : "-double"), {}, m};
                i.mistakes.add(m);
                i.mistakes.shininess_factor = f;
                out.push_back(i);
            }
            continue;
        }
        Injected i{std::string(mistake_name(m)), {}, m};
        i.mistakes.add(m);
        out.push_back(i);
    }
    return out;
}

// A class for an assignment: "correct", "aa4" (4x4 supersampling), "shift-x" and "shift-y" (the
// camera moved by one pixel), and one student per injected mistake.
void write_class(const Assignment& a, const std::string& dir, const std::vector<Injected>& mistakes) {
    for (const AssignmentScene& s : a.scenes) {
        const std::string file = s.image;
        write_png(dir + "/correct/" + file, render_with(s.scene, {}));
        RenderOptions aa;
        aa.aa = 4;
        write_png(dir + "/aa4/" + file, render_with(s.scene, aa));
        write_png(dir + "/shift-x/" + file, shifted_render(s.scene, 1, 0));
        write_png(dir + "/shift-y/" + file, shifted_render(s.scene, 0, -1));
        for (const Injected& m : mistakes) {
            RenderOptions o;
            o.mistakes = m.mistakes;
            write_png(dir + "/" + m.id + "/" + file, render_with(s.scene, o));
        }
    }
}

std::string ranking(const Diagnosis& d) {
    std::string r = "correct " + std::to_string(d.error_correct);
    for (const auto& [label, e] : d.ranking) r += ", " + label + " " + std::to_string(e);
    return r;
}

// Checks every mistake of the class: where its image differs visibly from the correct render,
// the student loses points on a criterion the mistake affects and is diagnosed with it, by at
// least kClearMargin. Returns how many (mistake, scene) pairs were visible.
int check_mistakes(const Assignment& a, const ClassGrade& c, const std::vector<Injected>& mistakes,
                   std::set<Mistake>* found_specific = nullptr) {
    int visible_pairs = 0;
    for (size_t si = 0; si < a.scenes.size(); ++si) {
        const SceneReference ref = make_reference(a.scenes[si], a.encoding);
        for (const Injected& m : mistakes) {
            RenderOptions o;
            o.mistakes = m.mistakes;
            // What the student's PNG shows of the image (clamped and quantised), read back.
            const std::string path = student(c, m.id).scenes[si].image_path;
            auto image = read_image(path);
            if (!image) {
                ADD_FAILURE() << image.error().message;
                continue;
            }
            const SceneGrade& g = student(c, m.id).scenes[si];
            if (!visible(ref, *image)) {
                // Inside the band: nothing to lose and nothing to diagnose.
                EXPECT_DOUBLE_EQ(g.score, g.possible) << m.id << " " << g.scene;
                continue;
            }
            ++visible_pairs;
            std::set<CriterionKind> want = specific(m.main);
            bool lost = false;
            for (const CriterionResult& r : g.criteria)
                if (r.verdict == Verdict::fail && want.count(r.kind) && found_specific) found_specific->insert(m.main);
            want.insert(CriterionKind::overall);
            for (const CriterionResult& r : g.criteria) lost = lost || (r.verdict == Verdict::fail && want.count(r.kind));
            // A mistake visible on a few pixels only may stay within the overall tolerance (1% of
            // the surface); it must then still be what the diagnosis names when anything failed.
            int64_t outside = 0, compared = 0;
            const Image e = band_excess(*image, ref.band);
            for (size_t i = 0; i < e.size(); ++i)
                if (ref.compared.data()[i] != 0) ++compared, outside += e.data()[i] > 0;
            const bool large = double(outside) > 0.01 * double(compared);
            if (large) {
                EXPECT_TRUE(lost) << m.id << " " << g.scene << ": no affected criterion failed";
            }
            if (!lost && !large) continue;
            if (mistake_only_scales_a_term(a.scenes[si].scene, m.main)) {
                // Not a formula this scene can show (diagnose.h): nothing is named, and a fit, if
                // one explains the image, reports the term's colour scale.
                EXPECT_FALSE(g.diagnosis && g.diagnosis->diagnosed) << m.id << " " << g.scene << ": named " << g.diagnosis->best_label;
                if (g.fit && g.fit->named) EXPECT_EQ(g.fit->tried[*g.fit->named].group, FitGroup::colours) << m.id << " " << g.scene;
                continue;
            }
            if (m.main == Mistake::shininess_scaled) {
                // A number, not a formula (diagnose.h, is_shininess_factor): where the shininess
                // fit can run (Phong shading, re-shaded per sample), it measures the factor, which
                // must be the injected one within 3 sigma (1e-6 for float rounding when the
                // residual is all quantisation), and the discrete factor is not named; elsewhere
                // the discrete variant with the injected factor is.
                const bool phong = a.scenes[si].scene.shading == ShadingMode::phong;
                if (!phong) {
                    if (!g.diagnosis) {
                        ADD_FAILURE() << m.id << " " << g.scene << ": not diagnosed";
                        continue;
                    }
                    EXPECT_TRUE(g.diagnosis->diagnosed && is_shininess_factor(*g.diagnosis)) << m.id << " " << g.scene << ": " << g.diagnosis->best_label;
                    EXPECT_EQ(g.diagnosis->best_mistakes.shininess_factor, m.mistakes.shininess_factor) << m.id << " " << g.scene;
                    continue;
                }
                EXPECT_FALSE(g.diagnosis && g.diagnosis->diagnosed) << m.id << " " << g.scene << ": named " << g.diagnosis->best_label;
                if (!(g.fit && g.fit->named)) {
                    ADD_FAILURE() << m.id << " " << g.scene << ": no fit named";
                    continue;
                }
                const FitResult& f = g.fit->tried[*g.fit->named];
                EXPECT_EQ(f.group, FitGroup::shininess) << m.id << " " << g.scene;
                EXPECT_LE(std::abs(f.parameters[0].value - m.mistakes.shininess_factor), 3 * f.parameters[0].sigma + 1e-6)
                    << m.id << " " << g.scene << ": fitted " << f.parameters[0].value << " +- " << f.parameters[0].sigma;
                continue;
            }
            if (!g.diagnosis) {
                ADD_FAILURE() << m.id << " " << g.scene << ": not diagnosed";
                continue;
            }
            EXPECT_TRUE(g.diagnosis->diagnosed) << m.id << " " << g.scene << " margin " << g.diagnosis->margin;
            // The mistake is the one named, or among those the scene cannot tell from it.
            bool named = std::find(g.diagnosis->best.begin(), g.diagnosis->best.end(), m.main) != g.diagnosis->best.end();
            for (const auto& e : g.diagnosis->equally) named = named || std::find(e.begin(), e.end(), m.main) != e.end();
            EXPECT_TRUE(named)
                << m.id << " " << g.scene << ": diagnosed as " << g.diagnosis->best_label << " (" << ranking(*g.diagnosis) << ")";
            EXPECT_FALSE(g.diagnosis->pair) << m.id << " " << g.scene << ": a single mistake diagnosed as the pair " << g.diagnosis->best_label;
        }
    }
    return visible_pairs;
}

TEST(Grade, ExampleClassOfCorrectShiftedSupersampledAndMistakenRenders) {
    const Assignment a = load_example();
    ASSERT_EQ(a.scenes.size(), 4u);
    const std::string dir = test::make_temp_dir("grade-example");
    const auto mistakes = every_mistake();
    write_class(a, dir, mistakes);
    auto c = grade_class(a, dir);
    ASSERT_TRUE(c) << c.error().message;
    ASSERT_EQ(c->students.size(), 4 + mistakes.size());
    for (const char* id : {"correct", "aa4", "shift-x", "shift-y"}) expect_full_marks(student(*c, id));
    // Each mistake is visible in at least one of the example's scenes: the example is built so.
    std::set<Mistake> shown;
    for (size_t si = 0; si < a.scenes.size(); ++si) {
        const SceneReference ref = make_reference(a.scenes[si], a.encoding);
        for (const Injected& m : mistakes) {
            auto image = read_image(student(*c, m.id).scenes[si].image_path);
            ASSERT_TRUE(image);
            if (visible(ref, *image)) shown.insert(m.main);
        }
    }
    for (Mistake m : kAllMistakes) EXPECT_TRUE(shown.count(m)) << mistake_name(m) << " shows in no scene of the example";
    std::set<Mistake> specific_failed;
    // 4 scenes x 16 injected students = 64 pairs, of which the scenes can show 47 (docs/grading.md,
    // "Measured margins"): more than 30 keeps the check from passing on a class where few show.
    EXPECT_GT(check_mistakes(a, *c, mistakes, &specific_failed), 30);
    // Beyond the image as a whole, each mistake costs a criterion of its own in some scene.
    for (Mistake m : kAllMistakes)
        if (!specific(m).empty()) EXPECT_TRUE(specific_failed.count(m)) << mistake_name(m) << " fails only the overall criterion";
}

// A student's icosphere, built as student code often builds it and not as phongref does: each
// face of the icosahedron (the standard orientation, vertices the cyclic permutations of
// (0, +-1, +-phi)) cut into a triangular grid of 2^level steps per edge, every grid point then
// pushed out to the sphere. From level 2 on its vertices differ from recursive halving's.
TriangleMesh grid_icosphere(const Sphere& s, int level) {
    const TriangleMesh base = icosphere(s, 0);
    const int n = 1 << level;
    TriangleMesh m;
    std::map<std::array<long long, 3>, uint32_t> index;  // shared edge points, by rounded direction
    auto add = [&](Vec3d d) {
        d = normalize(d);
        const std::array<long long, 3> key = {std::llround(d.x * 1e9), std::llround(d.y * 1e9), std::llround(d.z * 1e9)};
        auto [it, fresh] = index.try_emplace(key, uint32_t(m.positions.size()));
        if (fresh) {
            m.positions.push_back(s.center + s.radius * d);
            m.normals.push_back(d);
        }
        return it->second;
    };
    for (const auto& f : base.triangles) {
        const Vec3d a = base.normals[f[0]], b = base.normals[f[1]], c = base.normals[f[2]];
        auto at = [&](int i, int j) { return add(a + (b - a) * (double(i) / n) + (c - a) * (double(j) / n)); };
        for (int i = 0; i < n; ++i)
            for (int j = 0; i + j < n; ++j) {
                m.triangles.push_back({at(i, j), at(i + 1, j), at(i, j + 1)});
                if (i + j + 1 < n) m.triangles.push_back({at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)});
            }
    }
    return m;
}

// Where the assignment allows icospheres (sphere-meshes = ["uv", "icosphere"]), a student who
// draws each sphere as an icosphere of the matched level, built their own way, loses nothing;
// where it does not, the same images lose points on the coarse sphere (so the option is what
// forgives them); and every mistake is still caught and diagnosed with the option on.
TEST(Grade, IcospheresPassWhereTheAssignmentAllowsThem) {
    const std::string dir = test::make_temp_dir("grade-icosphere");
    std::string toml = test::read_text(example());
    const std::string scenes = test::source_dir() + "/examples/assignment/scenes/";
    const std::string relative = "file = \"scenes/";
    for (size_t k; (k = toml.find(relative)) != std::string::npos;) toml.replace(k, relative.size(), "file = \"" + scenes);
    toml.replace(toml.find("[[scenes]]"), 0, "sphere-meshes = [\"uv\", \"icosphere\"]\n\n");
    test::write_text(dir + "/ico.toml", toml);
    auto allowed = load_assignment(dir + "/ico.toml");
    ASSERT_TRUE(allowed) << allowed.error().message;
    const Assignment stated = load_example();
    const std::string root = dir + "/class";
    bool coarse_lost = false;
    int spheres = 0;
    for (size_t si = 0; si < allowed->scenes.size(); ++si) {
        const AssignmentScene& sc = allowed->scenes[si];
        Scene ico = sc.scene;
        for (Object& o : ico.objects)
            if (const auto* sp = std::get_if<Sphere>(&o.shape)) {
                const Sphere sphere = *sp;
                o.shape = grid_icosphere(sphere, icosphere_level_matching(sphere));
                ++spheres;
            }
        write_png(root + "/ico/" + sc.image, render(ico).color);
    }
    ASSERT_GT(spheres, 0);
    auto c = grade_class(*allowed, root);
    ASSERT_TRUE(c) << c.error().message;
    expect_full_marks(student(*c, "ico"));
    auto without = grade_class(stated, root);
    ASSERT_TRUE(without) << without.error().message;
    for (const SceneGrade& g : student(*without, "ico").scenes) coarse_lost = coarse_lost || g.score < g.possible;
    EXPECT_TRUE(coarse_lost) << "no scene of the example tells an icosphere from its UV sphere: the test shows nothing";
    // The band's widening must not hide a mistake.
    const auto mistakes = every_mistake();
    const std::string mdir = dir + "/mistakes";
    write_class(*allowed, mdir, mistakes);
    auto m = grade_class(*allowed, mdir);
    ASSERT_TRUE(m) << m.error().message;
    for (const char* id : {"correct", "aa4", "shift-x", "shift-y"}) expect_full_marks(student(*m, id));
    // As in the example class test: most of the 64 (scene, mistake) pairs stay visible.
    EXPECT_GT(check_mistakes(*allowed, *m, mistakes), 30);
}

// Generated scenes (the cross-validation's random scenes, at the size of an assignment): correct,
// shifted and supersampled renders lose nothing, and each visible mistake is found, on scenes no
// one here chose.
TEST(Grade, GeneratedScenesGiveNoFalseFailuresAndFindTheMistakes) {
    const std::string dir = test::make_temp_dir("grade-generated");
    Assignment a = every_criterion_assignment(dir + "/generated.json", 192, 192);
    RandomSceneOptions ro;
    ro.mesh_dir = test::source_dir() + "/reference_scenes/meshes";
    // Six scenes in the suite; GRADE_SCENES=N grades more (docs/grading.md records a long run).
    const uint64_t count = getenv("GRADE_SCENES") ? std::strtoull(getenv("GRADE_SCENES"), nullptr, 10) : 6;
    for (uint64_t i = 0; i < count; ++i) {
        const std::string text = random_scene_json(20261221, i, ro);
        LoadOptions lo;
        lo.allow_outside = true;  // the generator names the repository's meshes by absolute path
        auto scene = load_scene_text(text, "generated " + std::to_string(i), dir, lo);
        ASSERT_TRUE(scene) << scene.error().message;
        AssignmentScene s{"g" + std::to_string(i), "", "g" + std::to_string(i) + ".png", *scene};
        s.scene.camera.width = a.width;
        s.scene.camera.height = a.height;
        a.scenes.push_back(s);
    }
    const auto mistakes = every_mistake();
    write_class(a, dir + "/class", mistakes);
    auto c = grade_class(a, dir + "/class");
    ASSERT_TRUE(c) << c.error().message;
    for (const char* id : {"correct", "aa4", "shift-x", "shift-y"}) expect_full_marks(student(*c, id));
    // 6 scenes x 16 injected students = 96 pairs; a random scene shows fewer mistakes than the
    // example's built ones, but fewer than 20 visible would leave the check nearly empty.
    EXPECT_GT(check_mistakes(a, *c, mistakes), 20);
}

// Measurability is decided on phongref's own render, and a criterion it can be measured on fails
// when a student's image cannot be: generated scene 54 (of the 60 docs/grading.md records) has a
// light whose falloff the reference fixes to an uncertainty of 0.025 or less (a quarter of the
// tolerance) and a correct image shifted by a pixel to 0.0261, which cost that image the falloff
// point until a student's law is judged with up to twice the reference's uncertainty.
TEST(Grade, ShiftedRenderKeepsAFalloffItsScatterLeavesLessCertain) {
    const std::string dir = test::make_temp_dir("grade-g54");
    Assignment a = every_criterion_assignment(dir + "/generated.json", 192, 192);
    RandomSceneOptions ro;
    ro.mesh_dir = test::source_dir() + "/reference_scenes/meshes";
    const std::string text = random_scene_json(20261221, 54, ro);
    LoadOptions lo;
    lo.allow_outside = true;  // the generator names the repository's meshes by absolute path
    auto scene = load_scene_text(text, "generated 54", dir, lo);
    ASSERT_TRUE(scene) << scene.error().message;
    AssignmentScene s{"g54", "", "g54.png", *scene, {}};
    s.scene.camera.width = a.width;
    s.scene.camera.height = a.height;
    a.scenes.push_back(s);
    write_class(a, dir + "/class", {});
    auto c = grade_class(a, dir + "/class");
    ASSERT_TRUE(c) << c.error().message;
    for (const char* id : {"correct", "aa4", "shift-x", "shift-y"}) expect_full_marks(student(*c, id));
    // The falloff is measured on this scene (else the check above would hold trivially).
    bool measured = false;
    for (const CriterionResult& r : student(*c, "shift-x").scenes[0].criteria)
        measured = measured || (r.kind == CriterionKind::falloff && r.verdict == Verdict::pass);
    EXPECT_TRUE(measured);
}

// Broken files: each is reported for that image with its rule's score, and the class is graded.
TEST(Grade, BrokenSubmissionsAreNamedProblemsOfThatImage) {
    const Assignment a = load_example();
    const std::string dir = test::make_temp_dir("grade-broken");
    const std::string root = dir + "/class";
    const AssignmentScene& s0 = a.scenes[0];
    const Image good = render_with(s0.scene, {});
    auto put = [&](const std::string& who, const Image& im, const std::string& name = "") {
        write_png(root + "/" + who + "/" + (name.empty() ? s0.image : name), im);
    };
    put("ok", good);
    fs::create_directories(root + "/missing");
    // Wrong size, grey, alpha, 16-bit.
    put("small", Image(64, 64, 3, 0.5f));
    Image grey(a.width, a.height, 1);
    for (int y = 0; y < a.height; ++y)
        for (int x = 0; x < a.width; ++x) grey.at(x, y) = good.at(x, y, 1);
    put("grey", grey);
    Image rgba(a.width, a.height, 4, 1.0f);
    for (int y = 0; y < a.height; ++y)
        for (int x = 0; x < a.width; ++x)
            for (int c = 0; c < 3; ++c) rgba.at(x, y, c) = good.at(x, y, c);
    put("alpha", rgba);
    fs::create_directories(root + "/sixteen");
    ASSERT_TRUE(write_image(root + "/sixteen/" + s0.image, good, true));
    // Corrupt and truncated.
    put("truncated", good);
    const std::string t = root + "/truncated/" + s0.image;
    fs::resize_file(t, fs::file_size(t) / 2);
    fs::create_directories(root + "/corrupt");
    test::write_text(root + "/corrupt/" + s0.image, "this is not a PNG file at all");
    // A PNG header claiming 100000 x 100000 (IHDR only, no data): refused before decoding.
    {
        fs::create_directories(root + "/huge");
        std::string png = "\x89PNG\r\n\x1a\n";
        unsigned char ihdr[] = {0, 0, 0, 13, 'I', 'H', 'D', 'R', 0, 1, 0x86, 0xa0, 0, 1, 0x86, 0xa0, 8, 2, 0, 0, 0, 0, 0, 0, 0};
        // The chunk's CRC-32 (ISO 3309, as the PNG specification gives it) over type and data.
        uint32_t crc = 0xffffffffu;
        for (int k = 4; k < 21; ++k) {
            crc ^= ihdr[k];
            for (int b = 0; b < 8; ++b) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
        }
        crc ^= 0xffffffffu;
        for (int b = 0; b < 4; ++b) ihdr[21 + b] = (unsigned char)(crc >> (24 - 8 * b));
        png.append(reinterpret_cast<const char*>(ihdr), sizeof ihdr);
        test::write_text(root + "/huge/" + s0.image, png);
    }
    // NaN in an EXR where the assignment asks for PNG: two problems, nonfinite scores zero.
    {
        Image nan = good;
        nan.at(10, 10, 0) = NAN;
        nan.at(11, 10, 1) = INFINITY;
        fs::create_directories(root + "/nan");
        ASSERT_TRUE(write_image(root + "/nan/x.exr", nan));
        fs::rename(root + "/nan/x.exr", root + "/nan/" + s0.image);
    }
    // A symlink out of the submissions folder, to a readable correct image.
    put("../outside", good);
    fs::create_directories(root + "/symlink");
    fs::create_symlink(fs::absolute(dir + "/outside/" + s0.image), root + "/symlink/" + s0.image);
    // Spaces and non-ASCII in the student's name.
    put("José Núñez, group 2", good);
    test::write_text(root + "/notes.txt", "a stray file");

    GradeOptions o;
    o.images_dir = dir + "/out/images";
    auto c = grade_class(a, root, o);
    ASSERT_TRUE(c) << c.error().message;
    EXPECT_EQ(c->ignored, std::vector<std::string>{"notes.txt"});
    auto problems_of = [&](const std::string& id) {
        std::set<ImageProblem> p;
        for (const SubmissionProblem& q : student(*c, id).scenes[0].problems) p.insert(q.problem);
        return p;
    };
    const std::map<std::string, std::set<ImageProblem>> expected = {
        {"ok", {}},
        {"missing", {ImageProblem::missing}},
        {"small", {ImageProblem::wrong_size}},
        {"grey", {ImageProblem::channels}},
        {"alpha", {ImageProblem::alpha}},
        {"sixteen", {ImageProblem::depth}},
        {"truncated", {ImageProblem::unreadable}},
        {"corrupt", {ImageProblem::unreadable}},
        {"huge", {ImageProblem::too_large}},
        {"nan", {ImageProblem::depth, ImageProblem::nonfinite}},
        {"symlink", {ImageProblem::outside}},
        {"José Núñez, group 2", {}},
    };
    for (const auto& [id, want] : expected) EXPECT_EQ(problems_of(id), want) << id;
    // The example's rules: alpha and depth are graded, the rest scores zero.
    for (const char* id : {"ok", "alpha", "sixteen", "José Núñez, group 2"}) {
        const SceneGrade& g = student(*c, id).scenes[0];
        EXPECT_TRUE(g.graded) << id;
        EXPECT_DOUBLE_EQ(g.score, g.possible) << id;
    }
    for (const char* id : {"missing", "small", "truncated", "corrupt", "huge", "nan", "symlink"}) {
        const SceneGrade& g = student(*c, id).scenes[0];
        EXPECT_FALSE(g.graded) << id;
        EXPECT_EQ(g.score, 0) << id;
        EXPECT_FALSE(g.feedback.empty()) << id;
    }
    // Grey is graded as R = G = B of the green channel: it loses the colour criteria only.
    EXPECT_TRUE(student(*c, "grey").scenes[0].graded);

    // The reports: every student has a JSON and a text; the CSV quotes the name with a comma.
    const std::string out = dir + "/out";
    EXPECT_TRUE(fs::exists(out + "/images/ok/sphere_diff.png"));
    ASSERT_TRUE(write_class_outputs(class_doc(a, *c, 0, 1), out));
    for (const StudentGrade& s : c->students) {
        EXPECT_TRUE(fs::exists(out + "/students/" + s.slug + ".json")) << s.id;
        EXPECT_TRUE(fs::exists(out + "/students/" + s.slug + ".txt")) << s.id;
    }
    const std::string csv = test::read_text(out + "/gradebook.csv");
    EXPECT_NE(csv.find("\"José Núñez, group 2\","), std::string::npos) << csv;
}

// specular-unclamped in a linear EXR: the shader's pow(negative, alpha) is NaN and the host
// writes it unclamped, so the file holds NaN where phongref's variant draws black (0, as an 8-bit
// window shows NaN). The nonfinite rule "zero" still gives the scene no points, but the image is
// evidence of the bug and is diagnosed with those pixels as 0; the shader class had 5 such images
// left unnamed (docs/grading.md, "Rates on shader submissions"). The NaN pixels are where the
// variant is black and the correct render is not: exactly where the variant blackened a NaN.
TEST(Grade, AnImageBarredByNaNAloneIsStillDiagnosed) {
    Assignment a = load_example();
    a.encoding = Encoding::linear_exr;
    a.width = a.height = 64;
    std::vector<AssignmentScene> kept;
    for (AssignmentScene& s : a.scenes)
        if (s.name == "two_lights") {
            s.scene.camera.width = s.scene.camera.height = 64;
            for (Scene& alt : s.alternatives) alt.camera.width = alt.camera.height = 64;
            s.image = "two_lights.exr";
            kept.push_back(s);
        }
    ASSERT_EQ(kept.size(), 1u);
    a.scenes = kept;
    ASSERT_EQ(a.rule(ImageProblem::nonfinite), ProblemRule::zero);
    const AssignmentScene& s = a.scenes[0];
    RenderOptions o;
    o.mistakes.add(Mistake::specular_unclamped);
    Image drawn = render(s.scene, o).color;
    const Image correct = render(s.scene).color;
    int nan_pixels = 0;
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) {
            bool black = true, lit = false;
            for (int c = 0; c < 3; ++c) black = black && drawn.at(x, y, c) == 0, lit = lit || correct.at(x, y, c) > 0;
            if (!black || !lit) continue;
            ++nan_pixels;
            for (int c = 0; c < 3; ++c) drawn.at(x, y, c) = NAN;
        }
    ASSERT_GT(nan_pixels, 0);  // the scene must show the NaN
    const std::string dir = test::make_temp_dir("grade-nan-diagnosed");
    fs::create_directories(dir + "/unclamped");
    ASSERT_TRUE(write_image(dir + "/unclamped/two_lights.exr", drawn));
    // The same pixels +inf instead: a window shows them white, not black, so reading them as 0
    // would make up a match (specular-unclamped's). The infinities are kept for the diagnosis,
    // and no variant draws +inf there, so nothing is named; before they were kept the image was
    // not diagnosed at all.
    Image infinite = drawn;
    for (size_t i = 0; i < infinite.size(); ++i)
        if (std::isnan(infinite.data()[i])) infinite.data()[i] = INFINITY;
    fs::create_directories(dir + "/infinite");
    ASSERT_TRUE(write_image(dir + "/infinite/two_lights.exr", infinite));
    auto c = grade_class(a, dir);
    ASSERT_TRUE(c) << c.error().message;
    const SceneGrade& g = student(*c, "unclamped").scenes[0];
    EXPECT_FALSE(g.graded);
    EXPECT_EQ(g.score, 0);
    ASSERT_TRUE(g.diagnosis.has_value());
    EXPECT_TRUE(g.diagnosis->diagnosed && g.diagnosis->best_label == "specular-unclamped") << g.diagnosis->best_label;
    bool not_graded = false, named = false;
    for (const std::string& line : g.feedback) {
        not_graded = not_graded || line == "This image was not graded.";
        named = named || line.rfind("specular-unclamped: ", 0) == 0;
    }
    EXPECT_TRUE(not_graded);
    EXPECT_TRUE(named);
    const SceneGrade& inf = student(*c, "infinite").scenes[0];
    EXPECT_FALSE(inf.graded);
    EXPECT_EQ(inf.score, 0);
    ASSERT_TRUE(inf.diagnosis.has_value());
    EXPECT_FALSE(inf.diagnosis->diagnosed) << "named " << inf.diagnosis->best_label;
    // Its nearest variant leaves the infinite pixels outside its band.
    EXPECT_GT(inf.diagnosis->share_outside, 0) << inf.diagnosis->best_label;
    // The fit does not read the infinities as numbers: at 64 x 64 it samples every compared pixel.
    ASSERT_TRUE(inf.fit.has_value());
    EXPECT_FALSE(inf.fit->named);
    EXPECT_TRUE(inf.fit->tried.empty());
    EXPECT_NE(inf.fit->not_fitted.find("infinite"), std::string::npos) << inf.fit->not_fitted;
    fs::remove_all(dir);
}

// compare.h's rule in the bands: equal infinities differ by 0, so +inf lies inside a band only
// where the band reaches +inf (a render drawing +inf at or next to the pixel), never in a finite
// one, and nothing lies in a band edge that is NaN. make_band keeps an infinity as its own edge
// (its half-float step, inf x 2^-11, made the edge inf - inf = NaN before).
TEST(Grade, AnInfinityLiesOnlyInABandThatReachesIt) {
    EXPECT_EQ(excess_beyond_finite(INFINITY, 1.0f, INFINITY), 0.0f);
    EXPECT_EQ(excess_beyond_finite(INFINITY, 1.0f, 2.0f), INFINITY);
    EXPECT_EQ(excess_beyond_finite(-INFINITY, 1.0f, INFINITY), INFINITY);
    EXPECT_EQ(excess_beyond_finite(NAN, -INFINITY, INFINITY), INFINITY);
    EXPECT_EQ(excess_beyond_finite(0.5f, NAN, 1.0f), INFINITY);
    EXPECT_EQ(excess_beyond_finite(0.5f, INFINITY, INFINITY), INFINITY);  // finite where the band is +inf
    Image linear(5, 5, 3);
    for (size_t i = 0; i < linear.size(); ++i) linear.data()[i] = 0.5f;
    for (int y = 1; y <= 3; ++y)
        for (int x = 1; x <= 3; ++x)
            for (int c = 0; c < 3; ++c) linear.at(x, y, c) = INFINITY;
    const Band band = make_band(linear, Encoding::linear_exr);
    EXPECT_EQ(band.lo.at(2, 2, 0), INFINITY);  // every neighbour +inf
    EXPECT_EQ(band.hi.at(0, 0, 0), INFINITY);  // a +inf neighbour
    EXPECT_LT(band.lo.at(0, 0, 0), 0.5f);
    Image student = linear;
    EXPECT_EQ(pixel_band_excess(student, band, 2 * 5 + 2), 0.0f);
    student.at(2, 2, 1) = 0.5f;  // finite where every drawing of the render is +inf
    EXPECT_EQ(pixel_band_excess(student, band, 2 * 5 + 2), INFINITY);
    student.at(0, 0, 0) = INFINITY;  // +inf next to the render's +inf: inside
    EXPECT_EQ(pixel_band_excess(student, band, 0), 0.0f);
    const Band finite = make_band(Image(5, 5, 3), Encoding::linear_exr);
    EXPECT_EQ(pixel_band_excess(student, finite, 0), INFINITY);
    // Through an 8-bit encoding +inf shows as 1, as the window shows it: the band is finite.
    const Band png = make_band(linear, Encoding::srgb_png);
    EXPECT_TRUE(std::isfinite(png.lo.at(2, 2, 0)) && std::isfinite(png.hi.at(2, 2, 0)));
}

// An EXR with +inf over a highlight, measured by every criterion: each figure is a number or an
// infinity with its reason, never NaN, and the highlight criteria say the image is infinite there
// rather than measuring a centre from inf - inf weights (before: a centre at the first infinite
// pixel in scan order and a width of 0).
TEST(Grade, CriteriaOnInfinitePixelsSayWhatTheyCannotMeasure) {
    Assignment a = load_example();
    a.encoding = Encoding::linear_exr;
    for (const AssignmentScene& scene : a.scenes) {
        if (scene.name != "two_lights") continue;
        const SceneReference ref = make_reference(scene, a.encoding, a.rubric);
        ASSERT_FALSE(ref.highlights.empty());  // the scene must have a highlight to cover
        Image im = render(scene.scene).color;
        const auto& h = ref.highlights[0];
        int covered = 0;
        for (int y = 0; y < im.height(); ++y)
            for (int x = 0; x < im.width(); ++x)
                if (std::hypot(x + 0.5 - h.x, y + 0.5 - h.y) < 3) {
                    for (int c = 0; c < 3; ++c) im.at(x, y, c) = INFINITY;
                    ++covered;
                }
        ASSERT_GT(covered, 0);
        bool position_said = false;
        for (const CriterionResult& r : measure_criteria(ref, im, a.rubric)) {
            EXPECT_FALSE(std::isnan(r.figure)) << criterion_name(r.kind) << ": " << r.detail;
            if (r.kind == CriterionKind::highlight_position) {
                EXPECT_EQ(r.verdict, Verdict::fail);
                position_said = r.reason.find("your image is infinite at") != std::string::npos;
                EXPECT_TRUE(position_said) << r.reason;
            }
        }
        EXPECT_TRUE(position_said);
        return;
    }
    FAIL() << "no two_lights scene";
}

// The same inputs give the same grades, byte for byte, with one thread or two.
// The grader's one pass over a student's pixels (student_pass) against the definitions it
// fuses: compare_images for the metrics, band_excess for the overall count and heat_map for the
// heat map; and measure_criteria, which shares work between criteria, against each criterion
// measured alone. On the example's scenes, for a correct render, a mistake and an image with NaN,
// infinity and negative values in it.
TEST(Grade, OnePassAndSharedCriteriaEqualTheirDefinitions) {
    const Assignment a = load_example();
    for (const AssignmentScene& scene : a.scenes) {
        const SceneReference ref = make_reference(scene, a.encoding);
        RenderOptions wrong;
        wrong.mistakes.add(Mistake::swapped_model);
        wrong.mistakes.add(Mistake::no_attenuation);
        std::vector<Image> images = {render(scene.scene).color, render_with(scene.scene, wrong)};
        Image odd = images[0];
        odd.at(3, 4, 1) = NAN;
        odd.at(ref.compared.width() / 2, ref.compared.height() / 2, 0) = INFINITY;
        odd.at(5, 6, 2) = -0.5f;
        images.push_back(odd);
        for (const Image& im : images) {
            const StudentPass pass = student_pass(ref, im, 10);
            auto m = compare_images(im, ref.shown, 1.0 / 255, &ref.compared);
            ASSERT_TRUE(m) << m.error().message;
            // The same operations in the same order: equal to the last bit, not nearly.
            EXPECT_EQ(pass.metrics.rmse, m->rmse) << scene.name;
            EXPECT_EQ(pass.metrics.max_abs, m->max_abs) << scene.name;
            EXPECT_EQ(pass.metrics.psnr, m->psnr) << scene.name;
            EXPECT_EQ(pass.metrics.share_over_threshold, m->share_over_threshold) << scene.name;
            EXPECT_EQ(pass.metrics.pixels_compared, m->pixels_compared) << scene.name;
            EXPECT_EQ(pass.metrics.worst_x, m->worst_x) << scene.name;
            EXPECT_EQ(pass.metrics.worst_y, m->worst_y) << scene.name;
            const Image e = band_excess(im, ref.band);
            int64_t outside = 0;
            for (size_t i = 0; i < e.size(); ++i) outside += ref.compared.data()[i] != 0 && e.data()[i] > 0;
            EXPECT_EQ(pass.outside_band, outside) << scene.name;
            // The palette colour of each pixel, decoded, is heat_map's linear colour to within
            // the rounding of t to 8 bits (1/510, times the ramp's slope of 4 per unit t) plus
            // half an 8-bit sRGB step of the palette entry (largest at the top, 1 - decode(254.5 /
            // 255) = 0.0045): 0.0123.
            const Image h = heat_map(im, ref.shown, 10);
            double worst = 0;
            for (size_t p = 0; p < pass.heat.size(); ++p)
                for (size_t c = 0; c < 3; ++c) {
                    const double got = srgb_decode_8bit(heat_palette()[pass.heat[p]][c]);
                    worst = std::max(worst, std::abs(got - double(h.data()[3 * p + c])));
                }
            EXPECT_LE(worst, 4.0 / 510 + (1 - srgb_decode(254.5f / 255))) << scene.name;
            const std::vector<CriterionResult> all = measure_criteria(ref, im, a.rubric, &pass);
            ASSERT_EQ(all.size(), a.rubric.size());
            for (size_t k = 0; k < all.size(); ++k) {
                const CriterionResult one = measure_criterion(ref, im, a.rubric[k]);
                EXPECT_EQ(all[k].verdict, one.verdict) << scene.name << " " << criterion_name(one.kind);
                EXPECT_EQ(all[k].figure, one.figure) << scene.name << " " << criterion_name(one.kind);
                EXPECT_EQ(all[k].detail, one.detail) << scene.name << " " << criterion_name(one.kind);
                EXPECT_EQ(all[k].reason, one.reason) << scene.name << " " << criterion_name(one.kind);
            }
        }
    }
}

TEST(Grade, SameGradesOnAnyThreadCount) {
    const Assignment a = load_example();
    const std::string dir = test::make_temp_dir("grade-threads");
    std::vector<Injected> some;
    for (const Injected& m : every_mistake())
        if (m.main == Mistake::swapped_model || m.main == Mistake::gamma_twice || m.main == Mistake::no_attenuation) some.push_back(m);
    write_class(a, dir, some);
    GradeOptions one, two;
    one.threads = 1;
    two.threads = 2;
    auto c1 = grade_class(a, dir, one), c2 = grade_class(a, dir, two);
    ASSERT_TRUE(c1 && c2);
    EXPECT_EQ(class_doc(a, *c1, 0, 1).dump(), class_doc(a, *c2, 0, 1).dump());
}

TEST(Grade, CsvFieldsCannotBreakOutOrBecomeFormulas) {
    EXPECT_EQ(csv_field("plain"), "plain");
    EXPECT_EQ(csv_field("a,b"), "\"a,b\"");
    EXPECT_EQ(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
    EXPECT_EQ(csv_field("line\nbreak"), "\"line\nbreak\"");
    EXPECT_EQ(csv_field("=HYPERLINK(1)"), "'=HYPERLINK(1)");
    EXPECT_EQ(csv_field("-1+2"), "'-1+2");
}

TEST(Grade, AssignmentErrorsNameFileAndKey) {
    const std::string dir = test::make_temp_dir("grade-assignment");
    fs::copy(test::source_dir() + "/examples/assignment/scenes", dir + "/scenes");
    auto bad = [&](const std::string& name, const std::string& text) {
        test::write_text(dir + "/" + name, text);
        auto a = load_assignment(dir + "/" + name);
        EXPECT_FALSE(a) << text;
        return a ? std::string() : a.error().message;
    };
    const std::string base = "[[scenes]]\nfile = \"scenes/sphere.json\"\nimage = \"sphere.png\"\n";
    EXPECT_NE(bad("a.toml", base + "[rubric]\noveral = 1\n").find("rubric.overal: unknown criterion"), std::string::npos);
    EXPECT_NE(bad("b.toml", base + "[rubric]\noverall = -1\n").find("rubric.overall"), std::string::npos);
    EXPECT_NE(bad("c.toml", "width = 0\n" + base + "[rubric]\noverall = 1\n").find("width"), std::string::npos);
    EXPECT_NE(bad("d.toml", base + "[rubric]\noverall = 1\n[rules]\nmissing = \"grade\"\n").find("rules.missing"), std::string::npos);
    EXPECT_NE(bad("e.toml", "[[scenes]]\nfile = \"scenes/sphere.json\"\nimage = \"../x.png\"\n[rubric]\noverall = 1\n").find("scenes[0].image"),
              std::string::npos);
    EXPECT_NE(bad("f.toml", "title = \"x\n").find("f.toml:1:"), std::string::npos);
    EXPECT_NE(bad("g.json", "{\"scenes\": [], \"rubric\": {\"overall\": 1}}").find("scenes"), std::string::npos);
    EXPECT_NE(bad("h.toml", "[[scenes]]\nfile = \"scenes/none.json\"\nimage = \"s.png\"\n[rubric]\noverall = 1\n").find("none.json"),
              std::string::npos);
    EXPECT_NE(bad("i.toml", base + "[rubric]\noverall = 1\nextra = 2\n").find("rubric.extra"), std::string::npos);
}

// submit and [shaders] (docs/shader-assignments.md): read, and every misuse one error naming the key.
TEST(Grade, ShaderAssignmentsNameTheirFiles) {
    auto a = load_assignment(test::source_dir() + "/examples/shader-assignment/assignment.toml");
    ASSERT_TRUE(a) << a.error().message;
    EXPECT_EQ(a->submit, Submit::shaders);
    EXPECT_EQ(a->shaders.vertex, "student.vert");
    EXPECT_EQ(a->shaders.fragment, "student.frag");
    EXPECT_EQ(a->scenes.size(), 3u);
    auto images = load_assignment(example());
    ASSERT_TRUE(images);
    EXPECT_EQ(images->submit, Submit::images) << "submit left out: images, as before";

    const std::string dir = test::make_temp_dir("grade-shaders");
    fs::copy(test::source_dir() + "/examples/assignment/scenes", dir + "/scenes");
    auto error_of = [&](const std::string& head) {
        const std::string path = dir + "/s.toml";
        test::write_text(path, head + "\n[[scenes]]\nfile = \"scenes/sphere.json\"\nimage = \"sphere.exr\"\n[rubric]\noverall = 1\n");
        auto r = load_assignment(path);
        return r ? std::string("(loaded)") : r.error().message;
    };
    const std::string files = "[shaders]\nvertex = \"a.vert\"\nfragment = \"a.frag\"";
    EXPECT_EQ(error_of("submit = \"shaders\"\n" + files), "(loaded)");
    EXPECT_NE(error_of("submit = \"pictures\"").find("s.toml: submit: expected \"images\" or \"shaders\""), std::string::npos);
    EXPECT_NE(error_of("submit = \"shaders\"").find("s.toml: shaders: missing"), std::string::npos);
    EXPECT_NE(error_of(files).find("s.toml: shaders: only with submit = \"shaders\""), std::string::npos);
    EXPECT_NE(error_of("submit = \"shaders\"\n[shaders]\nvertex = \"a.vert\"").find("shaders.fragment: missing"), std::string::npos);
    EXPECT_NE(error_of("submit = \"shaders\"\n[shaders]\nvertex = \"../a.vert\"\nfragment = \"a.frag\"").find("shaders.vertex: expected a plain file name"),
              std::string::npos);
    EXPECT_NE(error_of("submit = \"shaders\"\n[shaders]\nvertex = \"a\"\nfragment = \"a\"").find("shaders.fragment: the same file"),
              std::string::npos);
    EXPECT_NE(error_of("submit = \"shaders\"\n" + files + "\ngeometry = \"a.geom\"").find("shaders.geometry: unknown key"), std::string::npos);
    fs::remove_all(dir);
}

}  // namespace
}  // namespace phongref
