// local_maxima and fit_peak (highlights.h).
#include "compare/highlights.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace phongref {

namespace {

bool inside(const Image& im, int x, int y) { return x >= 0 && y >= 0 && x < im.width() && y < im.height(); }
bool usable(const Image& im, const Image* region, int x, int y) {
    return inside(im, x, y) && (!region || region->at(x, y) != 0.0f);
}

std::string pixel_text(int x, int y) { return "(" + std::to_string(x) + ", " + std::to_string(y) + ")"; }

// Vertex offset of the parabola through (-1, lm), (0, lc), (1, lp); NaN when it has no maximum
// (A >= 0) or the maximum lies beyond the outer samples (the parabola would extrapolate). A
// middle sample that is the largest gives |t| <= 0.5; the wider range keeps a vertex on a pixel
// boundary, and its perturbations, defined.
double vertex_offset(double lm, double lc, double lp) {
    const double B = 0.5 * (lp - lm), A = 0.5 * (lp - 2 * lc + lm);
    if (!(A < 0)) return std::numeric_limits<double>::quiet_NaN();
    const double t = -B / (2 * A);
    return std::abs(t) <= 1 ? t : std::numeric_limits<double>::quiet_NaN();
}
double vertex_log_value(double lm, double lc, double lp) {
    const double B = 0.5 * (lp - lm), A = 0.5 * (lp - 2 * lc + lm);
    return lc - B * B / (4 * A);
}

struct AxisFit {
    bool ok = false;
    std::string reason;
    double offset = 0, value = 0, uncertainty = 0;
};

// One axis of fit_peak: m, c, p are the values at -1, 0, +1.
AxisFit fit_axis(double m, double c, double p, Precision precision, bool neighbour_may_be_brighter) {
    AxisFit f;
    if (!(m >= kMinNeighbourShare * c) || !(p >= kMinNeighbourShare * c)) {
        f.reason = "a neighbour of the brightest pixel is below 1/8 of it: the lobe is too narrow for one sample per "
                   "pixel, or cut by an edge";
        return f;
    }
    if (!neighbour_may_be_brighter && (m > c || p > c)) {
        f.reason = "the pixel is not a maximum along this axis";
        return f;
    }
    const double lm = std::log(m), lc = std::log(c), lp = std::log(p);
    const double t = vertex_offset(lm, lc, lp);
    if (std::isnan(t)) {
        f.reason = "the values do not curve down around the pixel (a flat or clipped top)";
        return f;
    }
    // ln(v + e) - ln v ~ e / v: each value moved by its precision, in both directions.
    const double dm = precision.at(m) / m, dc = precision.at(c) / c, dp = precision.at(p) / p;
    double worst = 0;
    for (int s = 0; s < 8; ++s) {
        const double t2 = vertex_offset(lm + ((s & 1) ? dm : -dm), lc + ((s & 2) ? dc : -dc), lp + ((s & 4) ? dp : -dp));
        if (std::isnan(t2)) {
            worst = std::numeric_limits<double>::infinity();
            break;
        }
        worst = std::max(worst, std::abs(t2 - t));
    }
    f.ok = true;
    f.offset = t;
    f.value = std::exp(vertex_log_value(lm, lc, lp));
    f.uncertainty = worst;
    return f;
}

// The image sampled along the horizontal or vertical line through (cx, cy): sample i of the line
// lies at pixel centre i + 0.5 along it, interpolated linearly across it between the two
// nearest rows (columns). Through the fitted centre rather than along the brightest pixel's row:
// the row would jump when two pixels are nearly equally bright (a centre on a pixel boundary),
// and an elongated lobe is narrower off its centre.
struct LineSampler {
    const Image& im;
    int channel;
    const Image* region;
    bool horizontal;
    int j0;
    double t;
    LineSampler(const Image& image, int ch, const Image* reg, double cx, double cy, bool horiz)
        : im(image), channel(ch), region(reg), horizontal(horiz) {
        const double across = (horiz ? cy : cx) - 0.5;
        j0 = int(std::floor(across));
        t = across - j0;
    }
    // NaN (and `why`) where a pixel it needs lies outside the region.
    double operator()(int i, std::string& why) const {
        const int x0 = horizontal ? i : j0, y0 = horizontal ? j0 : i;
        const int x1 = horizontal ? i : j0 + 1, y1 = horizontal ? j0 + 1 : i;
        if (!usable(im, region, x0, y0) || (t > 0 && !usable(im, region, x1, y1))) {
            why = "the half-maximum crossing leaves the compared region near " + pixel_text(x0, y0) +
                  " (a silhouette, an occlusion or spot cone edge, the terminator or the image border)";
            return std::numeric_limits<double>::quiet_NaN();
        }
        return (1 - t) * channel_value(im, x0, y0, channel) + (t > 0 ? t * channel_value(im, x1, y1, channel) : 0.0);
    }
};

// Full width at half maximum of the line through the centre, at `along` (the centre's coordinate
// along it). The half level is half of the line's own maximum: the log-parabola vertex through
// three samples around the centre (exact for a Gaussian), blended linearly between the two
// triplets that bracket the centre so that it does not jump as the centre crosses a sample.
// Each crossing is interpolated linearly between the samples on either side, walking out from
// the two samples that bracket the centre. NaN with `why` if a sample leaves the region.
double line_fwhm(const LineSampler& line, double along, std::string& why) {
    const double a = along - 0.5;
    const int lo = int(std::floor(a));
    const double frac = a - lo;
    double v[4];
    for (int k = 0; k < 4; ++k) {
        v[k] = line(lo - 1 + k, why);
        if (std::isnan(v[k])) return v[k];
    }
    auto vertex = [](double m, double c, double p) {
        if (m > 0 && c > 0 && p > 0) {
            const double lm = std::log(m), lc = std::log(c), lp = std::log(p);
            if (!std::isnan(vertex_offset(lm, lc, lp))) return std::exp(vertex_log_value(lm, lc, lp));
        }
        return std::max({m, c, p});
    };
    const double top = (1 - frac) * vertex(v[0], v[1], v[2]) + frac * vertex(v[1], v[2], v[3]);
    const double half = 0.5 * top;
    double width = 0;
    for (int dir : {-1, 1}) {
        // From the bracketing sample on this side, or, if that one is already below half (a lobe
        // about as narrow as a pixel), from the one on the other side.
        const bool near_ok = (dir < 0 ? v[1] : v[2]) >= half;
        int i = (dir < 0) == near_ok ? lo : lo + 1;
        double v0 = i == lo ? v[1] : v[2];
        if (v0 < half) {
            why = "the line through the fitted centre is below half of its maximum on both sides of the centre";
            return std::numeric_limits<double>::quiet_NaN();
        }
        for (;;) {
            const double v1 = line(i + dir, why);
            if (std::isnan(v1)) return v1;
            if (v1 < half) {
                const double crossing = i + 0.5 + dir * (v0 - half) / (v0 - v1);  // v0 >= half > v1
                width += dir * (crossing - along);
                break;
            }
            i += dir;
            v0 = v1;
        }
    }
    return width;
}

}  // namespace

std::vector<PixelXY> local_maxima(const Image& image, int channel, double min_value, double min_separation_px,
                                  const Image* region) {
    struct Candidate {
        PixelXY p;
        double v;
    };
    std::vector<Candidate> found;
    for (int y = 0; y < image.height(); ++y)
        for (int x = 0; x < image.width(); ++x) {
            if (!usable(image, region, x, y)) continue;
            const double c = channel_value(image, x, y, channel);
            if (!(c >= min_value) || !std::isfinite(c)) continue;
            bool is_max = true;
            for (int dy = -1; dy <= 1 && is_max; ++dy)
                for (int dx = -1; dx <= 1 && is_max; ++dx)
                    if ((dx || dy) && usable(image, region, x + dx, y + dy) && channel_value(image, x + dx, y + dy, channel) > c)
                        is_max = false;
            if (is_max) found.push_back({{x, y}, c});
        }
    std::stable_sort(found.begin(), found.end(), [](const Candidate& a, const Candidate& b) { return a.v > b.v; });
    std::vector<PixelXY> kept;
    const double sep2 = min_separation_px * min_separation_px;
    for (const Candidate& c : found) {
        bool near = false;
        for (const PixelXY& k : kept) {
            const double dx = c.p.x - k.x, dy = c.p.y - k.y;
            if (dx * dx + dy * dy < sep2) near = true;
        }
        if (!near) kept.push_back(c.p);
    }
    return kept;
}

PeakFit fit_peak(const Image& image, int channel, PixelXY at, const Image* region, Precision precision,
                 double max_uncertainty_px, bool neighbour_may_be_brighter) {
    PeakFit f;
    f.pixel = at;
    f.x = at.x + 0.5, f.y = at.y + 0.5;
    const double c = usable(image, region, at.x, at.y) ? channel_value(image, at.x, at.y, channel) : 0;
    f.peak = c;
    for (auto [dx, dy] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}})
        if (!usable(image, region, at.x + dx, at.y + dy) || !usable(image, region, at.x, at.y)) {
            f.position_reason = "the brightest pixel " + pixel_text(at.x, at.y) +
                                " touches the edge of the compared region (a silhouette, an occlusion or spot cone "
                                "edge, the terminator or the image border), which then decides where the peak is";
            f.width_reason = f.position_reason;
            return f;
        }
    auto v = [&](int dx, int dy) { return channel_value(image, at.x + dx, at.y + dy, channel); };
    const AxisFit fx = fit_axis(v(-1, 0), c, v(1, 0), precision, neighbour_may_be_brighter),
                  fy = fit_axis(v(0, -1), c, v(0, 1), precision, neighbour_may_be_brighter);
    if (!fx.ok || !fy.ok) {
        f.position_reason = "at " + pixel_text(at.x, at.y) + ", " + (fx.ok ? "column" : "row") + ": " + (fx.ok ? fy.reason : fx.reason);
        f.width_reason = f.position_reason;
        return f;
    }
    f.x += fx.offset, f.y += fy.offset;
    // Separable peak: the 2D vertex value multiplies both 1D gains over the centre sample.
    f.peak = fx.value * (fy.value / c);
    f.position_uncertainty_px = std::max(fx.uncertainty, fy.uncertainty);
    if (f.position_uncertainty_px <= max_uncertainty_px) {
        f.position_determined = true;
    } else {
        std::ostringstream why;
        why.precision(3);
        why << "at " << pixel_text(at.x, at.y) << " the values' precision moves the fitted centre by up to "
            << f.position_uncertainty_px << " px (more than " << max_uncertainty_px
            << "): the peak is too flat for its precision";
        f.position_reason = why.str();
    }
    std::string why;
    f.fwhm_x = line_fwhm(LineSampler(image, channel, region, f.x, f.y, true), f.x, why);
    f.fwhm_y = std::isnan(f.fwhm_x) ? f.fwhm_x : line_fwhm(LineSampler(image, channel, region, f.x, f.y, false), f.y, why);
    if (std::isnan(f.fwhm_y)) {
        f.width_reason = why;
        f.fwhm_x = f.fwhm_y = 0;
        return f;
    }
    f.fwhm = std::sqrt(f.fwhm_x * f.fwhm_y);
    if (f.fwhm_x < kMinResolvedFwhmPx || f.fwhm_y < kMinResolvedFwhmPx) {
        std::ostringstream w;
        w.precision(3);
        w << "the half-maximum width " << f.fwhm_x << " x " << f.fwhm_y << " px is under " << kMinResolvedFwhmPx
          << " px: one sample per pixel does not resolve it";
        f.width_reason = w.str();
        return f;
    }
    f.width_determined = true;
    return f;
}

}  // namespace phongref
