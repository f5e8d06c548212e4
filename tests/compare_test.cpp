// Tests for src/compare/ against closed forms: metrics of constant images, masks of rectangles,
// the falloff law on an analytic sphere and what it cannot determine, Gaussian and Phong
// highlight peaks and the peaks that are not measurements (cut by an edge, too flat, too narrow).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "compare/compare.h"
#include "compare/falloff.h"
#include "compare/highlights.h"

using phongref::Image;

namespace {

constexpr double kPi = std::numbers::pi;

// Orthographic view (v = +z) of a sphere of radius r_px pixels centred at (cx, cy) in continuous
// pixel coordinates; row 0 at the top so image y grows downwards while the normal's y grows up.
// Returns false outside the sphere's disc.
bool sphere_normal(double px, double py, double cx, double cy, double r_px, double n[3]) {
    const double u = (px - cx) / r_px, w = -(py - cy) / r_px;
    const double rho2 = u * u + w * w;
    if (rho2 >= 1) return false;
    n[0] = u;
    n[1] = w;
    n[2] = std::sqrt(1 - rho2);
    return true;
}

void normalize3(double v[3]) {
    const double len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int i = 0; i < 3; ++i) v[i] /= len;
}

double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Samples exp(-((x-x0)^2 + (y-y0)^2) / (2 s^2)) * peak at pixel centres into im (adds).
void add_gaussian(Image& im, double x0, double y0, double s, double peak) {
    for (int y = 0; y < im.height(); ++y)
        for (int x = 0; x < im.width(); ++x) {
            const double dx = x + 0.5 - x0, dy = y + 0.5 - y0;
            im.at(x, y) += float(peak * std::exp(-(dx * dx + dy * dy) / (2 * s * s)));
        }
}

// Phong specular (r.v)^n on the orthographic sphere, r = 2 (n.l) n - l, zero where n.l <= 0.
Image phong_sphere(int w, int h, double cx, double cy, double r_px, const double l[3], double shininess) {
    Image im(w, h, 1);
    const double v[3] = {0, 0, 1};
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double n[3];
            if (!sphere_normal(x + 0.5, y + 0.5, cx, cy, r_px, n)) continue;
            const double n_dot_l = dot3(n, l);
            if (n_dot_l <= 0) continue;
            double r[3];
            for (int i = 0; i < 3; ++i) r[i] = 2 * n_dot_l * n[i] - l[i];
            im.at(x, y) = float(std::pow(std::max(dot3(r, v), 0.0), shininess));
        }
    return im;
}

}  // namespace

// ---- Metrics ------------------------------------------------------------------------------------

TEST(CompareImages, ConstantImagesMatchClosedForm) {
    const Image a(8, 6, 3, 0.5f), b(8, 6, 3, 0.6f);
    auto m = phongref::compare_images(a, b, 0.05);
    ASSERT_TRUE(m) << m.error().message;
    // 0.6f - 0.5f = 0.100000024 (0.6f is 2.4e-8 above 0.6): 1e-7 covers float representation.
    constexpr double kFloatRep = 1e-7;
    EXPECT_NEAR(m->rmse, 0.1, kFloatRep);
    EXPECT_NEAR(m->max_abs, 0.1, kFloatRep);
    // psnr = 10 log10(1 / 0.01) = 20 dB; d(psnr)/d(rmse) = -20 / (ln 10 * rmse) = -87 dB per unit,
    // so the float error above moves it by < 1e-5 dB.
    EXPECT_NEAR(m->psnr, 20.0, 1e-5);
    EXPECT_EQ(m->share_over_threshold, 1.0);  // every pixel differs by 0.1 > 0.05
    EXPECT_EQ(m->pixels_compared, 48);
    EXPECT_EQ(m->worst_x, 0);  // all equal: the first pixel in scan order
    EXPECT_EQ(m->worst_y, 0);

    auto loose = phongref::compare_images(a, b, 0.2);
    ASSERT_TRUE(loose);
    EXPECT_EQ(loose->share_over_threshold, 0.0);  // 0.1 < 0.2 everywhere
}

TEST(CompareImages, IdenticalHasInfinitePsnrAndJsonSaysSo) {
    const Image a(4, 4, 1, 0.25f);
    auto m = phongref::compare_images(a, a, 0.0);
    ASSERT_TRUE(m);
    EXPECT_EQ(m->rmse, 0.0);
    EXPECT_TRUE(std::isinf(m->psnr) && m->psnr > 0);
    EXPECT_EQ(m->share_over_threshold, 0.0);  // 0 > 0 is false

    nlohmann::json j = *m;
    EXPECT_EQ(j["psnr"], "inf");
    const std::string text = j.dump();
    EXPECT_EQ(text.find("null"), std::string::npos) << text;
    phongref::ImageMetrics back = nlohmann::json::parse(text).get<phongref::ImageMetrics>();
    EXPECT_TRUE(std::isinf(back.psnr));
    EXPECT_EQ(back.pixels_compared, 16);
}

TEST(CompareImages, MaskExcludesPixelsAndWorstPixelIsReported) {
    Image a(10, 10, 3, 0.3f), b(10, 10, 3, 0.3f);
    b.at(7, 2, 1) = 0.9f;  // one bad channel value
    auto all = phongref::compare_images(a, b, 0.01);
    ASSERT_TRUE(all);
    EXPECT_EQ(all->worst_x, 7);
    EXPECT_EQ(all->worst_y, 2);
    EXPECT_NEAR(all->max_abs, 0.6, 1e-7);  // 0.9f - 0.3f, float representation as above
    // rmse = sqrt(0.36 / 300 values); share = 1 pixel of 100.
    EXPECT_NEAR(all->rmse, std::sqrt(0.36 / 300.0), 1e-7);
    EXPECT_DOUBLE_EQ(all->share_over_threshold, 0.01);

    Image mask(10, 10, 1, 1.0f);
    mask.at(7, 2) = 0.0f;
    auto masked = phongref::compare_images(a, b, 0.01, &mask);
    ASSERT_TRUE(masked);
    EXPECT_EQ(masked->pixels_compared, 99);
    EXPECT_EQ(masked->max_abs, 0.0);
    EXPECT_TRUE(std::isinf(masked->psnr));
}

TEST(CompareImages, ErrorsInsteadOfMeaninglessMetrics) {
    const Image a(4, 4, 3), b(4, 5, 3), c(4, 4, 1);
    EXPECT_FALSE(phongref::compare_images(a, b, 0.1));  // size differs
    EXPECT_FALSE(phongref::compare_images(a, c, 0.1));  // channels differ
    const Image bad_mask(4, 4, 3, 1.0f);
    EXPECT_FALSE(phongref::compare_images(a, a, 0.1, &bad_mask));  // mask must be 1-channel
    const Image empty_mask(4, 4, 1, 0.0f);
    EXPECT_FALSE(phongref::compare_images(a, a, 0.1, &empty_mask));  // nothing left to compare
}

TEST(CompareImages, NanCountsAsInfiniteDifference) {
    Image a(2, 2, 1, 0.5f), b(2, 2, 1, 0.5f);
    b.at(1, 1) = std::numeric_limits<float>::quiet_NaN();
    auto m = phongref::compare_images(a, b, 0.1);
    ASSERT_TRUE(m);
    EXPECT_TRUE(std::isinf(m->max_abs));
    EXPECT_EQ(m->worst_x, 1);
    EXPECT_EQ(m->worst_y, 1);
    EXPECT_EQ(nlohmann::json(*m)["rmse"], "inf");
}

// ---- Masks --------------------------------------------------------------------------------------

TEST(SilhouetteMask, ErodesTheIntersectionOfTwoRectangles) {
    // a covers x in [10,30), b covers x in [12,30); both y in [10,30). The intersection is
    // [12,30) x [10,30); eroding by 1 px leaves [13,29) x [11,29): 16 x 18 pixels.
    Image a(40, 40, 1), b(40, 40, 1);
    for (int y = 10; y < 30; ++y)
        for (int x = 10; x < 30; ++x) {
            a.at(x, y) = 1.0f;
            if (x >= 12) b.at(x, y) = 1.0f;
        }
    const Image m = phongref::silhouette_mask(a, b, 1);
    ASSERT_EQ(m.channels(), 1);
    int count = 0;
    for (int y = 0; y < 40; ++y)
        for (int x = 0; x < 40; ++x) {
            const bool inside = x >= 13 && x < 29 && y >= 11 && y < 29;
            EXPECT_EQ(m.at(x, y), inside ? 1.0f : 0.0f) << "pixel " << x << "," << y;
            count += m.at(x, y) == 1.0f;
        }
    EXPECT_EQ(count, 16 * 18);

    const Image m0 = phongref::silhouette_mask(a, b, 0);  // no erosion: the intersection itself
    int count0 = 0;
    for (size_t i = 0; i < m0.size(); ++i) count0 += m0.data()[i] == 1.0f;
    EXPECT_EQ(count0, 18 * 20);
}

TEST(SilhouetteMask, BorderIsNotASilhouetteAndPartialCoverageIsExcluded) {
    Image full(5, 5, 1, 1.0f);
    const Image m = phongref::silhouette_mask(full, full, 2);
    for (size_t i = 0; i < m.size(); ++i) EXPECT_EQ(m.data()[i], 1.0f) << "index " << i;

    Image partial = full;
    partial.at(2, 2) = 254.0f / 255.0f;  // an antialiased pixel: below kFullCoverage
    const Image mp = phongref::silhouette_mask(partial, full, 0);
    EXPECT_EQ(mp.at(2, 2), 0.0f);
    EXPECT_EQ(mp.at(1, 2), 1.0f);
    EXPECT_THROW(phongref::silhouette_mask(full, Image(4, 5, 1), 1), std::invalid_argument);
}

// ---- Falloff ------------------------------------------------------------------------------------

namespace {

// Samples of one light's diffuse ratio I_ext / I_ref on the analytic sphere, where the external
// image follows I = kd (n.l)^exponent and phongref's I = kd n.l: ratio = (n.l)^(exponent - 1).
std::vector<phongref::FalloffSample> sphere_samples(double scale, double exponent) {
    const int size = 96;
    double l[3] = {0.3, 0.4, 0.8};
    normalize3(l);
    std::vector<phongref::FalloffSample> out;
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            double n[3];
            if (!sphere_normal(x + 0.5, y + 0.5, 47.3, 48.1, 44.0, n)) continue;
            // The law is applied to the stored (float) cosine and both values are stored as
            // floats, as a renderer's passes would be.
            const double c = double(float(std::max(dot3(n, l), 0.0)));
            if (!(c > phongref::kFalloffCosFloor)) continue;
            const double ref = double(float(0.7 * c)), ext = double(float(scale * 0.7 * std::pow(c, exponent)));
            out.push_back({c, ext / ref, x, y});
        }
    return out;
}

// Float rounding of both values: 2 x 2^-24 relative per ratio.
constexpr double kFloatRatioNoise = 2 * 0x1p-24;

}  // namespace

TEST(Falloff, RecoversLambertAndSquaredCosine) {
    for (double exponent : {1.0, 2.0}) {
        const auto samples = sphere_samples(1.0, exponent);
        const phongref::FalloffMeasure m = phongref::measure_falloff(samples, 1e-3, kFloatRatioNoise, 0);
        ASSERT_TRUE(m.exponent_determined) << m.exponent_reason;
        // The only error is float storage (6e-8 relative per value), which the fit averages;
        // 1e-6 leaves a 16x margin over one ulp.
        constexpr double kFitTol = 1e-6;
        EXPECT_NEAR(m.exponent, exponent, kFitTol);
        // The scale is the ratios' geometric mean, i.e. the law's value at the samples' mean
        // ln n.l: exactly 1 for Lambert, exp((e - 1) mean ln c) otherwise.
        double mean_ln = 0;
        for (const auto& s : samples) mean_ln += std::log(s.cos_theta);
        mean_ln /= double(samples.size());
        EXPECT_NEAR(m.scale, std::exp((exponent - 1) * mean_ln), kFitTol);
        EXPECT_LT(m.exponent_se, 1e-6);  // thousands of samples over a wide spread of n.l
        // The disc has pi 44^2 = 6082 px; with l 32 degrees off the view the lit part covers
        // (1 + cos 32deg) / 2 = 92% of it (5515 px after the cos > 0.05 band): 5000 is a safe floor.
        EXPECT_GT(m.samples, 5000);
        if (exponent == 1.0) {
            EXPECT_LT(m.max_rel_deviation, kFitTol);
        }
    }
}

TEST(Falloff, DeviationShowsALawThatIsNotAPower) {
    auto samples = sphere_samples(1.0, 1.0);
    // An ambient term leaking into the external diffuse: I_ext = 0.7 c + 0.05 against 0.7 c.
    for (auto& s : samples) s.ratio = (0.7 * s.cos_theta + 0.05) / (0.7 * s.cos_theta);
    const phongref::FalloffMeasure m = phongref::measure_falloff(samples, 1e-3, kFloatRatioNoise, 0);
    // At the floor, 0.7*0.05 + 0.05 is 2.4x the pure law: the largest deviation is 1.43.
    EXPECT_GT(m.max_rel_deviation, 1.0);
    EXPECT_GT(m.scale, 1.05);
    // No power law fits both ends: the residuals' scatter (~0.1 in ln ratio) makes the slope's
    // standard error ~9e-4, over three times a quarter of 1e-3, so the exponent is not reported as a
    // figure; the deviation and the scale are what fail.
    EXPECT_FALSE(m.exponent_determined);
    EXPECT_GT(m.exponent_se, 2 * 0.25e-3);
}

// A directional light on a plane: n.l is the same at every pixel (up to float rounding of the
// normals), so scale and exponent of scale cos^(e-1) cannot be told apart. The fit must say so
// and fall back to the ratio, not report "scale 0.1455 exponent 0".
TEST(Falloff, ConstantCosineIsARatioCheck) {
    std::vector<phongref::FalloffSample> samples;
    for (int i = 0; i < 5000; ++i) {
        // n.l = 0.1455 with a float rounding of the normal (~6e-8 relative), the ratio 1 within float noise.
        const double c = double(float(0.1455 * (1 + 6e-8 * std::sin(i * 0.37))));
        const double ratio = 1 + 1e-7 * std::cos(i * 1.3);
        samples.push_back({c, ratio, i % 100, i / 100});
    }
    const phongref::FalloffMeasure m = phongref::measure_falloff(samples, 1e-3, kFloatRatioNoise, 0);
    EXPECT_FALSE(m.exponent_determined);
    EXPECT_NE(m.exponent_reason.find("varies too little"), std::string::npos) << m.exponent_reason;
    EXPECT_LT(m.ln_cos_spread, 1e-6);
    EXPECT_NEAR(m.scale, 1.0, 1e-6);  // the ratio itself is measured: the mean of 1 +- 1e-7
    EXPECT_LT(m.max_rel_deviation, 2e-7);
    // The same plane lit 3% too bright: the ratio check sees it although the law's shape is unknown.
    for (auto& s : samples) s.ratio *= 1.03;
    const phongref::FalloffMeasure bright = phongref::measure_falloff(samples, 1e-3, kFloatRatioNoise, 0);
    EXPECT_FALSE(bright.exponent_determined);
    EXPECT_NEAR(bright.scale, 1.03, 1e-6);
}

// The exponent is determined by the spread of n.l and the scatter of the ratio: a narrow band of
// cosines with the ratio's noise at 1e-4 (a 16-bit PNG at 1/4 scale) leaves it undetermined.
TEST(Falloff, ExponentNeedsSpreadAgainstNoise) {
    std::vector<phongref::FalloffSample> narrow, wide;
    for (int i = 0; i < 2000; ++i) {
        const double noise = 1e-4 * std::sin(i * 12.9898);  // deterministic, uncorrelated with c
        const double cn = 0.80 + 0.01 * (i % 50) / 50.0, cw = 0.1 + 0.9 * (i % 50) / 50.0;
        narrow.push_back({cn, 1 + noise, i, 0});
        wide.push_back({cw, 1 + noise, i, 0});
    }
    // se = sigma / sqrt(Sxx): ln c spans 0.0125 in the narrow band (sd 0.0036, Sxx 0.026 over
    // 2000 samples): se = 7e-5 / 0.16 = 4e-4, above a quarter of a 1e-3 tolerance; the wide band
    // (sd 0.6) gives se ~ 3e-6.
    const auto n = phongref::measure_falloff(narrow, 1e-3, kFloatRatioNoise, 0);
    const auto w = phongref::measure_falloff(wide, 1e-3, kFloatRatioNoise, 0);
    EXPECT_FALSE(n.exponent_determined) << n.exponent_se;
    ASSERT_TRUE(w.exponent_determined) << w.exponent_reason;
    EXPECT_NEAR(w.exponent, 1.0, 4 * w.exponent_se);
    EXPECT_GT(n.exponent_se, 0.25e-3);
}

// Seen on a generated scene: n.l spanning 0.95..1 and the two renderers' ratio tilting by 5e-5
// across it (float rounding, smooth over the image). Noise alone pins the slope to 2e-5, so the
// fit "measures" exponent 1.01 -- outside a 1e-2 tolerance while no pixel deviates by more than
// 5.5e-5. With the ratio's systematic precision (1e-4, core.cpp) the exponent is undetermined.
TEST(Falloff, ASmoothTiltOverANarrowSpreadDoesNotFixTheExponent) {
    std::vector<phongref::FalloffSample> samples;
    for (int i = 0; i < 2200; ++i) {
        const double c = 0.95 + 0.05 * (i % 110) / 110.0;
        samples.push_back({c, std::pow(c / 0.975, 0.01), i % 110, i / 110});  // exponent 1.01
    }
    const auto naive = phongref::measure_falloff(samples, 1e-2, kFloatRatioNoise, 0);
    ASSERT_TRUE(naive.exponent_determined);
    EXPECT_NEAR(naive.exponent, 1.01, 1e-6);
    EXPECT_LT(naive.max_rel_deviation, 3e-4);
    const auto honest = phongref::measure_falloff(samples, 1e-2, kFloatRatioNoise, 1e-4);
    EXPECT_FALSE(honest.exponent_determined);
    // sd(ln n.l) over 0.95..1 is 0.0148: 1e-4 / 0.0148 = 6.8e-3, above a quarter of 1e-2.
    EXPECT_NEAR(honest.exponent_se, 1e-4 / honest.ln_cos_spread, 1e-4);
    EXPECT_NEAR(honest.scale, 1.0, 1e-4);  // the ratio itself is still measured
}

TEST(Falloff, TooFewSamplesDetermineNothing) {
    const phongref::FalloffMeasure none = phongref::measure_falloff({}, 1e-3, kFloatRatioNoise, 0);
    EXPECT_EQ(none.samples, 0);
    EXPECT_FALSE(none.exponent_determined);
    const phongref::FalloffMeasure two = phongref::measure_falloff({{0.5, 1, 0, 0}, {0.9, 1, 1, 0}}, 1e-3, kFloatRatioNoise, 0);
    EXPECT_FALSE(two.exponent_determined);  // a line through two points has no scatter to judge it by
    // A zero ratio (the external image dark where phongref is lit) is a deviation of 1.
    const phongref::FalloffMeasure dark = phongref::measure_falloff({{0.5, 1, 0, 0}, {0.9, 0, 3, 4}}, 1e-3, kFloatRatioNoise, 0);
    EXPECT_EQ(dark.max_rel_deviation, 1.0);
    EXPECT_EQ(dark.worst_x, 3);
}

// ---- Highlights ---------------------------------------------------------------------------------

namespace {

// Precision of a float image (half an ulp), and a 16-bit PNG's at full scale.
constexpr phongref::Precision kFloat{};
constexpr phongref::Precision kPng16{0.5 / 65535, 0x1p-24};

phongref::PeakFit strongest(const Image& im, double min_value, const Image* region = nullptr,
                            phongref::Precision p = kFloat, double max_uncertainty = 0.02) {
    const auto at = phongref::local_maxima(im, 0, min_value, 3, region);
    if (at.empty()) return {};
    return phongref::fit_peak(im, 0, at.front(), region, p, max_uncertainty);
}

}  // namespace

TEST(Highlights, GaussianCentreAndWidth) {
    const double x0 = 20.3, y0 = 17.8, s = 2.5;
    Image im(48, 40, 1);
    add_gaussian(im, x0, y0, s, 1.0);
    const auto found = phongref::local_maxima(im, 0, 0.1, 5);
    ASSERT_EQ(found.size(), 1u);
    const phongref::PeakFit h = phongref::fit_peak(im, 0, found[0], nullptr, kFloat, 0.02);
    ASSERT_TRUE(h.position_determined) << h.position_reason;
    ASSERT_TRUE(h.width_determined) << h.width_reason;
    // The log of a Gaussian is exactly a parabola, so the 3-point fit is exact; the only error
    // is float storage (6e-8 relative per sample), amplified by 1/(2|A|) = s^2 = 6.25 in the
    // vertex formula: < 1e-6 px. 1e-4 px leaves a wide margin; the stated uncertainty bounds it.
    constexpr double kCentreTol = 1e-4;
    EXPECT_NEAR(h.x, x0, kCentreTol);
    EXPECT_NEAR(h.y, y0, kCentreTol);
    EXPECT_LT(h.position_uncertainty_px, 1e-5);
    EXPECT_NEAR(h.peak, 1.0, 1e-5);  // exact vertex value, float storage only
    // FWHM = 2 sqrt(2 ln 2) s. Linear interpolation of each half-max crossing errs by at most
    // max|f''| / (8 |f'|) over the interval around it: |f''| <= 0.45 / s^2 there and
    // |f'| = 0.589 / s at the crossing, so <= 0.095 / s per side, 0.076 px for both at s = 2.5.
    const double fwhm = 2 * std::sqrt(2 * std::log(2.0)) * s;
    constexpr double kWidthTol = 0.08;
    EXPECT_NEAR(h.fwhm_x, fwhm, kWidthTol);
    EXPECT_NEAR(h.fwhm_y, fwhm, kWidthTol);
    EXPECT_NEAR(h.fwhm, fwhm, kWidthTol);
}

TEST(Highlights, LocalMaximaAreSeparatedAndOrdered) {
    Image a(64, 32, 1);
    add_gaussian(a, 15.2, 16.4, 2.0, 1.0);
    add_gaussian(a, 45.7, 14.1, 3.0, 0.6);
    const auto m = phongref::local_maxima(a, 0, 0.1, 8);
    ASSERT_EQ(m.size(), 2u);
    EXPECT_EQ(m[0], (phongref::PixelXY{15, 16}));  // strongest first
    EXPECT_EQ(m[1], (phongref::PixelXY{45, 14}));
    // A ripple 3 px from the peak is a local maximum, but closer than a 5 px separation.
    Image ripple(32, 32, 1);
    add_gaussian(ripple, 16.5, 16.5, 2.0, 1.0);
    ripple.at(19, 16) += 0.3f;
    EXPECT_EQ(phongref::local_maxima(ripple, 0, 0.1, 5).size(), 1u);
    EXPECT_EQ(phongref::local_maxima(ripple, 0, 0.1, 1).size(), 2u);
    EXPECT_TRUE(phongref::local_maxima(ripple, 0, 2.0, 1).empty());  // nothing reaches 2.0
}

TEST(Highlights, PhongLobeOnASphereWithLightAlongTheView) {
    // l = v = +z: r.v = 2 (n.z)^2 - 1 = 1 - 2 rho^2 with rho the normalised distance from the
    // sphere's centre, so the lobe is radially symmetric about the (sub-pixel) centre and
    // I = (1 - 2 rho^2)^n reaches half at rho^2 = (1 - 2^(-1/n)) / 2: FWHM = 2 R rho.
    const double l[3] = {0, 0, 1};
    const double cx = 40.35, cy = 38.8, r_px = 40.0, shininess = 50.0;
    const Image im = phong_sphere(80, 80, cx, cy, r_px, l, shininess);
    const phongref::PeakFit h = strongest(im, 0.5);
    ASSERT_TRUE(h.position_determined) << h.position_reason;
    // ln I = n ln(1 - 2 rho^2) is a parabola to first order; its quartic term -2 n rho^4 (rho in
    // units of R) biases the 3-point vertex by about (quartic / quadratic) * offset ~
    // 2 (1.5 / 40)^2 * 0.5 = 1.4e-3 px at the samples +-1.5 px away; 5e-3 px allows for that
    // with a factor 3.
    constexpr double kPhongCentreTol = 5e-3;
    EXPECT_NEAR(h.x, cx, kPhongCentreTol);
    EXPECT_NEAR(h.y, cy, kPhongCentreTol);
    const double rho = std::sqrt((1 - std::pow(2.0, -1 / shininess)) / 2);
    const double fwhm = 2 * r_px * rho;  // 6.64 px
    // Near its peak the lobe is a Gaussian of s = fwhm / 2.355 = 2.8 px, so the linear-crossing
    // bound of GaussianCentreAndWidth gives 0.19 / s = 0.07 px; 0.08 as there.
    constexpr double kWidthTol = 0.08;
    ASSERT_TRUE(h.width_determined) << h.width_reason;
    EXPECT_NEAR(h.fwhm_x, fwhm, kWidthTol);
    EXPECT_NEAR(h.fwhm_y, fwhm, kWidthTol);
}

TEST(Highlights, PhongLobeOffAxisPeaksWhereReflectionMeetsView) {
    // The classic Phong term peaks where r = v, i.e. n = h = normalize(l + v); on the
    // orthographic sphere that normal is at pixel (cx + R h.x, cy - R h.y).
    double l[3] = {0.4, 0.3, 1.0};
    normalize3(l);
    double h_vec[3] = {l[0], l[1], l[2] + 1};
    normalize3(h_vec);
    const double cx = 40.0, cy = 40.0, r_px = 36.0;
    const Image im = phong_sphere(80, 80, cx, cy, r_px, l, 80.0);
    const phongref::PeakFit h = strongest(im, 0.5);
    ASSERT_TRUE(h.position_determined) << h.position_reason;
    const double px = cx + r_px * h_vec[0], py = cy - r_px * h_vec[1];
    // Off the disc's centre the sphere foreshortens the lobe (pixels map to angles nonlinearly),
    // so ln(r.v) is skewed in pixel space and the 3-point vertex is biased. The bias does not
    // depend on the exponent (ln I = n ln(r.v) only scales the parabola); for this light (h 13
    // degrees off the view) it is about 0.02 px. 0.05 px allows 2.5x that and stays 6x below the
    // 0.3 px agreement between Cycles' Glossy peak and Blinn-Phong that the fit must resolve
    // (docs/blender.md).
    constexpr double kOffAxisTol = 0.05;
    EXPECT_NEAR(h.x, px, kOffAxisTol);
    EXPECT_NEAR(h.y, py, kOffAxisTol);
}

// A highlight cut by an edge (a spot cone, a silhouette) is a property of that edge: the fit
// must not report a centre, a peak outside the samples or a negative width for it.
TEST(Highlights, APeakCutByAnEdgeIsNotMeasurable) {
    Image im(40, 40, 1);
    add_gaussian(im, 20.9, 20.5, 6.0, 0.05);
    for (int y = 0; y < 40; ++y)
        for (int x = 21; x < 40; ++x) im.at(x, y) = 1e-6f;  // the cone ends between pixels 20 and 21
    const phongref::PeakFit cut = strongest(im, 0.01);
    EXPECT_FALSE(cut.position_determined);
    EXPECT_NE(cut.position_reason.find("below 1/8"), std::string::npos) << cut.position_reason;
    EXPECT_LE(cut.peak, 0.05);  // no extrapolated vertex: the brightest sample itself
    // With a region that excludes the dark side, the edge is named as the reason.
    Image region(40, 40, 1, 1.0f);
    for (int y = 0; y < 40; ++y)
        for (int x = 20; x < 40; ++x) region.at(x, y) = 0;
    const phongref::PeakFit edged = strongest(im, 0.01, &region);
    EXPECT_FALSE(edged.position_determined);
    EXPECT_NE(edged.position_reason.find("edge of the compared region"), std::string::npos) << edged.position_reason;
}

// Too flat for its precision: a broad lobe in a 16-bit image moves by more than the allowed
// uncertainty when its values move by half a step, so its centre is not a figure; the same lobe
// in float is determined.
TEST(Highlights, AFlatPeakIsNotMeasurableAtLowPrecision) {
    Image im(200, 200, 1);
    add_gaussian(im, 100.3, 99.8, 60.0, 0.5);  // curvature 1/(2 s^2) = 1.4e-4 per px^2 in log space
    // Half a 16-bit step is 1.5e-5 relative at 0.5; the vertex moves by ~d / (2 |A|) = 0.05 px.
    const phongref::PeakFit png = strongest(im, 0.1, nullptr, kPng16, 0.02);
    EXPECT_FALSE(png.position_determined);
    EXPECT_GT(png.position_uncertainty_px, 0.02);
    const phongref::PeakFit flt = strongest(im, 0.1, nullptr, kFloat, 0.02);
    EXPECT_TRUE(flt.position_determined) << flt.position_reason;
    EXPECT_NEAR(flt.x, 100.3, 0.02);
}

// A peak centred on a pixel boundary has two equally bright pixels; a change of 1e-5 in the values
// picks one or the other. The figures must not flip with it (a fitted width that does is not a
// figure to compare): the width is measured on the lines through the fitted centre, and a second
// image is fitted with the first one's stencil.
TEST(Highlights, APeakOnAPixelBoundaryDoesNotFlip) {
    auto lobe = [](Image& im, double x0, double y0, double scale) {
        for (int y = 0; y < im.height(); ++y)
            for (int x = 0; x < im.width(); ++x) {
                const double dx = x + 0.5 - x0, dy = y + 0.5 - y0;
                // Elongated, tilted and lopsided (steeper above the centre than below): the rows
                // on either side of the centre are not alike, so a width along the brightest
                // pixel's row depends on which row that is.
                const double q = (dx * dx + 1.2 * dx * dy + (dy < 0 ? 2.5 : 1.5) * dy * dy) / (2 * 2.2 * 2.2);
                im.at(x, y) = float(scale * std::exp(-q - 0.15 * q * q));
            }
    };
    Image a(40, 40, 1), b(40, 40, 1);
    lobe(a, 20.5, 20.0, 1.0);  // y = 20.0: near the boundary between rows 19 and 20
    // Tie the two candidates exactly, then let a 1e-5 change pick row 19 in a and row 20 in b.
    a.at(20, 19) = a.at(20, 20) = std::max(a.at(20, 19), a.at(20, 20));
    b = a;
    a.at(20, 20) *= 1 - 1e-5f;
    b.at(20, 19) *= 1 - 1e-5f;
    const auto pa = phongref::local_maxima(a, 0, 0.5, 3), pb = phongref::local_maxima(b, 0, 0.5, 3);
    ASSERT_EQ(pa.size(), 1u);
    ASSERT_EQ(pb.size(), 1u);
    ASSERT_NE(pa[0], pb[0]) << "the test needs the two images to disagree on the brightest pixel";
    const phongref::PeakFit fa = phongref::fit_peak(a, 0, pa[0], nullptr, kFloat, 0.02);
    const phongref::PeakFit own = phongref::fit_peak(b, 0, pb[0], nullptr, kFloat, 0.02);
    const phongref::PeakFit same = phongref::fit_peak(b, 0, pa[0], nullptr, kFloat, 0.02, true);
    ASSERT_TRUE(fa.position_determined && fa.width_determined) << fa.position_reason << fa.width_reason;
    ASSERT_TRUE(own.position_determined && own.width_determined) << own.position_reason << own.width_reason;
    ASSERT_TRUE(same.position_determined && same.width_determined) << same.position_reason << same.width_reason;
    // A 1e-5 change of the values moves a log-parabola vertex by ~1e-5 / |A| ~ 1e-4 px and the
    // crossings by as little: 1e-3 (px, and relative for widths) is a hundred times the effect of
    // the change, and a flip between the rows' widths (they differ by ~10% here) would be 100x that.
    constexpr double kStable = 1e-3;
    EXPECT_NEAR(same.x, fa.x, kStable);
    EXPECT_NEAR(same.y, fa.y, kStable);
    EXPECT_NEAR(same.fwhm / fa.fwhm, 1.0, kStable);
    // Fitted from its own brightest pixel, b's lopsided lobe gets another 3-point vertex (it is
    // not a log-parabola), and the width on the line through that centre moves with it (0.7%
    // here): why the cross-validation fits the second image with the first one's stencil.
    EXPECT_GT(std::hypot(own.x - fa.x, own.y - fa.y), 10 * std::hypot(same.x - fa.x, same.y - fa.y) + 1e-4);
}

// The width needs both half-maximum crossings inside the region and at least two samples across.
TEST(Highlights, WidthNeedsItsCrossingsAndTwoSamples) {
    Image im(40, 40, 1);
    add_gaussian(im, 20.5, 20.5, 3.0, 1.0);
    Image region(40, 40, 1, 1.0f);
    for (int x = 0; x < 40; ++x) region.at(x, 24) = 0;  // a row 3.5 px below the centre
    const phongref::PeakFit cut = strongest(im, 0.1, &region);
    EXPECT_TRUE(cut.position_determined) << cut.position_reason;
    EXPECT_FALSE(cut.width_determined);  // the half-maximum radius is 3.5 px: the crossing is at row 24
    EXPECT_NE(cut.width_reason.find("(20, 24)"), std::string::npos) << cut.width_reason;
    Image narrow(40, 40, 1);
    add_gaussian(narrow, 20.5, 20.5, 0.7, 1.0);  // FWHM 1.65 px: neighbours at 0.36 of the peak
    const phongref::PeakFit n = strongest(narrow, 0.1);
    EXPECT_TRUE(n.position_determined) << n.position_reason;
    EXPECT_FALSE(n.width_determined);
    EXPECT_NE(n.width_reason.find("under 2 px"), std::string::npos) << n.width_reason;
}

// ---- Difference images --------------------------------------------------------------------------

TEST(DifferenceImages, AbsDifferenceAndHeatRamp) {
    Image a(5, 1, 2, 0.0f), b(5, 1, 2, 0.0f);
    for (int x = 0; x < 5; ++x) b.at(x, 0, 1) = float(x) * 0.25f / 4.0f;  // max diffs 0, 1/16 .. 1/4
    const Image d = phongref::abs_difference(a, b);
    ASSERT_EQ(d.channels(), 2);
    EXPECT_EQ(d.at(3, 0, 1), 0.1875f);
    const Image h = phongref::heat_map(a, b, 4.0);  // t = 0, 0.25, 0.5, 0.75, 1: the ramp's stops
    ASSERT_EQ(h.channels(), 3);
    const float stops[5][3] = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {1, 1, 0}, {1, 1, 1}};
    for (int x = 0; x < 5; ++x)
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(h.at(x, 0, c), stops[x][c], 1e-6) << "stop " << x << " channel " << c;  // exact stops, float t
    Image big = b;
    big.at(0, 0, 0) = 100.0f;
    const Image hb = phongref::heat_map(a, big, 4.0);
    EXPECT_EQ(hb.at(0, 0, 0), 1.0f);  // clamped to white
    EXPECT_EQ(hb.at(0, 0, 2), 1.0f);
    EXPECT_THROW(phongref::heat_map(a, Image(5, 1, 3), 1.0), std::invalid_argument);
}
