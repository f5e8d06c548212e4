// `phongref compare` (docs/cli.md) against closed forms: images written here with known differences
// give known RMSE, largest difference, place and shares, and idiff's verdict rules give known
// exit codes (0 pass, 1 warning, 2 failure; 3 unreadable or mismatched input).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>

#include "image/image.h"
#include "support.h"

namespace phongref {
namespace {


// IEC 61966-2-1, written here rather than taken from phongref: the value an 8-bit sRGB code means.
double srgb_to_linear(double code) {
    const double v = code / 255;
    return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
}

struct Pair {
    std::string dir, a, b;
};

// a: 0.5 everywhere (40x25 = 1000 pixels); b: a with 100 pixels (10%) +0.002 in green and one
// pixel (7, 3) +0.1 in red.
Pair write_pair() {
    Pair p;
    p.dir = test::make_temp_dir("compare");
    Image a(40, 25, 3, 0.5f), b = a;
    for (int i = 0; i < 100; ++i) b.at(i % 40, 10 + i / 40, 1) += 0.002f;
    b.at(7, 3, 0) += 0.1f;
    p.a = p.dir + "/a.exr", p.b = p.dir + "/b.exr";
    EXPECT_TRUE(write_image(p.a, a));
    EXPECT_TRUE(write_image(p.b, b));
    return p;
}

TEST(CompareCli, FiguresAreTheClosedFormOnes) {
    const Pair p = write_pair();
    const auto r = test::run(test::quoted_cli() + " compare " + p.a + " " + p.b + " --json --fail 0.05 --warn 0.001");
    ASSERT_EQ(r.exit_code, 2) << r.output;  // one pixel over the fail threshold: 0.1% > the default 0%
    const auto j = nlohmann::json::parse(r.output);
    // Differences as stored in float: 0.5f + 0.002f - 0.5f and 0.5f + 0.1f - 0.5f.
    const double small = double(0.5f + 0.002f) - 0.5, big = double(0.5f + 0.1f) - 0.5;
    const double mse = (100 * small * small + big * big) / (1000.0 * 3);
    EXPECT_NEAR(j["metrics"]["rmse"].get<double>(), std::sqrt(mse), 1e-12);
    EXPECT_NEAR(j["metrics"]["max_abs"].get<double>(), big, 1e-12);
    EXPECT_EQ(j["metrics"]["worst_x"], 7);
    EXPECT_EQ(j["metrics"]["worst_y"], 3);
    EXPECT_NEAR(j["metrics"]["share_over_threshold"].get<double>(), 1 / 1000.0, 1e-12);  // only the 0.1 pixel beyond 0.05
    EXPECT_NEAR(j["share_over_warn"].get<double>(), 101 / 1000.0, 1e-12);
    EXPECT_EQ(j["verdict"], "FAILURE");
}

TEST(CompareCli, VerdictsFollowIdiffsRules) {
    const Pair p = write_pair();
    auto code = [&](const std::string& args) { return test::run(test::quoted_cli() + " compare " + p.a + " " + p.b + " " + args).exit_code; };
    EXPECT_EQ(code(""), 2);                                                  // defaults: any pixel over 1e-6 fails
    EXPECT_EQ(code("--fail 0.2 --warn 0.2"), 0);                             // nothing over 0.2
    EXPECT_EQ(code("--fail 0.2 --warn 0.05"), 1);                            // one pixel over the warning threshold
    EXPECT_EQ(code("--fail 0.001 --failpercent 10.2 --warn 0.2"), 0);        // 10.1% over 0.001: not more than 10.2%
    EXPECT_EQ(code("--fail 0.001 --failpercent 10 --warn 0.2"), 2);          // ... but more than 10%
    EXPECT_EQ(code("--fail 0.2 --warn 0.2 --hardfail 0.05"), 2);             // one pixel beyond the hard limit
    EXPECT_EQ(code("--fail 0.2 --warn 0.2 --hardwarn 0.05"), 1);
    EXPECT_EQ(test::run(test::quoted_cli() + " compare " + p.a + " " + p.a).exit_code, 0);  // an image against itself
}

TEST(CompareCli, PngIsSrgbUnlessLinearAndBadInputIsExit3) {
    const std::string dir = test::make_temp_dir("compare-png");
    // A PNG of code 128 everywhere (written linear-encoded so the file holds exactly 128).
    Image code(16, 16, 3, 128.0f / 255.0f);
    Image linear_code = code;
    for (size_t i = 0; i < linear_code.size(); ++i) linear_code.data()[i] = srgb_decode(linear_code.data()[i]);
    ASSERT_TRUE(write_image(dir + "/p.png", linear_code));  // write_image encodes sRGB: the file holds 128
    Image srgb_meaning(16, 16, 3, float(srgb_to_linear(128))), raw_meaning(16, 16, 3, 128.0f / 255.0f);
    ASSERT_TRUE(write_image(dir + "/srgb.exr", srgb_meaning));
    ASSERT_TRUE(write_image(dir + "/raw.exr", raw_meaning));
    EXPECT_EQ(test::run(test::quoted_cli() + " compare " + dir + "/srgb.exr " + dir + "/p.png --fail 1e-6").exit_code, 0);
    EXPECT_EQ(test::run(test::quoted_cli() + " compare " + dir + "/raw.exr " + dir + "/p.png --linear --fail 1e-6").exit_code, 0);
    EXPECT_EQ(test::run(test::quoted_cli() + " compare " + dir + "/raw.exr " + dir + "/p.png --fail 1e-6").exit_code, 2);
    // Sizes differ, a file is missing: one line, exit 3.
    ASSERT_TRUE(write_image(dir + "/small.exr", Image(8, 8, 3, 0.5f)));
    const auto size = test::run(test::quoted_cli() + " compare " + dir + "/srgb.exr " + dir + "/small.exr");
    EXPECT_EQ(size.exit_code, 3) << size.output;
    EXPECT_NE(size.output.find("16x16"), std::string::npos) << size.output;
    EXPECT_EQ(test::run(test::quoted_cli() + " compare " + dir + "/nothere.exr " + dir + "/small.exr").exit_code, 3);
    // A scene as the reference is rendered; --diff writes the heat map.
    const std::string scene = test::source_dir() + "/reference_scenes/two_lights.json";
    ASSERT_EQ(test::run(test::quoted_cli() + " render " + scene + " -o " + dir + "/r.exr").exit_code, 0);
    EXPECT_EQ(test::run(test::quoted_cli() + " compare " + scene + " " + dir + "/r.exr --diff " + dir + "/d.png").exit_code, 0);
    auto heat = read_image(dir + "/d.png");
    ASSERT_TRUE(heat);
    EXPECT_EQ(heat->width(), 256);
}

// A scene as the reference also runs the grader's falloff and highlight checks on the image:
// phongref's own render, written as PNG, passes them and the whole-image thresholds; the same
// scene rendered with half the shininess (a lobe sqrt(2) wider, docs/mistakes.md) fails the
// highlight width, which makes the verdict a failure (exit 2) even with lenient thresholds.
TEST(CompareCli, SceneReferenceRunsFalloffAndHighlightChecks) {
    const std::string dir = test::make_temp_dir("compare-scene");
    const std::string scene = test::source_dir() + "/examples/assignment/scenes/sphere.json";
    ASSERT_EQ(test::run(test::quoted_cli() + " render '" + scene + "' --output " + dir + "/ok.png").exit_code, 0);
    ASSERT_EQ(test::run(test::quoted_cli() + " render '" + scene + "' --output " + dir + "/wide.png --mistake shininess-scaled --shininess-factor 0.5").exit_code, 0);
    // 8-bit sRGB steps are at most 0.5/255 of the encoded value, < 0.01 in linear light; 0.01
    // leaves room for them and nothing else.
    const std::string t = " --fail 0.01 --warn 0.01 --json";
    const auto ok = test::run(test::quoted_cli() + " compare '" + scene + "' " + dir + "/ok.png" + t);
    ASSERT_EQ(ok.exit_code, 0) << ok.output;
    const auto j = nlohmann::json::parse(ok.output);
    ASSERT_EQ(j["checks"].size(), 3u) << ok.output;
    for (const auto& c : j["checks"]) EXPECT_EQ(c["status"], "pass") << c.dump();
    const auto wide = test::run(test::quoted_cli() + " compare '" + scene + "' " + dir + "/wide.png --fail 1 --warn 1 --json");
    EXPECT_EQ(wide.exit_code, 2) << wide.output;
    const auto w = nlohmann::json::parse(wide.output);
    bool width_failed = false;
    for (const auto& c : w["checks"]) width_failed = width_failed || (c["check"] == "highlight-size" && c["status"] == "fail");
    EXPECT_TRUE(width_failed) << wide.output;
}

}  // namespace
}  // namespace phongref
