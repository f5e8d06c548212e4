// Image comparison for cross-validation (POV-Ray, Blender) and grading: error metrics, silhouette
// masks, difference images; the falloff law and highlights are in falloff.h and highlights.h.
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

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "image/image.h"
#include "base/error.h"

namespace phongref {

bool same_shape(const Image& a, const Image& b);  // width, height and channels all equal

// Channel `channel` of pixel (x, y), or its Rec. 709 luminance for channel -1 (channel 0 of a
// 1- or 2-channel image).
double channel_value(const Image& image, int x, int y, int channel);

// What one value of an image can be trusted to: |error| <= absolute + relative * |value|.
// A float image (a render, an EXR): half an ulp, relative 2^-24. A 16-bit PNG read back and
// divided by an exposure e: half a quantisation step, absolute 0.5 / (65535 e), on top.
struct Precision {
    double absolute = 0;
    double relative = 0x1p-24;
    double at(double value) const { return absolute + relative * (value < 0 ? -value : value); }
};
// The precision of a figure computed from two images' values: the errors add up.
inline Precision combine(Precision a, Precision b) { return {a.absolute + b.absolute, a.relative + b.relative}; }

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

// ---- Difference images --------------------------------------------------------------------------

// |a - b| per channel, linear. Throws std::invalid_argument if the shapes differ.
Image abs_difference(const Image& a, const Image& b);

// 3-channel visualisation: t = clamp(scale * max over channels |a - b|, 0, 1) through the ramp
// black (0) -> blue (0.25) -> red (0.5) -> yellow (0.75) -> white (1), linear between stops.
// Values are in [0, 1]; write as PNG. Throws std::invalid_argument if the shapes differ.
Image heat_map(const Image& a, const Image& b, double scale);
// The ramp of heat_map at t in [0, 1] (clamped; NaN gives white), linear RGB.
std::array<float, 3> heat_ramp(double t);

}  // namespace phongref
