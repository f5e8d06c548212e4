// The seeded scene generator: draws objects, a ground plane, camera, lights and materials in
// world units, writes them as scene JSON, and redraws until the cross-validation's
// checkability rule holds. Not for: validating scenes (the loader does that) or the rule
// itself (src/masks/checkable.h, which renders).
//
// Determinism across machines and compilers rests on three things: every random number comes
// from the xoshiro256** stream below (never a std distribution, whose algorithms are
// implementation-defined); the only maths used are IEEE + - * / and sqrt, which are correctly
// rounded everywhere, with exp2, log2, sin and cos written out as series here rather than
// taken from a libm that may differ in the last bit; and the target compiles with
// -ffp-contract=off, so no compiler fuses a * b + c into an FMA on one machine and not on
// another. Random draws are never two arguments of one function call, whose evaluation order
// C++ leaves open; braced lists ({a(), b(), c()}) are evaluated left to right.
#include "scenegen/random_scene.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <vector>

#include "base/format.h"
#include "masks/checkable.h"
#include "math/vec.h"
#include "scene/load_scene.h"
#include "scenegen/gen_scene.h"

namespace phongref::scenegen {
namespace {

// This file's own dot, cross, length, normalize, matrix product and point transform. math/vec.h
// has the same, but as inline functions other files compile too (with FMA contraction), and the
// linker may keep any one copy of an inline function that was not inlined; these internal ones
// are always this file's code. As non-templates they win overload resolution over vec.h's.
double dot(Vec3d a, Vec3d b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec3d cross(Vec3d a, Vec3d b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
double length(Vec3d a) { return std::sqrt(dot(a, a)); }
Vec3d normalize(Vec3d a) { return a / length(a); }
Mat4 mul(const Mat4& a, const Mat4& b) {
    Mat4 r;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            double s = 0;
            for (int k = 0; k < 4; ++k) s += a(i, k) * b(k, j);
            r(i, j) = s;
        }
    return r;
}
Vec3d apply(const Mat4& a, Vec3d p) {  // an affine transform of a point (last row 0 0 0 1)
    return {a(0, 0) * p.x + a(0, 1) * p.y + a(0, 2) * p.z + a(0, 3), a(1, 0) * p.x + a(1, 1) * p.y + a(1, 2) * p.z + a(1, 3),
            a(2, 0) * p.x + a(2, 1) * p.y + a(2, 2) * p.z + a(2, 3)};
}

// ---- random numbers ------------------------------------------------------------------------------

// splitmix64's output function: a bijection of 64-bit words that mixes every input bit.
uint64_t mix64(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}
uint64_t splitmix64(uint64_t& state) {
    state += 0x9e3779b97f4a7c15ULL;
    return mix64(state);
}
uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

constexpr double kPi = 3.141592653589793;
constexpr double kLn2 = 0.6931471805599453;

// 2^y: 2^floor(y) exactly (ldexp) times the Taylor series of e^(f ln 2), f in [0, 1), whose
// 22nd term is below 1e-25.
double exp2_series(double y) {
    double n = std::floor(y);
    double x = (y - n) * kLn2, term = 1, sum = 1;
    for (int k = 1; k <= 22; ++k) {
        term = term * x / k;
        sum += term;
    }
    return std::ldexp(sum, int(n));
}
// log2 v for v > 0: v = m 2^e with m in [sqrt(1/2), sqrt(2)), ln m = 2 atanh((m-1)/(m+1)) with
// |z| <= 0.172, so the series to z^41 is exact to double precision.
double log2_series(double v) {
    int e = 0;
    double m = std::frexp(v, &e);
    if (m < 0.7071067811865476) {
        m *= 2;
        e -= 1;
    }
    double z = (m - 1) / (m + 1), z2 = z * z, term = z, sum = 0;
    for (int k = 1; k <= 41; k += 2) {
        sum += term / k;
        term *= z2;
    }
    return e + 2 * sum / kLn2;
}
// sin and cos of x radians: reduced by multiples of pi/2 to |r| <= pi/4, where the Taylor
// series to r^23 leave an error below 1e-20. Good for the few turns used here.
struct SinCos {
    double s, c;
};
SinCos sin_cos(double x) {
    double q = std::round(x / (kPi / 2));
    double r = x - q * (kPi / 2), r2 = r * r;
    double sn = 0, cs = 0, ts = r, tc = 1;
    for (int k = 1; k <= 23; k += 2) {
        sn += ts;
        ts *= -r2 / double((k + 1) * (k + 2));
    }
    for (int k = 0; k <= 22; k += 2) {
        cs += tc;
        tc *= -r2 / double((k + 1) * (k + 2));
    }
    switch (((long long)q % 4 + 4) % 4) {
        case 0: return {sn, cs};
        case 1: return {cs, -sn};
        case 2: return {-sn, -cs};
        default: return {-cs, sn};
    }
}
SinCos sin_cos_deg(double degrees) { return sin_cos(degrees * (kPi / 180)); }


// ---- numbers and JSON text -----------------------------------------------------------------------

// Rounded to the 6 significant digits the scene text holds, so the generator computes with
// exactly the values the loader will read.
double r6(double x) {
    if (x == 0) return 0;
    char buf[40];
    auto r = std::to_chars(buf, buf + sizeof buf, x, std::chars_format::general, 6);
    double y = 0;
    std::from_chars(buf, r.ptr, y);
    return y;
}
Vec3d r6(Vec3d v) { return {r6(v.x), r6(v.y), r6(v.z)}; }
Rgbd r6(Rgbd c) { return {r6(c.r), r6(c.g), r6(c.b)}; }

// Shortest round-trip text of x exactly as it is (for the double-root attenuation, whose
// b^2 = 4ac must survive the round trip bit for bit).
std::string exact_number(double x) { return format_shortest(x); }
std::string num(double x) { return short_number(x); }
std::string triple(double x, double y, double z) {
    // Appended piece by piece: "[" + std::string temporaries trips GCC 12's -Wrestrict false positive.
    std::string r = "[";
    r += num(x);
    r += ", ";
    r += num(y);
    r += ", ";
    r += num(z);
    r += "]";
    return r;
}
std::string vec(Vec3d v) { return triple(v.x, v.y, v.z); }
std::string rgb(Rgbd c) { return triple(c.r, c.g, c.b); }
std::string json_string(const std::string& s) {
    std::string r = "\"";
    for (char ch : s) {
        if (ch == '"' || ch == '\\') r += '\\', r += ch;
        else if ((unsigned char)ch < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", (unsigned char)ch);
            r += buf;
        } else r += ch;
    }
    return r + "\"";
}

// ---- geometry ------------------------------------------------------------------------------------

// Rodrigues' formula as in math/mat.cpp, but on this file's sin and cos (see the top comment).
Mat4 rotation(Vec3d axis, double degrees) {
    Vec3d a = normalize(axis);
    SinCos t = sin_cos_deg(degrees);
    double c = t.c, s = t.s, k = 1 - c;
    Mat4 r;
    r(0, 0) = c + k * a.x * a.x;       r(0, 1) = k * a.x * a.y - s * a.z; r(0, 2) = k * a.x * a.z + s * a.y;
    r(1, 0) = k * a.y * a.x + s * a.z; r(1, 1) = c + k * a.y * a.y;       r(1, 2) = k * a.y * a.z - s * a.x;
    r(2, 0) = k * a.z * a.x - s * a.y; r(2, 1) = k * a.z * a.y + s * a.x; r(2, 2) = c + k * a.z * a.z;
    return r;
}
Mat4 translation(Vec3d t) {
    Mat4 r;
    r(0, 3) = t.x, r(1, 3) = t.y, r(2, 3) = t.z;
    return r;
}
Mat4 scaling(Vec3d s) {
    Mat4 r;
    r(0, 0) = s.x, r(1, 1) = s.y, r(2, 2) = s.z;
    return r;
}
// Direction of a transformed normal: cofactor(M) n, which is det(M) (M^-1)^T n; the sign of
// det is put back so mirroring transforms keep the normal's side, as the loader does.
Vec3d transform_normal(const Mat4& a, Vec3d n) {
    Vec3d c0{a(1, 1) * a(2, 2) - a(1, 2) * a(2, 1), -(a(0, 1) * a(2, 2) - a(0, 2) * a(2, 1)),
             a(0, 1) * a(1, 2) - a(0, 2) * a(1, 1)};
    Vec3d c1{-(a(1, 0) * a(2, 2) - a(1, 2) * a(2, 0)), a(0, 0) * a(2, 2) - a(0, 2) * a(2, 0),
             -(a(0, 0) * a(1, 2) - a(0, 2) * a(1, 0))};
    Vec3d c2{a(1, 0) * a(2, 1) - a(1, 1) * a(2, 0), -(a(0, 0) * a(2, 1) - a(0, 1) * a(2, 0)),
             a(0, 0) * a(1, 1) - a(0, 1) * a(1, 0)};
    double det = a(0, 0) * c0.x + a(0, 1) * c1.x + a(0, 2) * c2.x;
    Vec3d r{dot(Vec3d{c0.x, c1.x, c2.x}, n), dot(Vec3d{c0.y, c1.y, c2.y}, n), dot(Vec3d{c0.z, c1.z, c2.z}, n)};
    return det < 0 ? -r : r;
}
Vec3d any_perpendicular(Vec3d n) {
    // The loader's default u for a plane: the world axis least aligned with n, made perpendicular.
    int k = 0;
    for (int i = 1; i < 3; ++i)
        if (std::abs(n[i]) < std::abs(n[k])) k = i;
    Vec3d axis{0, 0, 0};
    axis[k] = 1;
    return normalize(axis - dot(axis, n) * n);
}

// The reference meshes: triangle counts after triangulation (for the scene's triangle budget)
// and bounding boxes, which stand in for the vertices only if a file cannot be read (the
// loader then rejects the scene anyway).
struct MeshInfo {
    const char* file;
    const char* label;
    Vec3d lo, hi;
    int triangles;
};
constexpr MeshInfo kMeshes[] = {
    {"octahedron.obj", "octahedron", {-1, -1, -1}, {1, 1, 1}, 8},
    {"suzanne.obj", "suzanne", {-3.86125, 0.267311, 3.25233}, {-1.126875, 2.236061, 4.955455}, 968},
    {"spot.obj", "spot", {-0.471552, -0.736784, -0.668909}, {0.471552, 0.953646, 1.049}, 5856},
};

// The vertex positions ("v x y z" lines) of an OBJ file, rounded to float as tinyobjloader
// reads them for the loader, so objects can be framed and set on the ground by their real
// extent rather than by a rotated box around them. Read once per file and process; empty when
// the file cannot be read. std::from_chars rounds correctly, so this is the same everywhere.
const std::vector<Vec3d>& obj_vertices(const std::string& path) {
    static std::mutex mutex;
    static std::map<std::string, std::vector<Vec3d>> cache;
    std::lock_guard<std::mutex> lock(mutex);
    auto it = cache.find(path);
    if (it != cache.end()) return it->second;
    std::vector<Vec3d> vertices;
    std::ifstream in(path, std::ios::binary);
    for (std::string line; std::getline(in, line);) {
        if (line.size() < 2 || line[0] != 'v' || (line[1] != ' ' && line[1] != '\t')) continue;
        const char* p = line.data() + 1;
        const char* end = line.data() + line.size();
        Vec3d v;
        bool ok = true;
        for (int i = 0; i < 3 && ok; ++i) {
            while (p < end && (*p == ' ' || *p == '\t')) ++p;
            double x = 0;
            auto r = std::from_chars(p, end, x);
            ok = r.ec == std::errc();
            p = r.ptr;
            v[i] = double(float(x));
        }
        if (ok) vertices.push_back(v);
    }
    return cache.emplace(path, std::move(vertices)).first->second;
}

void add_translate(GenObject& o, Vec3d t) {
    t = r6(t);
    o.steps.push_back("{\"translate\": " + vec(t) + "}");
    o.local = mul(translation(t), o.local);
}
void add_scale(GenObject& o, Vec3d s) {
    s = r6(s);
    if (s.x == s.y && s.y == s.z) o.steps.push_back("{\"scale\": " + num(s.x) + "}");
    else o.steps.push_back("{\"scale\": " + vec(s) + "}");
    o.local = mul(scaling(s), o.local);
}
void add_rotate(GenObject& o, Vec3d axis, double degrees) {
    axis = r6(axis);
    degrees = r6(degrees);
    o.steps.push_back("{\"rotate\": {\"axis\": " + vec(axis) + ", \"degrees\": " + num(degrees) + "}}");
    o.local = mul(rotation(axis, degrees), o.local);
}
void random_rotate(Rng& rng, GenObject& o) {
    Vec3d axis = rng.unit_vector();
    double degrees = rng.uniform(-180, 180);
    add_rotate(o, axis, degrees);
}
// A random scale step: mostly uniform, sometimes per axis, sometimes mirroring (one or three
// negative factors); returns a word for the description ("" for uniform).
std::string random_scale(Rng& rng, GenObject& o, double k) {
    double p = rng.u01();
    if (p < 0.6) {
        add_scale(o, {k, k, k});
        return "";
    }
    Vec3d s{k * rng.uniform(0.55, 1.45), k * rng.uniform(0.55, 1.45), k * rng.uniform(0.55, 1.45)};
    if (p < 0.85) {
        add_scale(o, s);
        return "non-uniformly scaled";
    }
    if (rng.chance(0.7)) {
        int axis = rng.integer(0, 2);
        s[axis] = -s[axis];
    } else {
        s = -s;
    }
    add_scale(o, s);
    return "mirrored";
}
void compute_local_box(GenObject& o) {
    Aabb b;
    const Mat4& m = o.local;
    o.fit_points.clear();
    o.fit_radius = 0;
    switch (o.kind) {
        case Kind::sphere: {
            // Exact for an ellipsoid M (r S^2): half extent along axis i is r |row i of M|.
            Vec3d c = apply(m, {0, 0, 0});
            Vec3d row;
            for (int i = 0; i < 3; ++i) {
                row[i] = std::sqrt(m(i, 0) * m(i, 0) + m(i, 1) * m(i, 1) + m(i, 2) * m(i, 2));
                b.lo[i] = c[i] - o.radius * row[i];
                b.hi[i] = c[i] + o.radius * row[i];
            }
            // A similarity has equal row lengths: a round sphere, framed by centre and radius;
            // an ellipsoid by its box's corners.
            if (std::abs(row.x - row.y) <= 1e-9 * row.x && std::abs(row.x - row.z) <= 1e-9 * row.x) {
                o.fit_points = {c};
                o.fit_radius = o.radius * row.x;
            } else {
                o.fit_points = b.corners();
            }
            break;
        }
        case Kind::card:
        case Kind::ground: {
            Vec3d u = o.u, v = cross(o.normal, o.u);
            for (int i = 0; i < 4; ++i) {
                double su = i & 1 ? 0.5 : -0.5, sv = i & 2 ? 0.5 : -0.5;
                o.fit_points.push_back(apply(m, u * (su * o.size[0]) + v * (sv * o.size[1])));
                b.add(o.fit_points.back());
            }
            break;
        }
        case Kind::box:
            for (Vec3d p : Aabb{-o.half, o.half}.corners()) o.fit_points.push_back(apply(m, p));
            for (Vec3d p : o.fit_points) b.add(p);
            break;
        case Kind::obj:
            if (o.vertices && !o.vertices->empty()) {
                for (Vec3d p : *o.vertices) o.fit_points.push_back(apply(m, p));
            } else {
                // Unreadable file: the transformed corners of the mesh's box, a looser bound.
                for (Vec3d p : Aabb{kMeshes[o.mesh].lo, kMeshes[o.mesh].hi}.corners())
                    o.fit_points.push_back(apply(m, p));
            }
            for (Vec3d p : o.fit_points) b.add(p);
            break;
    }
    o.local_box = b;
}


// ---- drawing each part ---------------------------------------------------------------------------

GenMaterial random_material(Rng& rng, const std::string& name) {
    GenMaterial m;
    m.name = name;
    m.phong = rng.chance(0.5);
    m.write_model = m.phong || rng.chance(0.7);  // blinn-phong is the default; leave it out sometimes
    m.shininess = r6(rng.log_uniform(0.5, 5000));
    if (rng.chance(0.04)) {
        m.kd = {0, 0, 0};  // a purely specular (or emissive) surface
    } else {
        m.kd = {rng.uniform(0.05, 0.85), rng.uniform(0.05, 0.85), rng.uniform(0.05, 0.85)};
        if (rng.chance(0.15)) m.kd[rng.integer(0, 2)] = 0;
    }
    double p = rng.u01();
    if (p < 0.12) {
        m.ks = {0, 0, 0};
    } else if (p < 0.55) {
        double g = rng.uniform(0.05, 0.8);
        m.ks = {g, g, g};
        m.ks_grey_number = rng.chance(0.5);
    } else {
        m.ks = {rng.uniform(0, 0.8), rng.uniform(0, 0.8), rng.uniform(0, 0.8)};
    }
    if (rng.chance(0.35)) {
        if (rng.chance(0.5)) m.ka = m.kd;
        else m.ka = {rng.uniform(0, 0.6), rng.uniform(0, 0.6), rng.uniform(0, 0.6)};
    }
    if (rng.chance(0.15)) m.ke = {rng.uniform(0, 0.25), rng.uniform(0, 0.25), rng.uniform(0, 0.25)};
    m.ka = r6(m.ka), m.kd = r6(m.kd), m.ks = r6(m.ks), m.ke = r6(m.ke);
    return m;
}

// Attenuation a + b d + c d^2 for a light at distance `dist` from what it lights, drawn so that
// a + b dist + c dist^2 = k in [0.7, 1.4]: the light neither dies out nor blinds at the scene,
// whatever the scene's scale. In the variable t = d / dist the polynomial is A + B t + C t^2,
// so a = A, b = B / dist, c = C / dist^2. Without a constant term att grows without bound near
// the light, so those cases first move the light out to at least min_dist_a0.
void random_attenuation(Rng& rng, GenLight& l, double& dist, double min_dist_a0) {
    static const char* const kCases[] = {"constant", "linear",        "quadratic", "a=0 linear", "a=0 quadratic",
                                         "a=0 linear+quadratic", "real roots", "double root", "complex roots"};
    if (rng.chance(0.22)) {
        l.att_case = "none";
        l.write_att = rng.chance(0.5);
        return;
    }
    int which = rng.integer(0, 8);
    l.att_case = kCases[which];
    if (which >= 3 && which <= 5) dist = std::max(dist, min_dist_a0);
    double k = rng.uniform(0.7, 1.4), A = 0, B = 0, C = 0;
    switch (which) {
        case 0:  // constant only, a != 1
            A = rng.chance(0.5) ? rng.uniform(0.5, 0.9) : rng.uniform(1.1, 2);
            break;
        case 1: {
            double w = rng.uniform(0.2, 0.8);
            A = w * k, B = (1 - w) * k;
            break;
        }
        case 2: {
            double w = rng.uniform(0.2, 0.8);
            A = w * k, C = (1 - w) * k;
            break;
        }
        case 3: B = k; break;
        case 4: C = k; break;
        case 5: {
            double w = rng.uniform(0.2, 0.8);
            B = w * k, C = (1 - w) * k;
            break;
        }
        case 6: {
            // C (t + r1)(t + r2) with r2 >= 1.5 r1: (r1 + r2)^2 >= 6.25 r1 r2 > 4 r1 r2 by 50 %,
            // far beyond the 6-digit rounding of the written numbers.
            double r1 = rng.log_uniform(0.05, 3);
            double r2 = r1 * rng.log_uniform(1.5, 10);
            C = k / ((1 + r1) * (1 + r2));
            A = C * r1 * r2, B = C * (r1 + r2);
            break;
        }
        case 7: {
            // (q + s d)^2 with q and s rounded to 8 significant bits, so that a = q^2, b = 2 q s,
            // c = s^2 and b^2 = 4 a c are all exact in double, and written exactly.
            double ratio = rng.uniform(0.1, 3);  // root at d = -ratio dist
            double s = std::sqrt(k) / (dist * (1 + ratio)), q = ratio * s * dist;
            auto bits8 = [](double x) {
                int e = 0;
                double m = std::frexp(x, &e);
                return std::ldexp(std::round(m * 256), e - 8);
            };
            q = bits8(q), s = bits8(s);
            l.att[0] = q * q, l.att[1] = 2 * q * s, l.att[2] = s * s;
            l.exact_att = true;
            return;
        }
        default: {
            // b^2 < 4ac: B between 10 % and 90 % of 2 sqrt(A C), then scaled to sum to k.
            double w = rng.uniform(0.2, 0.8);
            A = w, C = 1 - w;
            B = rng.uniform(0.1, 0.9) * 2 * std::sqrt(A * C);
            double f = k / (A + B + C);
            A *= f, B *= f, C *= f;
            break;
        }
    }
    l.att[0] = r6(A), l.att[1] = r6(B / dist), l.att[2] = r6(C / (dist * dist));
}

// Rejection-samples a direction whose y lies in [ylo, yhi] and whose cosine with `toward` is at
// least min_cos (-1: any); every such set used here has a large measure, so this ends fast.
Vec3d direction_in(Rng& rng, double ylo, double yhi, Vec3d toward, double min_cos) {
    for (int i = 0;; ++i) {
        Vec3d v = rng.unit_vector();
        if (v.y >= ylo && v.y <= yhi && (min_cos <= -1 || dot(v, toward) >= min_cos)) return v;
        if (i > 10000) min_cos = -1;  // a never-met cone constraint gives way to the band alone
    }
}

std::string mesh_file(const RandomSceneOptions& options, int mesh) {
    return (std::filesystem::path(options.mesh_dir) / kMeshes[mesh].file).string();
}

}  // namespace

// ---- the plain types' members (not inline: gen_scene.h says why) ---------------------------------

Rng::Rng(uint64_t seed, uint64_t index, uint64_t draw) {
    uint64_t state = mix64(mix64(seed) ^ index);
    if (draw > 0) state = mix64(state ^ mix64(draw));
    for (uint64_t& w : s_) w = splitmix64(state);
}
uint64_t Rng::next() {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
}
double Rng::u01() { return double(next() >> 11) * 0x1.0p-53; }
double Rng::uniform(double lo, double hi) { return lo + (hi - lo) * u01(); }
double Rng::log_uniform(double lo, double hi) { return lo * exp2_series(u01() * log2_series(hi / lo)); }
int Rng::integer(int lo, int hi) { return lo + int(next() % uint64_t(hi - lo + 1)); }
bool Rng::chance(double p) { return u01() < p; }
Vec3d Rng::unit_vector() {
    for (;;) {
        Vec3d v{uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
        double q = dot(v, v);
        if (q > 0.01 && q <= 1) return v / std::sqrt(q);
    }
}
Vec3d Rng::in_ball() {
    for (;;) {
        Vec3d v{uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
        if (dot(v, v) <= 1) return v;
    }
}

void Aabb::add(Vec3d p) {
    for (int i = 0; i < 3; ++i) lo[i] = std::min(lo[i], p[i]), hi[i] = std::max(hi[i], p[i]);
}
void Aabb::add(const Aabb& b) { add(b.lo), add(b.hi); }
Vec3d Aabb::centre() const { return (lo + hi) * 0.5; }
Vec3d Aabb::size() const { return hi - lo; }
double Aabb::radius() const { return 0.5 * length(size()); }
Aabb Aabb::shifted(Vec3d t) const { return {lo + t, hi + t}; }
std::vector<Vec3d> Aabb::corners() const {
    std::vector<Vec3d> c;
    for (int i = 0; i < 8; ++i) c.push_back({i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z});
    return c;
}

Aabb GenObject::world_box() const { return local_box.shifted(offset); }
Mat4 GenObject::full() const { return mul(translation(offset), local); }

// ---- the stages ----------------------------------------------------------------------------------

namespace {

// Global scale: everything in world units is drawn relative to S.
void draw_scale(Rng& rng, GenScene& scene) {
    double p = rng.u01();
    if (p < 0.15) scene.S = 1e-3, scene.scale_label = "millimetre scale (x0.001)";
    else if (p < 0.35) scene.S = r6(rng.log_uniform(10, 1000)), scene.scale_label = "scale x" + num(scene.S);
    else scene.S = r6(rng.log_uniform(0.4, 2.5)), scene.scale_label = "scale x" + num(scene.S);
}

// A sphere of diameter s_obj, placed by "center", by a uniform scale, or by a random scale and
// rotation; returns the description word of random_scale.
std::string draw_sphere(Rng& rng, GenObject& o, double s_obj, int triangles_so_far) {
    std::string word;
    o.segments = rng.integer(16, 96);
    o.rings = std::clamp(int(std::round(o.segments * rng.uniform(0.35, 0.65))), 6, 64);
    // Keep the scene's triangle count moderate (< 60k) so that it renders fast.
    while (triangles_so_far + 2 * o.segments * (o.rings - 1) > 50000 && o.segments > 16)
        o.segments /= 2, o.rings = std::max(6, o.rings / 2);
    o.triangles = 2 * o.segments * (o.rings - 1);
    double mode = rng.u01();
    o.radius = r6(s_obj / 2);
    if (mode < 0.4) {
        // no transform: the placement goes into "center"
    } else if (mode < 0.55) {
        double k = rng.log_uniform(0.5, 2);
        o.radius = r6(s_obj / 2 / k);
        add_scale(o, {k, k, k});
    } else {
        double k = rng.log_uniform(0.5, 2);
        o.radius = r6(s_obj / 2 / k);
        word = random_scale(rng, o, k);
        random_rotate(rng, o);
    }
    o.label = "sphere " + std::to_string(o.segments) + "x" + std::to_string(o.rings);
    return word;
}

std::string draw_box(Rng& rng, GenObject& o, double s_obj) {
    std::string word;
    o.half = r6(Vec3d{rng.uniform(0.35, 1), rng.uniform(0.35, 1), rng.uniform(0.35, 1)} * (s_obj / 2));
    o.triangles = 12;
    double mode = rng.u01();
    if (mode < 0.3) {
        // axis-aligned, the placement goes into min and max
    } else if (mode < 0.55) {
        add_rotate(o, {0, 1, 0}, rng.uniform(-90, 90));
    } else if (mode < 0.85) {
        random_rotate(rng, o);
    } else {
        // rotate, then scale per axis: a sheared parallelepiped (or a mirrored one)
        random_rotate(rng, o);
        word = random_scale(rng, o, 1);
        word = word.empty() ? "rotated then scaled" : "sheared, " + word;
    }
    o.label = "box";
    return word;
}

std::string draw_card(Rng& rng, GenObject& o, double s_obj) {
    std::string word;
    o.size[0] = r6(s_obj * rng.uniform(0.6, 1.4));
    o.size[1] = r6(s_obj * rng.uniform(0.6, 1.4));
    o.normal = r6(rng.unit_vector());
    o.write_u = rng.chance(0.5);
    if (o.write_u) {
        Vec3d u;
        do u = rng.unit_vector();
        while (length(cross(u, normalize(o.normal))) < 0.3);
        o.u = r6(u);
    }
    o.triangles = 2;
    double mode = rng.u01();
    if (mode < 0.7) {
    } else if (mode < 0.9) {
        random_rotate(rng, o);
    } else {
        word = random_scale(rng, o, 1);
        random_rotate(rng, o);
    }
    o.label = "plane";
    return word;
}

// One of the reference meshes, centred, scaled to s_obj across its widest side, mostly rotated.
std::string draw_mesh(Rng& rng, const RandomSceneOptions& options, GenObject& o, double s_obj) {
    double q = rng.u01();
    o.mesh = q < 0.35 ? 0 : q < 0.7 ? 1 : 2;
    const MeshInfo& mi = kMeshes[o.mesh];
    o.triangles = mi.triangles;
    o.file = mesh_file(options, o.mesh);
    o.vertices = &obj_vertices(o.file);
    Aabb mesh_box{mi.lo, mi.hi};
    if (!o.vertices->empty()) {
        mesh_box = {};
        for (Vec3d v : *o.vertices) mesh_box.add(v);
    }
    Vec3d ext = mesh_box.size();
    add_translate(o, -mesh_box.centre());
    std::string word = random_scale(rng, o, s_obj / std::max({ext.x, ext.y, ext.z}));
    if (rng.chance(0.75)) random_rotate(rng, o);
    o.label = std::string("obj ") + mi.label;
    return word;
}

// Object number i's shape and transform, in object space (placement comes after).
GenObject draw_shape(Rng& rng, const RandomSceneOptions& options, const GenScene& scene, int i) {
    GenObject o;
    double p = rng.u01();
    if (options.mesh_dir.empty()) p *= 0.7;  // the obj share goes to the other shapes
    o.kind = p < 0.35 ? Kind::sphere : p < 0.55 ? Kind::box : p < 0.7 ? Kind::card : Kind::obj;
    o.drawn_size = scene.S * rng.log_uniform(0.6, 2.0);  // the object's size (diameter, edge)
    const double s_obj = o.drawn_size;
    std::string word;
    const std::string n = std::to_string(i);
    switch (o.kind) {
        case Kind::sphere: word = draw_sphere(rng, o, s_obj, scene.triangles), o.name = "sphere" + n; break;
        case Kind::box: word = draw_box(rng, o, s_obj), o.name = "box" + n; break;
        case Kind::card: word = draw_card(rng, o, s_obj), o.name = "plane" + n; break;
        case Kind::ground: break;  // drawn once the objects are placed
        case Kind::obj: word = draw_mesh(rng, options, o, s_obj), o.name = std::string(kMeshes[o.mesh].label) + n; break;
    }
    if (!o.steps.empty() && rng.chance(0.06)) o.as_matrix = true, word += word.empty() ? "as a matrix" : ", as a matrix";
    if (!word.empty()) o.label += " (" + word + ")";
    // Plane normals and u as the loader will hold them (normalised, u made perpendicular).
    if (o.kind == Kind::card) {
        o.normal = normalize(o.normal);
        o.u = o.write_u ? normalize(o.u - dot(o.u, o.normal) * o.normal) : any_perpendicular(o.normal);
    }
    compute_local_box(o);
    return o;
}

// Placement: resting on the ground (y = 0) or floating, apart from the objects placed so far by
// their bounding circles (ground: in x-z) or spheres, unless overlap is allowed.
void place_object(Rng& rng, const GenScene& scene, GenObject& o) {
    const bool ground = scene.ground;
    const std::vector<GenObject>& objects = scene.objects;
    auto footprint = [&](const Aabb& b) {
        Vec3d e = b.size();
        return ground ? 0.5 * std::sqrt(e.x * e.x + e.z * e.z) : 0.5 * length(e);
    };
    // Candidates are drawn about the middle of the objects so far, within a radius that starts
    // where two objects would just touch and grows slowly: a compact group, which the camera
    // can frame tightly.
    const double rho = footprint(o.local_box);
    Vec3d middle{0, 0, 0};
    double widest = 0;
    for (const GenObject& q : objects) {
        middle += q.world_box().centre() * (1.0 / objects.size());
        widest = std::max(widest, footprint(q.local_box));
    }
    if (ground) middle.y = 0;
    double spread = (rho + widest) * (scene.allow_overlap ? 0.5 : 1.0);
    Vec3d at{0, 0, 0};
    for (int attempt = 0; !objects.empty(); ++attempt) {
        if (attempt % 8 == 7) spread *= 1.1;
        Vec3d b = middle + rng.in_ball() * spread;
        if (ground) b.y = 0;
        bool free = true;
        for (const GenObject& q : objects) {
            Vec3d d = b - q.world_box().centre();
            if (ground) d.y = 0;
            if (length(d) < rho + footprint(q.local_box)) free = false;
        }
        if (free || scene.allow_overlap) {
            at = b;
            break;
        }
    }
    Vec3d c = o.local_box.centre();
    o.offset = {at.x - c.x, at.y - c.y, at.z - c.z};
    if (ground) {
        // Resting on the ground, or lifted a little; cards always lifted, since a card lying
        // flat at y = 0 would coincide with the ground.
        double lift = (o.kind == Kind::card || rng.chance(0.3)) ? rng.uniform(0.05, 0.5) * o.drawn_size : 0;
        o.offset.y = -o.local_box.lo.y + lift;
    }
    o.offset = r6(o.offset);
}

// The view direction, target and up vector.
void draw_view(Rng& rng, GenScene& scene) {
    GenCamera& cam = scene.camera;
    if (!scene.ground) cam.w = rng.unit_vector();
    else if (cam.below) cam.w = direction_in(rng, -0.94, -0.26, {0, 0, 0}, -1);  // 15..70 degrees below
    else cam.w = direction_in(rng, 0.087, 0.985, {0, 0, 0}, -1);                 // 5..80 degrees above
    cam.target = scene.C + rng.in_ball() * (0.15 * scene.R);
    double p = rng.u01();
    if (p < 0.5) cam.up = {0, 1, 0};
    else if (p < 0.75) cam.up = normalize(Vec3d{0, 1, 0} + rng.in_ball() * 0.4);
    else cam.up = rng.unit_vector();
    // Far from parallel to the view direction (the loader's limit is a sine of 1e-6).
    while (length(cross(cam.w, cam.up)) < 0.2) cam.up = rng.unit_vector();
    cam.up = r6(cam.up);
}

// The field of view (or view height) and the distance at which every object is in frame, then
// the eye (camera.target is still unrounded: the eye is target + w d).
void frame_objects(Rng& rng, GenScene& scene) {
    GenCamera& cam = scene.camera;
    const double R = scene.R, aspect = double(scene.width) / scene.height;
    const Vec3d target = cam.target, w = cam.w;
    // The camera frame (gluLookAt's) depends only on the view direction and up, so the framing
    // can be fitted before the distance is known.
    Vec3d f = -w, right = normalize(cross(f, cam.up)), true_up = cross(right, f);
    // Framing: the objects (not the ground) reach `fill` of the half-frame on the side where they
    // are tightest, so they cover a good part of the image.
    const double fill = rng.uniform(0.75, 1.1);
    double d = 0, tan_x = 0, tan_y = 0, half = 0;
    if (!cam.ortho) {
        cam.fov_y = r6(rng.uniform(10, 90));
        SinCos h = sin_cos_deg(cam.fov_y / 2);
        tan_y = h.s / h.c * fill, tan_x = tan_y * aspect;
    }
    // Every object's box ends at least 0.2 R in front of the eye, so the eye is outside all.
    double d_min = 0;
    for (const GenObject& o : scene.objects) {
        if (o.kind == Kind::ground) continue;
        for (Vec3d p : o.world_box().corners()) d_min = std::max(d_min, -dot(p - target, f) + 0.2 * R);
        for (Vec3d q : o.fit_points) {
            // A point grown by radius rho at lateral offsets (x, y) and depth z beyond the target
            // is in frame when |x| + rho <= tan_x (d + z) and |y| + rho <= tan_y (d + z)
            // (perspective), or |x| + rho <= aspect h / 2 and |y| + rho <= h / 2 (orthographic).
            Vec3d p = q + o.offset - target;
            double x = std::abs(dot(p, right)) + o.fit_radius, y = std::abs(dot(p, true_up)) + o.fit_radius;
            if (!cam.ortho) d = std::max({d, x / tan_x - dot(p, f), y / tan_y - dot(p, f)});
            else half = std::max({half, x / aspect, y});
        }
    }
    if (cam.ortho) {
        cam.view_height = r6(2 * half / fill);
        d = R * rng.uniform(1.5, 5);
    }
    d = std::max(d, d_min);
    // Above the ground the eye stays at least 0.1 R over it, below at least 0.2 R under it.
    if (scene.ground && !cam.below && target.y + w.y * d < 0.1 * R) d = (0.1 * R - target.y) / w.y;
    if (cam.below && target.y + w.y * d > -0.2 * R) d = (-0.2 * R - target.y) / w.y;
    Vec3d eye = target + w * d;
    if (cam.ortho && scene.ground) {
        // Move back until the ground inside the view box lies beyond the near plane: its view
        // depth where the box's four long edges meet it stays well above 0.
        for (int i = 0; i < 60; ++i) {
            double zmin = std::numeric_limits<double>::infinity();
            for (int k = 0; k < 4; ++k) {
                double x = (k & 1 ? 0.5 : -0.5) * cam.view_height * aspect, y = (k & 2 ? 0.5 : -0.5) * cam.view_height;
                // ground y = 0: eye.y + x right.y + y true_up.y + z f.y = 0
                zmin = std::min(zmin, -(eye.y + x * right.y + y * true_up.y) / f.y);
            }
            if (zmin > 0.3 * (d - R)) break;
            d *= 1.25;
            eye = target + w * d;
        }
    }
    cam.d = d;
    cam.eye = r6(eye);
    cam.target = r6(target);
}

// Near and far planes around everything the camera sees.
void draw_depth_range(Rng& rng, GenScene& scene) {
    GenCamera& cam = scene.camera;
    const Vec3d f = normalize(cam.target - cam.eye);
    double zmin = std::numeric_limits<double>::infinity(), zmax = 0;
    for (const GenObject& o : scene.objects) {
        for (Vec3d p : o.world_box().corners()) {
            double z = dot(p - cam.eye, f);
            if (o.kind != Kind::ground) zmin = std::min(zmin, z);
            zmax = std::max(zmax, z);
        }
    }
    double near = std::max(zmin, 0.05 * cam.d) * rng.uniform(0.1, 0.6);
    // Perspective: a ground point is at least |eye.y| from the eye, and inside the frustum
    // (half-diagonal below 64 degrees with the default image sides) its view depth is at least
    // 0.44 |eye.y|, so the near plane cuts no visible ground.
    if (scene.ground && !cam.ortho) near = std::min(near, 0.3 * std::abs(cam.eye.y));
    near = std::max(near, 1e-4 * cam.d);
    double far = std::max(zmax * rng.uniform(1.02, 1.5), near * 2);
    cam.near = r6(near), cam.far = r6(far);
}

// Light number i of n_lights: kind, placement (on the camera's side), cone, attenuation, colours.
GenLight draw_light(Rng& rng, const GenScene& scene, int i, int n_lights) {
    const double R = scene.R;
    const bool per_pixel = scene.shading == "phong";
    GenLight l;
    double p = rng.u01();
    if (!per_pixel && i == 0) p *= 0.65;
    l.type = p < 0.4 ? "point" : p < 0.65 ? "directional" : "spot";
    const bool under = scene.camera.below && i == 0;  // the light that lights the ground seen from below
    Vec3d centre = under ? Vec3d{scene.C.x, 0, scene.C.z} : scene.C;
    // Direction from the scene to the light: the first light on the camera's side, so that what
    // the camera sees is lit; the rest mostly so; all above the ground when there is one.
    const Vec3d w = scene.camera.w;
    Vec3d to_light;
    double min_cos = i == 0 ? 0.3 : (rng.chance(0.7) ? 0.0 : -1);
    if (under) to_light = direction_in(rng, -1, -0.3, w, 0.0);
    else if (scene.ground) to_light = direction_in(rng, 0.26, 1, w, min_cos);
    else to_light = direction_in(rng, -1, 1, w, min_cos);
    to_light = normalize(r6(to_light));
    if (l.type == "directional") {
        l.direction = r6(-to_light);
    } else {
        double dist = R * rng.log_uniform(1.6, 6);
        if (l.type == "spot") {
            double q = rng.u01();
            l.cutoff = q < 0.15 ? 90 : r6(rng.uniform(5, 89));
            q = rng.u01();
            l.exponent = q < 0.3 ? 0 : q < 0.5 ? r6(rng.log_uniform(0.2, 2)) : r6(rng.uniform(2, 50));
            l.write_exponent = l.exponent != 0 || rng.chance(0.5);
            // The cone's radius where it meets the objects is at least half their size.
            if (l.cutoff < 90) {
                SinCos t = sin_cos_deg(l.cutoff);
                dist = std::max(dist, 0.5 * R * t.c / t.s);
            }
        }
        // a = 0 lights at 2.5 R or more: the nearest surface then gets at most
        // (2.5 / 1.5)^2 = 2.8 times the light's strength at the centre.
        random_attenuation(rng, l, dist, 2.5 * R);
        l.position = r6(centre + to_light * dist);
        if (l.type == "spot") {
            Vec3d aim = centre + rng.in_ball() * (0.25 * R);
            if (under) aim.y = 0;
            l.direction = r6(normalize(aim - l.position));
        }
    }
    // Per light, so that n lights together stay about as bright as one: peak pixels near 1.
    const double strength = 1 / std::sqrt(double(n_lights)) * rng.uniform(0.7, 1.4);
    l.Ld = r6(Rgbd{rng.uniform(0.3, 1), rng.uniform(0.3, 1), rng.uniform(0.3, 1)} * strength);
    l.Ls = r6(Rgbd{rng.uniform(0.3, 1), rng.uniform(0.3, 1), rng.uniform(0.3, 1)} * strength);
    double z = rng.u01();
    if (z < 0.1) l.Ls = {0, 0, 0};
    else if (z < 0.16) l.Ld = {0, 0, 0};
    if (rng.chance(0.3)) l.La = r6(Rgbd{rng.uniform(0, 0.08), rng.uniform(0, 0.08), rng.uniform(0, 0.08)});
    l.name = l.type + std::to_string(i);
    l.label = l.type;
    if (l.type == "spot") l.label += " cutoff " + num(l.cutoff) + " exponent " + num(l.exponent);
    if (l.type != "directional") l.label += " attenuation " + l.att_case;
    if (under) l.label += " below the ground";
    if (is_black(l.Ls)) l.label += " Ls 0";
    if (is_black(l.Ld)) l.label += " Ld 0";
    return l;
}

// ---- writing -------------------------------------------------------------------------------------

std::string describe(const GenScene& s) {
    std::string desc = "random scene seed " + std::to_string(s.seed) + " index " + std::to_string(s.index) +
                       (s.draw > 0 ? " draw " + std::to_string(s.draw) : std::string()) + ": " + s.scale_label + "; " +
                       std::to_string(s.lights.size()) + (s.lights.size() == 1 ? " light (" : " lights (");
    for (size_t i = 0; i < s.lights.size(); ++i) desc += (i ? ", " : "") + s.lights[i].label;
    desc += "); " + std::to_string(s.objects.size()) + (s.objects.size() == 1 ? " object (" : " objects (");
    for (size_t i = 0; i < s.objects.size(); ++i)
        desc += (i ? ", " : "") + (s.objects[i].kind == Kind::ground ? s.ground_label : s.objects[i].label);
    desc += ", " + std::to_string(s.triangles + (s.ground ? 2 : 0)) + " triangles); ";
    desc += s.camera.ortho ? "orthographic camera" : "perspective camera fov_y " + num(s.camera.fov_y);
    if (s.camera.below) desc += " below the ground";
    desc += std::string("; sides ") + (s.one_sided ? "one" : "two") + ", shading " + s.shading;
    return desc;
}

std::string light_json(const GenLight& l) {
    std::string j = "{\"type\": \"" + l.type + "\", \"name\": " + json_string(l.name);
    if (l.type != "directional") j += ", \"position\": " + vec(l.position);
    if (l.type != "point") j += ", \"direction\": " + vec(l.direction);
    if (l.type == "spot") {
        j += ", \"cutoff\": " + num(l.cutoff);
        if (l.write_exponent) j += ", \"exponent\": " + num(l.exponent);
    }
    if (l.type != "directional" && l.write_att) {
        auto n = l.exact_att ? exact_number : short_number;
        j += ", \"attenuation\": [" + n(l.att[0]) + ", " + n(l.att[1]) + ", " + n(l.att[2]) + "]";
    }
    if (!is_black(l.La)) j += ", \"La\": " + rgb(l.La);
    j += ", \"Ld\": " + rgb(l.Ld) + ", \"Ls\": " + rgb(l.Ls) + "}";
    return j;
}

std::string material_json(const GenMaterial& m) {
    std::string fields;
    auto field = [&](const std::string& s) { fields += (fields.empty() ? "" : ", ") + s; };
    if (!is_black(m.ka)) field("\"ka\": " + rgb(m.ka));
    field("\"kd\": " + rgb(m.kd));
    if (m.ks_grey_number) field("\"ks\": " + num(m.ks.r));
    else field("\"ks\": " + rgb(m.ks));
    if (!is_black(m.ke)) field("\"ke\": " + rgb(m.ke));
    field("\"shininess\": " + num(m.shininess));
    if (m.write_model) field(std::string("\"model\": ") + (m.phong ? "\"phong\"" : "\"blinn-phong\""));
    return json_string(m.name) + ": {" + fields + "}";
}

std::string object_json(const GenObject& o, const std::string* material) {
    const bool bake = o.steps.empty();
    const Vec3d at = o.offset;
    static const char* const kType[] = {"sphere", "plane", "box", "obj", "plane"};
    std::string j = std::string("{\"type\": \"") + kType[int(o.kind)] + "\", \"name\": " + json_string(o.name);
    if (material) j += ", \"material\": " + json_string(*material);
    switch (o.kind) {
        case Kind::sphere:
            if (bake) j += ", \"center\": " + vec(at);
            j += ", \"radius\": " + num(o.radius) + ", \"segments\": " + std::to_string(o.segments) +
                 ", \"rings\": " + std::to_string(o.rings);
            break;
        case Kind::card:
        case Kind::ground:
            if (bake) j += ", \"center\": " + vec(at);
            j += ", \"normal\": " + vec(r6(o.normal));
            if (o.write_u) j += ", \"u\": " + vec(r6(o.u));
            j += ", \"size\": [" + num(o.size[0]) + ", " + num(o.size[1]) + "]";
            break;
        case Kind::box:
            if (bake) j += ", \"min\": " + vec(r6(at - o.half)) + ", \"max\": " + vec(r6(at + o.half));
            else j += ", \"min\": " + vec(-o.half) + ", \"max\": " + vec(o.half);
            break;
        case Kind::obj: j += ", \"file\": " + json_string(o.file); break;
    }
    if (!bake) {
        j += ", \"transform\": [";
        if (o.as_matrix) {
            Mat4 m = o.full();
            j += "{\"matrix\": [";
            for (int k = 0; k < 16; ++k) j += (k ? ", " : "") + num(m.m[k]);
            j += "]}";
        } else {
            for (const std::string& s : o.steps) j += s + ", ";
            j += "{\"translate\": " + vec(at) + "}";
        }
        j += "]";
    }
    return j + "}";
}

}  // namespace

void draw_scale_and_image(Rng& rng, const RandomSceneOptions& options, GenScene& scene) {
    draw_scale(rng, scene);
    scene.width = rng.integer(options.min_side, options.max_side);
    scene.height = rng.integer(options.min_side, options.max_side);
}

void draw_objects(Rng& rng, const RandomSceneOptions& options, GenScene& scene) {
    const int n_total = rng.integer(1, 5);
    scene.ground = n_total >= 2 && rng.chance(0.5);
    const int n_objects = n_total - (scene.ground ? 1 : 0);
    // A few scenes let objects overlap: intersecting surfaces are valid and worth checking.
    scene.allow_overlap = n_objects >= 2 && rng.chance(0.1);
    for (int i = 0; i < n_objects; ++i) {
        GenObject o = draw_shape(rng, options, scene, i);
        scene.triangles += o.triangles;
        place_object(rng, scene, o);
        scene.objects.push_back(o);
    }
}

void draw_ground(Rng& rng, GenScene& scene) {
    Aabb cluster;
    for (const GenObject& o : scene.objects) cluster.add(o.world_box());
    scene.C = cluster.centre();
    scene.R = std::max(cluster.radius(), 1e-3 * scene.S);
    if (!scene.ground) return;
    const Vec3d C = scene.C;
    GenObject g;
    g.kind = Kind::ground;
    g.name = "ground";
    g.triangles = 2;
    Vec3d e = cluster.size();
    double extent = std::max(e.x, e.z);
    // From a little beyond the objects to 100 times their scale (a 2000-unit plane under 10-unit
    // objects): far-reaching planes stress depth range and the far plane.
    double L = std::max(1.5 * extent, scene.S * rng.log_uniform(4, 100));
    g.size[0] = r6(L * rng.uniform(0.8, 1.25));
    g.size[1] = r6(L * rng.uniform(0.8, 1.25));
    g.normal = {0, 1, 0};
    g.write_u = rng.chance(0.3);
    if (g.write_u) {
        SinCos t = sin_cos_deg(rng.uniform(0, 180));
        g.u = r6(Vec3d{t.c, 0, t.s});
    }
    g.offset = r6(Vec3d{C.x + rng.uniform(-0.2, 0.2) * extent, 0, C.z + rng.uniform(-0.2, 0.2) * extent});
    compute_local_box(g);
    scene.ground_label = "ground plane " + num(r6(g.size[0] / scene.S)) + "x" + num(r6(g.size[1] / scene.S));
    if (rng.chance(0.5)) scene.objects.push_back(g);
    else scene.objects.insert(scene.objects.begin(), g);
}

void draw_camera(Rng& rng, GenScene& scene) {
    scene.camera.ortho = rng.chance(0.3);
    scene.camera.below = scene.ground && rng.chance(0.2);
    draw_view(rng, scene);
    frame_objects(rng, scene);
    draw_depth_range(rng, scene);
}

void draw_lights(Rng& rng, GenScene& scene) {
    const double shading_draw = rng.u01();
    scene.shading = shading_draw < 0.8 ? "phong" : shading_draw < 0.9 ? "gouraud" : "flat";
    // Gouraud shading lights the corners of a large quad only: a spot cone in its middle would
    // leave it black. Such scenes get a point or directional first light (draw_light).
    const int n_lights = rng.integer(1, 4);
    for (int i = 0; i < n_lights; ++i) scene.lights.push_back(draw_light(rng, scene, i, n_lights));
    if (rng.chance(0.5)) scene.ambient = r6(Rgbd{rng.uniform(0.02, 0.12), rng.uniform(0.02, 0.12), rng.uniform(0.02, 0.12)});
}

void draw_materials(Rng& rng, GenScene& scene) {
    std::vector<GenMaterial>& materials = scene.materials;
    for (GenObject& o : scene.objects) {
        if (o.kind != Kind::ground && !materials.empty() && rng.chance(0.2)) {
            o.material = rng.integer(0, int(materials.size()) - 1);  // shared with another object
        } else {
            o.material = int(materials.size());
            // Appended, not "m" + std::to_string(...): that trips GCC 12's -Wrestrict false positive.
            std::string name = "m";
            name += std::to_string(materials.size());
            materials.push_back(random_material(rng, name));
        }
    }
    scene.omit_material = materials.size() == 1 && rng.chance(0.5);
    scene.one_sided = rng.chance(0.3);
    // One-sided scenes cull back faces; turn most cards towards the camera so they are seen.
    if (scene.one_sided)
        for (GenObject& o : scene.objects)
            if (o.kind == Kind::card && rng.chance(0.85)) {
                Vec3d n = transform_normal(o.local, o.normal);
                if (dot(n, scene.camera.eye - o.world_box().centre()) < 0) o.normal = -o.normal, o.u = -o.u;
            }
}

GenScene draw_gen_scene(uint64_t seed, uint64_t index, uint64_t draw, const RandomSceneOptions& options) {
    Rng rng(seed, index, draw);
    GenScene scene;
    scene.seed = seed, scene.index = index, scene.draw = draw;
    draw_scale_and_image(rng, options, scene);
    draw_objects(rng, options, scene);
    draw_ground(rng, scene);
    draw_camera(rng, scene);
    draw_lights(rng, scene);
    draw_materials(rng, scene);
    return scene;
}

std::string write_gen_scene(const GenScene& s) {
    const GenCamera& cam = s.camera;
    std::string j = "{\n";
    j += "  \"description\": " + json_string(describe(s)) + ",\n";
    j += "  \"image\": {\"width\": " + std::to_string(s.width) + ", \"height\": " + std::to_string(s.height) + "},\n";
    j += "  \"camera\": {\"type\": " + std::string(cam.ortho ? "\"orthographic\"" : "\"perspective\"") +
         ", \"eye\": " + vec(cam.eye) + ", \"target\": " + vec(cam.target) + ", \"up\": " + vec(cam.up) +
         (cam.ortho ? ", \"height\": " + num(cam.view_height) : ", \"fov_y\": " + num(cam.fov_y)) +
         ", \"near\": " + num(cam.near) + ", \"far\": " + num(cam.far) + "},\n";
    if (!is_black(s.ambient)) j += "  \"ambient\": " + rgb(s.ambient) + ",\n";
    j += "  \"shading\": \"" + s.shading + "\",\n";
    j += std::string("  \"sides\": \"") + (s.one_sided ? "one" : "two") + "\",\n";
    j += "  \"lights\": [\n";
    for (size_t i = 0; i < s.lights.size(); ++i) j += "    " + light_json(s.lights[i]) + (i + 1 < s.lights.size() ? ",\n" : "\n");
    j += "  ],\n";
    j += "  \"materials\": {\n";
    for (size_t i = 0; i < s.materials.size(); ++i)
        j += "    " + material_json(s.materials[i]) + (i + 1 < s.materials.size() ? ",\n" : "\n");
    j += "  },\n";
    j += "  \"objects\": [\n";
    for (size_t i = 0; i < s.objects.size(); ++i) {
        const std::string* material = s.omit_material ? nullptr : &s.materials[s.objects[i].material].name;
        j += "    " + object_json(s.objects[i], material) + (i + 1 < s.objects.size() ? ",\n" : "\n");
    }
    j += "  ]\n}\n";
    return j;
}

}  // namespace phongref::scenegen

namespace phongref {

std::string short_number(double x) {
    if (x == 0) return "0";
    return scenegen::exact_number(scenegen::r6(x));
}

std::string random_scene_draw(uint64_t seed, uint64_t index, uint64_t draw, const RandomSceneOptions& options) {
    return scenegen::write_gen_scene(scenegen::draw_gen_scene(seed, index, draw, options));
}

std::string random_scene_json(uint64_t seed, uint64_t index, const RandomSceneOptions& options) {
    std::string text;
    for (uint64_t draw = 0; draw < kMaxRandomSceneDraws; ++draw) {
        text = random_scene_draw(seed, index, draw, options);
        // The mesh paths are the ones the generator read its vertices from (relative to the
        // working folder if relative), so the check loads them from there too.
        auto scene = load_scene_text(text, "random scene " + std::to_string(seed) + "/" + std::to_string(index) + ".json", "",
                                     {.allow_outside = true});
        if (!scene) return text;  // the generator's own bug: the caller's loader reports it
        if (checkability(*scene).checkable()) return text;
    }
    return text;
}

}  // namespace phongref