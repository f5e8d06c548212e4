// The cross-validation masks (masks.h).
#include "crossval/masks.h"

#include <cmath>
#include <limits>

#include "scene/camera.h"
#include "shading/phong.h"

namespace phongref {

namespace {

// A kink in 1/depth larger than this share of 1/depth marks a fold. A smooth sphere 1 unit in
// radius 4 units away, 100 px across, bends 1/depth by < 1e-3 per pixel away from its
// silhouette; a leg 0.2 units in front of a body 3.5 units away jumps it by ~5%.
constexpr double kDepthKink = 0.01;
// |n.v| below this counts as grazing (grazing_mask). Near a flip n.v changes by a few hundredths
// per pixel on coarse meshes, so a sample displaced by 0.01 px moves it by < 1e-3; 0.01 keeps
// every pixel whose sample could land on the other side, and removes almost nothing elsewhere
// (on a sphere |n.v| < 0.01 is the outer 5e-5 of its radius).
constexpr double kGrazingNdotV = 0.01;

Vec3d at3(const Image& im, int x, int y) { return {im.at(x, y, 0), im.at(x, y, 1), im.at(x, y, 2)}; }
bool covered(const Image& positions, int x, int y) { return !std::isnan(positions.at(x, y, 0)); }

// 0 at every pixel whose 3x3 neighbourhood holds a covered pixel with another flag.
Image flag_steps(const std::vector<signed char>& flag, const Image& positions) {
    const int w = positions.width(), h = positions.height();
    Image out(w, h, 1, 1.0f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const signed char f = flag[size_t(y) * w + x];
            if (f < 0) continue;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
                    const signed char g = flag[size_t(yy) * w + xx];
                    if (g >= 0 && g != f) out.at(x, y) = 0;
                }
        }
    return out;
}

}  // namespace

Image world_positions(const Camera& camera, const Image& depth) {
    const int w = depth.width(), h = depth.height();
    Image out(w, h, 3, std::numeric_limits<float>::quiet_NaN());
    const CameraFrame frame = camera_frame(camera);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double d = depth.at(x, y);
            if (!std::isfinite(d)) continue;
            const Ray ray = primary_ray(camera, frame, x + 0.5, y + 0.5);
            // depth is measured along the view axis: t = depth / cos(ray, axis).
            const Vec3d p = ray.origin + ray.dir * (d / dot(ray.dir, frame.forward));
            for (int c = 0; c < 3; ++c) out.at(x, y, c) = float(p[c]);
        }
    return out;
}

Image same_object_mask(const Image& object_id) {
    const int w = object_id.width(), h = object_id.height();
    Image mask(w, h, 1, 1.0f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx >= 0 && yy >= 0 && xx < w && yy < h && object_id.at(xx, yy) != object_id.at(x, y)) mask.at(x, y) = 0;
                }
    return mask;
}

Image fold_mask(const Image& depth) {
    const int w = depth.width(), h = depth.height();
    std::vector<signed char> kink(size_t(w) * h, 0);
    auto inv = [&](int x, int y) { return 1.0 / double(depth.at(x, y)); };  // 0 where empty (+inf)
    for (int y = 1; y + 1 < h; ++y)
        for (int x = 1; x + 1 < w; ++x) {
            const double c = inv(x, y);
            const double dx = std::abs(inv(x - 1, y) - 2 * c + inv(x + 1, y));
            const double dy = std::abs(inv(x, y - 1) - 2 * c + inv(x, y + 1));
            if (std::max(dx, dy) > kDepthKink * c) kink[size_t(y) * w + x] = 1;
        }
    Image mask(w, h, 1, 1.0f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx >= 0 && yy >= 0 && xx < w && yy < h && kink[size_t(yy) * w + xx]) mask.at(x, y) = 0;
                }
    return mask;
}

Image grazing_mask(const Camera& camera, const Image& positions, const Image& normals) {
    const int w = positions.width(), h = positions.height();
    const CameraFrame frame = camera_frame(camera);
    const bool ortho = std::holds_alternative<OrthographicCamera>(camera.projection);
    std::vector<signed char> grazing(size_t(w) * h, -1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            if (!covered(positions, x, y)) continue;
            const Vec3d v = ortho ? -frame.forward : normalize(frame.eye - at3(positions, x, y));
            grazing[size_t(y) * w + x] = std::abs(dot(at3(normals, x, y), v)) < kGrazingNdotV;
        }
    // The grazing pixels themselves and their neighbours.
    Image mask(w, h, 1, 1.0f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx >= 0 && yy >= 0 && xx < w && yy < h && grazing[size_t(yy) * w + xx] == 1) mask.at(x, y) = 0;
                }
    return mask;
}

LightContinuity light_continuity(const Light& light, const Image& positions, const Image& normals) {
    const int w = positions.width(), h = positions.height();
    std::vector<signed char> lit(size_t(w) * h, -1), in_cone(size_t(w) * h, -1);
    const SpotLight* spot = std::get_if<SpotLight>(&light.kind);
    const double cos_cut = spot ? std::cos(spot->cutoff * 3.14159265358979323846 / 180.0) : 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            if (!covered(positions, x, y)) continue;
            const LightSample<double> ls = sample_light(light, at3(positions, x, y));
            const size_t i = size_t(y) * w + x;
            lit[i] = dot(at3(normals, x, y), ls.l) > 0;
            if (spot) in_cone[i] = -dot(ls.l, spot->direction) >= cos_cut;
        }
    LightContinuity c;
    c.terminator = flag_steps(lit, positions);
    c.cone = spot ? flag_steps(in_cone, positions) : Image(w, h, 1, 1.0f);
    return c;
}

void multiply_into(Image& a, const Image& b) {
    for (size_t i = 0; i < a.size(); ++i) a.data()[i] *= b.data()[i];
}

int64_t count_nonzero(const Image& mask) {
    int64_t n = 0;
    for (size_t i = 0; i < mask.size(); ++i) n += mask.data()[i] != 0;
    return n;
}

}  // namespace phongref
