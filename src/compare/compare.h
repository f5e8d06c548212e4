// Image comparison for cross-validation (POV-Ray, Blender) and grading: error metrics, silhouette
// masks, the diffuse falloff law, highlight position and width, difference images.
// Not for: rendering (never includes the rasteriser) or printing; results come back in structs.
//
// Conventions used throughout:
// - Images hold linear values; nothing here decodes or encodes sRGB.
// - Continuous pixel coordinates: pixel (i, j) covers [i, i+1) x [j, j+1), its centre is at
//   (i + 0.5, j + 0.5), row 0 at the top (the rasteriser's sample position).
// - "channel" -1 means Rec. 709 luminance Y = 0.2126 R + 0.7152 G + 0.0722 B (ITU-R BT.709-6,
//   item 3.2, applied to linear values) for 3- or 4-channel images, channel 0 otherwise.
// - Functions taking two images of different shape where the signature returns no Expected throw
//   std::invalid_argument (a caller bug); check with same_shape() first when inputs come from files.
#pragma once
#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "image/image.h"
#include "scene/error.h"

namespace phongref {

bool same_shape(const Image& a, const Image& b);  // width, height and channels all equal

// ---- Error metrics ------------------------------------------------------------------------------

struct ImageMetrics {
    double rmse = 0;      // sqrt(mean over compared pixels and all channels of (a - b)^2)
    double max_abs = 0;   // largest |a - b| over compared pixels and channels
    double psnr = 0;      // 10 log10(1 / mse), peak 1.0; +infinity when the images are identical
    double share_over_threshold = 0;  // share of compared pixels with any channel |a - b| > threshold
    int64_t pixels_compared = 0;
    int worst_x = -1, worst_y = -1;  // pixel holding max_abs (first in scan order on ties)
};

// Compares linear values over all channels (idiff's rule for the share: a pixel fails when any
// channel differs by more than threshold). mask, if given, is 1-channel of the same width and
// height; pixels where it is 0 are excluded. A value pair where either is NaN or only one is
// infinite counts as an infinite difference (equal infinities count as equal). Errors: shapes
// differ, the mask's shape is wrong, or no pixel is left to compare (a metric over nothing would
// pass silently).
Expected<ImageMetrics> compare_images(const Image& a, const Image& b, double threshold,
                                      const Image* mask = nullptr);

// JSON has no infinity: non-finite psnr / rmse / max_abs are written as the strings "inf",
// "-inf" or "nan" and read back from them (nlohmann's default would write null).
void to_json(nlohmann::json& j, const ImageMetrics& m);
void from_json(const nlohmann::json& j, ImageMetrics& m);

// ---- Masks --------------------------------------------------------------------------------------

// A coverage value counts as fully covered at >= 1 - 1/512: an 8-bit 255 passes, 254 (an
// antialiased edge) does not; 1/512 is half an 8-bit step.
inline constexpr double kFullCoverage = 1.0 - 1.0 / 512.0;

// 1-channel mask, 1 where every pixel within Chebyshev distance erode_px (the pixel itself
// included, erode_px >= 0) is fully covered in both coverage_a and coverage_b, else 0. This drops
// silhouette pixels and the pixels where the two coverages disagree, plus an erode_px margin.
// Neighbours outside the image are ignored (the border is not a silhouette). Coverage is read
// from channel 0. Throws std::invalid_argument if the widths or heights differ.
Image silhouette_mask(const Image& coverage_a, const Image& coverage_b, int erode_px);

// ---- Diffuse falloff ----------------------------------------------------------------------------

// Below this cosine the log-space fit is dominated by noise: log(cos) -> -inf at the terminator,
// so an absolute error (16-bit quantisation 1.5e-5, tessellated normals) turns into a large
// log error with a large lever arm. At 0.05 a 16-bit step on kd = 0.7 is still < 5e-4 relative.
inline constexpr double kFalloffCosFloor = 0.05;

struct FalloffFit {
    double scale = 0;     // s in I = s * cos^e
    double exponent = 0;  // e (1 for Lambert; POV-Ray's brilliance otherwise)
    double max_rel_deviation = 0;  // max over samples of |I - s cos^e| / (s cos^e)
    double rms_rel_deviation = 0;  // root mean square of the same
    int samples = 0;
};

// Fits I = scale * cos_theta^exponent by least squares on ln I = ln scale + exponent ln cos over
// pixels with cos_theta > cos_floor and I > 0 (and mask != 0 if a mask is given). diffuse is read
// from `channel` (-1: luminance); cos_theta (n.l from the renderer's pass) and mask from channel 0.
// Errors: shapes differ, fewer than 2 samples, or all samples share one cosine.
Expected<FalloffFit> fit_falloff(const Image& diffuse, int channel, const Image& cos_theta,
                                 double cos_floor = kFalloffCosFloor, const Image* mask = nullptr);

struct ProfileDeviation {
    double max_rel_deviation = 0;  // max |a[i] - b[i]| / |b[i]| over compared samples
    int worst_index = -1;
    int samples_compared = 0;
};

// Compares profile a against the reference b, sample by sample, where |b[i]| > floor_fraction *
// max|b| (relative error is meaningless where the reference vanishes; 0.05 matches
// kFalloffCosFloor for a cosine profile). Throws std::invalid_argument if the sizes differ.
ProfileDeviation compare_profiles(const std::vector<double>& a, const std::vector<double>& b,
                                  double floor_fraction = 0.05);

// n samples (n >= 2: both end points included; n == 1: the start point) along the segment from
// (x0, y0) to (x1, y1) in continuous pixel coordinates, bilinearly interpolated between pixel
// centres, clamped to the edge pixels outside them. channel -1: luminance.
std::vector<double> sample_line(const Image& image, int channel, double x0, double y0, double x1,
                                double y1, int n);

// ---- Highlights ---------------------------------------------------------------------------------

struct Highlight {
    bool found = false;
    double x = 0, y = 0;  // sub-pixel centre, continuous pixel coordinates
    double peak = 0;      // fitted peak value (the log-parabola vertex), >= the brightest pixel
    double fwhm_x = 0, fwhm_y = 0;  // full width at half maximum along the row / column, pixels
    double fwhm = 0;                // sqrt(fwhm_x * fwhm_y)
    int pixels_above_half = 0;      // 4-connected pixels around the maximum with value >= peak / 2
    bool width_clipped = false;     // a half-max crossing was not found before the image border
};

// Local maxima (>= their 8 neighbours) with value >= min_peak, strongest first; a weaker maximum
// within min_separation_px (Euclidean, between pixel centres) of a stronger one is dropped.
//
// Sub-pixel centre: a 1D parabola through the logs of the maximum and its two neighbours, along x
// and along y. Log space because a Gaussian is exactly a parabola there (so the fit is exact for
// it) and a Phong lobe cos^n(a) ~ exp(-n a^2 / 2) is close to Gaussian near its peak; in linear
// space the same 3-point fit is biased towards the pixel centre. Falls back to the linear-value
// parabola when a neighbour is <= 0 or outside the image. Offsets are clamped to half a pixel.
// The vertex of ln(cos^n) = n ln(cos) does not depend on n. A flat (clipped) top has no vertex:
// the offset is then 0, so measure highlights on unclamped float images (EXR, not 8-bit PNG).
//
// Width: along the maximum's row (column), half of that row's (column's) fitted maximum, crossing
// located by linear interpolation between the samples on each side. For a separable peak such as
// a Gaussian this gives the true FWHM even when the row misses the centre. fwhm is the geometric
// mean: the diameter of the circle whose area equals the half-max ellipse (pi/4 fwhm_x fwhm_y);
// chosen over 2 sqrt(pixels_above_half / pi) because the pixel count is quantised by whole pixels.
std::vector<Highlight> find_highlights(const Image& specular, int channel, double min_peak,
                                       int min_separation_px);
// The strongest highlight, found = false if none reaches min_peak.
Highlight find_highlight(const Image& specular, int channel, double min_peak);

struct HighlightMatch {
    double distance_px = 0;     // between the two centres; +infinity if a has no partner
    double width_rel_diff = 0;  // (a.fwhm - b.fwhm) / b.fwhm, signed; NaN if no partner
    int index_a = -1, index_b = -1;
};

// Pairs highlights one to one, closest pairs first (greedy on distance). One entry per element
// of a, in a's order; entries without a partner (b ran out) have index_b = -1.
std::vector<HighlightMatch> match_highlights(const std::vector<Highlight>& a, const std::vector<Highlight>& b);

// ---- Difference images --------------------------------------------------------------------------

// |a - b| per channel, linear. Throws std::invalid_argument if the shapes differ.
Image abs_difference(const Image& a, const Image& b);

// 3-channel visualisation: t = clamp(scale * max over channels |a - b|, 0, 1) through the ramp
// black (0) -> blue (0.25) -> red (0.5) -> yellow (0.75) -> white (1), linear between stops.
// Values are in [0, 1]; write as PNG. Throws std::invalid_argument if the shapes differ.
Image heat_map(const Image& a, const Image& b, double scale);

}  // namespace phongref
