// Comparison metrics, masks and difference images declared in compare.h.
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

// |a - b| with non-finite values handled as compare_images documents.
double value_difference(double a, double b) {
    if (a == b) return 0.0;  // includes equal infinities
    if (!std::isfinite(a) || !std::isfinite(b)) return kInf;
    return std::fabs(a - b);
}

}  // namespace

double channel_value(const Image& im, int x, int y, int channel) {
    if (channel >= 0) return im.at(x, y, channel);
    if (im.channels() >= 3)
        return 0.2126 * im.at(x, y, 0) + 0.7152 * im.at(x, y, 1) + 0.0722 * im.at(x, y, 2);
    return im.at(x, y, 0);
}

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

// ---- Difference images --------------------------------------------------------------------------

Image abs_difference(const Image& a, const Image& b) {
    require_same_shape(a, b, "abs_difference");
    Image out(a.width(), a.height(), a.channels());
    for (size_t i = 0; i < a.size(); ++i) out.data()[i] = float(value_difference(a.data()[i], b.data()[i]));
    return out;
}

std::array<float, 3> heat_ramp(double t) {
    // Ramp stops at t = 0, 0.25, 0.5, 0.75, 1.
    static constexpr float kStops[5][3] = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {1, 1, 0}, {1, 1, 1}};
    if (std::isnan(t)) t = 1.0;  // inf * 0: an infinite difference is never shown as none
    t = std::clamp(t, 0.0, 1.0);
    const double s = t * 4.0;
    const int k = std::min(int(s), 3);
    const double f = s - k;
    std::array<float, 3> out;
    for (int c = 0; c < 3; ++c) out[size_t(c)] = float((1 - f) * kStops[k][c] + f * kStops[k + 1][c]);
    return out;
}

Image heat_map(const Image& a, const Image& b, double scale) {
    require_same_shape(a, b, "heat_map");
    Image out = Image::uninitialized(a.width(), a.height(), 3);
    for (int y = 0; y < a.height(); ++y)
        for (int x = 0; x < a.width(); ++x) {
            double d = 0;
            for (int c = 0; c < a.channels(); ++c) d = std::max(d, value_difference(a.at(x, y, c), b.at(x, y, c)));
            const std::array<float, 3> colour = heat_ramp(d * scale);
            for (int c = 0; c < 3; ++c) out.at(x, y, c) = colour[size_t(c)];
        }
    return out;
}

}  // namespace phongref
