// The possible points of a scene are the scene's, not the student's: every student of an
// assignment has the same possible total, whatever their image (correct, supersampled, every
// catalogue mistake, black, white, noise, the highlight removed or moved to the rim of the disc
// it is measured in, NaN pixels, a missing file),
// and a criterion phongref's render can be measured on is never taken out of a broken image's
// total but failed with the reason. Not for: the scores themselves (tests/grade_test.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <random>
#include <string>

#include "grade/grade.h"
#include "raster/render.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

void write_file(const std::string& path, const Image& image) {
    fs::create_directories(fs::path(path).parent_path());
    auto w = write_image(path, image);
    ASSERT_TRUE(w) << w.error().message;
}

Image filled(int w, int h, float v) {
    Image im(w, h, 3);
    for (size_t i = 0; i < im.size(); ++i) im.data()[i] = v;
    return im;
}

// The scene as a student draws it without any specular term: no highlight anywhere.
Image without_highlights(const Scene& scene) {
    Scene s = scene;
    for (Material& m : s.materials) m.ks = {0, 0, 0};
    return render(s).color;
}

// The scene with its highlights moved right by `dx` pixels: phongref's ambient and diffuse passes
// plus its specular pass shifted, so a highlight can be put at the rim of the disc it is looked
// for in (cut) or out of it (missing).
Image highlights_moved(const Scene& scene, int dx) {
    RenderOptions o;
    o.passes = true;
    const RenderResult r = render(scene, o);
    Image out = r.color;
    for (int y = 0; y < out.height(); ++y)
        for (int x = 0; x < out.width(); ++x)
            for (int c = 0; c < 3; ++c) {
                const int from = x - dx;
                const float sp = from >= 0 && from < out.width() ? r.passes.specular.at(from, y, c) : 0.0f;
                out.at(x, y, c) = r.passes.ambient.at(x, y, c) + r.passes.diffuse.at(x, y, c) + sp;
            }
    return out;
}

// Every student's possible total equals the correct student's, scene by scene; and where the
// correct student's criterion was measured, every other student's was too (pass or fail).
void expect_same_possible(const ClassGrade& c, const std::string& reference_id) {
    const StudentGrade* ref = find_student(c, reference_id);
    ASSERT_NE(ref, nullptr);
    for (const StudentGrade& s : c.students) {
        EXPECT_DOUBLE_EQ(s.possible, ref->possible) << s.id;
        ASSERT_EQ(s.scenes.size(), ref->scenes.size());
        for (size_t k = 0; k < s.scenes.size(); ++k) {
            EXPECT_DOUBLE_EQ(s.scenes[k].possible, ref->scenes[k].possible) << s.id << " " << s.scenes[k].scene;
            if (!s.scenes[k].graded) continue;
            ASSERT_EQ(s.scenes[k].criteria.size(), ref->scenes[k].criteria.size());
            for (size_t j = 0; j < s.scenes[k].criteria.size(); ++j)
                EXPECT_EQ(s.scenes[k].criteria[j].verdict == Verdict::not_measurable,
                          ref->scenes[k].criteria[j].verdict == Verdict::not_measurable)
                    << s.id << " " << s.scenes[k].scene << " " << criterion_name(s.scenes[k].criteria[j].kind) << ": "
                    << s.scenes[k].criteria[j].reason;
        }
    }
}

// How many criteria of a student failed because their image, not the scene, could not be measured.
int failed_as_unmeasurable(const StudentGrade& s) {
    int n = 0;
    for (const SceneGrade& g : s.scenes)
        for (const CriterionResult& r : g.criteria) n += r.verdict == Verdict::fail && r.reason.find("your image cannot") != std::string::npos;
    return n;
}

TEST(GradePossible, EveryStudentOfThePngExampleHasTheSamePossibleTotal) {
    auto loaded = load_assignment(test::source_dir() + "/examples/assignment/assignment.toml");
    ASSERT_TRUE(loaded) << loaded.error().message;
    const Assignment& a = *loaded;
    const std::string dir = test::make_temp_dir("grade-possible");
    std::mt19937 rng(21);
    std::uniform_real_distribution<float> u(0, 1);
    for (const AssignmentScene& s : a.scenes) {
        write_file(dir + "/correct/" + s.image, render(s.scene).color);
        RenderOptions aa;
        aa.aa = 4;
        write_file(dir + "/aa4/" + s.image, render(s.scene, aa).color);
        write_file(dir + "/black/" + s.image, filled(a.width, a.height, 0));
        write_file(dir + "/white/" + s.image, filled(a.width, a.height, 1));
        Image noise(a.width, a.height, 3);
        for (size_t i = 0; i < noise.size(); ++i) noise.data()[i] = u(rng);
        write_file(dir + "/noise/" + s.image, noise);
        write_file(dir + "/no-highlight/" + s.image, without_highlights(s.scene));
        if (s.name != "floor") write_file(dir + "/missing-floor/" + s.image, render(s.scene).color);
        // The first highlight's peak moved to 2 px inside its disc's rim: its core reaches the rim.
        const SceneReference ref = make_reference(s, a.encoding, a.rubric);
        const int dx = ref.highlights.empty() ? 0 : int(ref.highlights[0].radius) - 2;
        write_file(dir + "/highlight-at-rim/" + s.image, highlights_moved(s.scene, dx));
        for (Mistake m : kAllMistakes) {
            RenderOptions o;
            o.mistakes.add(m);
            if (m == Mistake::shininess_scaled) o.mistakes.shininess_factor = 0.25;
            write_file(dir + "/" + std::string(mistake_name(m)) + "/" + s.image, render(s.scene, o).color);
        }
    }
    auto c = grade_class(a, dir);
    ASSERT_TRUE(c) << c.error().message;
    expect_same_possible(*c, "correct");
    // Some criteria the example measures are not measurable on a black image or one without
    // highlights (no positive ratio, no highlight): they fail rather than leave the total.
    EXPECT_GT(failed_as_unmeasurable(*find_student(*c, "black")), 0);
    // Without highlights, the width of each is missing: highlight-size fails wherever the scene
    // measures it, as highlight-position does, instead of leaving the total.
    const StudentGrade& none = *find_student(*c, "no-highlight");
    const StudentGrade& correct = *find_student(*c, "correct");
    int sized = 0;
    for (size_t k = 0; k < none.scenes.size(); ++k)
        for (size_t j = 0; j < none.scenes[k].criteria.size(); ++j) {
            const CriterionResult& r = none.scenes[k].criteria[j];
            if (r.kind != CriterionKind::highlight_size || correct.scenes[k].criteria[j].verdict == Verdict::not_measurable) continue;
            ++sized;
            EXPECT_EQ(r.verdict, Verdict::fail) << none.scenes[k].scene;
            EXPECT_NE(r.reason.find("no highlight"), std::string::npos) << none.scenes[k].scene << ": " << r.reason;
        }
    EXPECT_GT(sized, 0);  // the example measures some highlight's width (sphere, two_lights)
    // A highlight at the rim of its disc cannot have its width measured: that fails too.
    int cut = 0;
    for (const SceneGrade& g : find_student(*c, "highlight-at-rim")->scenes)
        for (const CriterionResult& r : g.criteria)
            cut += r.kind == CriterionKind::highlight_size && r.verdict == Verdict::fail &&
                   r.reason.find("reaches within 1 px of a silhouette") != std::string::npos;
    EXPECT_GT(cut, 0);
    // A correct student can be measured on everything the scene can: nothing failed that way.
    EXPECT_EQ(failed_as_unmeasurable(*find_student(*c, "correct")), 0);
    EXPECT_EQ(failed_as_unmeasurable(*find_student(*c, "aa4")), 0);
}

TEST(GradePossible, NanPixelsInAnExrLeaveThePossibleTotalAsIs) {
    auto loaded = load_assignment(test::source_dir() + "/examples/assignment/assignment.toml");
    ASSERT_TRUE(loaded) << loaded.error().message;
    Assignment a = *loaded;
    a.encoding = Encoding::linear_exr;
    a.rules[size_t(ImageProblem::nonfinite)] = ProblemRule::grade;  // NaN pixels are graded (as 0)
    for (AssignmentScene& s : a.scenes) s.image = fs::path(s.image).stem().string() + ".exr";
    const std::string dir = test::make_temp_dir("grade-possible-exr");
    for (const AssignmentScene& s : a.scenes) {
        const Image correct = render(s.scene).color;
        write_file(dir + "/correct/" + s.image, correct);
        Image sprinkled = correct, all_nan = correct;
        for (size_t i = 0; i < sprinkled.size(); i += 7) sprinkled.data()[i] = NAN;
        for (size_t i = 0; i < all_nan.size(); ++i) all_nan.data()[i] = NAN;
        write_file(dir + "/nan-sprinkled/" + s.image, sprinkled);
        write_file(dir + "/nan/" + s.image, all_nan);
        write_file(dir + "/no-highlight/" + s.image, without_highlights(s.scene));
    }
    auto c = grade_class(a, dir);
    ASSERT_TRUE(c) << c.error().message;
    for (const StudentGrade& s : c->students)
        for (const SceneGrade& g : s.scenes) EXPECT_TRUE(g.graded) << s.id << " " << g.scene;
    expect_same_possible(*c, "correct");
    EXPECT_GT(failed_as_unmeasurable(*find_student(*c, "nan")), 0);
}

}  // namespace
}  // namespace phongref
