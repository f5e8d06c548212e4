// Highlights as measurements: local maxima of a specular image, each located to sub-pixel
// precision with its width, and with a statement of whether the pixels at hand determine those
// figures. Not for: pairing a reference's highlights with another image's (crossval does that)
// or rendering.
//
// Conventions as in compare.h: continuous pixel coordinates with pixel (i, j) centred at
// (i + 0.5, j + 0.5), row 0 at the top; channel -1 is Rec. 709 luminance.
#pragma once
#include <string>
#include <vector>

#include "compare/compare.h"
#include "image/image.h"

namespace phongref {

struct PixelXY {
    int x = -1, y = -1;
    friend bool operator==(const PixelXY&, const PixelXY&) = default;
};

// Pixels whose value is >= every 8-neighbour inside `region` (1-channel, nonzero = usable;
// nullptr: the whole image) and >= min_value, themselves inside the region, strongest first
// (ties in scan order); a maximum within min_separation_px (Euclidean) of a stronger one is
// dropped.
std::vector<PixelXY> local_maxima(const Image& image, int channel, double min_value, double min_separation_px,
                                  const Image* region = nullptr);

struct PeakFit {
    PixelXY pixel;            // the brightest pixel the fit starts from
    double x = 0, y = 0;      // sub-pixel centre
    double peak = 0;          // fitted value at the centre (the log-parabola vertices, >= the pixel)
    double position_uncertainty_px = 0;  // largest move of the centre under the images' precision
    bool position_determined = false;
    std::string position_reason;  // why not (empty when determined)
    double fwhm_x = 0, fwhm_y = 0;  // full width at half maximum along the row and the column
    double fwhm = 0;                // sqrt(fwhm_x fwhm_y): the diameter of the equal-area circle
    bool width_determined = false;
    std::string width_reason;
};

// Below this the half-maximum width spans fewer than two samples per axis: one sample per
// pixel then does not resolve it (linear interpolation of the crossings errs by up to ~10%
// for a 1 px Gaussian, and by an amount that depends on where the peak falls in its pixel).
inline constexpr double kMinResolvedFwhmPx = 2.0;

// The neighbours of a determined peak's brightest pixel reach at least this share of it along
// both axes. A smooth lobe that narrow (a Gaussian of FWHM 1.2 px) is still sampled by three
// pixels, and the fitted vertex then exceeds the brightest sample by at most a factor
// exp(ln(8) / 4) = 1.68; a lobe cut by an edge (a neighbour near 0) could put it anywhere, which
// is how a fitted peak of 3.9 came from samples no brighter than 0.05.
inline constexpr double kMinNeighbourShare = 1.0 / 8.0;

// Fits the highlight whose brightest pixel is `at`.
//
// Centre: per axis, the parabola through the logs of the pixel and its two neighbours (a
// Gaussian is exactly a parabola there, and a Phong lobe cos^n is close to one near its peak);
// the vertex t = -B / (2A) with B = (ln p - ln m) / 2, A = (ln p - 2 ln c + ln m) / 2. The
// centre is determined only when
//   - the pixel and its four neighbours lie inside the region (a peak cut by a silhouette, a
//     spot cone's edge or the terminator is a property of that edge, not of the lobe);
//   - both neighbours are no brighter than the pixel (unless neighbour_may_be_brighter) and at
//     least kMinNeighbourShare of it, with A < 0 (a real, resolved maximum along both axes);
//   - moving each of the three values by its precision (precision.at(value), both signs) moves
//     the vertex by at most max_uncertainty_px, and never makes A >= 0.
// Width: along the horizontal and the vertical line through the fitted centre (interpolated
// linearly across each line), where the values fall below half of that line's own maximum (its
// log-parabola vertex), linearly interpolated between samples; determined only when every
// sample used lies inside the region and both widths are >= kMinResolvedFwhmPx. For a separable
// peak such as a Gaussian this is the true FWHM wherever the centre falls in its pixel.
// neighbour_may_be_brighter: fit at `at` even where a neighbour is brighter (the vertex may then
// lie up to a pixel away), to measure another image's peak with the same stencil as the first's.
PeakFit fit_peak(const Image& image, int channel, PixelXY at, const Image* region, Precision precision,
                 double max_uncertainty_px, bool neighbour_may_be_brighter = false);

}  // namespace phongref
