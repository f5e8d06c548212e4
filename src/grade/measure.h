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
#include "raster/render.h"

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
// Per pixel, the largest distance of any channel of `image` outside the band (0 inside; a
// non-finite value is infinitely far).
Image band_excess(const Image& image, const Band& band);
// The same at pixel index p (y * width + x) of a 3-channel image.
inline float pixel_band_excess(const Image& image, const Band& band, size_t p) {
    float e = 0;
    for (size_t c = 3 * p; c < 3 * p + 3; ++c) {
        const float v = image.data()[c];
        if (!(v - v == 0)) return INFINITY;  // NaN or infinite
        e = std::max({e, band.lo.data()[c] - v, v - band.hi.data()[c]});
    }
    return e;
}
// How many pixels where `compared` is not 0 have an excess above 0.
int64_t count_outside_band(const Image& image, const Band& band, const Image& compared);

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
};

SceneReference make_reference(const AssignmentScene& scene, Encoding encoding);

enum class Verdict { pass, fail, not_measurable };
const char* to_string(Verdict v);

struct CriterionResult {
    CriterionKind kind = CriterionKind::overall;
    Verdict verdict = Verdict::not_measurable;
    double figure = 0;     // the measured value the verdict compares with the tolerance
    double tolerance = 0;
    double points = 0, score = 0;
    std::string detail;    // the figure in words ("exponent 0.71 against 1 +- 0.1")
    std::string reason;    // not measurable: why; fail: what is wrong, for the feedback
};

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
