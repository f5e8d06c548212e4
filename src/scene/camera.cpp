#include "scene/camera.h"

#include <cmath>

namespace phongref {

namespace {
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
}

CameraFrame camera_frame(const Camera& c) {
    CameraFrame f;
    f.eye = c.eye;
    f.forward = normalize(c.target - c.eye);
    f.right = normalize(cross(f.forward, c.up));
    f.up = cross(f.right, f.forward);
    return f;
}

double horizontal_fov(const Camera& c, const PerspectiveCamera& p) {
    return 2.0 * std::atan(aspect_ratio(c) * std::tan(0.5 * p.fov_y * kDegToRad)) / kDegToRad;
}

Mat4 view_matrix(const Camera& c) {
    CameraFrame f = camera_frame(c);
    Mat4 m;
    const Vec3d rows[3] = {f.right, f.up, -f.forward};
    for (int r = 0; r < 3; ++r) {
        m(r, 0) = rows[r].x;
        m(r, 1) = rows[r].y;
        m(r, 2) = rows[r].z;
        m(r, 3) = -dot(rows[r], f.eye);
    }
    return m;
}

// gluPerspective and glOrtho.
Mat4 projection_matrix(const Camera& c) {
    Mat4 m;
    const double n = c.near, fa = c.far, aspect = aspect_ratio(c);
    if (const auto* p = std::get_if<PerspectiveCamera>(&c.projection)) {
        const double t = 1.0 / std::tan(0.5 * p->fov_y * kDegToRad);
        m(0, 0) = t / aspect;
        m(1, 1) = t;
        m(2, 2) = (fa + n) / (n - fa);
        m(2, 3) = 2 * fa * n / (n - fa);
        m(3, 2) = -1;
        m(3, 3) = 0;
    } else {
        const double half_h = 0.5 * std::get<OrthographicCamera>(c.projection).height;
        m(0, 0) = 1.0 / (half_h * aspect);
        m(1, 1) = 1.0 / half_h;
        m(2, 2) = -2.0 / (fa - n);
        m(2, 3) = -(fa + n) / (fa - n);
    }
    return m;
}

Ray primary_ray(const Camera& c, const CameraFrame& f, double sx, double sy) {
    const double x = ndc_x(c, sx), y = ndc_y(c, sy), aspect = aspect_ratio(c);
    if (const auto* p = std::get_if<PerspectiveCamera>(&c.projection)) {
        const double t = std::tan(0.5 * p->fov_y * kDegToRad);
        return {f.eye, normalize(f.forward + (x * t * aspect) * f.right + (y * t) * f.up)};
    }
    const double half_h = 0.5 * std::get<OrthographicCamera>(c.projection).height;
    return {f.eye + (x * half_h * aspect) * f.right + (y * half_h) * f.up, f.forward};
}

}  // namespace phongref
