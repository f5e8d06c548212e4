// Vectors, 4x4 matrices and RGB colours as plain value types with free functions.
// Templated on the scalar so the rasteriser (float) and the analytic reference (double)
// evaluate the very same formulas. Not for: anything that knows about scenes or pixels.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>

namespace phongref {

template <class T>
struct Vec3T {
    T x{}, y{}, z{};
    constexpr T operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
    constexpr T& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
    friend constexpr bool operator==(const Vec3T&, const Vec3T&) = default;
};
using Vec3 = Vec3T<float>;
using Vec3d = Vec3T<double>;

template <class T> constexpr Vec3T<T> operator+(Vec3T<T> a, Vec3T<T> b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
template <class T> constexpr Vec3T<T> operator-(Vec3T<T> a, Vec3T<T> b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
template <class T> constexpr Vec3T<T> operator-(Vec3T<T> a) { return {-a.x, -a.y, -a.z}; }
template <class T> constexpr Vec3T<T> operator*(Vec3T<T> a, T s) { return {a.x * s, a.y * s, a.z * s}; }
template <class T> constexpr Vec3T<T> operator*(T s, Vec3T<T> a) { return {a.x * s, a.y * s, a.z * s}; }
template <class T> constexpr Vec3T<T> operator/(Vec3T<T> a, T s) { return {a.x / s, a.y / s, a.z / s}; }
template <class T> constexpr Vec3T<T>& operator+=(Vec3T<T>& a, Vec3T<T> b) { a = a + b; return a; }
template <class T> constexpr T dot(Vec3T<T> a, Vec3T<T> b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
template <class T> constexpr Vec3T<T> cross(Vec3T<T> a, Vec3T<T> b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <class T> T length(Vec3T<T> a) { return std::sqrt(dot(a, a)); }
template <class T> Vec3T<T> normalize(Vec3T<T> a) { return a / length(a); }
template <class U, class T> constexpr Vec3T<U> cast(Vec3T<T> a) { return {U(a.x), U(a.y), U(a.z)}; }
template <class T> bool is_finite(Vec3T<T> a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }

// Mirror reflection of w about unit n: B(w) = 2(w.n)n - w (lecture, "How to compute the
// reflection vector?"). w need not be unit; n must be.
template <class T> constexpr Vec3T<T> reflect(Vec3T<T> w, Vec3T<T> n) { return T(2) * dot(w, n) * n - w; }
// Blinn's halfway vector h = normalize(l + v) (Blinn 1977). l and v unit, pointing away from the surface.
template <class T> Vec3T<T> half_vector(Vec3T<T> l, Vec3T<T> v) { return normalize(l + v); }

// Linear-light RGB. Same layout as Vec3 but a distinct type, so a colour is never
// passed where a direction is expected. Products are per channel (docs/shading.md's ⊗).
template <class T>
struct RgbT {
    T r{}, g{}, b{};
    constexpr T operator[](int i) const { return i == 0 ? r : (i == 1 ? g : b); }
    constexpr T& operator[](int i) { return i == 0 ? r : (i == 1 ? g : b); }
    friend constexpr bool operator==(const RgbT&, const RgbT&) = default;
};
using Rgb = RgbT<float>;
using Rgbd = RgbT<double>;
template <class T> constexpr RgbT<T> operator+(RgbT<T> a, RgbT<T> b) { return {a.r + b.r, a.g + b.g, a.b + b.b}; }
template <class T> constexpr RgbT<T> operator*(RgbT<T> a, RgbT<T> b) { return {a.r * b.r, a.g * b.g, a.b * b.b}; }
template <class T> constexpr RgbT<T> operator*(RgbT<T> a, T s) { return {a.r * s, a.g * s, a.b * s}; }
template <class T> constexpr RgbT<T>& operator+=(RgbT<T>& a, RgbT<T> b) { a = a + b; return a; }
template <class U, class T> constexpr RgbT<U> cast(RgbT<T> a) { return {U(a.r), U(a.g), U(a.b)}; }
template <class T> constexpr bool is_black(RgbT<T> a) { return a.r == 0 && a.g == 0 && a.b == 0; }
template <class T> constexpr T max_channel(RgbT<T> a) { return std::max({a.r, a.g, a.b}); }

// Row-major 4x4 matrix acting on column vectors: p' = M p.
struct Mat4 {
    std::array<double, 16> m{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    constexpr double operator()(int r, int c) const { return m[r * 4 + c]; }
    constexpr double& operator()(int r, int c) { return m[r * 4 + c]; }
    friend constexpr bool operator==(const Mat4&, const Mat4&) = default;
};

inline Mat4 operator*(const Mat4& a, const Mat4& b) {
    Mat4 r;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            double s = 0;
            for (int k = 0; k < 4; ++k) s += a(i, k) * b(k, j);
            r(i, j) = s;
        }
    return r;
}
inline Vec3d transform_point(const Mat4& a, Vec3d p) {
    double x = a(0, 0) * p.x + a(0, 1) * p.y + a(0, 2) * p.z + a(0, 3);
    double y = a(1, 0) * p.x + a(1, 1) * p.y + a(1, 2) * p.z + a(1, 3);
    double z = a(2, 0) * p.x + a(2, 1) * p.y + a(2, 2) * p.z + a(2, 3);
    double w = a(3, 0) * p.x + a(3, 1) * p.y + a(3, 2) * p.z + a(3, 3);
    return {x / w, y / w, z / w};
}
inline Vec3d transform_vector(const Mat4& a, Vec3d v) {
    return {a(0, 0) * v.x + a(0, 1) * v.y + a(0, 2) * v.z, a(1, 0) * v.x + a(1, 1) * v.y + a(1, 2) * v.z,
            a(2, 0) * v.x + a(2, 1) * v.y + a(2, 2) * v.z};
}
Mat4 translate(Vec3d t);
Mat4 scale(Vec3d s);
Mat4 rotate(Vec3d axis, double degrees);  // right-handed, about a unit-normalised axis
double determinant3(const Mat4& a);        // of the upper-left 3x3 block
// Inverse transpose of the upper-left 3x3 block, for transforming normals; requires determinant3 != 0.
Mat4 normal_matrix(const Mat4& a);

}  // namespace phongref
