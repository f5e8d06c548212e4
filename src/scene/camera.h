// Camera geometry derived from the scene's camera: the OpenGL-style look-at frame, the
// projection, and where each sample lies. Shared by the rasteriser, the analytic reference and
// the exporters, so every one of them puts pixel centres in the same place.
#pragma once
#include "scene/scene.h"

namespace phongref {

// Orthonormal right-handed frame: forward = normalize(target - eye), right = forward x up,
// true_up = right x forward (gluLookAt). Camera space looks down -Z with +Y up.
struct CameraFrame {
    Vec3d eye, forward, right, up;
};
CameraFrame camera_frame(const Camera& c);

inline double aspect_ratio(const Camera& c) { return double(c.width) / double(c.height); }
// Horizontal field of view in degrees for a perspective camera: 2 atan(aspect tan(fov_y / 2)).
double horizontal_fov(const Camera& c, const PerspectiveCamera& p);

Mat4 view_matrix(const Camera& c);        // world -> camera (eye) space
Mat4 projection_matrix(const Camera& c);  // camera -> clip space, OpenGL conventions (z_ndc in [-1, 1])

// A sample at continuous raster position (sx, sy), with (0, 0) the top-left corner of the image
// and (i + 0.5, j + 0.5) the centre of pixel (i, j), row 0 at the top, in NDC.
inline double ndc_x(const Camera& c, double sx) { return 2.0 * sx / c.width - 1.0; }
inline double ndc_y(const Camera& c, double sy) { return 1.0 - 2.0 * sy / c.height; }

// Primary ray through a raster position, for the analytic reference. dir is unit.
struct Ray {
    Vec3d origin, dir;
};
Ray primary_ray(const Camera& c, const CameraFrame& f, double sx, double sy);

}  // namespace phongref
