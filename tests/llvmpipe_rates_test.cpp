// The goals (docs/grading.md) that must hold on an independent class (tests/llvmpipe/rates.h):
// bugs the grader does not know are never named as a mistake the student did not make, and no
// correct render lost a point, whichever way it was drawn. On the example assignment and two
// generated scenes, held-out bugs only, so that it stays short; glsl_rates measures the full
// table (docs/grading.md, "Rates on an independent class").
#include <gtest/gtest.h>

#include <cstdio>

#include "llvmpipe/rates.h"
#include "support.h"

namespace phongref {
namespace {

TEST(LlvmpipeRates, HeldOutBugsAreNeverNamedAndCorrectRendersLoseNothing) {
    RatesOptions o;
    o.glsl_render = PHONGREF_GLSL_RENDER;
    o.source_dir = test::source_dir();
    o.work_dir = test::make_temp_dir("llvmpipe-rates");
    o.generated = 2;       // spot and directional lights, which the example lacks; few, for time
    o.size = 128;
    o.catalogue = false;   // the held-out bugs: the open set this test is about
    auto r = measure_rates(o);
    ASSERT_TRUE(r) << r.error().message;
    std::printf("%s", rates_markdown(*r).c_str());
    ASSERT_EQ(r->scenes, 6);

    for (const CorrectRate& c : r->correct) {
        EXPECT_EQ(c.images, r->scenes) << c.name;
        EXPECT_EQ(c.lost_points, 0) << c.name << ": " << c.first_loss;
    }
    int losing = 0;
    for (const MistakeRate& m : r->mistakes) {
        ASSERT_TRUE(m.open_set) << m.name;
        EXPECT_EQ(m.named_wrong, 0) << m.name << " named as something else, first " << m.first_wrong;
        losing += m.lost_points > 0;
    }
    // Not vacuous: the held-out bugs are gross enough (a doubled ambient, a diffuse capped at
    // 0.5, ...) that most of them cost points somewhere, so the diagnosis ran and was judged.
    // 5 of the 9: the integer shininess and the directional-only one may show in no scene here.
    EXPECT_GE(losing, 5);
}

// The table's shares (docs/grading.md, "Rates on an independent class"): (a) and (b) are of the
// images that can show the formula, so a scene where a mistake is only a term's scale (counted
// apart) neither counts against (a) nor hides a (c), whose share stays one of every image.
TEST(LlvmpipeRates, SharesOfTheFormulaLeaveOutScenesWhereAMistakeIsOnlyATermsScale) {
    Rates r;
    MistakeRate m;
    m.name = "ambient-per-light";
    m.kind = "catalogue";
    m.images = 24;
    m.shows = 12;
    m.only_a_scale = 4;  // 12 - 4 = 8 images can show the formula
    m.named_right = 6;
    m.unnamed = 1;
    m.named_wrong = 1;
    r.mistakes.push_back(m);
    const std::string t = rates_markdown(r);
    // 6 of 8 is 75%, 1 of 8 is 12.5% (printed as 12 or 13 by %.0f's rounding of the binary
    // 12.5, so the cell is matched up to its digit), and (c) 1 of all 12 showing is 8%.
    EXPECT_NE(t.find("| ambient-per-light | catalogue | 12 of 24 | 0 | 4 | 6 (75%) | 1 (1"), std::string::npos) << t;
    EXPECT_NE(t.find("%) | 1 (8%) |"), std::string::npos) << t;

    // A held-out bug has no formula phongref knows: no scale column and no (a).
    MistakeRate h = m;
    h.name = "held";
    h.kind = "held out";
    h.open_set = true;
    h.only_a_scale = 0;
    h.named_right = 0;
    r.mistakes = {h};
    EXPECT_NE(rates_markdown(r).find("| held | held out | 12 of 24 | 0 | n/a | n/a | 1 (8%) | 1 (8%) |"), std::string::npos)
        << rates_markdown(r);
}

}  // namespace
}  // namespace phongref
