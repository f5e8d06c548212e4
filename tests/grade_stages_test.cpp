// grade_class's stages called alone (grade/grade_stages.h): which mistake pairs a diagnosis
// renders, and one image's grade against a scene's reference, each checked against what its
// contract says by construction rather than through a whole class.
// Not for: grading whole classes (grade_test.cpp) or the diagnosis's decisions (diagnose_*_test.cpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <set>

#include "grade/grade_stages.h"
#include "support.h"

namespace phongref {
namespace {

Variant single(Mistake m, double factor = 1) {
    Variant v;
    v.mistakes.add(m);
    if (m == Mistake::shininess_scaled) v.mistakes.shininess_factor = factor;
    v.list = {m};
    v.label = std::string(mistake_name(m)) + (m == Mistake::shininess_scaled ? " x" + std::to_string(factor) : "");
    return v;
}

// The images (by index) pair_variants' pair of singles i and j is rendered for.
std::set<size_t> wanted_for(const std::vector<Variant>& singles, const std::vector<Variant>& pairs,
                            const std::vector<std::vector<size_t>>& wanted, size_t i, size_t j) {
    const std::string label = singles[i].label + " + " + singles[j].label;
    for (size_t p = 0; p < pairs.size(); ++p)
        if (pairs[p].label == label) return {wanted[p].begin(), wanted[p].end()};
    ADD_FAILURE() << "no pair " << label;
    return {};
}

TEST(GradeStages, PairsAreRenderedOnlyForImagesNoSingleMistakeExplainsAndHoldOneOfItsTwoBest) {
    // A = no_attenuation, B = ks_ignored, S.5 and S2 = shininess_scaled x0.5 and x2.
    const std::vector<Variant> singles = {single(Mistake::no_attenuation), single(Mistake::ks_ignored),
                                          single(Mistake::shininess_scaled, 0.5), single(Mistake::shininess_scaled, 2)};
    const std::vector<Variant> pairs = pair_variants(singles);
    ASSERT_EQ(pairs.size(), 5u) << "A+B, A+S.5, A+S2, B+S.5, B+S2 (two shininess factors make no pair)";
    // error[v][w] for the four singles and three images:
    //   image 0: A explains it exactly (0 <= kBandSlack): no pair at all;
    //   image 1: best S.5, then A: the pairs holding A, and those holding S with factor 0.5;
    //   image 2: best B, then A: every pair holding A or B, which is all of them.
    VariantErrors e;
    e.error = {{0.0, 0.2, 0.3}, {0.5, 0.9, 0.1}, {0.5, 0.1, 0.8}, {0.5, 0.8, 0.9}};
    e.outside.assign(4, std::vector<int64_t>(3, 0));
    const std::vector<std::vector<size_t>> wanted = wanted_pairs(singles, pairs, e);
    ASSERT_EQ(wanted.size(), pairs.size());
    EXPECT_EQ(wanted_for(singles, pairs, wanted, 0, 1), (std::set<size_t>{1, 2}));  // A+B
    EXPECT_EQ(wanted_for(singles, pairs, wanted, 0, 2), (std::set<size_t>{1, 2}));  // A+S.5
    EXPECT_EQ(wanted_for(singles, pairs, wanted, 0, 3), (std::set<size_t>{1, 2}));  // A+S2: holds A
    EXPECT_EQ(wanted_for(singles, pairs, wanted, 1, 2), (std::set<size_t>{1, 2}));  // B+S.5: holds S.5
    // B+S2: image 1's best is shininess x0.5, and a pair with the factor 2 does not hold it.
    EXPECT_EQ(wanted_for(singles, pairs, wanted, 1, 3), (std::set<size_t>{2}));
}

TEST(GradeStages, OneImageIsGradedAgainstTheReferenceAlone) {
    auto loaded = load_assignment(test::source_dir() + "/examples/assignment/assignment.toml");
    ASSERT_TRUE(loaded) << loaded.error().message;
    const Assignment& a = *loaded;
    const AssignmentScene& scene = a.scenes[0];
    const SceneReference ref = make_reference(scene, a.encoding, a.rubric);
    const double possible = possible_points(ref);
    double measurable = 0, all = 0;
    for (const Criterion& c : a.rubric) all += c.points;
    for (const CriterionResult& c : ref.on_reference) measurable += c.verdict == Verdict::not_measurable ? 0 : c.points;
    EXPECT_EQ(possible, measurable);
    EXPECT_GT(possible, 0);
    EXPECT_LE(possible, all);

    // Each image handed in as a student hands it in (the assignment's 8-bit sRGB PNG), read back
    // as grade_class reads it.
    const std::string root = test::make_temp_dir("grade-stages");
    auto hand_in = [&](const std::string& student, const Image& image) {
        std::filesystem::create_directories(root + "/" + student);
        auto written = write_image(root + "/" + student + "/" + scene.image, image);
        EXPECT_TRUE(written) << written.error().message;
        return read_submission(root, root + "/" + student, scene, a);
    };
    // phongref's own render: every point that can be had, nothing left for the diagnosis.
    const Submission correct = hand_in("correct", render(scene.scene).color);
    ASSERT_TRUE(correct.image) << correct.path;
    const ImageGrade g = grade_image(ref, a, correct, possible, "");
    EXPECT_TRUE(g.grade.graded);
    EXPECT_EQ(g.grade.scene, scene.name);
    EXPECT_DOUBLE_EQ(g.grade.score, possible);
    EXPECT_FALSE(g.pending);
    EXPECT_TRUE(g.write_error.empty());

    // Gamma left out darkens every mid-tone: a criterion fails, and the image goes on to the diagnosis.
    RenderOptions o;
    o.mistakes.add(Mistake::gamma_missing);
    const Submission wrong = hand_in("wrong", render(scene.scene, o).color);
    ASSERT_TRUE(wrong.image) << wrong.path;
    const ImageGrade w = grade_image(ref, a, wrong, possible, "");
    EXPECT_TRUE(w.grade.graded);
    EXPECT_LT(w.grade.score, possible);
    ASSERT_TRUE(w.pending);
    EXPECT_EQ(w.pending->size(), wrong.image->size());

    // No image: not graded, nothing measured, the scene's possible points still its total.
    Submission missing;
    missing.path = "missing.png";
    missing.problems.push_back({ImageProblem::missing, "no file"});
    const ImageGrade m = grade_image(ref, a, missing, possible, "");
    EXPECT_FALSE(m.grade.graded);
    EXPECT_TRUE(m.grade.criteria.empty());
    EXPECT_EQ(m.grade.score, 0);
    EXPECT_EQ(m.grade.possible, possible);
    EXPECT_FALSE(m.pending);
}

}  // namespace
}  // namespace phongref
