// Comparison metrics and the falloff and highlight checks declared in compare.h.
// Not for: file I/O or rendering.
#include "compare/compare.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace phongref {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string shape_string(const Image& im) {
    return std::to_string(im.width()) + "x" + std::to_string(im.height()) + "x" + std::to_string(im.channels());
}

void require_same_shape(const Image& a, const Image& b, const char* what) {
    if (!same_shape(a, b))
        throw std::invalid_argument(std::string(what) + ": image shapes differ (" + shape_string(a) + " vs " +
                                    shape_string(b) + ")");
}

// Channel value, or Rec. 709 luminance for channel -1 (see compare.h).
double value_at(const Image& im, int x, int y, int channel) {
    if (channel >= 0) return im.at(x, y, channel);
    if (im.channels() >= 3)
        return 0.2126 * im.at(x, y, 0) + 0.7152 * im.at(x, y, 1) + 0.0722 * im.at(x, y, 2);
    return im.at(x, y, 0);
}

// |a - b| with non-finite values handled as compare_images documents.
double value_difference(double a, double b) {
    if (a == b) return 0.0;  // includes equal infinities
    if (!std::isfinite(a) || !std::isfinite(b)) return kInf;
    return std::fabs(a - b);
}

void check_channel(const Image& im, int channel, const char* what) {
    if (channel < -1 || channel >= im.channels())
        throw std::invalid_argument(std::string(what) + ": channel " + std::to_string(channel) + " out of range for " +
                                    std::to_string(im.channels()) + " channels");
}

}  // namespace

bool same_shape(const Image& a, const Image& b) {
    return a.width() == b.width() && a.height() == b.height() && a.channels() == b.channels();
}

// ---- Error metrics ------------------------------------------------------------------------------

Expected<ImageMetrics> compare_images(const Image& a, const Image& b, double threshold, const Image* mask) {
    if (!same_shape(a, b))
        return Error{"compare: image shapes differ (" + shape_string(a) + " vs " + shape_string(b) + ")"};
    if (mask && (mask->width() != a.width() || mask->height() != a.height() || mask->channels() != 1))
        return Error{"compare: mask is " + shape_string(*mask) + ", expected " + std::to_string(a.width()) + "x" +
                     std::to_string(a.height()) + "x1"};
    ImageMetrics m;
    double sum_sq = 0;
    int64_t over = 0;
    const int ch = a.channels();
    for (int y = 0; y < a.height(); ++y)
        for (int x = 0; x < a.width(); ++x) {
            if (mask && mask->at(x, y) == 0.0f) continue;
            double pixel_max = 0;
            for (int c = 0; c < ch; ++c) {
                const double d = value_difference(a.at(x, y, c), b.at(x, y, c));
                sum_sq += d * d;
                pixel_max = std::max(pixel_max, d);
            }
            if (m.pixels_compared == 0 || pixel_max > m.max_abs) {
                m.max_abs = pixel_max;
                m.worst_x = x;
                m.worst_y = y;
            }
            if (pixel_max > threshold) ++over;
            ++m.pixels_compared;
        }
    if (m.pixels_compared == 0) return Error{"compare: no pixels to compare (the mask excludes all of them)"};
    const double mse = sum_sq / (double(m.pixels_compared) * ch);
    m.rmse = std::sqrt(mse);
    // PSNR = 10 log10(peak^2 / MSE) with peak 1.0; MSE 0 gives +inf, which is the intended value.
    m.psnr = mse == 0.0 ? kInf : 10.0 * std::log10(1.0 / mse);
    m.share_over_threshold = double(over) / double(m.pixels_compared);
    return m;
}

namespace {

nlohmann::json number_or_string(double v) {
    if (std::isfinite(v)) return v;
    if (std::isnan(v)) return "nan";
    return v > 0 ? "inf" : "-inf";
}

double number_from(const nlohmann::json& j) {
    if (j.is_number()) return j.get<double>();
    const std::string s = j.get<std::string>();
    if (s == "inf") return kInf;
    if (s == "-inf") return -kInf;
    if (s == "nan") return std::numeric_limits<double>::quiet_NaN();
    throw std::invalid_argument("ImageMetrics JSON: '" + s + "' is not a number, \"inf\", \"-inf\" or \"nan\"");
}

}  // namespace

void to_json(nlohmann::json& j, const ImageMetrics& m) {
    j = nlohmann::json{{"rmse", number_or_string(m.rmse)},
                       {"max_abs", number_or_string(m.max_abs)},
                       {"psnr", number_or_string(m.psnr)},
                       {"share_over_threshold", m.share_over_threshold},
                       {"pixels_compared", m.pixels_compared},
                       {"worst_x", m.worst_x},
                       {"worst_y", m.worst_y}};
}

void from_json(const nlohmann::json& j, ImageMetrics& m) {
    m.rmse = number_from(j.at("rmse"));
    m.max_abs = number_from(j.at("max_abs"));
    m.psnr = number_from(j.at("psnr"));
    m.share_over_threshold = j.at("share_over_threshold").get<double>();
    m.pixels_compared = j.at("pixels_compared").get<int64_t>();
    m.worst_x = j.at("worst_x").get<int>();
    m.worst_y = j.at("worst_y").get<int>();
}

// ---- Masks --------------------------------------------------------------------------------------

Image silhouette_mask(const Image& coverage_a, const Image& coverage_b, int erode_px) {
    if (coverage_a.width() != coverage_b.width() || coverage_a.height() != coverage_b.height())
        throw std::invalid_argument("silhouette_mask: coverage sizes differ (" + shape_string(coverage_a) + " vs " +
                                    shape_string(coverage_b) + ")");
    if (erode_px < 0) throw std::invalid_argument("silhouette_mask: erode_px must be >= 0");
    const int w = coverage_a.width(), h = coverage_a.height();
    Image both(w, h, 1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            both.at(x, y) = (coverage_a.at(x, y) >= kFullCoverage && coverage_b.at(x, y) >= kFullCoverage) ? 1.0f : 0.0f;
    // Erosion by a (2r+1)^2 square = minimum over the square, separable into a row pass and a
    // column pass; windows are cut at the border.
    Image rows(w, h, 1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            float v = 1.0f;
            for (int k = std::max(0, x - erode_px); k <= std::min(w - 1, x + erode_px) && v > 0; ++k)
                v = std::min(v, both.at(k, y));
            rows.at(x, y) = v;
        }
    Image out(w, h, 1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            float v = 1.0f;
            for (int k = std::max(0, y - erode_px); k <= std::min(h - 1, y + erode_px) && v > 0; ++k)
                v = std::min(v, rows.at(x, k));
            out.at(x, y) = v;
        }
    return out;
}

// ---- Diffuse falloff ----------------------------------------------------------------------------

Expected<FalloffFit> fit_falloff(const Image& diffuse, int channel, const Image& cos_theta, double cos_floor,
                                 const Image* mask) {
    if (diffuse.width() != cos_theta.width() || diffuse.height() != cos_theta.height())
        return Error{"falloff: image sizes differ (" + shape_string(diffuse) + " vs " + shape_string(cos_theta) + ")"};
    if (mask && (mask->width() != diffuse.width() || mask->height() != diffuse.height()))
        return Error{"falloff: mask size " + shape_string(*mask) + " differs from " + shape_string(diffuse)};
    if (channel < -1 || channel >= diffuse.channels())
        return Error{"falloff: channel " + std::to_string(channel) + " out of range"};
    if (cos_theta.channels() < 1) return Error{"falloff: cos_theta has no channels"};

    struct Sample {
        double ln_cos, ln_i, cos, i;
    };
    std::vector<Sample> samples;
    for (int y = 0; y < diffuse.height(); ++y)
        for (int x = 0; x < diffuse.width(); ++x) {
            if (mask && mask->at(x, y) == 0.0f) continue;
            const double c = cos_theta.at(x, y, 0);
            const double i = value_at(diffuse, x, y, channel);
            if (!(c > cos_floor) || !(i > 0) || !std::isfinite(i) || !std::isfinite(c)) continue;
            samples.push_back({std::log(c), std::log(i), c, i});
        }
    if (samples.size() < 2) return Error{"falloff: fewer than 2 lit samples above the cosine floor"};

    // Ordinary least squares for ln I = a + e ln c: e = Sxy / Sxx about the means, a = mean_y - e mean_x.
    // Sums about the means (two passes) keep the precision when ln c varies little.
    double mean_x = 0, mean_y = 0;
    for (const Sample& s : samples) {
        mean_x += s.ln_cos;
        mean_y += s.ln_i;
    }
    mean_x /= double(samples.size());
    mean_y /= double(samples.size());
    double sxx = 0, sxy = 0;
    for (const Sample& s : samples) {
        sxx += (s.ln_cos - mean_x) * (s.ln_cos - mean_x);
        sxy += (s.ln_cos - mean_x) * (s.ln_i - mean_y);
    }
    if (!(sxx > 0)) return Error{"falloff: every sample has the same cosine; the exponent is undetermined"};

    FalloffFit fit;
    fit.exponent = sxy / sxx;
    fit.scale = std::exp(mean_y - fit.exponent * mean_x);
    fit.samples = int(samples.size());
    double sum_sq = 0;
    for (const Sample& s : samples) {
        const double predicted = fit.scale * std::pow(s.cos, fit.exponent);
        const double rel = std::fabs(s.i - predicted) / predicted;
        fit.max_rel_deviation = std::max(fit.max_rel_deviation, rel);
        sum_sq += rel * rel;
    }
    fit.rms_rel_deviation = std::sqrt(sum_sq / double(samples.size()));
    return fit;
}

ProfileDeviation compare_profiles(const std::vector<double>& a, const std::vector<double>& b, double floor_fraction) {
    if (a.size() != b.size())
        throw std::invalid_argument("compare_profiles: sizes differ (" + std::to_string(a.size()) + " vs " +
                                    std::to_string(b.size()) + ")");
    double b_max = 0;
    for (double v : b) b_max = std::max(b_max, std::fabs(v));
    const double floor = floor_fraction * b_max;
    ProfileDeviation out;
    for (size_t i = 0; i < b.size(); ++i) {
        if (!(std::fabs(b[i]) > floor)) continue;
        const double rel = value_difference(a[i], b[i]) / std::fabs(b[i]);
        if (out.worst_index < 0 || rel > out.max_rel_deviation) {
            out.max_rel_deviation = rel;
            out.worst_index = int(i);
        }
        ++out.samples_compared;
    }
    return out;
}

std::vector<double> sample_line(const Image& image, int channel, double x0, double y0, double x1, double y1, int n) {
    check_channel(image, channel, "sample_line");
    std::vector<double> out;
    if (n <= 0 || image.width() <= 0 || image.height() <= 0) return out;
    const int w = image.width(), h = image.height();
    for (int k = 0; k < n; ++k) {
        const double t = n == 1 ? 0.0 : double(k) / double(n - 1);
        // Continuous coordinate -> position in the lattice of pixel centres.
        const double fx = std::clamp(x0 + t * (x1 - x0) - 0.5, 0.0, double(w - 1));
        const double fy = std::clamp(y0 + t * (y1 - y0) - 0.5, 0.0, double(h - 1));
        const int ix = std::min(int(fx), w - 2 < 0 ? 0 : w - 2), iy = std::min(int(fy), h - 2 < 0 ? 0 : h - 2);
        const int ix1 = std::min(ix + 1, w - 1), iy1 = std::min(iy + 1, h - 1);
        const double tx = fx - ix, ty = fy - iy;
        const double top = (1 - tx) * value_at(image, ix, iy, channel) + tx * value_at(image, ix1, iy, channel);
        const double bottom = (1 - tx) * value_at(image, ix, iy1, channel) + tx * value_at(image, ix1, iy1, channel);
        out.push_back((1 - ty) * top + ty * bottom);
    }
    return out;
}

// ---- Highlights ---------------------------------------------------------------------------------

namespace {

struct Vertex {
    double offset;  // from the middle sample, in pixels, within [-0.5, 0.5]
    double value;   // fitted value at the vertex
};

// Vertex of the parabola through (-1, m), (0, c), (1, p): L(t) = c + B t + A t^2 with
// B = (p - m) / 2, A = (p - 2c + m) / 2, vertex t* = -B / (2A), L(t*) = c - B^2 / (4A).
// In log space when all three are > 0 (exact for a Gaussian), else on the values themselves.
// A missing neighbour (border) is passed as NaN and gives offset 0.
Vertex parabola_vertex(double m, double c, double p) {
    if (!std::isfinite(m) || !std::isfinite(p)) return {0.0, c};
    const bool log_space = m > 0 && c > 0 && p > 0;
    const double lm = log_space ? std::log(m) : m, lc = log_space ? std::log(c) : c, lp = log_space ? std::log(p) : p;
    const double B = 0.5 * (lp - lm), A = 0.5 * (lp - 2 * lc + lm);
    if (!(A < 0)) return {0.0, c};  // not a maximum (flat or convex): no vertex to trust
    double t = -B / (2 * A);
    t = std::clamp(t, -0.5, 0.5);
    const double lv = lc + B * t + A * t * t;
    return {t, log_space ? std::exp(lv) : lv};
}

// Distance from the sample at index i0 (value >= half) outwards in direction dir to where the
// values cross `half`, linearly interpolated; returns false if the border comes first.
bool half_crossing(const std::vector<double>& line, int i0, int dir, double half, double& position) {
    for (int i = i0; i + dir >= 0 && i + dir < int(line.size()); i += dir) {
        const double v0 = line[size_t(i)], v1 = line[size_t(i + dir)];
        if (v1 < half) {
            const double t = (v0 - half) / (v0 - v1);  // v0 >= half > v1, so t in (0, 1]
            position = i + dir * t;
            return true;
        }
    }
    position = dir < 0 ? 0.0 : double(line.size() - 1);
    return false;
}

}  // namespace

std::vector<Highlight> find_highlights(const Image& specular, int channel, double min_peak, int min_separation_px) {
    check_channel(specular, channel, "find_highlights");
    const int w = specular.width(), h = specular.height();
    std::vector<double> v(size_t(w) * h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) v[size_t(y) * w + x] = value_at(specular, x, y, channel);
    auto at = [&](int x, int y) { return v[size_t(y) * w + x]; };
    auto at_or_nan = [&](int x, int y) {
        return (x < 0 || y < 0 || x >= w || y >= h) ? std::numeric_limits<double>::quiet_NaN() : at(x, y);
    };

    struct Candidate {
        int x, y;
        double value;
    };
    std::vector<Candidate> candidates;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double c = at(x, y);
            if (!(c >= min_peak) || !std::isfinite(c)) continue;
            bool is_max = true;
            for (int dy = -1; dy <= 1 && is_max; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int nx = x + dx, ny = y + dy;
                    if ((dx || dy) && nx >= 0 && ny >= 0 && nx < w && ny < h && at(nx, ny) > c) {
                        is_max = false;
                        break;
                    }
                }
            if (is_max) candidates.push_back({x, y, c});
        }
    // Strongest first; stable so equal peaks keep scan order and the result is deterministic.
    std::stable_sort(candidates.begin(), candidates.end(),
                     [](const Candidate& a, const Candidate& b) { return a.value > b.value; });
    std::vector<Candidate> kept;
    const double sep2 = double(min_separation_px) * min_separation_px;
    for (const Candidate& c : candidates) {
        bool near = false;
        for (const Candidate& k : kept) {
            const double dx = c.x - k.x, dy = c.y - k.y;
            if (dx * dx + dy * dy < sep2) {
                near = true;
                break;
            }
        }
        if (!near) kept.push_back(c);
    }

    std::vector<Highlight> out;
    for (const Candidate& c : kept) {
        Highlight hl;
        hl.found = true;
        const double centre = c.value;
        const Vertex vx = parabola_vertex(at_or_nan(c.x - 1, c.y), centre, at_or_nan(c.x + 1, c.y));
        const Vertex vy = parabola_vertex(at_or_nan(c.x, c.y - 1), centre, at_or_nan(c.x, c.y + 1));
        hl.x = c.x + 0.5 + vx.offset;
        hl.y = c.y + 0.5 + vy.offset;
        // Separable peak: the 2D vertex value multiplies both 1D gains over the centre sample.
        hl.peak = centre > 0 ? vx.value * (vy.value / centre) : centre;

        std::vector<double> row(static_cast<size_t>(w)), column(static_cast<size_t>(h));
        for (int x = 0; x < w; ++x) row[size_t(x)] = at(x, c.y);
        for (int y = 0; y < h; ++y) column[size_t(y)] = at(c.x, y);
        double left, right, top, bottom;
        bool ok = half_crossing(row, c.x, -1, 0.5 * vx.value, left);
        ok &= half_crossing(row, c.x, +1, 0.5 * vx.value, right);
        ok &= half_crossing(column, c.y, -1, 0.5 * vy.value, top);
        ok &= half_crossing(column, c.y, +1, 0.5 * vy.value, bottom);
        hl.width_clipped = !ok;
        hl.fwhm_x = right - left;
        hl.fwhm_y = bottom - top;
        hl.fwhm = std::sqrt(hl.fwhm_x * hl.fwhm_y);

        // 4-connected flood fill from the maximum over values >= peak / 2.
        const double half = 0.5 * hl.peak;
        std::vector<char> seen(size_t(w) * h, 0);
        std::vector<std::pair<int, int>> stack{{c.x, c.y}};
        seen[size_t(c.y) * w + c.x] = 1;
        while (!stack.empty()) {
            auto [x, y] = stack.back();
            stack.pop_back();
            if (!(at(x, y) >= half)) continue;
            ++hl.pixels_above_half;
            const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
            for (int k = 0; k < 4; ++k) {
                if (nx[k] < 0 || ny[k] < 0 || nx[k] >= w || ny[k] >= h) continue;
                char& s = seen[size_t(ny[k]) * w + nx[k]];
                if (!s) {
                    s = 1;
                    stack.push_back({nx[k], ny[k]});
                }
            }
        }
        hl.peak = std::max(hl.peak, centre);
        out.push_back(hl);
    }
    return out;
}

Highlight find_highlight(const Image& specular, int channel, double min_peak) {
    // Separation 0: no suppression is needed to take the strongest maximum.
    std::vector<Highlight> all = find_highlights(specular, channel, min_peak, 0);
    return all.empty() ? Highlight{} : all.front();
}

std::vector<HighlightMatch> match_highlights(const std::vector<Highlight>& a, const std::vector<Highlight>& b) {
    struct Pair {
        double d;
        int i, j;
    };
    std::vector<Pair> pairs;
    for (size_t i = 0; i < a.size(); ++i)
        for (size_t j = 0; j < b.size(); ++j)
            pairs.push_back({std::hypot(a[i].x - b[j].x, a[i].y - b[j].y), int(i), int(j)});
    std::stable_sort(pairs.begin(), pairs.end(), [](const Pair& p, const Pair& q) { return p.d < q.d; });

    std::vector<HighlightMatch> out(a.size());
    for (size_t i = 0; i < a.size(); ++i) {
        out[i].index_a = int(i);
        out[i].distance_px = kInf;
        out[i].width_rel_diff = std::numeric_limits<double>::quiet_NaN();
    }
    std::vector<char> used_b(b.size(), 0);
    for (const Pair& p : pairs) {
        if (out[size_t(p.i)].index_b >= 0 || used_b[size_t(p.j)]) continue;
        used_b[size_t(p.j)] = 1;
        HighlightMatch& m = out[size_t(p.i)];
        m.index_b = p.j;
        m.distance_px = p.d;
        m.width_rel_diff = (a[size_t(p.i)].fwhm - b[size_t(p.j)].fwhm) / b[size_t(p.j)].fwhm;
    }
    return out;
}

// ---- Difference images --------------------------------------------------------------------------

Image abs_difference(const Image& a, const Image& b) {
    require_same_shape(a, b, "abs_difference");
    Image out(a.width(), a.height(), a.channels());
    for (size_t i = 0; i < a.size(); ++i) out.data()[i] = float(value_difference(a.data()[i], b.data()[i]));
    return out;
}

Image heat_map(const Image& a, const Image& b, double scale) {
    require_same_shape(a, b, "heat_map");
    // Ramp stops at t = 0, 0.25, 0.5, 0.75, 1.
    static constexpr float kStops[5][3] = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {1, 1, 0}, {1, 1, 1}};
    Image out(a.width(), a.height(), 3);
    for (int y = 0; y < a.height(); ++y)
        for (int x = 0; x < a.width(); ++x) {
            double d = 0;
            for (int c = 0; c < a.channels(); ++c) d = std::max(d, value_difference(a.at(x, y, c), b.at(x, y, c)));
            double t = d * scale;
            if (std::isnan(t)) t = 1.0;  // inf * 0: an infinite difference is never shown as none
            t = std::clamp(t, 0.0, 1.0);
            const double s = t * 4.0;
            const int k = std::min(int(s), 3);
            const double f = s - k;
            for (int c = 0; c < 3; ++c) out.at(x, y, c) = float((1 - f) * kStops[k][c] + f * kStops[k + 1][c]);
        }
    return out;
}

}  // namespace phongref
