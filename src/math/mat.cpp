#include "math/vec.h"

namespace phongref {

Mat4 translate(Vec3d t) {
    Mat4 r;
    r(0, 3) = t.x; r(1, 3) = t.y; r(2, 3) = t.z;
    return r;
}

Mat4 scale(Vec3d s) {
    Mat4 r;
    r(0, 0) = s.x; r(1, 1) = s.y; r(2, 2) = s.z;
    return r;
}

// Rodrigues' rotation formula: R = cos t I + sin t [a]x + (1 - cos t) a a^T.
Mat4 rotate(Vec3d axis, double degrees) {
    Vec3d a = normalize(axis);
    double t = degrees * (3.14159265358979323846 / 180.0);
    double c = std::cos(t), s = std::sin(t), k = 1 - c;
    Mat4 r;
    r(0, 0) = c + k * a.x * a.x;       r(0, 1) = k * a.x * a.y - s * a.z; r(0, 2) = k * a.x * a.z + s * a.y;
    r(1, 0) = k * a.y * a.x + s * a.z; r(1, 1) = c + k * a.y * a.y;       r(1, 2) = k * a.y * a.z - s * a.x;
    r(2, 0) = k * a.z * a.x - s * a.y; r(2, 1) = k * a.z * a.y + s * a.x; r(2, 2) = c + k * a.z * a.z;
    return r;
}

double determinant3(const Mat4& a) {
    return a(0, 0) * (a(1, 1) * a(2, 2) - a(1, 2) * a(2, 1)) - a(0, 1) * (a(1, 0) * a(2, 2) - a(1, 2) * a(2, 0)) +
           a(0, 2) * (a(1, 0) * a(2, 1) - a(1, 1) * a(2, 0));
}

// (M^-1)^T = cofactor(M) / det(M) for the 3x3 block.
Mat4 normal_matrix(const Mat4& a) {
    double d = determinant3(a);
    Mat4 r;
    r(0, 0) = (a(1, 1) * a(2, 2) - a(1, 2) * a(2, 1)) / d;
    r(0, 1) = -(a(1, 0) * a(2, 2) - a(1, 2) * a(2, 0)) / d;
    r(0, 2) = (a(1, 0) * a(2, 1) - a(1, 1) * a(2, 0)) / d;
    r(1, 0) = -(a(0, 1) * a(2, 2) - a(0, 2) * a(2, 1)) / d;
    r(1, 1) = (a(0, 0) * a(2, 2) - a(0, 2) * a(2, 0)) / d;
    r(1, 2) = -(a(0, 0) * a(2, 1) - a(0, 1) * a(2, 0)) / d;
    r(2, 0) = (a(0, 1) * a(1, 2) - a(0, 2) * a(1, 1)) / d;
    r(2, 1) = -(a(0, 0) * a(1, 2) - a(0, 2) * a(1, 0)) / d;
    r(2, 2) = (a(0, 0) * a(1, 1) - a(0, 1) * a(1, 0)) / d;
    return r;
}

}  // namespace phongref
