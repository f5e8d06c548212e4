// Tests for src/compare/compare.cpp against closed forms: metrics of constant images, masks of
// rectangles, the falloff law on an analytic sphere, Gaussian and Phong highlight peaks.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "compare/compare.h"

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

// Diffuse pass I = kd * (n.l)^exponent and the cos pass n.l on the analytic sphere.
void falloff_sphere(double kd, double exponent, Image& diffuse, Image& cos_theta) {
    const int size = 96;
    diffuse = Image(size, size, 1);
    cos_theta = Image(size, size, 1);
    double l[3] = {0.3, 0.4, 0.8};
    normalize3(l);
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            double n[3];
            if (!sphere_normal(x + 0.5, y + 0.5, 47.3, 48.1, 44.0, n)) continue;
            const double c = std::max(dot3(n, l), 0.0);
            cos_theta.at(x, y) = float(c);
            // The law is applied to the stored (float) cosine, as a renderer's two passes would.
            diffuse.at(x, y) = float(kd * std::pow(double(float(c)), exponent));
        }
}

}  // namespace

TEST(FalloffFit, RecoversLambertAndSquaredCosine) {
    for (double exponent : {1.0, 2.0}) {
        Image diffuse, cos_theta;
        falloff_sphere(0.7, exponent, diffuse, cos_theta);
        auto fit = phongref::fit_falloff(diffuse, 0, cos_theta);
        ASSERT_TRUE(fit) << fit.error().message;
        // The only error is rounding I to float: 6e-8 relative per sample, which the fit averages.
        // 1e-6 leaves a 16x margin over one float ulp.
        constexpr double kFitTol = 1e-6;
        EXPECT_NEAR(fit->exponent, exponent, kFitTol);
        EXPECT_NEAR(fit->scale, 0.7, kFitTol);
        EXPECT_LT(fit->max_rel_deviation, kFitTol);
        EXPECT_LT(fit->rms_rel_deviation, kFitTol);
        // The disc has pi 44^2 = 6082 px; with l 32 degrees off the view the lit part covers
        // (1 + cos 32deg) / 2 = 92% of it (5515 px after the cos > 0.05 band): 5000 is a safe floor.
        EXPECT_GT(fit->samples, 5000);
    }
}

TEST(FalloffFit, DeviationShowsALawThatIsNotAPower) {
    Image diffuse, cos_theta;
    falloff_sphere(0.7, 1.0, diffuse, cos_theta);
    // Add a constant 0.05 (as an ambient term leaking into the diffuse pass would): I = 0.7 c + 0.05.
    for (size_t i = 0; i < diffuse.size(); ++i)
        if (cos_theta.data()[i] > 0) diffuse.data()[i] += 0.05f;
    auto fit = phongref::fit_falloff(diffuse, 0, cos_theta);
    ASSERT_TRUE(fit);
    // At the floor, 0.7*0.05 + 0.05 is 2.4x the pure law: no power law fits both ends within 10%.
    EXPECT_GT(fit->max_rel_deviation, 0.1);
    EXPECT_LT(fit->exponent, 0.95);  // the offset flattens the log-log slope below 1
}

TEST(FalloffFit, ErrorsWithoutEnoughSamples) {
    Image diffuse(4, 4, 1, 0.5f), cos_theta(4, 4, 1, 0.5f);
    EXPECT_FALSE(phongref::fit_falloff(diffuse, 0, cos_theta));  // one cosine: exponent undetermined
    Image dark(4, 4, 1, 0.0f);
    EXPECT_FALSE(phongref::fit_falloff(diffuse, 0, dark));  // nothing above the floor
    EXPECT_FALSE(phongref::fit_falloff(diffuse, 0, Image(5, 4, 1)));  // size mismatch
}

TEST(Profiles, LargestRelativeDeviationAboveTheFloor) {
    const std::vector<double> ref = {0.001, 0.2, 0.5, 1.0, 0.5};
    std::vector<double> a = {0.5, 0.202, 0.49, 1.0, 0.5};  // 0.001 is below 5% of 1.0: ignored
    const phongref::ProfileDeviation d = phongref::compare_profiles(a, ref);
    EXPECT_NEAR(d.max_rel_deviation, 0.02, 1e-12);  // |0.49 - 0.5| / 0.5; double rounding only
    EXPECT_EQ(d.worst_index, 2);
    EXPECT_EQ(d.samples_compared, 4);
    EXPECT_THROW(phongref::compare_profiles({1.0}, ref), std::invalid_argument);
}

TEST(Profiles, SampleLineIsExactOnALinearField) {
    // Bilinear interpolation reproduces a linear function exactly between pixel centres.
    Image im(16, 12, 2);
    for (int y = 0; y < 12; ++y)
        for (int x = 0; x < 16; ++x) {
            im.at(x, y, 0) = float(2 * (x + 0.5) + 3 * (y + 0.5));
            im.at(x, y, 1) = -1.0f;
        }
    const std::vector<double> p = phongref::sample_line(im, 0, 0.5, 0.5, 10.5, 5.5, 11);
    ASSERT_EQ(p.size(), 11u);
    for (int k = 0; k < 11; ++k) {
        const double x = 0.5 + k, y = 0.5 + 0.5 * k;
        EXPECT_NEAR(p[size_t(k)], 2 * x + 3 * y, 1e-5) << "k = " << k;  // float storage of values < 60: ~4e-6
    }
    // Outside the centre lattice the edge value is held (clamp-to-edge).
    EXPECT_NEAR(phongref::sample_line(im, 0, 0.0, 0.5, 0.0, 0.5, 1)[0], 2 * 0.5 + 3 * 0.5, 1e-6);
}

// ---- Highlights ---------------------------------------------------------------------------------

TEST(Highlights, GaussianCentreAndWidth) {
    const double x0 = 20.3, y0 = 17.8, s = 2.5;
    Image im(48, 40, 1);
    add_gaussian(im, x0, y0, s, 1.0);
    const std::vector<phongref::Highlight> found = phongref::find_highlights(im, 0, 0.1, 5);
    ASSERT_EQ(found.size(), 1u);
    const phongref::Highlight& h = found[0];
    EXPECT_TRUE(h.found);
    EXPECT_FALSE(h.width_clipped);
    // The log of a Gaussian is exactly a parabola, so the 3-point fit is exact; the only error
    // is float storage (6e-8 relative per sample), amplified by 1/(2|A|) = s^2 = 6.25 in the
    // vertex formula: < 1e-6 px. 1e-4 px leaves a wide margin.
    constexpr double kCentreTol = 1e-4;
    EXPECT_NEAR(h.x, x0, kCentreTol);
    EXPECT_NEAR(h.y, y0, kCentreTol);
    EXPECT_NEAR(h.peak, 1.0, 1e-5);  // exact vertex value, float storage only
    // FWHM = 2 sqrt(2 ln 2) s. Linear interpolation of each half-max crossing errs by at most
    // max|f''| / (8 |f'|) over the interval around it: |f''| <= 0.45 / s^2 there and
    // |f'| = 0.589 / s at the crossing, so <= 0.095 / s per side, 0.076 px for both at s = 2.5.
    const double fwhm = 2 * std::sqrt(2 * std::log(2.0)) * s;
    constexpr double kWidthTol = 0.08;
    EXPECT_NEAR(h.fwhm_x, fwhm, kWidthTol);
    EXPECT_NEAR(h.fwhm_y, fwhm, kWidthTol);
    EXPECT_NEAR(h.fwhm, fwhm, kWidthTol);
    // Area of the half-max disc, pi fwhm^2 / 4 = 27.2 px; the pixel count is quantised by the
    // ~pi * fwhm = 18 px perimeter, so within +-9 pixels.
    EXPECT_NEAR(h.pixels_above_half, kPi * fwhm * fwhm / 4, 9);
}

TEST(Highlights, SeparationAndMatching) {
    Image a(64, 32, 1), b(64, 32, 1);
    add_gaussian(a, 15.2, 16.4, 2.0, 1.0);
    add_gaussian(a, 45.7, 14.1, 3.0, 0.6);
    add_gaussian(b, 15.2 + 0.3, 16.4 - 0.4, 2.0, 1.0);  // moved by (0.3, -0.4): 0.5 px
    add_gaussian(b, 45.7, 14.1, 3.3, 0.6);                // same place, 10% wider
    const auto ha = phongref::find_highlights(a, 0, 0.1, 8);
    const auto hb = phongref::find_highlights(b, 0, 0.1, 8);
    ASSERT_EQ(ha.size(), 2u);
    ASSERT_EQ(hb.size(), 2u);
    EXPECT_GT(ha[0].peak, ha[1].peak);  // strongest first
    const auto m = phongref::match_highlights(ha, hb);
    ASSERT_EQ(m.size(), 2u);
    EXPECT_EQ(m[0].index_b, 0);
    EXPECT_EQ(m[1].index_b, 1);
    // The two Gaussians' tails overlap by exp(-(30 px)^2 / (2 * 3^2)) ~ 1e-22: no bias, so the
    // centre tolerance of GaussianCentreAndWidth applies.
    EXPECT_NEAR(m[0].distance_px, 0.5, 1e-4);
    EXPECT_NEAR(m[1].distance_px, 0.0, 1e-4);
    // (3 - 3.3) / 3.3 = -0.0909; each width carries the 0.095/s-per-side bound above, relative
    // 0.19 / (2.355 s^2) = 0.9% at s = 3.
    EXPECT_NEAR(m[1].width_rel_diff, 3.0 / 3.3 - 1.0, 0.01);
    EXPECT_NEAR(m[0].width_rel_diff, 0.0, 0.01);

    // A single highlight and a missing partner.
    const auto one = phongref::match_highlights(ha, {hb[1]});
    EXPECT_EQ(one[1].index_b, 0);
    EXPECT_EQ(one[0].index_b, -1);
    EXPECT_TRUE(std::isinf(one[0].distance_px));

    // A ripple 3 px from the peak is a local maximum but closer than the separation.
    Image ripple(32, 32, 1);
    add_gaussian(ripple, 16.5, 16.5, 2.0, 1.0);
    ripple.at(19, 16) += 0.3f;
    EXPECT_EQ(phongref::find_highlights(ripple, 0, 0.1, 5).size(), 1u);
    EXPECT_EQ(phongref::find_highlights(ripple, 0, 0.1, 1).size(), 2u);
    EXPECT_FALSE(phongref::find_highlight(ripple, 0, 2.0).found);  // nothing reaches 2.0
}

TEST(Highlights, PhongLobeOnASphereWithLightAlongTheView) {
    // l = v = +z: r.v = 2 (n.z)^2 - 1 = 1 - 2 rho^2 with rho the normalised distance from the
    // sphere's centre, so the lobe is radially symmetric about the (sub-pixel) centre and
    // I = (1 - 2 rho^2)^n reaches half at rho^2 = (1 - 2^(-1/n)) / 2: FWHM = 2 R rho.
    const double l[3] = {0, 0, 1};
    const double cx = 40.35, cy = 38.8, r_px = 40.0, shininess = 50.0;
    const Image im = phong_sphere(80, 80, cx, cy, r_px, l, shininess);
    const phongref::Highlight h = phongref::find_highlight(im, 0, 0.5);
    ASSERT_TRUE(h.found);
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
    const phongref::Highlight h = phongref::find_highlight(im, 0, 0.5);
    ASSERT_TRUE(h.found);
    const double px = cx + r_px * h_vec[0], py = cy - r_px * h_vec[1];
    // Off the disc's centre the sphere foreshortens the lobe (pixels map to angles nonlinearly),
    // so ln(r.v) is skewed in pixel space and the 3-point vertex is biased. The bias does not
    // depend on the exponent (ln I = n ln(r.v) only scales the parabola); for this light (h 13
    // degrees off the view) it is about 0.02 px. 0.05 px allows 2.5x that and stays 6x below the
    // 0.3 px agreement between Cycles' Glossy peak and Blinn-Phong that the finder must resolve
    // (external-renderers.md).
    constexpr double kOffAxisTol = 0.05;
    EXPECT_NEAR(h.x, px, kOffAxisTol);
    EXPECT_NEAR(h.y, py, kOffAxisTol);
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
