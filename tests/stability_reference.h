// The long-double yardstick of the stiff-case suite (tests/stability_test.cpp, and
// tests/stability_external_test.cpp for POV-Ray and Cycles): camera rays, ray-sphere, ray-plane
// and ray-triangle intersections and the model of docs/shading.md, written here from the docs
// and sharing nothing with phongref's camera, intersection or shading code; only the loaded
// Scene. Also the per-pixel tolerances (error models), the comparison, and the table rows that
// scripts/stability_table.sh collects into docs/stability.md.
#pragma once
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "raster/render.h"
#include "scene/load_scene.h"
#include "support.h"

namespace phongref::stiff {

using ld = long double;

// ---- Long-double vectors ---------------------------------------------------------------------

struct L3 {
    ld x = 0, y = 0, z = 0;
};
inline L3 operator+(L3 a, L3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline L3 operator-(L3 a, L3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline L3 operator-(L3 a) { return {-a.x, -a.y, -a.z}; }
inline L3 operator*(ld s, L3 a) { return {s * a.x, s * a.y, s * a.z}; }
inline ld dot(L3 a, L3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline L3 cross(L3 a, L3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
inline ld length(L3 a) { return std::sqrt(dot(a, a)); }
inline L3 normalize(L3 a) {
    const ld n = length(a);
    return n > 0 ? (1 / n) * a : L3{};
}
inline L3 to_l3(const Vec3d& v) { return {v.x, v.y, v.z}; }
constexpr ld kPiL = 3.141592653589793238462643383279502884L;

// ---- Camera and rays, from docs/scene-format.md and camera.h's stated conventions -------------
// forward = normalize(target - eye), right = normalize(forward x up), up' = right x forward; the
// sample at raster (sx, sy) has NDC x = 2 sx / W - 1, y = 1 - 2 sy / H and, perspective, the ray
// direction normalize(forward + x tan(fov/2) aspect right + y tan(fov/2) up').

struct RefCamera {
    L3 eye, forward, right, up;
    ld tan_half = 0, aspect = 1;
    int width = 0, height = 0;
    ld near = 0, far = 0;
};

inline RefCamera ref_camera(const Camera& c) {
    RefCamera r;
    r.eye = to_l3(c.eye);
    r.forward = normalize(to_l3(c.target) - r.eye);
    r.right = normalize(cross(r.forward, to_l3(c.up)));
    r.up = cross(r.right, r.forward);
    const auto& p = std::get<PerspectiveCamera>(c.projection);  // every stiff scene is perspective
    r.tan_half = std::tan(ld(p.fov_y) * kPiL / 360);
    r.aspect = ld(c.width) / ld(c.height);
    r.width = c.width;
    r.height = c.height;
    r.near = c.near;
    r.far = c.far;
    return r;
}

inline L3 ray_dir(const RefCamera& c, ld sx, ld sy) {
    const ld x = 2 * sx / c.width - 1, y = 1 - 2 * sy / c.height;
    return normalize(c.forward + (x * c.tan_half * c.aspect) * c.right + (y * c.tan_half) * c.up);
}

// ---- Shapes and intersection ----------------------------------------------------------------

struct RefHit {
    bool hit = false;
    int object = -1;
    ld t = 0;
    L3 p;
    int triangle = -1;  // meshes: which triangle
};

// The near root of |o + t d - c|^2 = r^2 that lies in [t_min, t_max], by the textbook formula and
// then two Newton steps on g(t) = |(o - c) + t d|^2 - r^2 (whose value, formed from the components
// of (o - c) + t d, does not cancel the way b^2 - c does), so t is right to the rounding of the
// point itself. Written independently of phongref's (Haines et al.) form.
inline std::optional<ld> ref_sphere(L3 o, L3 d, L3 c, ld r, ld t_min, ld t_max) {
    const L3 f = o - c;
    const ld b = dot(f, d), cc = dot(f, f) - r * r;
    const ld disc = b * b - cc;
    if (disc < 0) {
        // A ray within rounding of tangency: decided by the refined closest approach below.
        const L3 closest = f + (-b) * d;
        if (dot(closest, closest) > r * r) return std::nullopt;
    }
    const ld s = std::sqrt(std::max(disc, ld(0)));
    for (ld t : {-b - s, -b + s}) {
        for (int k = 0; k < 2; ++k) {
            const L3 q = f + t * d;
            const ld g = dot(q, q) - r * r, dg = 2 * dot(q, d);
            if (dg != 0) t -= g / dg;
        }
        if (t >= t_min && t <= t_max) return t;
    }
    return std::nullopt;
}

struct RefQuad {
    L3 center, n, u, w;
    ld half_u, half_w;
};

inline std::optional<ld> ref_quad(L3 o, L3 d, const RefQuad& q, ld t_min, ld t_max) {
    const ld denom = dot(d, q.n);
    if (denom == 0) return std::nullopt;
    const ld t = dot(q.center - o, q.n) / denom;
    if (!(t >= t_min && t <= t_max)) return std::nullopt;
    const L3 rel = o + t * d - q.center;
    if (std::abs(dot(rel, q.u)) > q.half_u || std::abs(dot(rel, q.w)) > q.half_w) return std::nullopt;
    return t;
}

// Moller-Trumbore, both sides (every stiff scene is two-sided).
inline std::optional<ld> ref_triangle(L3 o, L3 d, L3 a, L3 b, L3 c, ld t_min, ld t_max) {
    const L3 e1 = b - a, e2 = c - a, pv = cross(d, e2);
    const ld det = dot(e1, pv);
    if (det == 0) return std::nullopt;
    const L3 tv = o - a;
    const ld u = dot(tv, pv) / det;
    if (u < 0 || u > 1) return std::nullopt;
    const L3 qv = cross(tv, e1);
    const ld v = dot(d, qv) / det;
    if (v < 0 || u + v > 1) return std::nullopt;
    const ld t = dot(e2, qv) / det;
    if (!(t >= t_min && t <= t_max)) return std::nullopt;
    return t;
}

struct RefScene {
    const Scene* scene = nullptr;
    RefCamera cam;
    // Per object, the shape in world space (no stiff scene has a transform).
    struct Shape {
        int kind = 0;  // 0 sphere, 1 quad, 2 mesh
        L3 center;
        ld radius = 0;
        RefQuad quad;
        const TriangleMesh* mesh = nullptr;
    };
    std::vector<Shape> shapes;
};

inline RefScene ref_scene(const Scene& s) {
    RefScene r;
    r.scene = &s;
    r.cam = ref_camera(s.camera);
    for (const Object& o : s.objects) {
        EXPECT_EQ(o.transform, Mat4{}) << "the reference handles untransformed objects only";
        RefScene::Shape sh;
        if (const auto* sp = std::get_if<Sphere>(&o.shape)) {
            sh.kind = 0;
            sh.center = to_l3(sp->center);
            sh.radius = sp->radius;
        } else if (const auto* q = std::get_if<Quad>(&o.shape)) {
            sh.kind = 1;
            sh.quad.center = to_l3(q->center);
            sh.quad.n = normalize(to_l3(q->normal));
            sh.quad.u = normalize(to_l3(q->u));
            sh.quad.w = cross(sh.quad.n, sh.quad.u);  // the h edge runs along normal x u
            sh.quad.half_u = ld(q->size[0]) / 2;
            sh.quad.half_w = ld(q->size[1]) / 2;
        } else if (const auto* m = std::get_if<TriangleMesh>(&o.shape)) {
            sh.kind = 2;
            sh.mesh = m;
            EXPECT_EQ(m->normals.size(), m->positions.size()) << "the stiff meshes give their normals";
        } else {
            ADD_FAILURE() << "no boxes in the stiff scenes";
        }
        r.shapes.push_back(sh);
    }
    return r;
}

// The nearest hit along the ray within the camera's depth range (near and far are distances
// along the view axis, so t_min = near / (d . forward)). Ties keep the first object listed.
inline RefHit trace(const RefScene& rs, L3 o, L3 d) {
    const ld along = dot(d, rs.cam.forward);
    const ld t_min = rs.cam.near / along, t_max = rs.cam.far / along;
    RefHit best;
    for (size_t i = 0; i < rs.shapes.size(); ++i) {
        const auto& sh = rs.shapes[i];
        std::optional<ld> t;
        int tri = -1;
        if (sh.kind == 0) {
            t = ref_sphere(o, d, sh.center, sh.radius, t_min, t_max);
        } else if (sh.kind == 1) {
            t = ref_quad(o, d, sh.quad, t_min, t_max);
        } else {
            for (size_t k = 0; k < sh.mesh->triangles.size(); ++k) {
                const auto& tr = sh.mesh->triangles[k];
                auto tk = ref_triangle(o, d, to_l3(sh.mesh->positions[tr[0]]), to_l3(sh.mesh->positions[tr[1]]),
                                       to_l3(sh.mesh->positions[tr[2]]), t_min, t_max);
                if (tk && (!t || *tk < *t)) t = tk, tri = int(k);
            }
        }
        if (t && (!best.hit || *t < best.t)) {
            best.hit = true;
            best.object = int(i);
            best.t = *t;
            best.triangle = tri;
        }
    }
    if (best.hit) best.p = o + best.t * d;
    return best;
}

// The shading normal of object `object` at (or, for perturbed points, near) p, before the
// facing rule: the sphere's radial direction, the plane's normal, or the mesh's vertex normals
// interpolated with the barycentric coordinates of p's projection onto the triangle, then
// normalised (zero stays zero: docs/shading.md "Zero interpolated normal").
inline L3 normal_at(const RefScene& rs, int object, int triangle, L3 p, ld* interpolated_length = nullptr) {
    const auto& sh = rs.shapes[size_t(object)];
    if (sh.kind == 0) return normalize(p - sh.center);
    if (sh.kind == 1) return sh.quad.n;
    const auto& tr = sh.mesh->triangles[size_t(triangle)];
    const L3 a = to_l3(sh.mesh->positions[tr[0]]), b = to_l3(sh.mesh->positions[tr[1]]),
             c = to_l3(sh.mesh->positions[tr[2]]);
    const L3 e1 = b - a, e2 = c - a, q = p - a;
    const ld d11 = dot(e1, e1), d12 = dot(e1, e2), d22 = dot(e2, e2), q1 = dot(q, e1), q2 = dot(q, e2);
    const ld det = d11 * d22 - d12 * d12;
    const ld u = (d22 * q1 - d12 * q2) / det, v = (d11 * q2 - d12 * q1) / det;
    const L3 n = (1 - u - v) * to_l3(sh.mesh->normals[tr[0]]) + u * to_l3(sh.mesh->normals[tr[1]]) +
                 v * to_l3(sh.mesh->normals[tr[2]]);
    if (interpolated_length) *interpolated_length = length(n);
    return normalize(n);
}

// The geometric normal of the surface at a hit (the sphere's radial direction, the plane's normal,
// the triangle's face normal): the tangent plane the rasteriser's 1/w plane lies in.
inline L3 shape_normal(const RefScene& rs, const RefHit& hit) {
    const auto& sh = rs.shapes[size_t(hit.object)];
    if (sh.kind == 0) return normalize(hit.p - sh.center);
    if (sh.kind == 1) return sh.quad.n;
    const auto& tr = sh.mesh->triangles[size_t(hit.triangle)];
    const L3 a = to_l3(sh.mesh->positions[tr[0]]), b = to_l3(sh.mesh->positions[tr[1]]),
             c = to_l3(sh.mesh->positions[tr[2]]);
    return normalize(cross(b - a, c - a));
}

// ---- The model, docs/shading.md "The formula", in long double --------------------------------

struct Terms {
    std::array<ld, 3> ambient{}, diffuse{}, specular{};
    std::vector<std::array<ld, 3>> diffuse_light, specular_light;
    std::vector<ld> spot_power;       // per light: the spot exponent e (0 for other lights)
    std::array<ld, 3> color() const {
        return {ambient[0] + diffuse[0] + specular[0], ambient[1] + diffuse[1] + specular[1],
                ambient[2] + diffuse[2] + specular[2]};
    }
};

inline ld pow_l(ld x, ld a) { return std::pow(x, a); }  // powl: 0^0 = 1, 0^a = 0 for a > 0

inline Terms shade(const Scene& s, const Material& m, L3 p, L3 n, L3 v) {
    Terms t;
    const size_t lights = s.lights.size();
    t.diffuse_light.assign(lights, {});
    t.specular_light.assign(lights, {});
    t.spot_power.assign(lights, 0);
    std::array<ld, 3> La = {s.ambient.r, s.ambient.g, s.ambient.b};
    for (const Light& light : s.lights) {
        La[0] += light.colours.La.r;
        La[1] += light.colours.La.g;
        La[2] += light.colours.La.b;
    }
    const ld ka[3] = {m.ka.r, m.ka.g, m.ka.b}, kd[3] = {m.kd.r, m.kd.g, m.kd.b}, ks[3] = {m.ks.r, m.ks.g, m.ks.b},
             ke[3] = {m.ke.r, m.ke.g, m.ke.b};
    for (int c = 0; c < 3; ++c) t.ambient[c] = ke[c] + ka[c] * La[c];
    for (size_t i = 0; i < lights; ++i) {
        const Light& light = s.lights[i];
        L3 l;
        ld factor = 1;
        if (const auto* dl = std::get_if<DirectionalLight>(&light.kind)) {
            l = -normalize(to_l3(dl->direction));
        } else {
            const bool spot = std::holds_alternative<SpotLight>(light.kind);
            const Vec3d position = spot ? std::get<SpotLight>(light.kind).position : std::get<PointLight>(light.kind).position;
            const Attenuation& k = spot ? std::get<SpotLight>(light.kind).attenuation : std::get<PointLight>(light.kind).attenuation;
            const L3 to = to_l3(position) - p;
            const ld d = length(to);
            if (!(d > 0)) continue;  // a light at the point: l = 0, n.l = 0, no diffuse or specular
            l = (1 / d) * to;
            factor = 1 / (ld(k.a) + ld(k.b) * d + ld(k.c) * d * d);
            if (spot) {
                const SpotLight& sl = std::get<SpotLight>(light.kind);
                const ld cos_angle = -dot(l, normalize(to_l3(sl.direction)));
                if (!(cos_angle >= std::cos(ld(sl.cutoff) * kPiL / 180))) continue;  // outside the cone
                factor *= pow_l(std::max(cos_angle, ld(0)), sl.exponent);
                t.spot_power[i] = sl.exponent;
            }
        }
        const ld n_dot_l = dot(n, l);
        if (!(n_dot_l > 0)) continue;
        ld S = 0;
        if (m.model == SpecularModel::phong) {
            const L3 r = (2 * n_dot_l) * n - l;  // mirror reflection of l about n
            S = pow_l(std::clamp(dot(r, v), ld(0), ld(1)), m.shininess);
        } else {
            const L3 h = l + v;
            if (length(h) > 0) S = pow_l(std::clamp(dot(n, normalize(h)), ld(0), ld(1)), m.shininess);
        }
        const ld Ld[3] = {light.colours.Ld.r, light.colours.Ld.g, light.colours.Ld.b};
        const ld Ls[3] = {light.colours.Ls.r, light.colours.Ls.g, light.colours.Ls.b};
        for (int c = 0; c < 3; ++c) {
            t.diffuse_light[i][c] = factor * kd[c] * Ld[c] * n_dot_l;
            t.specular_light[i][c] = factor * ks[c] * Ls[c] * S;
            t.diffuse[c] += t.diffuse_light[i][c];
            t.specular[c] += t.specular_light[i][c];
        }
    }
    return t;
}

// ---- Error models: what each renderer's inputs to the formula may be off by ------------------

struct ErrorModel {
    // Position error, relative to |eye| + distance along the ray (the size of the numbers the
    // point is formed from): the point is eye + t dir, so its rounding scales with those.
    ld position_rel = 0;
    ld sagitta = 0;   // tessellation: the facets lie up to this far inside the sphere (spheres only)
    ld normal = 0;    // normal error, radians
    ld storage = 0;   // relative: rounding of the result (float images) and of the arithmetic
    ld power_eps = 0; // relative error of the base of a power: x^alpha is off by alpha times it
    ld vertex = 0;    // absolute position error of the drawn surface (float vertices)
    // Vertices snapped to this many samples (the rasteriser's 1/256, so up to half that off):
    // the 1/w plane through them is off by its screen gradient times that, and the point
    // eye + w dir moves along the ray by as much of w.
    ld snap = 0;
    // Absolute rounding of an interpolated vertex normal before it is renormalised: its
    // direction is off by this over the interpolated length (meshes whose normals cancel).
    ld interpolated_normal = 0;
    // Flush to zero: a light's att spot S or att spot n.l below this is 0 before the colour
    // kd Ld or ks Ls scales it (FTZ/DAZ, docs/shading.md "Precision"), so the term is off by up
    // to this times the colour.
    ld flush = 0;
};

// The analytic mode: double throughout, float images. A point eye + t dir in double is within a
// few ulp (2^-53) of |eye| + t: 8 ulp, for the product and sum of three components. Normals come
// from points (spheres) or are exact (planes). The images are float: 2 ulp of 2^-24 for storage
// and the sum of three terms.
inline ErrorModel analytic_model() { return {8 * 0x1p-53L, 0, 8 * 0x1p-53L, 2 * 0x1p-24L, 8 * 0x1p-53L, 0, 0, 0}; }

// The rasteriser: float. Its point is eye + w dir with 1/w from an interpolated plane,
// c + gx X + gy Y, whose terms can exceed the value several times over a 64-sample tile: 32 ulp
// of float (2^-24) of |eye| + w |dir| in all. Its surfaces are its float vertices, each clip
// coordinate rounded to 2^-24 of itself: the drawn surface lies up to 2 ulp of the object's
// largest vertex coordinate off the exact one (what matters for triangles much larger than the
// view). Its normals: unit after renormalisation (4 ulp) on planes; on a UV sphere of angular
// facet size h the interpolated vertex normal deviates from the true one by up to about h^2 / 8
// (tests/render_test.cpp's Lambert test measured 1.4e-4 at h = 2 pi / 256), taken twice for the
// two directions of a facet; the centre of an h x h facet lies r (1 - cos(h / sqrt 2)) ~ r h^2 / 4
// inside the sphere. Arithmetic: about ten float roundings and fast_pow01's 1e-6 (docs/shading.md
// "Powers in the rasteriser"): 4e-6. A power's base (n.h, r.v, -l.s) is off by ~8 ulp of float.
// Vertices snap to 1/256 of a sample, which moves the 1/w plane (snap below).
ErrorModel raster_model(const Scene& s, int object) {
    ErrorModel e{32 * 0x1p-24L, 0, 4 * 0x1p-24L, 4e-6L, 8 * 0x1p-24L};
    // Snapping to 1/256 sample puts a vertex up to 1/512 off: 2^-9, doubled for the three
    // vertices' combined effect on the plane (barycentric weights sum to 1, two coordinates).
    e.snap = 2 * 0x1p-9L;
    // n/w interpolated from planes whose terms can exceed the value over a tile: 64 ulp of the
    // unit vertex normals.
    e.interpolated_normal = 64 * 0x1p-24L;
    e.flush = 0x1p-126L;
    const Object& o = s.objects[size_t(object)];
    ld extent = 0;  // largest |coordinate| of the object's vertices
    if (const auto* sp = std::get_if<Sphere>(&o.shape)) {
        const ld h = std::max(2 * kPiL / sp->segments, kPiL / sp->rings);
        e.normal += 2 * h * h / 8;
        e.sagitta = ld(sp->radius) * (1 - std::cos(h / std::sqrt(ld(2))));
        extent = length(to_l3(sp->center)) + sp->radius;
    } else if (const auto* q = std::get_if<Quad>(&o.shape)) {
        extent = length(to_l3(q->center)) + std::hypot(ld(q->size[0]), ld(q->size[1])) / 2;
    } else if (const auto* m = std::get_if<TriangleMesh>(&o.shape)) {
        for (const Vec3d& p : m->positions) extent = std::max(extent, length(to_l3(p)));
    }
    e.vertex = 2 * 0x1p-24L * extent;
    return e;
}

// A pixel of the reference: what it hits, the terms, and each term's tolerance under an error
// model: the largest change of the term when p moves by 2 dp along each axis (normal and v
// recomputed there), plus the largest when n turns by 2 dn about two tangent axes (2x, so that a
// discontinuity within dp in any direction is seen by one of the axis probes: |u_k| >= 1/sqrt(3)
// for some k), plus storage |term| and, per light, power_eps times the exponents times that
// light's terms.
struct RefPixel {
    RefHit hit;
    L3 n;  // after the facing rule
    Terms value;
    Terms tol;
    ld depth = 0;  // along the view axis
};

inline void add_abs_diff(std::array<ld, 3>& tol, const std::array<ld, 3>& a, const std::array<ld, 3>& b) {
    for (int c = 0; c < 3; ++c) tol[c] = std::max(tol[c], std::abs(a[c] - b[c]));
}

inline RefPixel ref_pixel(const RefScene& rs, int x, int y, const ErrorModel* model_override = nullptr,
                   bool raster = false) {
    RefPixel px;
    const L3 d = ray_dir(rs.cam, x + ld(0.5), y + ld(0.5));
    px.hit = trace(rs, rs.cam.eye, d);
    if (!px.hit.hit) return px;
    const Scene& s = *rs.scene;
    const Material& m = s.materials[size_t(s.objects[size_t(px.hit.object)].material)];
    auto facing = [&](L3 n, L3 v) { return dot(n, v) < 0 ? -n : n; };  // two-sided
    const L3 v = -d;
    px.n = facing(normal_at(rs, px.hit.object, px.hit.triangle, px.hit.p), v);
    px.value = shade(s, m, px.hit.p, px.n, v);
    px.depth = px.hit.t * dot(d, rs.cam.forward);
    const ErrorModel e = model_override ? *model_override : raster ? raster_model(s, px.hit.object) : analytic_model();
    ld n_length = 1;
    const L3 n_geom = normal_at(rs, px.hit.object, px.hit.triangle, px.hit.p, &n_length);
    const ld n_dot_v = std::max(std::abs(dot(n_geom, v)), ld(0.05));
    ld dp = e.position_rel * (length(rs.cam.eye) + px.hit.t) + e.sagitta / n_dot_v;
    if (e.snap > 0) {
        // The screen gradient of 1/depth on the surface's tangent plane, from the neighbouring
        // pixel centres' rays meeting that plane.
        const L3 pn = shape_normal(rs, px.hit);
        auto inv_depth = [&](ld sx, ld sy) {
            const L3 dd = ray_dir(rs.cam, sx, sy);
            const ld t = dot(pn, px.hit.p - rs.cam.eye) / dot(pn, dd);
            return 1 / (t * dot(dd, rs.cam.forward));
        };
        const ld here = 1 / px.depth;
        const ld gradient = std::abs(inv_depth(x + ld(1.5), y + ld(0.5)) - here) + std::abs(inv_depth(x + ld(0.5), y + ld(1.5)) - here);
        dp += e.snap * gradient / here * px.hit.t;
    }
    const ld normal_error = e.normal + (n_length > 0 ? e.interpolated_normal / n_length : ld(4));
    // Position and normal errors come from different sources and add: the largest change under
    // each kind of probe, summed. Storage rounding applies to whichever value the renderer lands
    // on, so to the largest of the probed values.
    const size_t lights = s.lights.size();
    Terms pos_tol, normal_tol, biggest;
    for (Terms* t : {&pos_tol, &normal_tol, &biggest, &px.tol}) {
        t->diffuse_light.assign(lights, {});
        t->specular_light.assign(lights, {});
    }
    auto probe = [&](Terms& tol, const Terms& q) {
        add_abs_diff(tol.ambient, q.ambient, px.value.ambient);
        add_abs_diff(tol.diffuse, q.diffuse, px.value.diffuse);
        add_abs_diff(tol.specular, q.specular, px.value.specular);
        const std::array<ld, 3> zero{};
        add_abs_diff(biggest.ambient, q.ambient, zero);
        add_abs_diff(biggest.diffuse, q.diffuse, zero);
        add_abs_diff(biggest.specular, q.specular, zero);
        for (size_t i = 0; i < lights; ++i) {
            add_abs_diff(tol.diffuse_light[i], q.diffuse_light[i], px.value.diffuse_light[i]);
            add_abs_diff(tol.specular_light[i], q.specular_light[i], px.value.specular_light[i]);
            add_abs_diff(biggest.diffuse_light[i], q.diffuse_light[i], zero);
            add_abs_diff(biggest.specular_light[i], q.specular_light[i], zero);
        }
    };
    probe(biggest, px.value);
    const ld dp_all = dp + e.vertex;
    for (int axis = 0; axis < 3; ++axis)
        for (ld sign : {-1.0L, 1.0L}) {
            L3 dq;
            (axis == 0 ? dq.x : axis == 1 ? dq.y : dq.z) = sign * 2 * dp_all;
            const L3 q = px.hit.p + dq;
            const L3 vq = normalize(rs.cam.eye - q);
            probe(pos_tol, shade(s, m, q, facing(normal_at(rs, px.hit.object, px.hit.triangle, q), vq), vq));
        }
    if (normal_error < 0.5L && length(px.n) > 0) {
        const L3 t1 = normalize(cross(px.n, std::abs(px.n.x) < 0.9L ? L3{1, 0, 0} : L3{0, 1, 0}));
        const L3 t2 = cross(px.n, t1);
        for (const L3& t : {t1, -t1, t2, -t2})
            probe(normal_tol, shade(s, m, px.hit.p, normalize(px.n + (2 * normal_error) * t), v));
    } else if (normal_error >= 0.5L) {
        // The renderer's normal direction is undetermined (an interpolated normal within rounding
        // of zero): any unit normal facing the viewer, or none. Probed at the directions that
        // maximise each light's terms (l_i, the half vector, the mirror of v) and the axes.
        std::vector<L3> dirs = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}, {}};
        for (const Light& light : s.lights) {
            L3 l;
            if (const auto* dl = std::get_if<DirectionalLight>(&light.kind)) l = -normalize(to_l3(dl->direction));
            else if (const auto* pl = std::get_if<PointLight>(&light.kind)) l = normalize(to_l3(pl->position) - px.hit.p);
            else l = normalize(to_l3(std::get<SpotLight>(light.kind).position) - px.hit.p);
            dirs.push_back(l);
            dirs.push_back(normalize(l + v));
        }
        for (const L3& dn : dirs) probe(normal_tol, shade(s, m, px.hit.p, facing(dn, v), v));
    }
    Terms& tol = px.tol;
    for (int c = 0; c < 3; ++c) {
        tol.ambient[c] = pos_tol.ambient[c] + normal_tol.ambient[c];
        tol.diffuse[c] = pos_tol.diffuse[c] + normal_tol.diffuse[c];
        tol.specular[c] = pos_tol.specular[c] + normal_tol.specular[c];
        for (size_t i = 0; i < lights; ++i) {
            tol.diffuse_light[i][c] = pos_tol.diffuse_light[i][c] + normal_tol.diffuse_light[i][c];
            tol.specular_light[i][c] = pos_tol.specular_light[i][c] + normal_tol.specular_light[i][c];
        }
    }
    const Terms& val = biggest;
    for (int c = 0; c < 3; ++c) {
        tol.ambient[c] += e.storage * val.ambient[c];
        tol.diffuse[c] += e.storage * val.diffuse[c];
        tol.specular[c] += e.storage * val.specular[c];
        for (size_t i = 0; i < lights; ++i) {
            const ld power = e.power_eps * px.value.spot_power[i];
            const Light& light = s.lights[i];
            const ld d_i = val.diffuse_light[i][c] * (e.storage + power) +
                           e.flush * ld(m.kd[c]) * ld(light.colours.Ld[c]);
            const ld s_i = val.specular_light[i][c] * (e.storage + power + e.power_eps * ld(m.shininess)) +
                           e.flush * ld(m.ks[c]) * ld(light.colours.Ls[c]);
            tol.diffuse_light[i][c] += d_i;
            tol.specular_light[i][c] += s_i;
            tol.diffuse[c] += d_i;
            tol.specular[c] += s_i;
        }
    }
    return px;
}

// ---- Rendering and checks --------------------------------------------------------------------

inline std::string stiff_dir() { return test::source_dir() + "/reference_scenes/stiff"; }

inline Scene load_stiff(const std::string& name) {
    auto s = load_scene_file(stiff_dir() + "/" + name + ".json");
    if (!s) ADD_FAILURE() << s.error().message;
    return s ? *s : Scene{};
}

// Every value of every image finite; depth +inf exactly where nothing is covered.
inline int non_finite(const RenderResult& r) {
    int bad = 0;
    auto count = [&](const Image& im) {
        for (size_t i = 0; i < im.size(); ++i) bad += !std::isfinite(im.data()[i]);
    };
    count(r.color);
    const RenderPasses& p = r.passes;
    for (const Image* im : {&p.ambient, &p.diffuse, &p.specular, &p.normal, &p.coverage}) count(*im);
    for (const auto* v : {&p.diffuse_light, &p.specular_light, &p.lambert_light})
        for (const Image& im : *v) count(im);
    for (int y = 0; y < p.depth.height(); ++y)
        for (int x = 0; x < p.depth.width(); ++x) {
            const float z = p.depth.at(x, y);
            bad += p.coverage.at(x, y) > 0 ? !std::isfinite(z) : !(std::isinf(z) && z > 0);
        }
    return bad;
}

// What one renderer's comparison measured on one case.
struct Measured {
    int compared = 0, failures = 0, coverage_mismatch = 0;
    ld peak = 0;          // largest |colour| of the reference over compared pixels
    ld max_abs = 0;       // largest |colour error| over compared pixels and channels
    ld worst_ratio = 0;   // largest error / tolerance (<= 1 passes)
    ld max_tol = 0;       // largest colour tolerance used
    int worst_x = -1, worst_y = -1;
    std::string first_failures;
};

// Compares the colour and every term pass pixel by pixel. A pixel whose coverage differs is
// allowed only within `silhouette_px` of a pixel the reference sees a different object at (or
// nothing): tessellation moves silhouettes by up to the sagitta, rounding moves edges by a pixel.
inline Measured compare(const RefScene& rs, const RenderResult& r, bool raster, int silhouette_px) {
    Measured m;
    const Scene& s = *rs.scene;
    const int W = s.camera.width, H = s.camera.height;
    std::vector<RefPixel> ref(size_t(W) * H);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) ref[size_t(y) * W + x] = ref_pixel(rs, x, y, nullptr, raster);
    auto object_at = [&](int x, int y) { return ref[size_t(y) * W + x].hit.hit ? ref[size_t(y) * W + x].hit.object : -1; };
    auto near_silhouette = [&](int x, int y) {
        const int o = object_at(x, y);
        for (int dy = -silhouette_px; dy <= silhouette_px; ++dy)
            for (int dx = -silhouette_px; dx <= silhouette_px; ++dx) {
                const int xx = x + dx, yy = y + dy;
                if (xx < 0 || yy < 0 || xx >= W || yy >= H) continue;
                if (object_at(xx, yy) != o) return true;
            }
        return false;
    };
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const RefPixel& px = ref[size_t(y) * W + x];
            const bool covered = r.passes.coverage.at(x, y) > 0;
            if (covered != px.hit.hit || (near_silhouette(x, y) && silhouette_px > 0)) {
                if (covered != px.hit.hit) {
                    ++m.coverage_mismatch;
                    if (!near_silhouette(x, y)) {
                        ++m.failures;
                        if (m.first_failures.size() < 600)
                            m.first_failures += "coverage at (" + std::to_string(x) + ", " + std::to_string(y) + "); ";
                    }
                }
                continue;  // silhouette pixels: the renderer may see another surface there
            }
            if (!px.hit.hit) continue;
            ++m.compared;
            auto check = [&](const char* pass, const Image& im, const std::array<ld, 3>& want, const std::array<ld, 3>& tol) {
                for (int c = 0; c < 3; ++c) {
                    const ld got = im.at(x, y, c), err = std::abs(got - want[c]);
                    const ld allowed = tol[c] + 1e-37L;  // below FLT_MIN: FTZ (docs/shading.md "Precision")
                    m.worst_ratio = std::max(m.worst_ratio, err / allowed);
                    if (err > allowed) {
                        ++m.failures;
                        if (m.first_failures.size() < 600) {
                            char b[200];
                            std::snprintf(b, sizeof b, "%s(%d,%d)[%d] got %.9Lg want %.9Lg tol %.3Lg; ", pass, x, y, c,
                                          got, want[c], tol[c]);
                            m.first_failures += b;
                        }
                    }
                }
            };
            const auto color = px.value.color();
            const std::array<ld, 3> color_tol = {px.tol.ambient[0] + px.tol.diffuse[0] + px.tol.specular[0],
                                                 px.tol.ambient[1] + px.tol.diffuse[1] + px.tol.specular[1],
                                                 px.tol.ambient[2] + px.tol.diffuse[2] + px.tol.specular[2]};
            check("colour", r.color, color, color_tol);
            check("ambient", r.passes.ambient, px.value.ambient, px.tol.ambient);
            check("diffuse", r.passes.diffuse, px.value.diffuse, px.tol.diffuse);
            check("specular", r.passes.specular, px.value.specular, px.tol.specular);
            for (size_t i = 0; i < s.lights.size(); ++i) {
                check("diffuse_light", r.passes.diffuse_light[i], px.value.diffuse_light[i], px.tol.diffuse_light[i]);
                check("specular_light", r.passes.specular_light[i], px.value.specular_light[i], px.tol.specular_light[i]);
            }
            for (int c = 0; c < 3; ++c) {
                const ld err = std::abs(ld(r.color.at(x, y, c)) - color[c]);
                m.peak = std::max(m.peak, std::abs(color[c]));
                m.max_tol = std::max(m.max_tol, color_tol[c]);
                if (err > m.max_abs) {
                    m.max_abs = err;
                    m.worst_x = x;
                    m.worst_y = y;
                }
            }
        }
    return m;
}

inline RenderOptions all_passes() {
    RenderOptions o;
    o.passes = true;
    o.per_light = true;
    return o;
}

inline bool has_only_spheres_and_planes(const Scene& s) {
    for (const Object& o : s.objects)
        if (!std::holds_alternative<Sphere>(o.shape) && !std::holds_alternative<Quad>(o.shape)) return false;
    return true;
}

// The table docs/stability.md holds: one line per case and renderer mode, printed for
// scripts/stability_table.sh to collect.
inline void print_row(const std::string& name, const char* mode, const Measured& m, const std::string& note = "") {
    std::printf("STABILITY| %s | %s | %d | %.2Lg | %.2Lg | %.2Lg | %.2Lg | %d | %s\n", name.c_str(), mode, m.compared,
                m.peak, m.max_abs, m.peak > 0 ? m.max_abs / m.peak : 0.0L, m.worst_ratio, m.coverage_mismatch,
                note.c_str());
}

// Silhouette allowance in pixels for a scene: one pixel for edge rounding, plus, on spheres, the
// sagitta seen edge-on: sqrt(2 r sagitta) is how far a chord's end moves in from the silhouette,
// converted to pixels at the sphere's distance.
inline int silhouette_pixels(const Scene& s, const RefScene& rs) {
    int px = 1;
    for (size_t i = 0; i < s.objects.size(); ++i)
        if (const auto* sp = std::get_if<Sphere>(&s.objects[i].shape)) {
            const ld sag = raster_model(s, int(i)).sagitta;
            const ld reach = std::sqrt(2 * sp->radius * sag);
            const ld dist = std::max(length(to_l3(sp->center) - rs.cam.eye) - ld(sp->radius), ld(rs.cam.near));
            const ld pixel = 2 * rs.cam.tan_half * dist / rs.cam.height;
            px = std::max(px, 1 + int(std::ceil(reach / pixel)));
        }
    return px;
}

}  // namespace phongref::stiff
