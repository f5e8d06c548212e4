#include "study/study.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "analytic/raycast.h"
#include "scene/tessellate.h"

namespace phongref {

ErrorStats error_stats(const Image& test, const Image& ref, const Image* mask) {
    ErrorStats s;
    const int w = std::min(test.width(), ref.width()), h = std::min(test.height(), ref.height());
    const int ch = std::min(test.channels(), ref.channels());
    std::vector<float> abs_diff;
    abs_diff.reserve(size_t(w) * h * ch);
    double sum2 = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            if (mask && !(mask->at(x, y) > 0.5f)) continue;
            ++s.pixels;
            for (int c = 0; c < ch; ++c) {
                // In double: float differences of ~1e-7 squared are summed over millions of pixels.
                const double d = double(test.at(x, y, c)) - double(ref.at(x, y, c));
                sum2 += d * d;
                const double a = std::abs(d);
                s.max_abs = std::max(s.max_abs, a);
                abs_diff.push_back(float(a));
            }
        }
    if (abs_diff.empty()) return s;
    s.rmse = std::sqrt(sum2 / double(abs_diff.size()));
    // Nearest rank: the smallest value with at least 99% of the values at or below it.
    const size_t rank = size_t(std::ceil(0.99 * double(abs_diff.size()))) - 1;
    std::nth_element(abs_diff.begin(), abs_diff.begin() + rank, abs_diff.end());
    s.p99_abs = abs_diff[rank];
    return s;
}

Image interior_mask(const Image& coverage, const Image& depth, const Image* test_coverage) {
    const int w = coverage.width(), h = coverage.height();
    Image edge(w, h, 1);
    // A step of depth: the second difference across a pixel is more than 1% of its depth. A
    // plane's depth along a screen line is a ratio of linear functions, whose second difference
    // over one pixel is orders of magnitude below that; a silhouette's or an occlusion's is O(1).
    auto d = [&](int x, int y) { return double(depth.at(x, y)); };
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            bool e = !(coverage.at(x, y) >= 1.0f) || !std::isfinite(d(x, y));
            if (!e && x > 0 && x + 1 < w) e = std::abs(d(x - 1, y) + d(x + 1, y) - 2 * d(x, y)) > 0.01 * d(x, y);
            if (!e && y > 0 && y + 1 < h) e = std::abs(d(x, y - 1) + d(x, y + 1) - 2 * d(x, y)) > 0.01 * d(x, y);
            if (!e && test_coverage) e = !(test_coverage->at(x, y) >= 1.0f);
            edge.at(x, y) = e ? 1.0f : 0.0f;
        }
    // Interior: no edge pixel in the 3x3 neighbourhood, so a silhouette that the image under
    // test places up to a pixel away from the exact one stays out of "covered".
    Image mask(w, h, 1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            bool inside = true;
            for (int j = -1; j <= 1 && inside; ++j)
                for (int i = -1; i <= 1 && inside; ++i) {
                    const int xx = std::clamp(x + i, 0, w - 1), yy = std::clamp(y + j, 0, h - 1);
                    inside = edge.at(xx, yy) == 0.0f;
                }
            mask.at(x, y) = inside ? 1.0f : 0.0f;
        }
    return mask;
}

OrderFit fit_order(const std::vector<double>& value, const std::vector<double>& rmse, double floor, int tail) {
    OrderFit f;
    std::vector<std::pair<double, double>> p;
    int at_floor = 0;
    for (size_t i = 0; i < value.size() && i < rmse.size(); ++i) {
        if (!(value[i] > 0) || !(rmse[i] > 0)) continue;
        if (rmse[i] <= 3 * floor) {
            ++at_floor;
            continue;
        }
        p.emplace_back(value[i], rmse[i]);
    }
    std::sort(p.begin(), p.end());
    // A curve flattening onto the renderer's own floor (float rounding, the rasteriser's 1/256 px
    // vertex snapping), which no a-priori floor above knows: a last point whose local slope is
    // below 0.6 of the median of the curve's other local slopes has left the asymptotic range.
    // 0.6: an order-2 curve's last step measured -1.8 in range and -0.8 on the floor (docs/study.md).
    int flattened = 0;
    while (p.size() >= 4) {
        std::vector<double> slopes;
        for (size_t i = 1; i < p.size(); ++i)
            slopes.push_back(std::log(p[i].second / p[i - 1].second) / std::log(p[i].first / p[i - 1].first));
        const double last = slopes.back();
        slopes.pop_back();
        const double m = median(slopes);
        if (!(m < 0) || last < 0.6 * m) break;
        p.pop_back();
        ++flattened;
    }
    if (int(p.size()) > tail) p.erase(p.begin(), p.end() - tail);
    if (at_floor) {
        char b[120];
        std::snprintf(b, sizeof b, "%d point(s) within 3x the floor %.3g left out", at_floor, floor);
        f.why = b;
    }
    if (flattened)
        f.why += (f.why.empty() ? "" : "; ") + std::to_string(flattened) + " last point(s) flattening (local slope < 0.6 x the median) left out";
    if (p.size() < 3) {
        f.why = "fewer than 3 points in the asymptotic range" + (f.why.empty() ? "" : " (" + f.why + ")");
        return f;
    }
    double sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
    const double n = double(p.size());
    for (auto [v, e] : p) {
        const double x = std::log(v), y = std::log(e);
        sx += x, sy += y, sxx += x * x, sxy += x * y, syy += y * y;
    }
    const double vx = sxx - sx * sx / n, vy = syy - sy * sy / n, cxy = sxy - sx * sy / n;
    if (!(vx > 0)) {
        f.why = "every point at one knob value";
        return f;
    }
    f.order = cxy / vx;
    f.r2 = vy > 0 ? cxy * cxy / (vx * vy) : 1.0;
    f.from = p.front().first;
    f.to = p.back().first;
    f.points = int(p.size());
    return f;
}

KnobRange full_range() {
    KnobRange r;
    r.segments = {8, 16, 32, 64, 128, 256, 512, 1024, 2048};
    r.aa = {1, 2, 3, 4, 6, 8};
    r.povray_method1 = {1, 2, 3, 4};
    r.povray_method2 = {1, 2, 3};
    r.cycles_samples = {1, 4, 16, 64, 256, 1024};
    r.cycles_segments = {16, 64, 256, 1024};
    return r;
}

KnobRange quick_range() {
    KnobRange r;
    // Enough points past the pre-asymptotic 8..32 for a 3-point fit of each order.
    r.segments = {16, 64, 256, 1024};
    r.aa = {1, 2, 4};
    r.aa_segments = 256;
    r.povray_method1 = {2};
    r.povray_method2 = {};
    r.cycles_samples = {1, 16};
    r.cycles_segments = {64};
    r.repeats = 1;
    return r;
}

Scene with_segments(const Scene& scene, int segments) {
    Scene s = scene;
    for (Object& o : s.objects)
        if (auto* sp = std::get_if<Sphere>(&o.shape)) {
            sp->segments = segments;
            sp->rings = std::max(2, segments / 2);
        }
    return s;
}

int64_t physical_memory_bytes() {
    const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
    if (pages <= 0 || page <= 0) return int64_t(8) << 30;
    return int64_t(pages) * int64_t(page);
}

Expected<bool> check_memory(const Scene& scene, const KnobRange& range, int64_t limit_bytes) {
    const int64_t pixels = int64_t(scene.camera.width) * scene.camera.height;
    auto mb = [](int64_t b) { return std::to_string(b >> 20) + " MiB"; };
    auto check = [&](const std::string& what, int segments, int aa, int64_t bytes_per_triangle) -> Expected<bool> {
        const Scene s = segments > 0 ? with_segments(scene, segments) : scene;
        const int64_t tris = scene_triangle_count(s);
        if (tris > kMaxSceneTriangles)
            return Error{what + ": " + std::to_string(tris) + " triangles, above the limit of " +
                         std::to_string(kMaxSceneTriangles) + "; lower the segments"};
        const int64_t samples = pixels * aa * aa;
        if (samples > kMaxImagePixels)
            return Error{what + ": " + std::to_string(samples) + " samples, above the limit of " +
                         std::to_string(kMaxImagePixels) + "; lower --aa"};
        const int64_t bytes = samples * 16 + pixels * 64 + tris * bytes_per_triangle;
        if (bytes > limit_bytes)
            return Error{what + ": needs about " + mb(bytes) + ", above the memory limit of " + mb(limit_bytes)};
        return true;
    };
    int max_seg = 0, max_aa = 1, max_cycles_seg = 0;
    for (int s : range.segments) max_seg = std::max(max_seg, s);
    for (int a : range.aa) max_aa = std::max(max_aa, a);
    for (int s : range.cycles_segments) max_cycles_seg = std::max(max_cycles_seg, s);
    if (range.reference_aa < 1) return Error{"the reference grid must be at least 1 x 1"};
    if (auto ok = check("segments " + std::to_string(max_seg), max_seg, 1, 100); !ok) return ok;
    if (auto ok = check("aa " + std::to_string(max_aa), range.aa_segments, max_aa, 100); !ok) return ok;
    // POV-Ray's mesh2 parse and Blender's mesh hold several copies of each triangle: 300 B per
    // triangle covers POV-Ray's ~200 B and the exporter's streamed file.
    if (auto ok = check("POV-Ray mesh2 at segments " + std::to_string(max_seg), max_seg, 1, 300); !ok) return ok;
    if (auto ok = check("Cycles exact at segments " + std::to_string(max_cycles_seg), max_cycles_seg, 1, 300); !ok) return ok;
    return true;
}

Expected<bool> has_analytic_reference(const Scene& scene) {
    // A 1 x 1 image is enough to know whether the shapes can be ray-cast.
    Scene tiny = scene;
    tiny.camera.width = tiny.camera.height = 1;
    RenderOptions o;
    o.shading = ShadingMode::phong;
    o.threads = 1;
    auto r = render_analytic(tiny, o);
    if (!r) return r.error();
    return true;
}

double median(std::vector<double> v) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace phongref
