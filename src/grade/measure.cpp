#include "grade/measure.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "base/format.h"
#include "compare/falloff.h"
#include "compare/highlights.h"
#include "masks/masks.h"
#include "raster/render.h"
#include "shading/phong.h"

namespace phongref {

namespace {

constexpr double kY[3] = {0.2126, 0.7152, 0.0722};  // Rec. 709 luminance, as compare.h

double luminance(const Image& im, int x, int y) {
    return kY[0] * im.at(x, y, 0) + kY[1] * im.at(x, y, 1) + kY[2] * im.at(x, y, 2);
}

// Each figure as a double, as the formats' conversions (%f, %g) read them.
template <class... Figures>
std::string fmt(const char* f, Figures... figures) { return format_sentence(f, double(figures)...); }

// The median of v (the upper one for an even count), reordering v.
double median_of(std::vector<double>& v) {
    if (v.empty()) return NAN;
    const size_t m = v.size() / 2;
    std::nth_element(v.begin(), v.begin() + m, v.end());
    return v[m];
}
double median(std::vector<double> v) { return median_of(v); }

// The median of v and its standard error for n values of this spread (the interquartile range
// over 1.349 estimates sigma for a normal sample; the median's error is 1.2533 sigma / sqrt(n)),
// reordering v. The quartiles are selected within the halves the median's selection left.
double median_and_se(std::vector<double>& v, double& se) {
    const double m = median_of(v);
    se = INFINITY;
    if (v.size() < 4) return m;
    const size_t mid = v.size() / 2, q1 = v.size() / 4, q3 = 3 * v.size() / 4;
    std::nth_element(v.begin(), v.begin() + q1, v.begin() + mid);
    const double a = v[q1];
    if (q3 > mid) std::nth_element(v.begin() + mid + 1, v.begin() + q3, v.end());
    const double b = v[q3];
    se = 1.2533 * (b - a) / 1.349 / std::sqrt(double(v.size()));
    return m;
}

// A value the encoding cannot show as itself: an 8-bit PNG's saturated code, and in any encoding
// a non-finite value (an EXR's +inf from a power past float's range): no law is measured on it.
bool clipped(const Image& im, int x, int y, Encoding e) {
    for (int c = 0; c < 3; ++c) {
        const float v = im.at(x, y, c);
        if (!std::isfinite(v) || (e == Encoding::srgb_png && v >= 1.0f - 1.0f / 512)) return true;
    }
    return false;
}

// The student's specular estimate: the image less phongref's ambient and diffuse terms.
Image specular_estimate(const SceneReference& ref, const Image& s) {
    Image e(s.width(), s.height(), 3);
    const Image& a = ref.render.passes.ambient;
    const Image& d = ref.render.passes.diffuse;
    for (size_t i = 0; i < e.size(); ++i) e.data()[i] = s.data()[i] - a.data()[i] - d.data()[i];
    return e;
}

Image luminance_image(const Image& im) {
    Image y(im.width(), im.height(), 1);
    for (int j = 0; j < im.height(); ++j)
        for (int i = 0; i < im.width(); ++i) y.at(i, j) = float(luminance(im, i, j));
    return y;
}

// Per pixel, max - min (or max alone) of an image's luminance over the pixel and its 8 neighbours.
Image neighbourhood(const Image& lum, bool range) {
    const int w = lum.width(), h = lum.height();
    Image out(w, h, 1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            float lo = INFINITY, hi = -INFINITY;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const float v = lum.at(std::clamp(x + dx, 0, w - 1), std::clamp(y + dy, 0, h - 1));
                    lo = std::min(lo, v), hi = std::max(hi, v);
                }
            out.at(x, y) = range ? hi - lo : hi;
        }
    return out;
}

struct DiffuseSample {
    int x, y;
    double ln_cos_theta, ratio, ln_distance, distance;
    size_t index;  // into SceneReference::diffuse_pixels of its light
};

struct HighlightMatch;

// A student's image and what several criteria take from it, each computed at most once.
struct Student {
    Student(const SceneReference& r, const Image& image);  // after HighlightMatch is complete
    const SceneReference& ref;
    const Image& s;
    int64_t outside_band = -1;  // compared pixels outside the band (StudentPass); -1: not counted
    std::vector<std::vector<DiffuseSample>> samples;  // per light, once asked for
    std::vector<bool> sampled;
    bool matched = false;
    std::vector<HighlightMatch> matches;
    std::vector<std::string> match_notes;
    // Set while make_reference measures phongref's own render: per light, whether it determines
    // the falloff's and the attenuation's law (SceneReference::falloff_lights, attenuation_lights).
    std::vector<uint8_t>* fill_falloff = nullptr;
    std::vector<uint8_t>* fill_attenuation = nullptr;
};

// A law (falloff, attenuation) of a light that phongref's own render determines is judged on a
// student's image with up to twice the uncertainty the reference is held to (half the
// tolerance, not a quarter: a correct image, shifted or supersampled, scatters a little more
// than the reference and still lands outside the tolerance only beyond two of its own
// uncertainties); an image too uncertain even so, or with too few usable pixels, fails that
// light: the image, not the scene, prevents the measurement.
constexpr double kStudentUncertaintyFactor = 2;

std::string unmeasurable_on_image(const std::string& why) { return "phongref's render can be measured here but your image cannot: " + why; }

// ---- overall ------------------------------------------------------------------------------------

CriterionResult overall(Student& st, CriterionResult r) {
    const SceneReference& ref = st.ref;
    const Image& s = st.s;
    const int64_t n = ref.compared_pixels;
    int64_t bad = st.outside_band;
    if (bad < 0) bad = count_outside_band(s, ref.band, ref.compared);
    if (n == 0) {
        r.reason = "no pixel lies away from the silhouettes";
        return r;
    }
    r.figure = outside_share(bad, n);
    r.verdict = within_overall(r.figure, r.tolerance) ? Verdict::pass : Verdict::fail;
    r.detail = fmt("%.2f%% of the compared pixels lie outside the tolerance band (allowed %.2f%%)", 100 * r.figure,
                   100 * r.tolerance);
    if (r.verdict == Verdict::fail) {
        // Where: the box the outside pixels lie in, and the one farthest outside.
        const int w = s.width();
        int x0 = w, y0 = s.height(), x1 = -1, y1 = -1, fx = 0, fy = 0;
        float far = -1;
        for (size_t p = 0; p < ref.compared.size(); ++p) {
            if (ref.compared.data()[p] == 0) continue;
            const float e = pixel_band_excess(s, ref.band, p);
            if (!(e > 0)) continue;
            const int x = int(p % size_t(w)), y = int(p / size_t(w));
            x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
            if (e > far) far = e, fx = x, fy = y;
        }
        r.reason = fmt("%.1f%% of the compared surface (", 100 * r.figure) + std::to_string(bad) + " of " + std::to_string(n) +
                   " pixels away from the silhouettes) lies outside the tolerance band of phongref's render" +
                   fmt(" (allowed %.2f%%), within x %.0f", 100 * r.tolerance, x0) + fmt(" to %.0f, y %.0f", x1, y0) + fmt(" to %.0f;", y1) +
                   fmt(" farthest outside, by %.3g, at pixel (%.0f, ", far, fx) + fmt("%.0f)", fy);
    }
    return r;
}

// ---- outliers: few pixels, grossly wrong --------------------------------------------------------

// How far outside the band pixel p lies beyond the detail its samples leave unresolved, in band
// widths: per channel (excess - SceneReference::unresolved) / (hi - lo), the width at least one
// quantisation step plus 2 kBandSlack; the largest of the three, 0 within; infinite for a
// non-finite value outside (excess_beyond_finite) and for a finite one where the band is an
// infinity.
float gross_widths(const Band& band, const Image& unresolved, const Image& s, size_t p) {
    float r = 0;
    for (size_t c = 3 * p; c < 3 * p + 3; ++c) {
        const float v = s.data()[c];
        const float lo = band.lo.data()[c], hi = band.hi.data()[c];
        if (!(v - v == 0) || !(lo - lo == 0) || !(hi - hi == 0)) {
            if (excess_beyond_finite(v, lo, hi) > 0) return INFINITY;
            continue;
        }
        const float e = std::max(lo - v, v - hi) - unresolved.data()[p];
        if (e > 0) r = std::max(r, e / (hi - lo));
    }
    return r;
}

// The image's outermost ring: a shift of one pixel brings in what lies beyond the frame, which
// no sample of the band saw (an object just outside it).
bool on_frame(size_t p, size_t w, size_t h) { return p % w == 0 || p % w == w - 1 || p < w || p >= (h - 1) * w; }

// How far outside the band pixel p's farthest channel lies in the encoding's own units: 8-bit
// sRGB steps for PNG (the distance of the two values' codes, unrounded), linear for EXR.
double outside_in_units(const Image& s, const Band& band, size_t p, Encoding encoding) {
    double worst = 0;
    for (size_t c = 3 * p; c < 3 * p + 3; ++c) {
        const float v = s.data()[c];
        if (!std::isfinite(v) || !std::isfinite(band.lo.data()[c]) || !std::isfinite(band.hi.data()[c])) {
            if (excess_beyond_finite(v, band.lo.data()[c], band.hi.data()[c]) > 0) return INFINITY;
            continue;
        }
        const float edge = v < band.lo.data()[c] ? band.lo.data()[c] : v > band.hi.data()[c] ? band.hi.data()[c] : v;
        double d = std::abs(double(v) - double(edge));
        if (encoding == Encoding::srgb_png)
            d = 255 * std::abs(double(srgb_encode(std::clamp(v, 0.0f, 1.0f))) - double(srgb_encode(std::clamp(edge, 0.0f, 1.0f))));
        worst = std::max(worst, d);
    }
    return worst;
}

// The 8-connected regions of the pixels where `gross` is set, largest first (ties: farthest
// outside first), with their boxes; `gross` is cleared on the way.
std::vector<PixelRegion> gross_regions(const SceneReference& ref, const Image& s, std::vector<uint8_t>& gross) {
    const int w = s.width(), h = s.height();
    std::vector<PixelRegion> out;
    std::vector<size_t> stack;
    for (size_t start = 0; start < gross.size(); ++start) {
        if (!gross[start]) continue;
        PixelRegion r;
        r.x0 = r.x1 = int(start % size_t(w)), r.y0 = r.y1 = int(start / size_t(w));
        gross[start] = 0;
        stack.push_back(start);
        while (!stack.empty()) {
            const size_t p = stack.back();
            stack.pop_back();
            const int x = int(p % size_t(w)), y = int(p / size_t(w));
            r.x0 = std::min(r.x0, x), r.x1 = std::max(r.x1, x), r.y0 = std::min(r.y0, y), r.y1 = std::max(r.y1, y);
            ++r.pixels;
            r.outside = std::max(r.outside, outside_in_units(s, ref.band, p, ref.encoding));
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
                    const size_t q = size_t(yy) * size_t(w) + size_t(xx);
                    if (gross[q]) gross[q] = 0, stack.push_back(q);
                }
        }
        out.push_back(r);
    }
    std::stable_sort(out.begin(), out.end(), [](const PixelRegion& a, const PixelRegion& b) {
        return a.pixels != b.pixels ? a.pixels > b.pixels : a.outside > b.outside;
    });
    return out;
}

std::string region_words(const PixelRegion& r, Encoding encoding) {
    return std::to_string(r.pixels) + (r.pixels == 1 ? " pixel" : " pixels") + fmt(" within x %.0f", r.x0) + fmt(" to %.0f,", r.x1) +
           fmt(" y %.0f", r.y0) + fmt(" to %.0f", r.y1) +
           (encoding == Encoding::srgb_png ? fmt(" (up to %.0f 8-bit steps outside)", r.outside) : fmt(" (up to %.3g outside)", r.outside));
}

// The band is built to hold every correct render (docs/grading.md, "What students may differ
// in"); beyond it, correct renders reach only as far as the detail its samples leave unresolved,
// and at the frame, which is left out. So no correct render has a gross outlier, and the
// criterion allows none: a pixel more than `tolerance` band widths beyond that fails it, however
// few such pixels there are. The figure is the farthest compared pixel's distance in widths.
CriterionResult outliers(Student& st, CriterionResult r) {
    const SceneReference& ref = st.ref;
    const Image& s = st.s;
    const int64_t n = ref.compared_pixels;
    if (n == 0) {
        r.reason = "no pixel lies away from the silhouettes";
        return r;
    }
    r.verdict = Verdict::pass;
    const std::string gross_from = fmt("gross from %g band widths outside", r.tolerance);
    if (st.outside_band == 0) {  // the student pass found every compared pixel inside the band
        r.detail = "every compared pixel lies inside the tolerance band (" + gross_from + ")";
        return r;
    }
    std::vector<uint8_t> gross;
    int64_t count = 0, measured = 0;
    size_t farthest = 0;
    double far_units = -1;
    const size_t w = size_t(s.width()), h = size_t(s.height());
    for (size_t p = 0; p < ref.compared.size(); ++p) {
        if (ref.compared.data()[p] == 0) continue;
        if (on_frame(p, w, h)) continue;
        ++measured;
        const float widths = gross_widths(ref.band, ref.unresolved, s, p);
        if (!(widths > 0)) continue;
        r.figure = std::max(r.figure, double(widths));
        if (!(widths > r.tolerance)) continue;
        if (gross.empty()) gross.assign(ref.compared.size(), 0);
        gross[p] = 1, ++count;
        const double u = outside_in_units(s, ref.band, p, ref.encoding);
        if (u > far_units) far_units = u, farthest = p;
    }
    if (r.figure == 0) {
        r.detail = "every compared pixel lies inside the tolerance band (" + gross_from + ")";
        return r;
    }
    r.detail = fmt("the compared pixel farthest outside the tolerance band lies %.3g band widths outside it", r.figure) + " (" +
               gross_from + ")";
    if (count == 0) return r;
    r.verdict = Verdict::fail;
    const std::vector<PixelRegion> regions = gross_regions(ref, s, gross);
    r.regions.assign(regions.begin(), regions.begin() + long(std::min(regions.size(), kMaxOutlierRegions)));
    const bool png = ref.encoding == Encoding::srgb_png;
    r.detail = std::to_string(count) + " compared pixels lie more than " + fmt("%g band widths outside the tolerance band", r.tolerance) +
               fmt(" (the farthest %.3g widths; allowed none)", r.figure);
    r.reason = std::to_string(count) + " of the " + std::to_string(measured) +
               " compared pixels (away from the silhouettes and the frame) lie more than " +
               fmt("%g band widths outside the tolerance band of phongref's render (allowed none), ", r.tolerance) +
               (png ? fmt("by up to %.0f 8-bit steps", far_units) : fmt("by up to %.3g", far_units)) +
               fmt(" at pixel (%.0f, ", double(farthest % w)) + fmt("%.0f); ", double(farthest / w)) +
               (regions.size() == 1 ? std::string("in one region: ")
                : "in " + std::to_string(regions.size()) + " regions" +
                      (r.regions.size() < regions.size() ? ", the " + std::to_string(r.regions.size()) + " largest: " : std::string(": ")));
    for (size_t k = 0; k < r.regions.size(); ++k) r.reason += (k ? "; " : "") + region_words(r.regions[k], ref.encoding);
    return r;
}

// ---- diffuse: the samples where one light's diffuse term is all there is --------------------------


// Pixels where light i's diffuse term is the only non-ambient term in the reference (no
// specular from any light, other lights' diffuse below 1e-3 of it), n.l >= kFalloffCosFloor, the
// term at least 20 quantisation steps (so the ratio is good to 5% at worst, far better on
// average), the reference not clipped, and a shift of a pixel moving the ratio by at most 5%
// (the term's range over the neighbours) with no highlight of any light next to the pixel.
std::vector<SceneReference::DiffusePixel> diffuse_pixels(const SceneReference& ref, size_t i) {
    std::vector<SceneReference::DiffusePixel> out;
    const RenderPasses& p = ref.render.passes;
    const Light& light = ref.scene->scene.lights[i];
    const Vec3d* position = position_of(light);
    for (int y = 0; y < ref.surface.height(); ++y)
        for (int x = 0; x < ref.surface.width(); ++x) {
            if (ref.surface.at(x, y) == 0) continue;
            const double lam = p.lambert_light[i].at(x, y);
            if (lam < kFalloffCosFloor) continue;
            const double d = luminance(p.diffuse_light[i], x, y);
            const double total = luminance(p.diffuse, x, y);
            if (total - d > 1e-3 * d) continue;
            if (luminance(p.specular, x, y) > 1e-3 * d) continue;
            const double a = luminance(p.ambient, x, y);
            if (d < 20 * quantisation(a + d, ref.encoding)) continue;
            if (clipped(ref.render.color, x, y, ref.encoding)) continue;
            if (ref.diffuse_range[i].at(x, y) > 0.05 * d || ref.ambient_diffuse_range.at(x, y) > 0.05 * d + (total - d)) continue;
            if (ref.specular_max.at(x, y) > 1e-3 * d) continue;
            float distance = 0;
            if (position) {
                const Vec3d q{ref.positions.at(x, y, 0), ref.positions.at(x, y, 1), ref.positions.at(x, y, 2)};
                distance = float(length(*position - q));
            }
            SceneReference::DiffusePixel q{x, y, float(lam), float(d), float(a), distance, std::log(float(lam)), std::log(distance)};
            for (int c = 0; c < 3; ++c) {
                q.ambient_c[c] = p.ambient.at(x, y, c);
                q.diffuse_c[c] = p.diffuse_light[i].at(x, y, c);
                // The channels whose own term is at least 20 quantisation steps.
                if (q.diffuse_c[c] >= 20 * quantisation(q.ambient_c[c] + q.diffuse_c[c], ref.encoding)) q.channels |= uint8_t(1 << c);
            }
            out.push_back(q);
        }
    return out;
}

// The reference's diffuse pixels of light i where the student's image is not clipped either,
// with the ratio student / phongref.
std::vector<DiffuseSample> diffuse_samples(const SceneReference& ref, const Image& s, size_t i) {
    std::vector<DiffuseSample> out;
    out.reserve(ref.diffuse_pixels[i].size());
    for (const SceneReference::DiffusePixel& p : ref.diffuse_pixels[i]) {
        if (clipped(s, p.x, p.y, ref.encoding)) continue;
        out.push_back({p.x, p.y, p.ln_cos_theta, (luminance(s, p.x, p.y) - p.ambient) / p.diffuse, p.ln_distance,
                       p.distance, size_t(&p - ref.diffuse_pixels[i].data())});
    }
    return out;
}

const std::vector<DiffuseSample>& samples_of(Student& st, size_t i) {
    if (st.samples.empty()) st.samples.resize(st.ref.diffuse_pixels.size()), st.sampled.resize(st.samples.size());
    if (!st.sampled[i]) st.samples[i] = diffuse_samples(st.ref, st.s, i), st.sampled[i] = true;
    return st.samples[i];
}

// Samples in ascending order of `key` as 8 bins of equal count: per bin the geometric mean of the
// key and the median ratio, as measure_falloff takes them; `noise` gets the largest median's
// standard error. Medians, because a shift of the image moves the pixels of one bin up on one
// side of an object and down on the other, which a median cancels and a mean keeps.
// ln_key: the logarithm of the key, which the reference holds.
std::vector<FalloffSample> binned_medians(const std::vector<DiffuseSample>& samples, double DiffuseSample::*ln_key, double& noise) {
    constexpr int kBins = 8;
    std::vector<FalloffSample> bins;
    std::vector<double> ratios;
    for (int b = 0; b < kBins; ++b) {
        const size_t lo = samples.size() * b / kBins, hi = samples.size() * (b + 1) / kBins;
        ratios.clear();
        double sum_ln = 0;
        for (size_t k = lo; k < hi; ++k) {
            ratios.push_back(samples[k].ratio);
            sum_ln += samples[k].*ln_key;
        }
        double se;
        const double m = median_and_se(ratios, se);
        noise = std::max(noise, se);
        bins.push_back({std::exp(sum_ln / double(hi - lo)), m, samples[lo].x, samples[lo].y});
    }
    return bins;
}

bool light_has_diffuse(const Scene& scene, size_t i) {
    for (const Object& o : scene.objects)
        if (!is_black(scene.materials[size_t(o.material)].kd * scene.lights[i].colours.Ld)) return true;
    return false;
}
bool light_has_specular(const Scene& scene, size_t i) {
    for (const Object& o : scene.objects)
        if (!is_black(scene.materials[size_t(o.material)].ks * scene.lights[i].colours.Ls)) return true;
    return false;
}

constexpr int kMinSamples = 64;  // fewer pixels than an 8x8 patch: too few to fit a law to

std::string light_label(const Scene& scene, size_t i) {
    const std::string& n = scene.lights[i].name;
    return n.empty() ? "light " + std::to_string(i) : "light '" + n + "'";
}

// ---- falloff ------------------------------------------------------------------------------------

// The ratio student / phongref against n.l, as the medians of 8 bins of equal count in ln n.l:
// a shift of the image moves pixels of one bin up on one side of the object and down on the
// other, which the median cancels where a mean would keep the outliers.
CriterionResult falloff(Student& st, CriterionResult r) {
    const SceneReference& ref = st.ref;
    const Scene& scene = ref.scene->scene;
    double worst = -1;
    std::vector<std::string> unmeasured;
    // Whether phongref's own render decided which lights can be measured (make_reference).
    const bool by_reference = !st.fill_falloff && !ref.falloff_lights.empty();
    bool failed_on_image = false;
    auto cannot = [&](const std::string& why) {
        if (by_reference) {
            r.verdict = Verdict::fail, r.reason = unmeasurable_on_image(why), failed_on_image = true;
        } else {
            unmeasured.push_back(why);
        }
    };
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        if (!light_has_diffuse(scene, i)) continue;
        if (by_reference && !ref.falloff_lights[i]) continue;  // not measurable on this scene for anyone
        const std::vector<DiffuseSample>& samples = samples_of(st, i);
        if (int(samples.size()) < kMinSamples) {
            cannot(light_label(scene, i) + ": " + std::to_string(samples.size()) + " pixels lit by it alone without a highlight (needs " +
                   std::to_string(kMinSamples) + ")");
            continue;
        }
        // diffuse_samples keeps the reference's order: ascending n.l.
        double noise = 0;
        const std::vector<FalloffSample> bins = binned_medians(samples, &DiffuseSample::ln_cos_theta, noise);
        // The medians are still what a tessellated sphere's interpolated normals give: their n.l
        // is off from the exact one by up to ~1e-3 at 64 segments, a smooth bias of that size.
        FalloffMeasure m = measure_falloff(bins, r.tolerance, std::max(noise, 1e-3), 5e-3);
        if (st.fill_falloff) (*st.fill_falloff)[i] = m.exponent_determined;
        if (!m.exponent_determined && by_reference) {
            const FalloffMeasure wide = measure_falloff(bins, kStudentUncertaintyFactor * r.tolerance, std::max(noise, 1e-3), 5e-3);
            if (wide.exponent_determined) m = wide;
        }
        if (!m.exponent_determined) {
            const std::string why = by_reference && std::isfinite(m.exponent_se)
                                        ? fmt("the exponent's uncertainty %.3g exceeds half the tolerance (%.3g)", m.exponent_se, r.tolerance / 2)
                                        : "over the " + std::to_string(bins.size()) + " bins of these pixels by n.l, " + m.exponent_reason;
            cannot(light_label(scene, i) + ", on the " + std::to_string(samples.size()) + " pixels lit by it alone: " + why);
            continue;
        }
        const double off = std::abs(m.exponent - 1);
        if (off > worst) {
            worst = off;
            r.figure = m.exponent;
            r.detail = light_label(scene, i) + ": brightness ~ (n.l)^" + fmt("%.3f", m.exponent) +
                       fmt(" (+- %.3f), Lambert's law is exponent 1 +- %.3g", m.exponent_se, r.tolerance);
        }
        if (off > r.tolerance) {
            r.verdict = Verdict::fail;
            r.reason = "on the " + std::to_string(samples.size()) + " pixels lit by the diffuse term of " + light_label(scene, i) +
                       " alone, your image less phongref's ambient goes as (n.l)^" +
                       fmt("%.2f (+- %.2f)", m.exponent, m.exponent_se) + fmt(" of phongref's n.l (allowed exponent 1 +- %.2g)", r.tolerance);
        }
    }
    if (failed_on_image) return r;
    if (worst < 0) {
        r.verdict = Verdict::not_measurable;
        r.reason = unmeasured.empty() ? "no light has a diffuse term" : unmeasured.front();
        return r;
    }
    if (r.verdict != Verdict::fail) r.verdict = Verdict::pass;
    return r;
}

// ---- attenuation --------------------------------------------------------------------------------

// How the ratio student / phongref varies with the distance d to an attenuated light, as the
// slope c of ln ratio against ln d through the medians of 8 bins of equal count in ln d (the
// medians cancel what a shift of a pixel does, as in the falloff). Right, c = 0; with the
// attenuation left out the ratio grows as a + b d + c d^2, a slope of
// s_missing = mean of (b d + 2 c d^2) / (a + b d + c d^2). The figure is c / s_missing. On a
// plane n.l = h / d, so a wrong cosine law shows here too; the falloff criterion tells which.
CriterionResult attenuation(Student& st, CriterionResult r) {
    const SceneReference& ref = st.ref;
    const Scene& scene = ref.scene->scene;
    bool any = false;
    double worst = -1;
    std::vector<std::string> unmeasured;
    const bool by_reference = !st.fill_attenuation && !ref.attenuation_lights.empty();  // as in falloff
    bool failed_on_image = false;
    auto cannot = [&](const std::string& why) {
        if (by_reference) {
            r.verdict = Verdict::fail, r.reason = unmeasurable_on_image(why), failed_on_image = true;
        } else {
            unmeasured.push_back(why);
        }
    };
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        const Attenuation* att = attenuation_of(scene.lights[i]);
        if (!is_attenuated(scene.lights[i]) || !light_has_diffuse(scene, i)) continue;
        any = true;
        if (by_reference && !ref.attenuation_lights[i]) continue;  // not measurable on this scene for anyone
        std::vector<DiffuseSample> samples = samples_of(st, i);
        if (int(samples.size()) < kMinSamples) {
            cannot(light_label(scene, i) + ": " + std::to_string(samples.size()) + " pixels lit by it alone (needs " +
                   std::to_string(kMinSamples) + ")");
            continue;
        }
        double s_missing = 0;
        for (const DiffuseSample& d : samples) s_missing += attenuation_log_slope(*att, d.distance);
        s_missing /= double(samples.size());
        {
            // In order of distance, through the reference's permutation (samples skip clipped pixels).
            std::vector<int> at(ref.diffuse_pixels[i].size(), -1);
            for (size_t k = 0; k < samples.size(); ++k) at[samples[k].index] = int(k);
            std::vector<DiffuseSample> sorted;
            sorted.reserve(samples.size());
            for (uint32_t idx : ref.diffuse_by_distance[i])
                if (at[idx] >= 0) sorted.push_back(samples[size_t(at[idx])]);
            samples = std::move(sorted);
        }
        double noise = 0;
        // measure_falloff fits a power law in its cos_theta argument: here the distance.
        const std::vector<FalloffSample> bins = binned_medians(samples, &DiffuseSample::ln_distance, noise);
        const double tolerance = r.tolerance * s_missing;
        FalloffMeasure m = measure_falloff(bins, tolerance, std::max(noise, 1e-3), 5e-3);
        if (st.fill_attenuation) (*st.fill_attenuation)[i] = m.exponent_determined && s_missing > 0;
        if (!m.exponent_determined && by_reference) {
            const FalloffMeasure wide = measure_falloff(bins, kStudentUncertaintyFactor * tolerance, std::max(noise, 1e-3), 5e-3);
            if (wide.exponent_determined) m = wide;
        }
        if (!m.exponent_determined || !(s_missing > 0)) {
            cannot(light_label(scene, i) + ", on the " + std::to_string(samples.size()) + " pixels lit by it alone" +
                   fmt(": the slope's uncertainty %.3g is too large to tell", m.exponent_se) +
                   fmt(" (a missing attenuation would give slope %.3g)", s_missing));
            continue;
        }
        const double slope = m.exponent - 1, share = slope / s_missing;
        if (std::abs(share) > worst) {
            worst = std::abs(share);
            r.figure = share;
            r.detail = light_label(scene, i) + fmt(": ratio ~ d^%.3f, where a missing attenuation gives d^%.3f", slope, s_missing);
        }
        if (std::abs(share) > r.tolerance) {
            r.verdict = Verdict::fail;
            r.reason = "on the " + std::to_string(samples.size()) + " pixels lit by the diffuse term of " + light_label(scene, i) +
                       fmt(" alone, at distances %.3g to %.3g from it,", samples.front().distance, samples.back().distance) +
                       fmt(" your image's ratio to phongref's goes as d^%.3f where a missing attenuation gives d^%.3f", slope, s_missing) +
                       fmt(" (%.2f of that slope, allowed +- %.2g)", share, r.tolerance);
        }
    }
    if (!any) {
        r.reason = "no light with a diffuse term is attenuated";
        return r;
    }
    if (failed_on_image) return r;
    if (worst < 0) {
        r.reason = unmeasured.empty() ? "phongref's render determines no attenuated light's law here" : unmeasured.front();
        return r;
    }
    if (r.verdict != Verdict::fail) r.verdict = Verdict::pass;
    return r;
}

// ---- highlights ---------------------------------------------------------------------------------

// A highlight as a blob of a specular image, measured with one operator on both images so that
// the same pixels give the same figures: within a disc around phongref's peak, the centre is the
// centroid of the values above half the disc's maximum (weights value - max / 2) and the width
// the root-mean-square radius of the values above a tenth of it, times 2 sqrt(2 ln 2) / sqrt(2),
// which for a Gaussian lobe is its FWHM. Clipped highlights (an 8-bit PNG saturates) are clipped
// the same way in both, since both are taken from what the encoding can show. Unlike a
// three-pixel peak fit, the centroid of a broad, flat lobe does not hop with the quantisation.
struct Blob {
    bool found = false;
    double x = 0, y = 0, peak = 0, width = 0;
    int core_pixels = 0;   // pixels above half the maximum
    bool cut = false;      // the core touches the disc's rim or a pixel off the surface
    int infinite = 0;      // usable pixels of the disc whose value is not finite: then nothing is measured
};

// usable: surface pixels whose ambient + diffuse range is at most `noise` (a twentieth of the
// highlight's peak): elsewhere a shift of a pixel alone could move the estimate by more.
// pad: how close (px) a core pixel may come to the rim or an unusable pixel before the blob is
// cut. phongref's highlights are kept only with 2 px clear, so that the same lobe moved by the
// pixel the band forgives still has 1 px clear: a student's is measured with pad 1.
Blob measure_blob(const Image& e, const Image& surface, const Image& ad_range, double noise, double cx, double cy,
                  double radius, int pad = 2) {
    Blob b;
    const int x0 = std::max(0, int(cx - radius)), x1 = std::min(e.width() - 1, int(cx + radius));
    const int y0 = std::max(0, int(cy - radius)), y1 = std::min(e.height() - 1, int(cy + radius));
    if (x0 > x1 || y0 > y1) return b;
    const int ww = x1 - x0 + 1, wh = y1 - y0 + 1;
    auto usable = [&](int x, int y) {
        return std::hypot(x + 0.5 - cx, y + 0.5 - cy) <= radius && surface.at(x, y) != 0 && ad_range.at(x, y) <= noise;
    };
    PixelXY top;
    for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
            if (!usable(x, y)) continue;
            if (!std::isfinite(e.at(x, y))) ++b.infinite;
            else if (e.at(x, y) > b.peak) b.peak = e.at(x, y), top = {x, y};
        }
    // An infinite value has no centroid or width (inf - inf weights): the blob is not measured.
    if (b.infinite > 0 || !(b.peak > 0)) return b;
    b.found = true;
    // The lobe is the 8-connected region around the brightest pixel above a level, so that
    // another highlight or an edge's residue elsewhere in the disc does not join it.
    auto region = [&](double level) {
        std::vector<uint8_t> in(size_t(ww) * wh, 0);
        std::vector<PixelXY> stack = {top};
        in[size_t(top.y - y0) * ww + (top.x - x0)] = 1;
        std::vector<PixelXY> out;
        while (!stack.empty()) {
            const PixelXY p = stack.back();
            stack.pop_back();
            out.push_back(p);
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int x = p.x + dx, y = p.y + dy;
                    if (x < x0 || x > x1 || y < y0 || y > y1) continue;
                    uint8_t& seen = in[size_t(y - y0) * ww + (x - x0)];
                    if (seen || !usable(x, y) || e.at(x, y) < level) continue;
                    seen = 1;
                    stack.push_back({x, y});
                }
        }
        return out;
    };
    double w_sum = 0, wx = 0, wy = 0;
    for (const PixelXY& p : region(0.5 * b.peak)) {
        // Cut: a core pixel within 2 px of the rim or of an unusable pixel, so that the same
        // lobe moved by a pixel could lose part of its core there.
        if (std::hypot(p.x + 0.5 - cx, p.y + 0.5 - cy) > radius - (pad + 0.5)) b.cut = true;
        for (int dy = -pad; dy <= pad && !b.cut; ++dy)
            for (int dx = -pad; dx <= pad && !b.cut; ++dx) {
                const int x = p.x + dx, y = p.y + dy;
                if (x >= 0 && y >= 0 && x < e.width() && y < e.height() && !usable(x, y)) b.cut = true;
            }
        const double w = e.at(p.x, p.y) - 0.5 * b.peak;
        w_sum += w, wx += w * (p.x + 0.5), wy += w * (p.y + 0.5);
        ++b.core_pixels;
    }
    if (w_sum > 0) b.x = wx / w_sum, b.y = wy / w_sum;
    else b.x = top.x + 0.5, b.y = top.y + 0.5;
    double m_sum = 0, r2 = 0;
    for (const PixelXY& p : region(0.1 * b.peak)) {
        const double w = e.at(p.x, p.y) - 0.1 * b.peak;
        m_sum += w;
        r2 += w * ((p.x + 0.5 - b.x) * (p.x + 0.5 - b.x) + (p.y + 0.5 - b.y) * (p.y + 0.5 - b.y));
    }
    // For a 2-D Gaussian sigma^2 = r2 / 2 and FWHM = 2 sqrt(2 ln 2) sigma (the weights' offset of
    // a tenth of the peak narrows both images' figure alike).
    b.width = m_sum > 0 ? 2 * std::sqrt(2 * std::log(2.0)) * std::sqrt(r2 / m_sum / 2) : 0;
    return b;
}

struct HighlightMatch {
    size_t light;
    Blob ref, student;
    double distance = 0;
    double radius = 0;  // of the disc both were measured in
};

// Here, not in Student: its vector<HighlightMatch> member's constructor needs the complete type
// (Clang refuses it where HighlightMatch is only declared; GCC happens to defer it).
Student::Student(const SceneReference& r, const Image& image) : ref(r), s(image) {}

// Fewer pixels above half maximum than this and the centroid rests on a handful of quantised
// values: the blob is not resolved.
constexpr int kMinCorePixels = 12;  // a disc of about 4 px across

// phongref's highlights of each light: local maxima of its specular term's luminance of at least
// a tenth of the light's brightest (at most four per light), each measured in the reference's
// and the student's specular estimate (the image less phongref's ambient and diffuse terms, from
// what the encoding shows) in a disc of radius max(8 px, 3 x its width) around the maximum.
// The specular-model fit's pixels: on the surface, where either model's highlight reaches 2% of
// the brighter peak, not clipped, and where a shift moves ambient + diffuse by at most 2% of it.
void find_model_rows(SceneReference& ref) {
    if (ref.specular_swapped.size() == 0) return;
    const Image sp = luminance_image(ref.render.passes.specular);
    const Image sw = luminance_image(ref.specular_swapped);
    float peak = 0;
    for (size_t k = 0; k < sp.size(); ++k) peak = std::max({peak, sp.data()[k], sw.data()[k]});
    ref.model_peak = peak;
    for (int y = 1; y + 1 < sp.height(); ++y)
        for (int x = 1; x + 1 < sp.width(); ++x) {
            if (ref.surface.at(x, y) == 0 || std::max(sp.at(x, y), sw.at(x, y)) < 0.02 * peak) continue;
            if (clipped(ref.render.color, x, y, ref.encoding)) continue;
            if (ref.ambient_diffuse_range.at(x, y) > 0.02 * peak) continue;
            ref.model_rows.push_back({x, y, sw.at(x, y) - sp.at(x, y), 0.5f * (sp.at(x + 1, y) - sp.at(x - 1, y)),
                                      0.5f * (sp.at(x, y + 1) - sp.at(x, y - 1)), sp.at(x, y),
                                      float(quantisation(luminance(ref.render.color, x, y), ref.encoding))});
        }
}

// The highlights' pixels (specular at least 2% of the peak) and 2 px around them, so that a
// highlight moved by a pixel keeps its energy inside. Pixels that cannot be used (off the
// surface, clipped, or where a shift alone moves ambient + diffuse by more than 2% of the peak)
// are not left out one by one, which would cut the energy unevenly: if they hold more than 5% of
// the specular energy (term_colours adds the student's clipped pixels), the hue is not measured.
void find_hue_pixels(SceneReference& ref) {
    const RenderPasses& p = ref.render.passes;
    float peak = 0;
    for (size_t k = 0; k < p.specular.size(); ++k) peak = std::max(peak, p.specular.data()[k]);
    ref.hue_peak = peak;
    const int w = p.specular.width(), h = p.specular.height();
    Image region(w, h, 1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            if (luminance(p.specular, x, y) < 0.02 * peak) continue;
            for (int dy = -2; dy <= 2; ++dy)
                for (int dx = -2; dx <= 2; ++dx) region.at(std::clamp(x + dx, 0, w - 1), std::clamp(y + dy, 0, h - 1)) = 1;
        }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            if (region.at(x, y) == 0) continue;
            const double ys = luminance(p.specular, x, y);
            ref.hue_energy += ys;
            if (ref.surface.at(x, y) == 0 || clipped(ref.render.color, x, y, ref.encoding) || ref.ambient_diffuse_range.at(x, y) > 0.02 * peak)
                ref.hue_unusable += ys;
            else
                ref.hue_pixels.push_back({x, y, {float(quantisation(ref.render.color.at(x, y, 0), ref.encoding)),
                                                 float(quantisation(ref.render.color.at(x, y, 1), ref.encoding)),
                                                 float(quantisation(ref.render.color.at(x, y, 2), ref.encoding))}});
        }
}

void find_highlights(SceneReference& ref) {
    const Scene& scene = ref.scene->scene;
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        if (!light_has_specular(scene, i)) continue;
        const Image sp = luminance_image(ref.render.passes.specular_light[i]);
        float peak = 0;
        for (size_t k = 0; k < sp.size(); ++k)
            if (ref.surface.data()[k] != 0) peak = std::max(peak, sp.data()[k]);
        if (!(peak > 20 * quantisation(0.5, ref.encoding))) {
            ref.highlight_notes.push_back(light_label(scene, i) + ": its highlight is too faint to locate");
            continue;
        }
        const std::vector<PixelXY> maxima = local_maxima(sp, 0, 0.1 * peak, 4, &ref.surface);
        for (size_t m = 0; m < maxima.size() && m < 4; ++m) {
            const double cx = maxima[m].x + 0.5, cy = maxima[m].y + 0.5;
            // The lobe's own width first, on the light's pass, to size the disc.
            const Blob probe = measure_blob(sp, ref.surface, ref.ambient_diffuse_range, INFINITY, cx, cy, 16);
            const double radius = std::max(8.0, 3 * probe.width);
            const double noise = 0.05 * probe.peak;
            const Blob b = measure_blob(ref.specular_estimate_lum, ref.surface, ref.ambient_diffuse_range, noise, cx, cy, radius);
            if (b.core_pixels < kMinCorePixels) {
                ref.highlight_notes.push_back(light_label(scene, i) + ": the highlight covers fewer than " + std::to_string(kMinCorePixels) + " pixels");
                continue;
            }
            if (b.cut) {
                ref.highlight_notes.push_back(light_label(scene, i) + ": the highlight is cut by a silhouette, the terminator or an edge of the diffuse term");
                continue;
            }
            ref.highlights.push_back({i, cx, cy, radius, noise, b.x, b.y, b.peak, b.width});
        }
    }
}

std::vector<HighlightMatch> match_highlights(const SceneReference& ref, const Image& s, std::vector<std::string>& why) {
    why = ref.highlight_notes;
    if (ref.highlights.empty()) return {};
    // The specular estimate where measure_blob reads it: in each disc's bounding box.
    Image e = Image::uninitialized(s.width(), s.height(), 1);
    for (const SceneReference::Highlight& rh : ref.highlights) {
        const int x0 = std::max(0, int(rh.cx - rh.radius)), x1 = std::min(e.width() - 1, int(rh.cx + rh.radius));
        const int y0 = std::max(0, int(rh.cy - rh.radius)), y1 = std::min(e.height() - 1, int(rh.cy + rh.radius));
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) e.at(x, y) = float(luminance(s, x, y) - ref.ambient_diffuse_lum.at(x, y));
    }
    std::vector<HighlightMatch> out;
    for (const SceneReference::Highlight& rh : ref.highlights) {
        HighlightMatch h;
        h.light = rh.light;
        h.radius = rh.radius;
        h.ref.found = true;
        h.ref.x = rh.x, h.ref.y = rh.y, h.ref.peak = rh.peak, h.ref.width = rh.width;
        h.student = measure_blob(e, ref.surface, ref.ambient_diffuse_range, rh.noise, rh.cx, rh.cy, rh.radius, 1);
        // A quarter of phongref's peak: a highlight that dim is not the student's version of it.
        if (h.student.found && h.student.peak >= 0.25 * h.ref.peak)
            h.distance = std::hypot(h.student.x - h.ref.x, h.student.y - h.ref.y);
        else
            h.student.found = false;
        out.push_back(h);
    }
    return out;
}

const std::vector<HighlightMatch>& matches_of(Student& st, std::vector<std::string>& why) {
    if (!st.matched) st.matches = match_highlights(st.ref, st.s, st.match_notes), st.matched = true;
    why = st.match_notes;
    return st.matches;
}

// What was looked for where a highlight of phongref's has none of the student's (or where the
// student's image is infinite in its disc, which has no centre or width).
std::string missing_highlight(const SceneReference& ref, const HighlightMatch& h) {
    if (h.student.infinite > 0)
        return "your image is infinite at " + std::to_string(h.student.infinite) + (h.student.infinite == 1 ? " pixel" : " pixels") +
               fmt(" within %.0f px of the highlight of ", h.radius) + light_label(ref.scene->scene, h.light) +
               fmt(" at (%.1f, %.1f), where a highlight's centre and width cannot be measured", h.ref.x, h.ref.y);
    return "your image has no highlight of at least a quarter of phongref's peak (" + fmt("%.3g", 0.25 * h.ref.peak) +
           fmt(" in luminance) within %.0f px of the highlight of ", h.radius) + light_label(ref.scene->scene, h.light) +
           fmt(" at (%.1f, %.1f)", h.ref.x, h.ref.y);
}

CriterionResult highlight_position(Student& st, CriterionResult r) {
    const SceneReference& ref = st.ref;
    std::vector<std::string> why;
    const std::vector<HighlightMatch>& matches = matches_of(st, why);
    if (matches.empty()) {
        r.reason = why.empty() ? "the scene has no highlight" : why.front();
        return r;
    }
    r.verdict = Verdict::pass;
    r.figure = 0;
    for (const HighlightMatch& h : matches) {
        const std::string where = light_label(ref.scene->scene, h.light) + fmt(" at (%.1f, %.1f)", h.ref.x, h.ref.y);
        if (!h.student.found) {
            r.verdict = Verdict::fail;
            r.figure = INFINITY;
            r.detail = where + (h.student.infinite > 0 ? ": your image is infinite near it" : ": no highlight found near it");
            r.reason = missing_highlight(ref, h);
            continue;
        }
        if (h.distance > r.figure) {
            r.figure = h.distance;
            r.detail = where + fmt(": yours is %.2f px away (allowed %.2g px)", h.distance, r.tolerance);
        }
        if (h.distance > r.tolerance) {
            r.verdict = Verdict::fail;
            r.reason = "your highlight of " + light_label(ref.scene->scene, h.light) + fmt(" is centred at (%.1f, %.1f),", h.student.x, h.student.y) +
                       fmt(" %.1f px from phongref's at (%.1f, ", h.distance, h.ref.x) + fmt("%.1f) (allowed %.2g px)", h.ref.y, r.tolerance);
        }
    }
    return r;
}

CriterionResult highlight_size(Student& st, CriterionResult r) {
    const SceneReference& ref = st.ref;
    const Scene& scene = ref.scene->scene;
    std::vector<std::string> why;
    const std::vector<HighlightMatch>& matches = matches_of(st, why);
    double worst = -1;
    r.verdict = Verdict::pass;
    bool any = false;  // a highlight phongref's render can measure the width of
    for (const HighlightMatch& h : matches) {
        if (h.ref.width < kMinResolvedFwhmPx) {
            why.push_back(light_label(scene, h.light) + fmt(": the highlight is %.1f px wide, too narrow to measure", h.ref.width));
            continue;
        }
        any = true;
        // phongref's highlight can be measured here: a student's that is missing or cut is
        // what prevents the measurement, and fails it.
        const std::string where = light_label(scene, h.light) + fmt(" at (%.1f, %.1f)", h.ref.x, h.ref.y);
        if (!h.student.found || h.student.cut) {
            r.verdict = Verdict::fail;
            r.figure = INFINITY;
            worst = INFINITY;
            r.detail = where + (h.student.found       ? ": your highlight is cut, its width not measured"
                                : h.student.infinite ? ": your image is infinite near it"
                                                     : ": no highlight found near it");
            r.reason = h.student.found ? "the core of your highlight near " + where +
                                             " (above half its peak) reaches within 1 px of a silhouette, an edge of the diffuse term or the rim of the" +
                                             fmt(" %.0f px disc it is measured in, so its width cannot be measured", h.radius)
                                       : missing_highlight(ref, h) + (h.student.infinite > 0 ? "" : ", so its width cannot be measured");
            continue;
        }
        const double rel = h.student.width / h.ref.width - 1;
        if (std::abs(rel) > worst) {
            worst = std::abs(rel);
            r.figure = rel;
            r.detail = light_label(scene, h.light) + fmt(": width %.2f px against phongref's %.2f px", h.student.width, h.ref.width) +
                       fmt(" (%+.1f%%, allowed +-%.0f%%)", 100 * rel, 100 * r.tolerance);
        }
        if (std::abs(rel) > r.tolerance)
            r.verdict = Verdict::fail, r.reason = "your highlight near " + where + fmt(" is %.2f px wide (half-maximum width)", h.student.width) +
                                                  fmt(" against phongref's %.2f px", h.ref.width) +
                                                  fmt(" (%+.0f%%, allowed +-%.0f%%)", 100 * rel, 100 * r.tolerance);
    }
    if (!any) {
        r.verdict = Verdict::not_measurable;
        r.reason = !why.empty() ? why.front() : "the scene has no highlight";
    }
    return r;
}

// ---- ambient ------------------------------------------------------------------------------------

// Pixels no light reaches (no diffuse or specular there or at any neighbour): what is left is
// ke + ka La. Per channel, the median difference from phongref's.
std::vector<PixelXYValue> dark_pixels(const SceneReference& ref) {
    const RenderPasses& p = ref.render.passes;
    const int w = ref.surface.width(), h = ref.surface.height();
    std::vector<PixelXYValue> out;
    for (int y = 1; y + 1 < h; ++y)
        for (int x = 1; x + 1 < w; ++x) {
            if (ref.surface.at(x, y) == 0) continue;
            bool dark = true;
            for (int dy = -1; dy <= 1 && dark; ++dy)
                for (int dx = -1; dx <= 1 && dark; ++dx)
                    for (int c = 0; c < 3; ++c)
                        if (p.diffuse.at(x + dx, y + dy, c) != 0 || p.specular.at(x + dx, y + dy, c) != 0) dark = false;
            if (dark) out.push_back({x, y});
        }
    return out;
}

CriterionResult ambient(Student& st, CriterionResult r) {
    const SceneReference& ref = st.ref;
    const Image& s = st.s;
    std::vector<double> diff[3];
    double level[3] = {0, 0, 0};
    for (const PixelXYValue& q : ref.dark_pixels)
        for (int c = 0; c < 3; ++c) {
            diff[c].push_back(s.at(q.x, q.y, c) - ref.shown.at(q.x, q.y, c));
            level[c] += ref.shown.at(q.x, q.y, c);
        }
    if (int(diff[0].size()) < kMinSamples) {
        r.reason = std::to_string(diff[0].size()) + " pixels are reached by no light (needs " + std::to_string(kMinSamples) + ")";
        return r;
    }
    r.verdict = Verdict::pass;
    double worst = -1;
    static const char* names[3] = {"red", "green", "blue"};
    for (int c = 0; c < 3; ++c) {
        const double mean_level = level[c] / double(diff[c].size());
        const double d = median(diff[c]);
        const double allowed = r.tolerance * mean_level + 2 * quantisation(mean_level, ref.encoding);
        const double share = std::abs(d) / allowed;
        if (share > worst) {
            worst = share;
            r.figure = mean_level > 0 ? d / mean_level : d;
            r.detail = std::string(names[c]) + fmt(": unlit level %.4g against phongref's %.4g", mean_level + d, mean_level);
        }
        if (share > 1) {
            r.verdict = Verdict::fail;
            r.reason = "on the " + std::to_string(diff[c].size()) + " pixels no light's diffuse or specular term reaches, your " + names[c] +
                       fmt(" level is %.4g against phongref's %.4g", mean_level + d, mean_level) +
                       fmt(" (median difference %+.3g, allowed +- %.3g)", d, allowed);
        }
    }
    return r;
}

// ---- Phong against Blinn-Phong ------------------------------------------------------------------

// Least squares of the student's specular residual on the step to the other model and on the
// gradient of phongref's specular term: E - Sp = t (Sp' - Sp) + sx dSp/dx + sy dSp/dy. t = 0 is the
// model asked for, t = 1 the other one; the gradient terms take up a shift of the image so that
// it does not pass for a model.
CriterionResult specular_model(Student& st, CriterionResult r) {
    const SceneReference& ref = st.ref;
    const Image& s = st.s;
    if (ref.specular_swapped.size() == 0) {
        r.reason = "the scene has no specular term";
        return r;
    }
    double A[3][3] = {}, b[3] = {};
    int64_t n = 0;
    double q2 = 0;
    const float peak = ref.model_peak;
    for (const SceneReference::ModelRow& m : ref.model_rows) {
        if (clipped(s, m.x, m.y, ref.encoding)) continue;
        const double row[3] = {m.step, m.dx, m.dy};
        const double yv = luminance(s, m.x, m.y) - ref.ambient_diffuse_lum.at(m.x, m.y) - m.specular;
        for (int u = 0; u < 3; ++u) {
            b[u] += row[u] * yv;
            for (int v = 0; v < 3; ++v) A[u][v] += row[u] * row[v];
        }
        q2 += double(m.q) * m.q;
        ++n;
    }
    if (n < kMinSamples || A[0][0] <= 0) {
        r.reason = std::to_string(n) + " of the highlights' " + std::to_string(ref.model_rows.size()) + " pixels are usable (needs " +
                   std::to_string(kMinSamples) + ")";
        return r;
    }
    const double det = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
                       A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
    if (!(std::abs(det) > 0)) {
        r.reason = "on the " + std::to_string(n) + " pixels of the highlights, the two models' highlights differ only by a shift";
        return r;
    }
    const double inv00 = (A[1][1] * A[2][2] - A[1][2] * A[2][1]) / det;
    const double inv01 = (A[0][2] * A[2][1] - A[0][1] * A[2][2]) / det;
    const double inv02 = (A[0][1] * A[1][2] - A[0][2] * A[1][1]) / det;
    const double t = inv00 * b[0] + inv01 * b[1] + inv02 * b[2];
    // Its error from the quantisation noise alone, and from a 1% misfit of the lobe (tessellation,
    // another rasteriser's interpolation), whichever is larger.
    const double sigma = std::max(std::sqrt(q2 / double(n)), 0.01 * peak / 4);
    const double se = sigma * std::sqrt(std::max(inv00, 0.0));
    // The two models must differ by 4 errors at the tolerance's share of the way.
    if (!(se * 4 <= std::min(r.tolerance, 1 - r.tolerance))) {
        r.reason = fmt("the scene's two specular models differ too little to tell apart (error of the share %.2g)", se);
        return r;
    }
    const Scene& scene = ref.scene->scene;
    bool blinn = false;
    for (const Object& o : scene.objects) blinn = blinn || scene.materials[size_t(o.material)].model == SpecularModel::blinn_phong;
    const char* asked = blinn ? "Blinn-Phong (n.h)" : "Phong (r.v)";
    const char* other = blinn ? "Phong (r.v)" : "Blinn-Phong (n.h)";
    r.figure = t;
    r.detail = fmt("%.2f of the way from ", t) + std::string(asked) + " to " + other + fmt(" (+- %.2f)", se);
    r.verdict = t <= r.tolerance ? Verdict::pass : Verdict::fail;
    if (r.verdict == Verdict::fail)
        r.reason = "on the " + std::to_string(n) + fmt(" pixels of the highlights, your specular term lies %.2f", t) +
                   fmt(" (+- %.2f) of the way from ", se) + asked + " to " + other + fmt(" (allowed %.2g)", r.tolerance);
    return r;
}

// ---- colours of the terms -----------------------------------------------------------------------

// Per channel: the diffuse gain (median of student / phongref over the diffuse-only pixels of
// every light) and the specular hue (each channel's integral over the highlights, over the
// channels' mean: shift-invariant, and independent of a wrong shininess).
CriterionResult term_colours(Student& st, CriterionResult r) {
    const SceneReference& ref = st.ref;
    const Image& s = st.s;
    const Scene& scene = ref.scene->scene;
    const RenderPasses& p = ref.render.passes;
    std::vector<double> gain[3];
    std::string diffuse_lights;  // the lights whose pixels the gains come from, for the feedback
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        if (!light_has_diffuse(scene, i)) continue;
        const std::vector<DiffuseSample>& samples = samples_of(st, i);
        if (!samples.empty()) diffuse_lights += (diffuse_lights.empty() ? "" : ", ") + light_label(scene, i);
        for (std::vector<double>& g : gain) g.reserve(g.size() + samples.size());
        for (const DiffuseSample& d : samples) {
            const SceneReference::DiffusePixel& q = ref.diffuse_pixels[i][d.index];
            for (int c = 0; c < 3; ++c)
                if (q.channels & (1 << c)) gain[c].push_back((s.at(d.x, d.y, c) - q.ambient_c[c]) / q.diffuse_c[c]);
        }
    }
    static const char* names[3] = {"red", "green", "blue"};
    bool measured = false;
    double worst = -1;
    r.verdict = Verdict::pass;
    for (int c = 0; c < 3; ++c) {
        if (int(gain[c].size()) < kMinSamples) continue;
        measured = true;
        const double g = median(gain[c]);
        if (std::abs(g - 1) > worst) {
            worst = std::abs(g - 1);
            r.figure = g - 1;
            r.detail = std::string("diffuse ") + names[c] + fmt(" %.3f x phongref's", g);
        }
        if (std::abs(g - 1) > r.tolerance) {
            r.verdict = Verdict::fail;
            r.reason = "on the " + std::to_string(gain[c].size()) + " pixels lit by one light's diffuse term alone (" + diffuse_lights +
                       "), your " + names[c] + fmt(" channel less phongref's ambient is %.3f x phongref's diffuse term", g) +
                       fmt(" (allowed 1 +- %.2g)", r.tolerance);
        }
    }
    double sum_e[3] = {}, sum_s[3] = {}, sum_q[3] = {};
    double peak = ref.hue_peak, unusable = ref.hue_unusable;
    const double energy = ref.hue_energy;
    for (const SceneReference::HuePixel& q : ref.hue_pixels) {
        if (clipped(s, q.x, q.y, ref.encoding)) {
            unusable += luminance(p.specular, q.x, q.y);
            continue;
        }
        for (int c = 0; c < 3; ++c) {
            const double a = p.ambient.at(q.x, q.y, c) + p.diffuse.at(q.x, q.y, c);
            sum_e[c] += s.at(q.x, q.y, c) - a, sum_s[c] += p.specular.at(q.x, q.y, c);
            sum_q[c] += q.q[c];
        }
    }
    if (unusable > 0.05 * energy) peak = 0;  // not measured
    const double mean_s = (sum_s[0] + sum_s[1] + sum_s[2]) / 3, mean_e = (sum_e[0] + sum_e[1] + sum_e[2]) / 3;
    const double q_all = (sum_q[0] + sum_q[1] + sum_q[2]) / 3;
    if (peak > 20 * quantisation(0.5, ref.encoding) && mean_e > 0 && mean_s > 0 && q_all <= 0.25 * r.tolerance * mean_s) {
        for (int c = 0; c < 3; ++c) {
            // A channel is measured where even quantisation errors all of one sign (their sum)
            // would move its share by at most a quarter of the tolerance.
            if (sum_s[c] < 0.05 * mean_s || sum_q[c] > 0.25 * r.tolerance * sum_s[c]) continue;
            measured = true;
            const double hue = (sum_e[c] / mean_e) / (sum_s[c] / mean_s);
            if (std::abs(hue - 1) > worst) {
                worst = std::abs(hue - 1);
                r.figure = hue - 1;
                r.detail = std::string("highlight ") + names[c] + fmt(" share %.3f x phongref's", hue);
            }
            if (std::abs(hue - 1) > r.tolerance) {
                r.verdict = Verdict::fail;
                r.reason = "over the " + std::to_string(ref.hue_pixels.size()) + " pixels of the highlights, " + names[c] +
                           fmt("'s share of your specular energy is %.3f x its share in phongref's", hue) +
                           fmt(" (allowed 1 +- %.2g)", r.tolerance);
            }
        }
    }
    if (!measured) {
        r.verdict = Verdict::not_measurable;
        size_t most = 0;
        for (const std::vector<double>& g : gain) most = std::max(most, g.size());
        std::string hue_why;
        if (!(energy > 0)) hue_why = "the scene has no highlight";
        else if (unusable > 0.05 * energy) hue_why = fmt("%.1f%% of their specular energy lies on unusable or clipped pixels (at most 5%%)", 100 * unusable / energy);
        else if (!(peak > 20 * quantisation(0.5, ref.encoding))) hue_why = fmt("their peak %.3g is under 20 quantisation steps", peak);
        else if (!(mean_e > 0)) hue_why = "over the " + std::to_string(ref.hue_pixels.size()) + fmt(" pixels of the highlights your image less phongref's ambient and diffuse averages %.3g, no specular energy", mean_e);
        else hue_why = fmt("their quantisation sums to %.2g of the specular energy (at most a quarter of the tolerance)", mean_s > 0 ? q_all / mean_s : INFINITY);
        r.reason = std::to_string(most) + " unclipped pixels carry one light's diffuse term alone (needs " + std::to_string(kMinSamples) +
                   "), and the highlights' colour is not measured: " + hue_why;
    }
    return r;
}

}  // namespace

const char* to_string(Verdict v) {
    switch (v) {
        case Verdict::pass: return "pass";
        case Verdict::fail: return "fail";
        case Verdict::not_measurable: return "not measurable";
    }
    return "?";
}

Image displayable(const Image& linear, Encoding encoding) {
    Image out = linear;
    if (encoding == Encoding::srgb_png)
        for (size_t i = 0; i < out.size(); ++i) out.data()[i] = std::clamp(out.data()[i], 0.0f, 1.0f);
    return out;
}

namespace {

// The 8-bit cells of quantisation(): edge[c] to edge[c + 1] read back as code c.
const std::array<double, 257>& srgb_cell_edges() {
    static const std::array<double, 257> edge = [] {
        std::array<double, 257> e{};
        e[0] = 0;
        e[256] = 1;
        for (int k = 1; k < 256; ++k) e[size_t(k)] = srgb_decode(float((k - 0.5) / 255));
        return e;
    }();
    return edge;
}

}  // namespace

double quantisation(double v, Encoding encoding) {
    if (encoding == Encoding::linear_exr) return std::abs(v) * 0x1p-11;
    // An image value v with 8-bit code c can be read back as anything in the cell of c.
    const auto& edge = srgb_cell_edges();
    const double c = std::clamp(v, 0.0, 1.0);
    const int code = srgb_encode_8bit(float(c));
    return std::max({edge[size_t(code) + 1] - c, c - edge[size_t(code)], 0.0});
}

namespace {

// v - quantisation(v) and v + quantisation(v), without computing the quantisation twice.
void widen(double v, Encoding encoding, float& lo, float& hi) {
    if (!std::isfinite(v)) {  // an infinity is its own band (excess_beyond_finite), NaN holds nothing
        lo = hi = float(v);
        return;
    }
    if (encoding == Encoding::linear_exr) {
        lo = float(v - std::abs(v) * 0x1p-11 - kBandSlack);
        hi = float(v + std::abs(v) * 0x1p-11 + kBandSlack);
        return;
    }
    const auto& edge = srgb_cell_edges();
    const double c = std::clamp(v, 0.0, 1.0);
    const int code = srgb_encode_8bit(float(c));
    const double q = std::max({edge[size_t(code) + 1] - c, c - edge[size_t(code)], 0.0});
    lo = float(v - q - kBandSlack);
    hi = float(v + q + kBandSlack);
}

}  // namespace

Band make_band(const Image& linear, Encoding encoding) {
    const Image shown = displayable(linear, encoding);
    const int w = shown.width(), h = shown.height();
    // Min and max over the 3 x 3 neighbourhood, separably: along rows, then along columns.
    Image row_lo = Image::uninitialized(w, h, 3), row_hi = Image::uninitialized(w, h, 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) {
                const float a = shown.at(std::max(x - 1, 0), y, c), b = shown.at(x, y, c), d = shown.at(std::min(x + 1, w - 1), y, c);
                row_lo.at(x, y, c) = std::min({a, b, d});
                row_hi.at(x, y, c) = std::max({a, b, d});
            }
    Band band{Image::uninitialized(w, h, 3), Image::uninitialized(w, h, 3)};
    for (int y = 0; y < h; ++y) {
        const int ya = std::max(y - 1, 0), yb = std::min(y + 1, h - 1);
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) {
                const float lo = std::min({row_lo.at(x, ya, c), row_lo.at(x, y, c), row_lo.at(x, yb, c)});
                const float hi = std::max({row_hi.at(x, ya, c), row_hi.at(x, y, c), row_hi.at(x, yb, c)});
                float unused;
                widen(lo, encoding, band.lo.at(x, y, c), unused);
                widen(hi, encoding, unused, band.hi.at(x, y, c));
            }
    }
    return band;
}

float excess_beyond_finite(float v, float lo, float hi) {
    if (std::isnan(v) || std::isnan(lo) || std::isnan(hi)) return INFINITY;
    if (std::isinf(v)) return (v > 0 ? hi == v : lo == v) ? 0.0f : INFINITY;
    return std::max({0.0f, lo - v, v - hi});  // a finite v beyond an infinite edge: infinitely far
}

Image band_excess(const Image& image, const Band& band) {
    Image out = Image::uninitialized(image.width(), image.height(), 1);
    for (size_t p = 0; p < out.size(); ++p) out.data()[p] = pixel_band_excess(image, band, p);
    return out;
}

int64_t count_outside_band(const Image& image, const Band& band, const Image& compared) {
    int64_t n = 0;
    for (size_t p = 0; p < compared.size(); ++p)
        if (compared.data()[p] != 0 && pixel_band_excess(image, band, p) > 0) ++n;
    return n;
}

void widen_band(Band& band, const Band& other) {
    for (size_t k = 0; k < band.lo.size(); ++k) {
        band.lo.data()[k] = std::min(band.lo.data()[k], other.lo.data()[k]);
        band.hi.data()[k] = std::max(band.hi.data()[k], other.hi.data()[k]);
    }
}

Band tolerance_band(const AssignmentScene& scene, const Mistakes& mistakes, Encoding encoding, const Image* one_sample,
                    Image* supersampled) {
    RenderOptions one;
    one.threads = 1;  // classes are graded in parallel over students and variants instead
    one.mistakes = mistakes;
    Band band = make_band(one_sample ? *one_sample : render(scene.scene, one).color, encoding);
    // A student who supersamples averages detail finer than a pixel (a glint, a thin part),
    // which can leave the range of the neighbours' point samples: 4 x 4 samples' values widen
    // the band too.
    RenderOptions aa = one;
    aa.aa = 4;
    Image aa_color = render(scene.scene, aa).color;
    widen_band(band, make_band(aa_color, encoding));
    if (supersampled) *supersampled = std::move(aa_color);
    // What another correct drawing of the scene shows (spheres as icospheres), at 1 sample.
    for (const Scene& alternative : scene.alternatives) widen_band(band, make_band(render(alternative, one).color, encoding));
    return band;
}

Image handed_in(const Image& linear, Encoding encoding) {
    Image out = linear;
    for (size_t i = 0; i < out.size(); ++i) {
        float& v = out.data()[i];
        if (encoding == Encoding::srgb_png) {
            v = srgb_decode_8bit(srgb_encode_8bit(v));
        } else if (std::isfinite(v) && v != 0) {
            int e;
            const double m = std::frexp(double(v), &e);  // |m| in [0.5, 1): 11 significant bits are m * 2^11
            v = float(std::ldexp(std::nearbyint(std::ldexp(m, 11)), e - 11));
        }
    }
    return out;
}

double outside_share(int64_t outside, int64_t compared) { return compared > 0 ? double(outside) / double(compared) : 0.0; }

double overall_tolerance(const std::vector<Criterion>& rubric) {
    for (const Criterion& c : rubric)
        if (c.kind == CriterionKind::overall) return c.tolerance;
    return default_tolerance(CriterionKind::overall);
}

double outliers_tolerance(const std::vector<Criterion>& rubric) {
    for (const Criterion& c : rubric)
        if (c.kind == CriterionKind::outliers) return c.tolerance;
    return default_tolerance(CriterionKind::outliers);
}

GrossCount count_gross(const Image& student, const Band& band, const Image& unresolved, const Image& compared, double widths) {
    GrossCount g;
    const size_t w = size_t(student.width()), h = size_t(student.height());
    for (size_t p = 0; p < compared.size(); ++p) {
        if (compared.data()[p] == 0 || on_frame(p, w, h)) continue;
        const float d = gross_widths(band, unresolved, student, p);
        if (!(d > 0)) continue;
        g.farthest = std::max(g.farthest, double(d));
        g.pixels += d > widths;
    }
    return g;
}

namespace {
CriterionResult measure_one(Student& st, const Criterion& criterion);

// SceneReference::unresolved: kBandSubSamples x |supersampled - one|, the largest over the
// channels and the 3 x 3 neighbourhood (the shift of up to a pixel the band forgives).
Image unresolved_detail(const Image& one, const Image& supersampled) {
    const int w = one.width(), h = one.height();
    Image d = Image::uninitialized(w, h, 1), out = Image::uninitialized(w, h, 1);
    for (size_t p = 0; p < d.size(); ++p) {
        float m = 0;
        for (size_t c = 3 * p; c < 3 * p + 3; ++c) {
            const float v = float(kBandSubSamples) * std::abs(supersampled.data()[c] - one.data()[c]);
            if (std::isfinite(v)) m = std::max(m, v);
        }
        d.data()[p] = m;
    }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            float m = 0;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) m = std::max(m, d.at(std::clamp(x + dx, 0, w - 1), std::clamp(y + dy, 0, h - 1)));
            out.at(x, y) = m;
        }
    return out;
}
}  // namespace

FullBand full_band(const AssignmentScene& scene, const Mistakes& mistakes, Encoding encoding, const Image& compared) {
    RenderOptions one;
    one.threads = 1;  // classes are graded in parallel over students and variants instead
    one.mistakes = mistakes;
    const Image color = render(scene.scene, one).color;
    FullBand f;
    Image supersampled;
    f.band = tolerance_band(scene, mistakes, encoding, &color, &supersampled);
    f.unresolved = unresolved_detail(displayable(color, encoding), displayable(supersampled, encoding));
    int64_t compared_pixels = 0;
    for (size_t p = 0; p < compared.size(); ++p) compared_pixels += compared.data()[p] != 0;
    // Sample positions the band's own renders (the centre, and 4 x 4) do not use: 2 x 2 puts
    // them at quarter pixels, 3 x 3 at thirds.
    for (int aa : {2, 3}) {
        RenderOptions o = one;
        o.aa = aa;
        const Image other = handed_in(render(scene.scene, o).color, encoding);
        f.sampling_share = std::max(f.sampling_share, outside_share(count_outside_band(other, f.band, compared), compared_pixels));
    }
    return f;
}

SceneReference make_reference(const AssignmentScene& scene, Encoding encoding, const std::vector<Criterion>& rubric) {
    SceneReference ref;
    ref.scene = &scene;
    ref.encoding = encoding;
    RenderOptions o;
    o.passes = true;
    o.per_light = true;
    o.threads = 1;  // the class is graded in parallel over scenes' students instead
    ref.render = render(scene.scene, o);
    ref.shown = displayable(ref.render.color, encoding);
    Image supersampled;
    ref.band = tolerance_band(scene, Mistakes{}, encoding, &ref.render.color, &supersampled);
    ref.unresolved = unresolved_detail(ref.shown, displayable(supersampled, encoding));
    const Image ids = object_id_image(scene.scene, 1);
    const int w = ids.width(), h = ids.height();
    ref.compared = Image(w, h, 1);
    ref.surface = Image(w, h, 1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float id = ids.at(x, y);
            bool same = true;
            for (int dy = -2; dy <= 2 && same; ++dy)
                for (int dx = -2; dx <= 2 && same; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
                    same = ids.at(xx, yy) == id && (id == 0 || ref.render.passes.coverage.at(xx, yy) >= kFullCoverage);
                }
            ref.compared.at(x, y) = same ? 1.0f : 0.0f;
            ref.surface.at(x, y) = same && id != 0 ? 1.0f : 0.0f;
        }
    // Folds of an object over itself (a depth kink) are silhouettes too.
    multiply_into(ref.surface, fold_mask(ref.render.passes.depth));
    multiply_into(ref.compared, fold_mask(ref.render.passes.depth));
    for (size_t k = 0; k < ref.compared.size(); ++k) ref.compared_pixels += ref.compared.data()[k] != 0;
    ref.positions = world_positions(scene.scene.camera, ref.render.passes.depth);
    {
        Image ad = ref.render.passes.ambient;
        for (size_t k = 0; k < ad.size(); ++k) ad.data()[k] += ref.render.passes.diffuse.data()[k];
        ref.ambient_diffuse_range = neighbourhood(luminance_image(ad), true);
        for (const Image& d : ref.render.passes.diffuse_light) ref.diffuse_range.push_back(neighbourhood(luminance_image(d), true));
        ref.specular_max = neighbourhood(luminance_image(ref.render.passes.specular), false);
        ref.ambient_diffuse_lum = luminance_image(ad);
        ref.specular_estimate_lum = luminance_image(specular_estimate(ref, ref.shown));
    }
    for (size_t i = 0; i < scene.scene.lights.size(); ++i) {
        // In order of n.l, the falloff's bins; by_distance gives the attenuation's order.
        auto pixels = diffuse_pixels(ref, i);
        std::stable_sort(pixels.begin(), pixels.end(), [](const auto& a, const auto& b) { return a.cos_theta < b.cos_theta; });
        std::vector<uint32_t> order(pixels.size());
        for (size_t k = 0; k < order.size(); ++k) order[k] = uint32_t(k);
        std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return pixels[a].distance < pixels[b].distance; });
        ref.diffuse_pixels.push_back(std::move(pixels));
        ref.diffuse_by_distance.push_back(std::move(order));
    }
    ref.dark_pixels = dark_pixels(ref);
    find_highlights(ref);
    find_model_rows(ref);
    find_hue_pixels(ref);
    bool specular = false;
    for (const Object& ob : scene.scene.objects)
        for (const Light& l : scene.scene.lights)
            specular = specular || !is_black(scene.scene.materials[size_t(ob.material)].ks * l.colours.Ls);
    if (specular) {
        RenderOptions s;
        s.passes = true;
        s.threads = 1;
        s.mistakes.add(Mistake::swapped_model);
        ref.specular_swapped = render(scene.scene, s).passes.specular;
    }
    if (!rubric.empty()) {
        const Image own = handed_in(ref.render.color, encoding);
        Student st{ref, own};
        std::vector<uint8_t> falloff_lights(scene.scene.lights.size(), 0), attenuation_lights(scene.scene.lights.size(), 0);
        st.fill_falloff = &falloff_lights;
        st.fill_attenuation = &attenuation_lights;
        for (const Criterion& c : rubric) ref.on_reference.push_back(measure_one(st, c));
        ref.falloff_lights = std::move(falloff_lights);
        ref.attenuation_lights = std::move(attenuation_lights);
    }
    return ref;
}

namespace {

// The reference's own result for a criterion of this kind and tolerance, or nullptr.
const CriterionResult* on_reference(const SceneReference& ref, const Criterion& c) {
    for (const CriterionResult& r : ref.on_reference)
        if (r.kind == c.kind && r.tolerance == c.tolerance) return &r;
    return nullptr;
}

CriterionResult measure_one(Student& st, const Criterion& criterion) {
    CriterionResult r;
    r.kind = criterion.kind;
    r.tolerance = criterion.tolerance;
    r.points = criterion.points;
    // Measurability is the scene's: what phongref's own render cannot be measured on is out of
    // every student's possible total, whatever their image.
    const CriterionResult* own = on_reference(st.ref, criterion);
    if (own && own->verdict == Verdict::not_measurable) {
        r.verdict = Verdict::not_measurable;
        r.reason = own->reason;
        return r;
    }
    switch (criterion.kind) {
        case CriterionKind::overall: r = overall(st, r); break;
        case CriterionKind::falloff: r = falloff(st, r); break;
        case CriterionKind::highlight_position: r = highlight_position(st, r); break;
        case CriterionKind::highlight_size: r = highlight_size(st, r); break;
        case CriterionKind::ambient: r = ambient(st, r); break;
        case CriterionKind::attenuation: r = attenuation(st, r); break;
        case CriterionKind::specular_model: r = specular_model(st, r); break;
        case CriterionKind::term_colours: r = term_colours(st, r); break;
        case CriterionKind::outliers: r = outliers(st, r); break;
    }
    if (own && r.verdict == Verdict::not_measurable) {
        // phongref's render can be measured here: the student's image is what prevents it.
        r.verdict = Verdict::fail;
        r.reason = unmeasurable_on_image(r.reason);
    }
    // The report's criterion table shows a failure's detail: a failure without a figure of its
    // own (an image that could not be measured) shows its reason there.
    if (r.verdict == Verdict::fail && r.detail.empty()) r.detail = r.reason;
    r.score = r.verdict == Verdict::pass ? r.points : 0;
    return r;
}

}  // namespace

CriterionResult measure_criterion(const SceneReference& ref, const Image& student, const Criterion& criterion) {
    Student st{ref, student};
    return measure_one(st, criterion);
}

std::vector<CriterionResult> measure_criteria(const SceneReference& ref, const Image& student, const std::vector<Criterion>& rubric,
                                              const StudentPass* pass) {
    Student st{ref, student};
    if (pass) st.outside_band = pass->outside_band;
    std::vector<CriterionResult> out;
    for (const Criterion& c : rubric) out.push_back(measure_one(st, c));
    return out;
}

const std::vector<std::array<uint8_t, 3>>& heat_palette() {
    static const std::vector<std::array<uint8_t, 3>> palette = [] {
        std::vector<std::array<uint8_t, 3>> p(256);
        for (int k = 0; k < 256; ++k) {
            const std::array<float, 3> c = heat_ramp(k / 255.0);
            for (int ch = 0; ch < 3; ++ch) p[size_t(k)][size_t(ch)] = uint8_t(srgb_encode_8bit(c[size_t(ch)]));
        }
        return p;
    }();
    return palette;
}

StudentPass student_pass(const SceneReference& ref, const Image& student, double heat_scale) {
    // The metrics are compare_images(student, ref.shown, 1/255, &ref.compared)'s, in the same
    // order of operations (tests/grade_test.cpp holds them equal), so that one pass over the
    // pixels also gives the band count and the heat map.
    StudentPass out;
    const int w = student.width(), h = student.height();
    const bool heat = heat_scale > 0;
    const size_t pixels = size_t(w) * size_t(h);
    if (heat) out.heat.resize(pixels);
    ImageMetrics& m = out.metrics;
    double sum_sq = 0;
    int64_t over = 0;
    const float* a = student.data();
    const float* b = ref.shown.data();
    for (size_t p = 0; p < pixels; ++p) {
        const bool compared = ref.compared.data()[p] != 0;
        double pixel_max = 0;
        for (size_t c = 0; c < 3; ++c) {
            const float va = a[3 * p + c], vb = b[3 * p + c];
            // compare.h's rule: equal values (infinities too) differ by 0, a non-finite one by inf.
            const double d = va == vb ? 0.0 : (std::isfinite(va) && std::isfinite(vb) ? std::fabs(double(va) - double(vb)) : INFINITY);
            if (compared) sum_sq += d * d;
            pixel_max = std::max(pixel_max, d);
        }
        if (heat) {
            double t = pixel_max * heat_scale;
            if (std::isnan(t)) t = 1.0;
            out.heat[p] = uint8_t(std::lround(std::clamp(t, 0.0, 1.0) * 255));
        }
        if (!compared) continue;
        if (m.pixels_compared == 0 || pixel_max > m.max_abs) {
            m.max_abs = pixel_max;
            m.worst_x = int(p % size_t(w));
            m.worst_y = int(p / size_t(w));
        }
        if (pixel_max > 1.0 / 255) ++over;
        ++m.pixels_compared;
        if (pixel_band_excess(student, ref.band, p) > 0) ++out.outside_band;
    }
    if (m.pixels_compared > 0) {
        const double mse = sum_sq / (double(m.pixels_compared) * 3);
        m.rmse = std::sqrt(mse);
        m.psnr = mse == 0.0 ? INFINITY : 10.0 * std::log10(1.0 / mse);
        m.share_over_threshold = double(over) / double(m.pixels_compared);
    }
    return out;
}

}  // namespace phongref
