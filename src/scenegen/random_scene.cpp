// The seeded scene generator: draws objects, a ground plane, camera, lights and materials in
// world units, writes them as scene JSON, and redraws until the cross-validation's
// checkability rule holds. Not for: validating scenes (the loader does that) or the rule
// itself (src/crossval/checkable.h, which renders).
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

#include "crossval/checkable.h"
#include "math/vec.h"
#include "scene/load_scene.h"

namespace phongref {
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

// xoshiro256** (Blackman and Vigna), its state filled by splitmix64 from (seed, index, draw), so
// that scene i of a stream is drawn without drawing scenes 0..i-1. Draw 0 is the stream of
// (seed, index) alone, as before draws existed; a redraw k >= 1 mixes k in.
class Rng {
public:
    Rng(uint64_t seed, uint64_t index, uint64_t draw) {
        uint64_t state = mix64(mix64(seed) ^ index);
        if (draw > 0) state = mix64(state ^ mix64(draw));
        for (uint64_t& w : s_) w = splitmix64(state);
    }
    uint64_t next() {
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
    double u01() { return double(next() >> 11) * 0x1.0p-53; }  // [0, 1), 53 bits
    double uniform(double lo, double hi) { return lo + (hi - lo) * u01(); }
    double log_uniform(double lo, double hi) { return lo * exp2_series(u01() * log2_series(hi / lo)); }
    int integer(int lo, int hi) {  // inclusive; the modulo bias (< 2^-50) does not matter here
        return lo + int(next() % uint64_t(hi - lo + 1));
    }
    bool chance(double p) { return u01() < p; }
    // Uniform on the unit sphere: rejection from the cube, then normalise.
    Vec3d unit_vector() {
        for (;;) {
            Vec3d v{uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
            double q = dot(v, v);
            if (q > 0.01 && q <= 1) return v / std::sqrt(q);
        }
    }
    Vec3d in_ball() {
        for (;;) {
            Vec3d v{uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
            if (dot(v, v) <= 1) return v;
        }
    }

private:
    uint64_t s_[4];
};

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
std::string exact_number(double x) {
    if (x == 0) return "0";
    char buf[40];
    auto r = std::to_chars(buf, buf + sizeof buf, x);
    return std::string(buf, r.ptr);
}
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


struct Aabb {
    Vec3d lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
             std::numeric_limits<double>::infinity()};
    Vec3d hi{-lo.x, -lo.y, -lo.z};
    void add(Vec3d p) {
        for (int i = 0; i < 3; ++i) lo[i] = std::min(lo[i], p[i]), hi[i] = std::max(hi[i], p[i]);
    }
    void add(const Aabb& b) { add(b.lo), add(b.hi); }
    Vec3d centre() const { return (lo + hi) * 0.5; }
    Vec3d size() const { return hi - lo; }
    double radius() const { return 0.5 * length(size()); }  // of the bounding sphere about centre()
    Aabb shifted(Vec3d t) const { return {lo + t, hi + t}; }
    std::vector<Vec3d> corners() const {
        std::vector<Vec3d> c;
        for (int i = 0; i < 8; ++i) c.push_back({i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z});
        return c;
    }
};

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

// ---- the scene under construction ----------------------------------------------------------------

enum class Kind { sphere, card, box, obj, ground };

struct GenObject {
    Kind kind = Kind::sphere;
    std::string name, label;
    int material = 0;
    int triangles = 0;
    // shape parameters in object space
    double radius = 1;
    int segments = 32, rings = 16;
    Vec3d normal{0, 1, 0}, u{1, 0, 0};
    bool write_u = false;
    double size[2] = {1, 1};
    Vec3d half{0.5, 0.5, 0.5};
    int mesh = 0;
    const std::vector<Vec3d>* vertices = nullptr;  // obj: the file's vertex positions
    // transform: steps as JSON and their composite; the placement offset comes last, written
    // into center / min / max when there are no steps (bake), else as a final translate
    std::vector<std::string> steps;
    Mat4 local;
    bool as_matrix = false;  // write the whole transform as one "matrix" step
    Vec3d offset{0, 0, 0};
    Aabb local_box;  // of the shape under `local`
    // Framing: points (under `local`) the camera must see, each grown by fit_radius (a sphere's
    // centre and radius, else box or plane corners or mesh vertices with radius 0).
    std::vector<Vec3d> fit_points;
    double fit_radius = 0;
    Aabb world_box() const { return local_box.shifted(offset); }
    Mat4 full() const { return mul(translation(offset), local); }
};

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

struct GenLight {
    std::string type, name, label;
    Vec3d position, direction;
    double cutoff = 90, exponent = 0;
    bool write_exponent = true;
    double att[3] = {1, 0, 0};
    bool exact_att = false, write_att = true;
    std::string att_case;
    Rgbd La{0, 0, 0}, Ld{1, 1, 1}, Ls{1, 1, 1};
};

struct GenMaterial {
    std::string name;
    Rgbd ka{0, 0, 0}, kd{0, 0, 0}, ks{0, 0, 0}, ke{0, 0, 0};
    double shininess = 1;
    bool phong = false, write_model = true;
    bool ks_grey_number = false;
};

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

std::string short_number(double x) {
    if (x == 0) return "0";
    return exact_number(r6(x));
}

std::string random_scene_draw(uint64_t seed, uint64_t index, uint64_t draw, const RandomSceneOptions& options) {
    Rng rng(seed, index, draw);
    const bool have_meshes = !options.mesh_dir.empty();

    // ---- global scale: everything in world units is drawn relative to S ----
    double S = 1;
    std::string scale_label;
    {
        double p = rng.u01();
        if (p < 0.15) S = 1e-3, scale_label = "millimetre scale (x0.001)";
        else if (p < 0.35) S = r6(rng.log_uniform(10, 1000)), scale_label = "scale x" + num(S);
        else S = r6(rng.log_uniform(0.4, 2.5)), scale_label = "scale x" + num(S);
    }

    const int width = rng.integer(options.min_side, options.max_side);
    const int height = rng.integer(options.min_side, options.max_side);
    const double aspect = double(width) / height;

    // ---- objects ----
    const int n_total = rng.integer(1, 5);
    const bool ground = n_total >= 2 && rng.chance(0.5);
    const int n_objects = n_total - (ground ? 1 : 0);
    // A few scenes let objects overlap: intersecting surfaces are valid and worth checking.
    const bool allow_overlap = n_objects >= 2 && rng.chance(0.1);

    std::vector<GenObject> objects;
    std::vector<GenMaterial> materials;
    int triangles = 0;
    for (int i = 0; i < n_objects; ++i) {
        GenObject o;
        double p = rng.u01();
        if (!have_meshes) p *= 0.7;  // the obj share goes to the other shapes
        o.kind = p < 0.35 ? Kind::sphere : p < 0.55 ? Kind::box : p < 0.7 ? Kind::card : Kind::obj;
        const double s_obj = S * rng.log_uniform(0.6, 2.0);  // the object's size (diameter, edge)
        std::string word;
        switch (o.kind) {
            case Kind::sphere: {
                o.segments = rng.integer(16, 96);
                o.rings = std::clamp(int(std::round(o.segments * rng.uniform(0.35, 0.65))), 6, 64);
                // Keep the scene's triangle count moderate (< 60k) so that it renders fast.
                while (triangles + 2 * o.segments * (o.rings - 1) > 50000 && o.segments > 16)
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
                o.name = "sphere" + std::to_string(i);
                break;
            }
            case Kind::box: {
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
                o.name = "box" + std::to_string(i);
                break;
            }
            case Kind::card: {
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
                o.name = "plane" + std::to_string(i);
                break;
            }
            case Kind::ground: break;  // drawn once the objects are placed
            case Kind::obj: {
                double q = rng.u01();
                o.mesh = q < 0.35 ? 0 : q < 0.7 ? 1 : 2;
                const MeshInfo& mi = kMeshes[o.mesh];
                o.triangles = mi.triangles;
                o.vertices = &obj_vertices(mesh_file(options, o.mesh));
                Aabb mesh_box{mi.lo, mi.hi};
                if (!o.vertices->empty()) {
                    mesh_box = {};
                    for (Vec3d v : *o.vertices) mesh_box.add(v);
                }
                Vec3d ext = mesh_box.size();
                add_translate(o, -mesh_box.centre());
                word = random_scale(rng, o, s_obj / std::max({ext.x, ext.y, ext.z}));
                if (rng.chance(0.75)) random_rotate(rng, o);
                o.label = std::string("obj ") + mi.label;
                o.name = std::string(mi.label) + std::to_string(i);
                break;
            }
        }
        if (!o.steps.empty() && rng.chance(0.06)) o.as_matrix = true, word += word.empty() ? "as a matrix" : ", as a matrix";
        if (!word.empty()) o.label += " (" + word + ")";
        // Plane normals and u as the loader will hold them (normalised, u made perpendicular).
        if (o.kind == Kind::card) {
            o.normal = normalize(o.normal);
            o.u = o.write_u ? normalize(o.u - dot(o.u, o.normal) * o.normal) : any_perpendicular(o.normal);
        }
        compute_local_box(o);
        triangles += o.triangles;

        // Placement: resting on the ground (y = 0) or floating, apart from the objects placed so
        // far by their bounding circles (ground: in x-z) or spheres, unless overlap is allowed.
        auto footprint = [&](const Aabb& b) {
            Vec3d e = b.size();
            return ground ? 0.5 * std::sqrt(e.x * e.x + e.z * e.z) : 0.5 * length(e);
        };
        // Candidates are drawn about the middle of the objects so far, within a radius that
        // starts where two objects would just touch and grows slowly: a compact group, which
        // the camera can frame tightly.
        const double rho = footprint(o.local_box);
        Vec3d middle{0, 0, 0};
        double widest = 0;
        for (const GenObject& q : objects) {
            middle += q.world_box().centre() * (1.0 / objects.size());
            widest = std::max(widest, footprint(q.local_box));
        }
        if (ground) middle.y = 0;
        double spread = (rho + widest) * (allow_overlap ? 0.5 : 1.0);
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
            if (free || allow_overlap) {
                at = b;
                break;
            }
        }
        Vec3d c = o.local_box.centre();
        o.offset = {at.x - c.x, at.y - c.y, at.z - c.z};
        if (ground) {
            // Resting on the ground, or lifted a little; cards always lifted, since a card lying
            // flat at y = 0 would coincide with the ground.
            double lift = (o.kind == Kind::card || rng.chance(0.3)) ? rng.uniform(0.05, 0.5) * s_obj : 0;
            o.offset.y = -o.local_box.lo.y + lift;
        }
        o.offset = r6(o.offset);
        objects.push_back(o);
    }

    Aabb cluster;
    for (const GenObject& o : objects) cluster.add(o.world_box());
    const Vec3d C = cluster.centre();
    const double R = std::max(cluster.radius(), 1e-3 * S);

    std::string ground_label;
    if (ground) {
        GenObject g;
        g.kind = Kind::ground;
        g.name = "ground";
        g.triangles = 2;
        Vec3d e = cluster.size();
        double extent = std::max(e.x, e.z);
        // From a little beyond the objects to 100 times their scale (a 2000-unit plane under
        // 10-unit objects): far-reaching planes stress depth range and the far plane.
        double L = std::max(1.5 * extent, S * rng.log_uniform(4, 100));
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
        ground_label = "ground plane " + num(r6(g.size[0] / S)) + "x" + num(r6(g.size[1] / S));
        if (rng.chance(0.5)) objects.push_back(g);
        else objects.insert(objects.begin(), g);
    }

    // ---- camera ----
    const bool ortho = rng.chance(0.3);
    const bool below = ground && rng.chance(0.2);
    Vec3d w;  // from the target towards the eye
    if (!ground) w = rng.unit_vector();
    else if (below) w = direction_in(rng, -0.94, -0.26, {0, 0, 0}, -1);  // 15..70 degrees below
    else w = direction_in(rng, 0.087, 0.985, {0, 0, 0}, -1);             // 5..80 degrees above
    const Vec3d target = C + rng.in_ball() * (0.15 * R);
    Vec3d up{0, 1, 0};
    {
        double p = rng.u01();
        if (p < 0.5) up = {0, 1, 0};
        else if (p < 0.75) up = normalize(Vec3d{0, 1, 0} + rng.in_ball() * 0.4);
        else up = rng.unit_vector();
        // Far from parallel to the view direction (the loader's limit is a sine of 1e-6).
        while (length(cross(w, up)) < 0.2) up = rng.unit_vector();
        up = r6(up);
    }
    // The camera frame (gluLookAt's) depends only on the view direction and up, so the framing
    // can be fitted before the distance is known.
    Vec3d f = -w, right = normalize(cross(f, up)), true_up = cross(right, f);
    // Framing: the objects (not the ground) reach `fill` of the half-frame on the side where they
    // are tightest, so they cover a good part of the image.
    const double fill = rng.uniform(0.75, 1.1);
    double fov_y = 0, view_height = 0, d = 0, tan_x = 0, tan_y = 0, half = 0;
    if (!ortho) {
        fov_y = r6(rng.uniform(10, 90));
        SinCos h = sin_cos_deg(fov_y / 2);
        tan_y = h.s / h.c * fill, tan_x = tan_y * aspect;
    }
    // Every object's box ends at least 0.2 R in front of the eye, so the eye is outside all.
    double d_min = 0;
    for (const GenObject& o : objects) {
        if (o.kind == Kind::ground) continue;
        for (Vec3d p : o.world_box().corners()) d_min = std::max(d_min, -dot(p - target, f) + 0.2 * R);
        for (Vec3d q : o.fit_points) {
            // A point grown by radius rho at lateral offsets (x, y) and depth z beyond the target
            // is in frame when |x| + rho <= tan_x (d + z) and |y| + rho <= tan_y (d + z)
            // (perspective), or |x| + rho <= aspect h / 2 and |y| + rho <= h / 2 (orthographic).
            Vec3d p = q + o.offset - target;
            double x = std::abs(dot(p, right)) + o.fit_radius, y = std::abs(dot(p, true_up)) + o.fit_radius;
            if (!ortho) d = std::max({d, x / tan_x - dot(p, f), y / tan_y - dot(p, f)});
            else half = std::max({half, x / aspect, y});
        }
    }
    if (ortho) {
        view_height = r6(2 * half / fill);
        d = R * rng.uniform(1.5, 5);
    }
    d = std::max(d, d_min);
    // Above the ground the eye stays at least 0.1 R over it, below at least 0.2 R under it.
    if (ground && !below && target.y + w.y * d < 0.1 * R) d = (0.1 * R - target.y) / w.y;
    if (below && target.y + w.y * d > -0.2 * R) d = (-0.2 * R - target.y) / w.y;
    Vec3d eye = target + w * d;
    if (ortho && ground) {
        // Move back until the ground inside the view box lies beyond the near plane: its view
        // depth where the box's four long edges meet it stays well above 0.
        for (int i = 0; i < 60; ++i) {
            double zmin = std::numeric_limits<double>::infinity();
            for (int k = 0; k < 4; ++k) {
                double x = (k & 1 ? 0.5 : -0.5) * view_height * aspect, y = (k & 2 ? 0.5 : -0.5) * view_height;
                // ground y = 0: eye.y + x right.y + y true_up.y + z f.y = 0
                zmin = std::min(zmin, -(eye.y + x * right.y + y * true_up.y) / f.y);
            }
            if (zmin > 0.3 * (d - R)) break;
            d *= 1.25;
            eye = target + w * d;
        }
    }
    eye = r6(eye);
    Vec3d target_w = r6(target);
    f = normalize(target_w - eye);
    double near = 0, far = 0;
    {
        double zmin = std::numeric_limits<double>::infinity(), zmax = 0;
        for (const GenObject& o : objects) {
            for (Vec3d p : o.world_box().corners()) {
                double z = dot(p - eye, f);
                if (o.kind != Kind::ground) zmin = std::min(zmin, z);
                zmax = std::max(zmax, z);
            }
        }
        near = std::max(zmin, 0.05 * d) * rng.uniform(0.1, 0.6);
        // Perspective: a ground point is at least |eye.y| from the eye, and inside the frustum
        // (half-diagonal below 64 degrees with the default image sides) its view depth is at
        // least 0.44 |eye.y|, so the near plane cuts no visible ground.
        if (ground && !ortho) near = std::min(near, 0.3 * std::abs(eye.y));
        near = std::max(near, 1e-4 * d);
        far = std::max(zmax * rng.uniform(1.02, 1.5), near * 2);
        near = r6(near), far = r6(far);
    }

    // ---- lights ----
    const double shading_draw = rng.u01();
    const char* shading = shading_draw < 0.8 ? "phong" : shading_draw < 0.9 ? "gouraud" : "flat";
    // Gouraud shading lights the corners of a large quad only: a spot cone in its middle would
    // leave it black. Such scenes get a point or directional first light.
    const bool per_pixel = std::string(shading) == "phong";
    const int n_lights = rng.integer(1, 4);
    std::vector<GenLight> lights;
    // Per light, so that n lights together stay about as bright as one: peak pixels near 1.
    const double share = 1 / std::sqrt(double(n_lights));
    for (int i = 0; i < n_lights; ++i) {
        GenLight l;
        double p = rng.u01();
        if (!per_pixel && i == 0) p *= 0.65;
        l.type = p < 0.4 ? "point" : p < 0.65 ? "directional" : "spot";
        const bool under = below && i == 0;  // the light that lights the ground seen from below
        Vec3d centre = under ? Vec3d{C.x, 0, C.z} : C;
        // Direction from the scene to the light: the first light on the camera's side, so that
        // what the camera sees is lit; the rest mostly so; all above the ground when there is one.
        Vec3d to_light;
        double min_cos = i == 0 ? 0.3 : (rng.chance(0.7) ? 0.0 : -1);
        if (under) to_light = direction_in(rng, -1, -0.3, w, 0.0);
        else if (ground) to_light = direction_in(rng, 0.26, 1, w, min_cos);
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
        const double strength = share * rng.uniform(0.7, 1.4);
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
        lights.push_back(l);
    }
    Rgbd ambient{0, 0, 0};
    if (rng.chance(0.5)) ambient = r6(Rgbd{rng.uniform(0.02, 0.12), rng.uniform(0.02, 0.12), rng.uniform(0.02, 0.12)});

    // ---- materials ----
    for (GenObject& o : objects) {
        if (o.kind != Kind::ground && !materials.empty() && rng.chance(0.2)) {
            o.material = rng.integer(0, int(materials.size()) - 1);  // shared with another object
        } else {
            o.material = int(materials.size());
            materials.push_back(random_material(rng, "m" + std::to_string(materials.size())));
        }
    }
    const bool omit_material = materials.size() == 1 && rng.chance(0.5);

    const bool one_sided = rng.chance(0.3);
    // One-sided scenes cull back faces; turn most cards towards the camera so they are seen.
    if (one_sided)
        for (GenObject& o : objects)
            if (o.kind == Kind::card && rng.chance(0.85)) {
                Vec3d n = transform_normal(o.local, o.normal);
                if (dot(n, eye - o.world_box().centre()) < 0) o.normal = -o.normal, o.u = -o.u;
            }

    // ---- writing ----
    std::string desc = "random scene seed " + std::to_string(seed) + " index " + std::to_string(index) +
                       (draw > 0 ? " draw " + std::to_string(draw) : std::string()) + ": " + scale_label + "; " + std::to_string(lights.size()) + (lights.size() == 1 ? " light (" : " lights (");
    for (size_t i = 0; i < lights.size(); ++i) desc += (i ? ", " : "") + lights[i].label;
    desc += "); " + std::to_string(objects.size()) + (objects.size() == 1 ? " object (" : " objects (");
    for (size_t i = 0; i < objects.size(); ++i)
        desc += (i ? ", " : "") + (objects[i].kind == Kind::ground ? ground_label : objects[i].label);
    desc += ", " + std::to_string(triangles + (ground ? 2 : 0)) + " triangles); ";
    desc += ortho ? "orthographic camera" : "perspective camera fov_y " + num(fov_y);
    if (below) desc += " below the ground";
    desc += std::string("; sides ") + (one_sided ? "one" : "two") + ", shading " + shading;

    std::string j = "{\n";
    j += "  \"description\": " + json_string(desc) + ",\n";
    j += "  \"image\": {\"width\": " + std::to_string(width) + ", \"height\": " + std::to_string(height) + "},\n";
    j += "  \"camera\": {\"type\": " + std::string(ortho ? "\"orthographic\"" : "\"perspective\"") +
         ", \"eye\": " + vec(eye) + ", \"target\": " + vec(target_w) + ", \"up\": " + vec(up) +
         (ortho ? ", \"height\": " + num(view_height) : ", \"fov_y\": " + num(fov_y)) + ", \"near\": " + num(near) +
         ", \"far\": " + num(far) + "},\n";
    if (!is_black(ambient)) j += "  \"ambient\": " + rgb(ambient) + ",\n";
    j += std::string("  \"shading\": \"") + shading + "\",\n";
    j += std::string("  \"sides\": \"") + (one_sided ? "one" : "two") + "\",\n";
    j += "  \"lights\": [\n";
    for (size_t i = 0; i < lights.size(); ++i) {
        const GenLight& l = lights[i];
        j += "    {\"type\": \"" + l.type + "\", \"name\": " + json_string(l.name);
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
        j += i + 1 < lights.size() ? ",\n" : "\n";
    }
    j += "  ],\n";
    j += "  \"materials\": {\n";
    for (size_t i = 0; i < materials.size(); ++i) {
        const GenMaterial& m = materials[i];
        j += "    " + json_string(m.name) + ": {";
        std::string fields;
        auto field = [&](const std::string& s) { fields += (fields.empty() ? "" : ", ") + s; };
        if (!is_black(m.ka)) field("\"ka\": " + rgb(m.ka));
        field("\"kd\": " + rgb(m.kd));
        if (m.ks_grey_number) field("\"ks\": " + num(m.ks.r));
        else field("\"ks\": " + rgb(m.ks));
        if (!is_black(m.ke)) field("\"ke\": " + rgb(m.ke));
        field("\"shininess\": " + num(m.shininess));
        if (m.write_model) field(std::string("\"model\": ") + (m.phong ? "\"phong\"" : "\"blinn-phong\""));
        j += fields + "}";
        j += i + 1 < materials.size() ? ",\n" : "\n";
    }
    j += "  },\n";
    j += "  \"objects\": [\n";
    for (size_t i = 0; i < objects.size(); ++i) {
        const GenObject& o = objects[i];
        const bool bake = o.steps.empty();
        const Vec3d at = o.offset;
        static const char* const kType[] = {"sphere", "plane", "box", "obj", "plane"};
        j += std::string("    {\"type\": \"") + kType[int(o.kind)] + "\", \"name\": " + json_string(o.name);
        if (!omit_material) j += ", \"material\": " + json_string(materials[o.material].name);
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
            case Kind::obj: {
                j += ", \"file\": " + json_string(mesh_file(options, o.mesh));
                break;
            }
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
        j += "}";
        j += i + 1 < objects.size() ? ",\n" : "\n";
    }
    j += "  ]\n}\n";
    return j;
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
