// measure_falloff (falloff.h).
#include "compare/falloff.h"

#include <cmath>
#include <limits>
#include <sstream>

namespace phongref {

FalloffMeasure measure_falloff(const std::vector<FalloffSample>& samples, double exponent_tolerance,
                               double ratio_noise, double ratio_bias) {
    FalloffMeasure m;
    m.samples = int(samples.size());
    m.exponent_se = std::numeric_limits<double>::infinity();
    struct Point {
        double x, y;  // ln cos, ln ratio
    };
    std::vector<Point> points;
    points.reserve(samples.size());
    for (const FalloffSample& s : samples) {
        const double dev = std::isfinite(s.ratio) ? std::abs(s.ratio - 1) : std::numeric_limits<double>::infinity();
        if (m.worst_x < 0 || dev > m.max_rel_deviation) m.max_rel_deviation = dev, m.worst_x = s.x, m.worst_y = s.y;
        if (s.ratio > 0 && std::isfinite(s.ratio) && s.cos_theta > 0) points.push_back({std::log(s.cos_theta), std::log(s.ratio)});
    }
    if (points.empty()) {
        m.exponent_reason = "no sample has a positive ratio";
        return m;
    }
    // Means first, then sums about them: keeps the precision when ln cos varies little.
    const double n = double(points.size());
    double mean_x = 0, mean_y = 0;
    for (const Point& p : points) mean_x += p.x, mean_y += p.y;
    mean_x /= n, mean_y /= n;
    double sxx = 0, sxy = 0;
    for (const Point& p : points) sxx += (p.x - mean_x) * (p.x - mean_x), sxy += (p.x - mean_x) * (p.y - mean_y);
    m.ln_cos_spread = std::sqrt(sxx / n);
    m.scale = std::exp(mean_y);
    if (points.size() < 3 || !(sxx > 0)) {
        m.exponent_reason = points.size() < 3 ? "fewer than 3 samples" : "n.l is the same at every sample";
        return m;
    }
    const double slope = sxy / sxx;
    double ss_res = 0;
    for (const Point& p : points) {
        const double r = p.y - (mean_y + slope * (p.x - mean_x));
        ss_res += r * r;
    }
    // Standard error of an OLS slope: sigma / sqrt(Sxx), sigma^2 = SS_res / (n - 2).
    const double sigma = std::max(std::sqrt(ss_res / (n - 2)), ratio_noise);
    m.exponent_se = std::hypot(sigma / std::sqrt(sxx), ratio_bias / m.ln_cos_spread);
    if (m.exponent_se <= 0.25 * exponent_tolerance) {
        m.exponent_determined = true;
        m.exponent = 1 + slope;
        return m;
    }
    std::ostringstream why;
    why.precision(3);
    why << "n.l varies too little over the samples (standard deviation of ln n.l " << m.ln_cos_spread
        << ") to fix the exponent: its uncertainty " << m.exponent_se << " exceeds a quarter of the tolerance "
        << exponent_tolerance << "; checked as a ratio";
    m.exponent_reason = why.str();
    return m;
}

}  // namespace phongref
