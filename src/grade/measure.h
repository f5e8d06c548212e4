// The grading measurements: phongref's render of an assignment scene, prepared once per scene
// (term passes, the tolerance band, the masks), and each rubric criterion measured on a
// student's image against it. Every figure says when the image cannot determine it.
// docs/grading.md describes each criterion and tolerance. Not for: reading files or scoring a
// class (grade.h).
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "compare/compare.h"
#include "grade/assignment.h"
#include "render_api/render_types.h"

namespace phongref {

// The values a correct submission may take at each pixel: [lo, hi] per channel, linear. The
// reference's own value at the pixel and its 8 neighbours (a sub-pixel offset convention, a
// shift up to one pixel, supersampling and another rasteriser's coverage rule all give values
// in between), widened by half a quantisation step of the assignment's encoding and by the
// float slack kBandSlack. The correct render's band is the union of this band for 1 and for
// 4 x 4 samples per pixel.
struct Band {
    Image lo, hi;
};
// Float evaluation order, interpolation and powers differ between correct renderers by ~1e-6
// relative (tests/conformance_test.cpp measures phongref's against double); 1e-4 is still below
// the smallest 8-bit sRGB step above black (1/255/12.92 = 3.0e-4).
inline constexpr double kBandSlack = 1e-4;

// What a student's image can show of a linear value: clamped to [0, 1] for PNG.
Image displayable(const Image& linear, Encoding encoding);
// Half a quantisation step at linear value v: 8-bit sRGB for PNG, half-float (2^-11 relative)
// for EXR.
double quantisation(double v, Encoding encoding);
Band make_band(const Image& linear, Encoding encoding);
// band becomes the union of band and other, pixel by pixel.
void widen_band(Band& band, const Band& other);
// The tolerance band of phongref's render of the scene with `mistakes` injected (none: the
// correct render's band, SceneReference::band): make_band of 1 sample per pixel, of 4 x 4
// samples and of each alternative drawing of the scene at 1 sample, joined pixel by pixel.
// one_sample: the 1-sample colour of that render when the caller has it already.
// supersampled: when given, receives the 4 x 4-sample colour.
Band tolerance_band(const AssignmentScene& scene, const Mistakes& mistakes, Encoding encoding, const Image* one_sample = nullptr,
                    Image* supersampled = nullptr);
// What a correct student hands in of a linear render: the 8-bit sRGB codes of a PNG read back,
// or an EXR's half floats (11 significant bits).
Image handed_in(const Image& linear, Encoding encoding);
// How far v lies outside [lo, hi] where the plain difference cannot say (compare.h's rule: equal
// values, infinities too, differ by 0, a non-finite one by inf): an infinity lies inside only a
// band that reaches it, which only a render that draws that infinity next to the pixel has (the
// unnormalised half vector's power past float's range, docs/mistakes.md); NaN lies outside every
// band, and a band edge that is NaN holds nothing.
float excess_beyond_finite(float v, float lo, float hi);
// Per pixel, the largest distance of any channel of `image` outside the band (0 inside; a
// non-finite value as excess_beyond_finite says).
Image band_excess(const Image& image, const Band& band);
// The same at pixel index p (y * width + x) of a 3-channel image.
inline float pixel_band_excess(const Image& image, const Band& band, size_t p) {
    float e = 0;
    for (size_t c = 3 * p; c < 3 * p + 3; ++c) {
        const float v = image.data()[c], lo = band.lo.data()[c], hi = band.hi.data()[c];
        const float below = lo - v, above = v - hi;
        if (below <= 0 && above <= 0) continue;  // inside, all finite
        if (below - below == 0 && above - above == 0) {
            e = std::max(e, std::max(below, above));
            continue;
        }
        e = std::max(e, excess_beyond_finite(v, lo, hi));
    }
    return e;
}
// How many pixels where `compared` is not 0 have an excess above 0.
int64_t count_outside_band(const Image& image, const Band& band, const Image& compared);
// The overall criterion's figure and test: the share of the compared pixels outside a band (0
// when there are none), within the tolerance when at most it. The diagnosis's absolute test
// takes the same figure and test against a mistake variant's band (diagnose.h).
double outside_share(int64_t outside, int64_t compared);
inline bool within_overall(double share, double tolerance) { return share <= tolerance; }
// The rubric's overall tolerance, or the default one when the rubric has no overall criterion.
double overall_tolerance(const std::vector<Criterion>& rubric);
// The rubric's outliers tolerance (band widths), or the default one when it has no outliers
// criterion: the diagnosis holds a named variant to it as well (diagnose.h, explain()).
double outliers_tolerance(const std::vector<Criterion>& rubric);

// The band a mistake variant is held to when it would be named, the detail its samples leave
// unresolved (SceneReference::unresolved, of this variant's renders), and the share of the
// compared pixels that phongref's own renders of the variant at other sample positions (2 x 2
// and 3 x 3 ordered grids, as handed in) leave outside that band: what a student who made
// exactly this mistake, but samples differently, may leave outside it (diagnose.h, explain()).
struct FullBand {
    Band band;
    Image unresolved;
    double sampling_share = 0;
};
FullBand full_band(const AssignmentScene& scene, const Mistakes& mistakes, Encoding encoding, const Image& compared);

// The outliers criterion's measure against any band: the compared pixels away from the image's
// outermost ring that lie more than `widths` band widths outside `band` beyond `unresolved`
// (docs/grading.md, "outliers"), and the farthest compared pixel's distance in widths.
struct GrossCount {
    int64_t pixels = 0;
    double farthest = 0;
};
GrossCount count_gross(const Image& student, const Band& band, const Image& unresolved, const Image& compared, double widths);

enum class Verdict { pass, fail, not_measurable };
const char* to_string(Verdict v);

// Where a criterion's pixels lie: one 8-connected region's bounding box (inclusive), its pixel
// count and how far outside the band its farthest pixel is (8-bit steps for PNG, linear for EXR).
struct PixelRegion {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    int64_t pixels = 0;
    double outside = 0;
};

struct CriterionResult {
    CriterionKind kind = CriterionKind::overall;
    Verdict verdict = Verdict::not_measurable;
    double figure = 0;     // the measured value the verdict compares with the tolerance
    double tolerance = 0;
    double points = 0, score = 0;
    std::string detail;    // the figure in words ("exponent 0.71 against 1 +- 0.1")
    // not measurable: why; fail: what was measured, with its figure and where (which light,
    // which pixels), for the feedback. Never a guess at the cause: that is the diagnosis's.
    std::string reason;
    // outliers, when it fails: the largest regions of gross pixels, largest first (at most
    // kMaxOutlierRegions), for the feedback and the report page's overlay.
    std::vector<PixelRegion> regions;
};
inline constexpr size_t kMaxOutlierRegions = 5;
// The band's 4 x 4 samples per pixel: detail that one of them catches moves their average by
// 1/16 of its height, so a point sample elsewhere in the pixel may reach 16 times that
// difference (SceneReference::unresolved).
inline constexpr double kBandSubSamples = 16;


struct PixelXYValue {
    int x, y;
};

struct SceneReference {
    const AssignmentScene* scene = nullptr;
    Encoding encoding = Encoding::srgb_png;
    RenderResult render;   // colour and per-light passes
    Image shown;           // displayable(render.color)
    Band band;
    // 1 where a pixel and everything within 2 px show the same object (or all background):
    // the silhouette band a shift of one pixel plus an antialiased edge reaches is left out.
    Image compared;
    int64_t compared_pixels = 0;  // where compared is 1
    Image surface;         // compared and covered (an object, not the background)
    // Per pixel (1 channel), detail finer than the band's samples: the largest, over the pixel,
    // its 8 neighbours and the 3 channels, of kBandSubSamples x |4 x 4-sample average - 1 sample|
    // (displayable values). A glint narrower than a pixel (shininess in the thousands on a dense
    // mesh) or facets smaller than one (flat shading) that the pixel centres miss are sampled by
    // a student's other sample position up to about that far outside the band; the outliers
    // criterion allows it (docs/grading.md, "outliers"). The largest channel's, because a
    // channel clipped at 1 in both renders hides the detail the others show.
    Image unresolved;
    Image positions;       // world position per covered pixel (NaN elsewhere)
    Image specular_swapped;  // the specular pass with Phong and Blinn-Phong swapped; empty if no specular
    // How much a shift of up to one pixel can move a term at each pixel: the range (max - min)
    // of its luminance over the pixel and its 8 neighbours. Measurements that subtract phongref's
    // terms from the student's image use only pixels where that error is small against what
    // they measure (a spot cone's edge, a material boundary, a steep flank).
    Image ambient_diffuse_range;          // of ambient + diffuse
    std::vector<Image> diffuse_range;     // of each light's diffuse term
    Image specular_max;                   // the largest specular luminance over the 3 x 3
    // What the criteria use of the reference alone, formed once per scene (measure.cpp).
    struct DiffusePixel {
        int x, y;
        float cos_theta, diffuse, ambient, distance;  // n.l, luminances, distance to the light
        float ln_cos_theta, ln_distance;  // the bins' keys, for their geometric means
        float ambient_c[3] = {}, diffuse_c[3] = {};  // per channel: the ambient pass and the light's diffuse term
        uint8_t channels = 0;  // bit c: channel c's own term is at least 20 quantisation steps
    };
    std::vector<std::vector<DiffusePixel>> diffuse_pixels;  // per light: where its diffuse term is all there is, by n.l
    std::vector<std::vector<uint32_t>> diffuse_by_distance;  // per light: those pixels' indices by distance
    Image ambient_diffuse_lum;            // luminance of ambient + diffuse
    Image specular_estimate_lum;          // luminance of what the encoding shows less ambient + diffuse
    std::vector<PixelXYValue> dark_pixels;  // no light reaches the pixel or its neighbours
    struct Highlight {
        size_t light;
        double cx, cy, radius, noise;    // the disc measured in, and the usable pixels' bound
        double x, y, peak, width;        // phongref's blob in it
    };
    std::vector<Highlight> highlights;   // measurable ones
    std::vector<std::string> highlight_notes;  // why the others are not
    struct ModelRow {
        int x, y;
        float step, dx, dy, specular, q;  // Sp' - Sp, the gradient of Sp, Sp, the quantisation
    };
    std::vector<ModelRow> model_rows;    // the specular-model fit's pixels
    float model_peak = 0;
    struct HuePixel {
        int x, y;
        float q[3];  // quantisation per channel
    };
    std::vector<HuePixel> hue_pixels;    // the highlights' usable pixels
    double hue_energy = 0, hue_unusable = 0, hue_peak = 0;  // specular luminance in the region, of it unusable
    // The rubric measured on handed_in(render.color), phongref's own render as a student hands
    // it in: which criteria the scene can measure at all, the same for every student of it.
    // A criterion not measurable here is not measurable for anyone (its points leave everyone's
    // possible total); one measurable here that a student's image cannot be measured on fails.
    // Empty (make_reference without a rubric): each image decides for itself.
    std::vector<CriterionResult> on_reference;
    // Per light, 1 where phongref's own render (as above) determines the falloff's, and the
    // attenuation's, law: only those lights are measured on any student's image, and one of them
    // a student's image cannot be measured on fails (measure.cpp, kStudentUncertaintyFactor).
    std::vector<uint8_t> falloff_lights, attenuation_lights;
};

// rubric: the criteria whose measurability the reference decides (SceneReference::on_reference).
SceneReference make_reference(const AssignmentScene& scene, Encoding encoding, const std::vector<Criterion>& rubric = {});


// What a report shows of a student's image beside the criteria, from one pass over its pixels.
struct StudentPass {
    ImageMetrics metrics;          // compare_images(student, ref.shown, 1/255, &ref.compared)
    int64_t outside_band = 0;      // compared pixels outside ref.band (the overall criterion's count)
    std::vector<uint8_t> heat;     // per pixel round(255 t), heat_map's t at heat_scale; heat_palette() colours it
};
// heat_scale 0: no heat map (nothing is written to show it).
StudentPass student_pass(const SceneReference& ref, const Image& student, double heat_scale);
// heat_ramp at k / 255 for k = 0..255, as 8-bit sRGB: the palette of StudentPass::heat.
const std::vector<std::array<uint8_t, 3>>& heat_palette();

// The student's image as linear RGB of the assignment's size. measure_criteria measures a whole
// rubric, sharing what several criteria take from the image (and the band count of `pass`).
CriterionResult measure_criterion(const SceneReference& ref, const Image& student, const Criterion& criterion);
std::vector<CriterionResult> measure_criteria(const SceneReference& ref, const Image& student, const std::vector<Criterion>& rubric,
                                              const StudentPass* pass = nullptr);

}  // namespace phongref
