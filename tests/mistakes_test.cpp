// The student mistakes of render_api/mistakes.h held to independent expectations: for every pixel of
// small scenes the mistaken model is evaluated here in double, written out from docs/mistakes.md
// (not through phong.h or the kernels), at the surface point and normal the rasteriser used (read
// back from its depth and normal passes, which are themselves checked against ray-cast geometry),
// and compared with the colour and every pass. Also: each mistake changes a scene that can show
// it, mistake_changes_scene() false means a bit-identical image, an empty set changes nothing,
// pairs compose as written, outputs stay finite, and the CLI's --mistake.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "image/image.h"
#include "analytic/raycast.h"
#include "raster/render.h"
#include "scene/load_scene.h"
#include "scene/tessellate.h"
#include "support.h"

namespace phongref {
namespace {

constexpr double kPi = 3.14159265358979323846;

// ---- Tolerances -----------------------------------------------------------------------------------
//
// The comparison of a term allows 1e-7 + kRelative |expected| + the term's change when each cosine
// in it moves by its cosine error (the power's conditioning, as in tests/conformance_test.cpp).
//
// Cosines. The test rebuilds the point as eye + depth * dir with dir in double, where the kernels
// have dir in float (base + X dx + Y dy, ~3 ulp of |dir| <= 1.3) and the same float depth (<= 5): the
// points differ by <= 5 * 1.3 * 3 * 6e-8 = 1.2e-6, which moves l by <= 1.2e-6 / d with d >= 0.5 here,
// 2.4e-6. n is the very float normal the kernels used (the normal pass), v is off by ~2 ulp. A dot
// product of unit float vectors adds ~3 ulp: 4e-6 bounds every cosine n.l, l.v, n.v, -l.s.
constexpr double kCosine = 4e-6;
// r.v = 2 (n.l)(n.v) - l.v and n.h = n.(l + v)/|l + v| combine up to five such cosines.
constexpr double kSpecularCosine = 5 * kCosine;
// Products of ~10 float factors (6e-7), attenuation from a distance off by 2.4e-6 relative times
// (b d + 2 c d^2)/(a + b d + c d^2) <= 2, and fast_pow01's own ~1e-6 (docs/shading.md).
constexpr double kRelative = 8e-6;
// A cosine this close to a discontinuity (n.l = 0 where the lit test switches a term, the spot
// cone's edge) may fall on either side: such a pixel is not compared (counted, and bounded).
constexpr double kEdge = 20 * kCosine;
// 2^64, where the kernels stop the unnormalised half vector's power when lighting per vertex
// (docs/mistakes.md); per fragment it is float's, +inf past FLT_MAX.
constexpr double kHalfVectorCap = 18446744073709551616.0;

// ---- The mistaken model, written out ---------------------------------------------------------------

double clamp01(double x) { return std::min(std::max(x, 0.0), 1.0); }

// IEC 61966-2-1, written out here rather than taken from image.h.
double srgb_decode_ref(double e) { return e <= 0.04045 ? e / 12.92 : std::pow((e + 0.055) / 1.055, 2.4); }

// gluLookAt's frame, by hand: forward, right = forward x up, up' = right x forward.
struct View {
    Vec3d eye, forward, right, up;
    bool perspective = true;
    double sx = 1, sy = 1;  // NDC (1, 1) maps to sx right + sy up (perspective: on the plane forward = 1)
};
View make_view(const Camera& c) {
    View v;
    v.eye = c.eye;
    v.forward = normalize(c.target - c.eye);
    v.right = normalize(cross(v.forward, c.up));
    v.up = cross(v.right, v.forward);
    const double aspect = double(c.width) / c.height;
    if (const auto* p = std::get_if<PerspectiveCamera>(&c.projection)) {
        v.sy = std::tan(p->fov_y * kPi / 360);
    } else {
        v.perspective = false;
        v.sy = std::get<OrthographicCamera>(c.projection).height / 2;
    }
    v.sx = v.sy * aspect;
    return v;
}
// light_in_view_space: eye coordinates (x right, y up, z backwards).
Vec3d eye_point(const View& v, Vec3d p) {
    const Vec3d q = p - v.eye;
    return {dot(q, v.right), dot(q, v.up), -dot(q, v.forward)};
}
Vec3d eye_direction(const View& v, Vec3d d) { return {dot(d, v.right), dot(d, v.up), -dot(d, v.forward)}; }

// The largest change of f(c) = min(clamp(c, 0, top)^e, cap) when c moves by at most dc.
double power_spread(double c, double e, double dc, double top = 1, double cap = INFINITY) {
    auto f = [&](double x) { return std::min(std::pow(std::min(std::max(x, 0.0), top), e), cap); };
    const double mid = f(c);
    return std::max(std::abs(f(c + dc) - mid), std::abs(mid - f(c - dc)));
}

// One pixel's expected terms and their tolerances.
struct Expect {
    Rgbd ambient, diffuse, specular, colour;
    Rgbd tol_ambient, tol_diffuse, tol_specular;
    std::vector<Rgbd> diffuse_light, specular_light, tol_diffuse_light, tol_specular_light;
    std::vector<double> lambert;
    bool near_edge = false;
    // Per channel, NaN in GLSL: every channel under specular_unclamped (a pow of a negative
    // base), the black channels of ks Ls where the unnormalised half vector's power passes
    // float's range (ks * Ls * inf).
    std::array<bool, 3> undefined{};
    bool any_undefined() const { return undefined[0] || undefined[1] || undefined[2]; }
};

Rgbd abs_rgb(Rgbd c) { return {std::abs(c.r), std::abs(c.g), std::abs(c.b)}; }
Rgbd scale(Rgbd c, double s) { return {c.r * s, c.g * s, c.b * s}; }
Rgbd plus(Rgbd a, double s) { return {a.r + s, a.g + s, a.b + s}; }

// The model of docs/shading.md with the mistakes of docs/mistakes.md, at point p with the normal n
// the rasteriser used (after its facing rule) and the true unit direction to the eye. per_vertex:
// lit at a vertex or face centre (Gouraud, flat), where the unnormalised half vector's power
// stops at 2^64; per fragment it is float's, +inf where float's pow passes FLT_MAX.
Expect hand_model(const Scene& scene, const Material& m, Vec3d p, Vec3d n, Vec3d v_true, const Mistakes& mk, bool per_vertex) {
    const View view = make_view(scene.camera);
    auto has = [&](Mistake x) { return mk.has(x); };
    Vec3d v = has(Mistake::fixed_view_vector) && view.perspective ? -view.forward : v_true;
    if (has(Mistake::view_from_origin)) v = length(p) > 0 ? normalize(-p) : Vec3d{};  // replaces the fixed v too
    // eye_space_world_lights: the student's shader, literally: p, n and v in eye coordinates,
    // the lights' world coordinates taken as they are (dot products do not depend on the frame).
    if (has(Mistake::eye_space_world_lights)) {
        p = eye_point(view, p);
        n = eye_direction(view, n);
        v = eye_direction(view, v);
    }
    const bool phong_model = (m.model == SpecularModel::phong) != has(Mistake::swapped_model);
    double alpha = m.shininess;
    if (has(Mistake::shininess_scaled)) alpha *= mk.shininess_factor;

    Expect e;
    const Rgbd ke = has(Mistake::emission_missing) ? Rgbd{} : m.ke;
    // ambient_per_light: ka La_global once per light (below) instead of once, and no La_i.
    e.ambient = has(Mistake::ambient_per_light) ? ke : ke + m.ka * scene.ambient;
    for (const Light& light : scene.lights) {
        const Rgbd drow = has(Mistake::ld_ls_swapped) ? m.kd * light.colours.Ls : m.kd * light.colours.Ld;
        Rgbd srow = has(Mistake::ld_ls_swapped) ? m.ks * light.colours.Ld : m.ks * light.colours.Ls;
        if (has(Mistake::ks_ignored)) srow = has(Mistake::ld_ls_swapped) ? light.colours.Ld : light.colours.Ls;
        const bool has_diffuse = !is_black(drow), has_specular = !is_black(srow);
        // Light geometry, where the student's shader has the light.
        Vec3d l;
        double att = 1, spot = 1, d_spot = 0, cos_spot = 1;
        bool attenuated = false, is_spot = false, beyond_cone = false;
        if (const auto* dl = std::get_if<DirectionalLight>(&light.kind)) {
            const Vec3d dir = has(Mistake::light_in_view_space) ? eye_direction(view, dl->direction) : dl->direction;
            l = -dir;
        } else {
            Vec3d pos;
            Attenuation a;
            if (const auto* pl = std::get_if<PointLight>(&light.kind)) {
                pos = pl->position;
                a = pl->attenuation;
            } else {
                const SpotLight& s = std::get<SpotLight>(light.kind);
                pos = s.position;
                a = s.attenuation;
                is_spot = true;
            }
            if (has(Mistake::light_in_view_space)) pos = eye_point(view, pos);
            const Vec3d to = pos - p;
            const double d = length(to);
            l = d > 0 ? to / d : Vec3d{};
            attenuated = !a.is_none() && !has(Mistake::no_attenuation);
            if (attenuated) att = d > 0 ? 1 / (a.a + a.b * d + a.c * d * d) : 0;
            if (is_spot) {
                const SpotLight& s = std::get<SpotLight>(light.kind);
                const Vec3d axis = has(Mistake::light_in_view_space) ? eye_direction(view, s.direction) : s.direction;
                cos_spot = -dot(l, axis);  // the cone takes the right l even with reversed_light
                // cutoff_as_angle: the cosine compared with the angle itself, in radians.
                const double cos_cut =
                    has(Mistake::cutoff_as_angle) ? s.cutoff * kPi / 180 : std::cos(s.cutoff * kPi / 180);
                const double exponent = has(Mistake::spot_exponent_ignored) ? 0 : s.exponent;
                if (std::abs(cos_spot - cos_cut) < kEdge) e.near_edge = true;
                spot = cos_spot >= cos_cut ? std::pow(clamp01(cos_spot), exponent) : 0;
                beyond_cone = !(cos_spot >= cos_cut);
                d_spot = cos_spot >= cos_cut ? power_spread(cos_spot, exponent, kCosine) : 0;
            }
        }
        const double factor = att * spot;
        // attenuated_ambient: La_i att_i spot_i (OpenGL's rule), otherwise La_i as is.
        const Rgbd ka_La = m.ka * (has(Mistake::ambient_per_light) ? scene.ambient : light.colours.La);
        const bool ambient_varies = has(Mistake::attenuated_ambient) && (attenuated || is_spot) && !is_black(ka_La);
        const Rgbd amb_i = ambient_varies ? scale(ka_La, factor) : ka_La;
        e.ambient += amb_i;
        if (ambient_varies) e.tol_ambient += scale(abs_rgb(amb_i), kRelative) + scale(abs_rgb(ka_La), att * d_spot);

        // The student's pow runs for a black specular row too: 0 x NaN (specular_unclamped) and
        // 0 x inf (the unnormalised half vector's power past float's range) are NaN.
        const bool overflows = has(Mistake::unnormalised_half_vector) && !phong_model && alpha >= 128;
        // skip_outside_cone: `if (outside) continue;`, so no NaN of this light reaches the point.
        const bool reached = !(mk.skip_outside_cone && beyond_cone);
        const bool power = has_specular || has(Mistake::specular_unclamped) || overflows;
        const bool reversed = has(Mistake::reversed_light) && (has_diffuse || power);
        const Vec3d lr = reversed ? -l : l;
        const double ndl = dot(n, lr);
        if ((has_diffuse || power) && std::abs(ndl) < kEdge) e.near_edge = true;
        const bool lit = ndl > 0;
        const bool unclamped = has(Mistake::unclamped_n_dot_l) && has_diffuse;
        const double g = unclamped ? ndl : std::max(ndl, 0.0);
        const Rgbd diffuse = has_diffuse ? scale(drow, factor * g) : Rgbd{};
        const Rgbd tol_d = scale(abs_rgb(diffuse), kRelative) +
                           scale(abs_rgb(drow), att * (spot * kCosine + std::abs(g) * d_spot + kCosine * d_spot));
        double S = 0, dS = 0;
        if (power && (lit || has(Mistake::highlight_behind))) {
            double c;  // the power's base as the student's code has it
            // h = normalize(l - v) under half_vector_minus_view.
            const Vec3d sum = has(Mistake::half_vector_minus_view) ? lr - v : lr + v;
            if (phong_model) {
                // r = reflect(-l, n) = 2 (n.l) n - l; reflect_wrong_sign: reflect(l, n) = l - 2 (n.l) n.
                const Vec3d r = has(Mistake::reflect_wrong_sign) ? lr - 2 * dot(n, lr) * n : 2 * dot(n, lr) * n - lr;
                c = dot(r, v);
                S = std::pow(clamp01(c), alpha);
                dS = power_spread(c, alpha, kSpecularCosine);
            } else if (has(Mistake::unnormalised_half_vector)) {
                c = dot(n, sum);  // no 1/|l + v|, no clamp at 1
                const double cap = per_vertex ? kHalfVectorCap : INFINITY;
                S = std::min(std::pow(std::max(c, 0.0), alpha), cap);
                dS = power_spread(c, alpha, kSpecularCosine, INFINITY, cap);
                if (overflows && c > 0) {
                    // float's pow is inf from alpha log2(c) = 128 on (FLT_MAX < 2^128); the
                    // kernels' log2 and the cosine's own error move that edge. Per fragment the
                    // float products ks Ls att S may pass FLT_MAX a little before it: within 8
                    // octaves of the edge (factors up to 256) either may hold.
                    const double y = alpha * std::log2(c), dy = alpha * (kSpecularCosine / (c * std::log(2.0)) + 1e-5);
                    if (std::abs(y - 128) < dy || (!per_vertex && y > 120 - dy && y < 128)) e.near_edge = true;
                    if (y >= 128 && !per_vertex) S = INFINITY, dS = 0;
                    if (y >= 128 && reached)
                        for (int ch = 0; ch < 3; ++ch)
                            if (srow[ch] == 0) e.undefined[size_t(ch)] = true;
                }
            } else {
                const double len = length(sum);
                c = len > 0 ? dot(n, sum) / len : 0;
                S = std::pow(clamp01(c), alpha);
                // n.h = n.s / |s|: an error of kSpecularCosine in n.s and |s| moves it by about
                // 2 kSpecularCosine / |s|; |l - v| can be small, |l + v| >= 1 wherever n.l > 0.
                dS = power_spread(c, alpha, len > 0 ? std::max(kSpecularCosine, 2 * kSpecularCosine / len) : 1);
            }
            if (has(Mistake::specular_unclamped)) {
                if (std::abs(c) < kEdge) e.near_edge = true;
                if (c < 0 && reached) e.undefined = {true, true, true};
            }
        }
        // Outside a spot's cone the factor is 0 and so is the term, also for S = +inf.
        Rgbd specular = has_specular && factor > 0 ? scale(srow, factor * S) : Rgbd{};
        Rgbd tol_s = scale(abs_rgb(specular), kRelative) + scale(abs_rgb(srow), att * (spot * dS + S * d_spot + dS * d_spot));
        if (std::isinf(S)) {  // +inf exactly where ks Ls is not black; a black channel is undefined (above)
            for (int ch = 0; ch < 3; ++ch) specular[ch] = specular[ch] > 0 ? INFINITY : 0;
            tol_s = {};
        }
        e.diffuse += diffuse;
        e.specular += specular;
        e.tol_diffuse += tol_d;
        e.tol_specular += tol_s;
        e.diffuse_light.push_back(diffuse);
        e.specular_light.push_back(specular);
        e.tol_diffuse_light.push_back(plus(tol_d, 1e-7));
        e.tol_specular_light.push_back(plus(tol_s, 1e-7));
        e.lambert.push_back(unclamped ? ndl : std::max(ndl, 0.0));
    }
    e.tol_ambient = plus(e.tol_ambient + scale(abs_rgb(e.ambient), 2e-7), 1e-7);
    e.tol_diffuse = plus(e.tol_diffuse, 1e-7);
    e.tol_specular = plus(e.tol_specular, 1e-7);
    // NaN in a channel of the sum, which GL's conversion to unorm writes as 0 (all three: a black
    // pixel), and phongref's passes 0 there too (docs/mistakes.md).
    for (int c = 0; c < 3; ++c) {
        if (!e.undefined[size_t(c)]) continue;
        e.ambient[c] = e.diffuse[c] = e.specular[c] = 0;
        for (size_t L = 0; L < e.diffuse_light.size(); ++L) e.diffuse_light[L][c] = e.specular_light[L][c] = 0;
    }
    e.colour = e.ambient + e.diffuse + e.specular;
    return e;
}

// ---- Ray-cast geometry of the tessellated scene ----------------------------------------------------

struct Hit {
    bool hit = false;
    int mesh = -1, triangle = -1;
    double t = INFINITY, b[3] = {0, 0, 0};  // barycentrics of the triangle's vertices 0, 1, 2
    // Per vertex k: how far the rasteriser's barycentric b_k may be from the ray's. Vertices snap
    // to 1/256 pixel (docs/rasteriser.md), at most eps = sqrt(2)/512 pixel from where they project;
    // b_k is the distance to the opposite edge over the altitude h_k, both moved by <= eps, so
    // |db_k| <= 2 eps / h_k (h_k in pixels; a few pixels on the coarse sphere: ~2e-3).
    double db[3] = {0, 0, 0};
    double edge_distance = 0;  // pixels from the pixel centre to the nearest edge of the triangle
};

// Nearest hit of the ray (o, d) with the world-space triangles (Moller-Trumbore, double).
Hit cast_ray(const std::vector<WorldMesh>& meshes, Vec3d o, Vec3d d) {
    Hit best;
    for (size_t mi = 0; mi < meshes.size(); ++mi) {
        const WorldMesh& w = meshes[mi];
        for (size_t ti = 0; ti < w.triangles.size(); ++ti) {
            const Vec3d a = cast<double>(w.positions[w.triangles[ti][0]]), b = cast<double>(w.positions[w.triangles[ti][1]]),
                        c = cast<double>(w.positions[w.triangles[ti][2]]);
            const Vec3d e1 = b - a, e2 = c - a, pv = cross(d, e2);
            const double det = dot(e1, pv);
            if (std::abs(det) < 1e-14) continue;
            const Vec3d tv = o - a;
            const double u = dot(tv, pv) / det;
            if (u < 0 || u > 1) continue;
            const Vec3d qv = cross(tv, e1);
            const double vv = dot(d, qv) / det;
            if (vv < 0 || u + vv > 1) continue;
            const double t = dot(e2, qv) / det;
            if (t > 1e-9 && t < best.t) {
                best = {true, int(mi), int(ti), t, {1 - u - vv, u, vv}};
            }
        }
    }
    return best;
}

// Where a world point projects, in pixels (x right, y down), by hand.
struct PixelPoint {
    double x, y;
};
PixelPoint project(const View& v, const Camera& c, Vec3d p) {
    const Vec3d q = p - v.eye;
    const double z = v.perspective ? dot(q, v.forward) : 1;
    const double nx = dot(q, v.right) / (z * v.sx), ny = dot(q, v.up) / (z * v.sy);
    return {(nx + 1) / 2 * c.width, (1 - ny) / 2 * c.height};
}

// The pixel's view ray, by hand: direction with forward component 1 (perspective), or the ray's
// origin on the eye plane (orthographic).
struct PixelRay {
    Vec3d origin, dir;  // dir: perspective forward + ..., orthographic forward
};
PixelRay pixel_ray(const View& v, const Camera& c, int x, int y) {
    const double nx = 2.0 * (x + 0.5) / c.width - 1, ny = 1 - 2.0 * (y + 0.5) / c.height;
    if (v.perspective) return {v.eye, v.forward + (nx * v.sx) * v.right + (ny * v.sy) * v.up};
    return {v.eye + (nx * v.sx) * v.right + (ny * v.sy) * v.up, v.forward};
}

bool curved(const Scene& s, const WorldMesh& w) {
    const Shape& shape = s.objects[size_t(w.object)].shape;
    return std::holds_alternative<Sphere>(shape) || std::holds_alternative<TriangleMesh>(shape);
}

// A pixel to compare: its ray hit, and the point the rasteriser shaded (from its depth pass).
// (The triangle the ray meets is the one the rasteriser drew there: same vertices, and pixels
// near an edge or where the depths disagree are left out.)
struct Pixel {
    int x, y;
    Hit hit;
    const Material* material;
    Vec3d p, v_true;  // p: eye + depth dir; v_true: unit, towards the eye
};

// Covered pixels whose ray hit and rasterised fragment agree on the surface: the depth pass within
// 1e-3 of the ray's (a different surface differs by far more; vertex snapping to 1/256 pixel
// moves an oblique surface by ~1e-5 here), and away from triangle edges, where the face (and
// its face normal, or Gouraud's vertex values) that covers the pixel may differ.
std::vector<Pixel> pixels_to_compare(const Scene& scene, const RenderResult& r, int* skipped = nullptr) {
    const std::vector<WorldMesh> meshes = tessellate(scene);
    const View view = make_view(scene.camera);
    std::vector<Pixel> out;
    int skip = 0;
    for (int y = 0; y < scene.camera.height; ++y)
        for (int x = 0; x < scene.camera.width; ++x) {
            const float depth = r.passes.depth.at(x, y);
            const PixelRay ray = pixel_ray(view, scene.camera, x, y);
            Hit h = cast_ray(meshes, ray.origin, normalize(ray.dir));
            if (!std::isfinite(depth) || !h.hit) {
                if (std::isfinite(depth) != h.hit) ++skip;
                continue;
            }
            const double ray_depth = h.t * dot(normalize(ray.dir), view.forward);
            const WorldMesh& w = meshes[size_t(h.mesh)];
            const auto& tri = w.triangles[size_t(h.triangle)];
            PixelPoint q[3];
            for (int k = 0; k < 3; ++k) q[k] = project(view, scene.camera, cast<double>(w.positions[tri[size_t(k)]]));
            const double area2 = std::abs((q[1].x - q[0].x) * (q[2].y - q[0].y) - (q[2].x - q[0].x) * (q[1].y - q[0].y));
            h.edge_distance = INFINITY;
            for (int k = 0; k < 3; ++k) {
                const PixelPoint a = q[(k + 1) % 3], b = q[(k + 2) % 3];
                const double altitude = area2 / std::hypot(b.x - a.x, b.y - a.y);
                h.db[k] = 2 * (std::sqrt(2.0) / 512) / altitude;
                h.edge_distance = std::min(h.edge_distance, h.b[k] * altitude);
            }
            // 0.02 pixel: well past the 0.003 pixel a snapped edge may move.
            if (std::abs(ray_depth - depth) > 1e-3 * ray_depth || h.edge_distance < 0.02) {
                ++skip;
                continue;
            }
            Pixel px{x, y, h, &scene.materials[size_t(meshes[size_t(h.mesh)].material)], {}, {}};
            px.p = ray.origin + double(depth) * ray.dir;
            px.v_true = view.perspective ? normalize(view.eye - px.p) : -view.forward;
            out.push_back(px);
        }
    if (skipped) *skipped = skip;
    return out;
}

Vec3d pass_vec(const Image& im, int x, int y) { return {im.at(x, y, 0), im.at(x, y, 1), im.at(x, y, 2)}; }
Rgbd pass_rgb(const Image& im, int x, int y) { return {im.at(x, y, 0), im.at(x, y, 1), im.at(x, y, 2)}; }

std::string describe(const Mistakes& mk) {
    if (mk.empty()) return "no mistake";
    std::string s;
    for (Mistake m : kAllMistakes)
        if (mk.has(m)) s += (s.empty() ? "" : " + ") + std::string(mistake_name(m));
    return s;
}

// The vertex normal the student's shader has at vertex `index` of w: the tessellator's world
// normal, or under normals_model_matrix M n_object with M the object's transform and n_object
// unit (the world normal is normalize(M^-T n_object)), not normalised: the student's vertex
// shader writes vNormal = mat3(model) * aNormal and normalises per fragment, so its length
// weights the interpolation (docs/mistakes.md). n_object: a quad's own normal from the scene;
// for other shapes M^T n_world normalised, as it is n_object up to a positive factor.
Vec3d student_vertex_normal(const Scene& scene, const WorldMesh& w, uint32_t index, const Mistakes& mk) {
    const Vec3d n_world = cast<double>(w.normals[index]);
    if (!mk.has(Mistake::normals_model_matrix)) return n_world;
    const Object& o = scene.objects[size_t(w.object)];
    const Mat4& M = o.transform;
    Vec3d n_object;
    if (const auto* q = std::get_if<Quad>(&o.shape)) {
        n_object = normalize(q->normal);
    } else {
        for (int i = 0; i < 3; ++i)
            n_object[i] = M(0, i) * n_world.x + M(1, i) * n_world.y + M(2, i) * n_world.z;
        n_object = normalize(n_object);
    }
    Vec3d out;
    for (int i = 0; i < 3; ++i) out[i] = M(i, 0) * n_object.x + M(i, 1) * n_object.y + M(i, 2) * n_object.z;
    return out;
}

// The normal the rasteriser should have used at the hit, from the ray cast: the interpolated
// vertex normal (renormalised unless unnormalised_normal), or the face normal under
// flat_normals on a curved mesh, flipped towards the eye where two-sided. Phong shading only.
// tolerance: the float rounding of the renderer's normal (1e-6) plus, for an interpolated one,
// what the barycentrics' error moves it by: with sum db_k = 0, |sum db_k n_k| <= sum |db_k| max_k |n_k - n_0|.
Vec3d expected_normal(const Scene& scene, const std::vector<WorldMesh>& meshes, const Pixel& px, const Mistakes& mk,
                      double& tolerance) {
    const WorldMesh& w = meshes[size_t(px.hit.mesh)];
    const auto& tri = w.triangles[size_t(px.hit.triangle)];
    Vec3d n;
    tolerance = 1e-6;
    if (mk.has(Mistake::flat_normals) && curved(scene, w)) {
        const Vec3d a = cast<double>(w.positions[tri[0]]), b = cast<double>(w.positions[tri[1]]),
                    c = cast<double>(w.positions[tri[2]]);
        n = normalize(cross(b - a, c - a));
    } else {
        double spread = 0;
        Vec3d nk[3];
        for (int k = 0; k < 3; ++k) nk[k] = student_vertex_normal(scene, w, tri[size_t(k)], mk);
        for (int k = 0; k < 3; ++k) {
            n += px.hit.b[k] * nk[k];
            spread = std::max(spread, length(nk[k] - nk[0]));
        }
        tolerance += (px.hit.db[0] + px.hit.db[1] + px.hit.db[2]) * spread;
        if (!mk.has(Mistake::unnormalised_normal)) n = normalize(n);
    }
    if (scene.two_sided && dot(n, px.v_true) < 0) n = -n;
    return n;
}

struct CheckStats {
    int compared = 0, near_edge = 0, skipped = 0;
    double worst_normal = 0, worst_ratio = 0;  // worst |actual - expected| / tolerance, normal and terms
};

// One render with the pixels the checks compare (pixels_to_compare, counting the skipped ones in
// st) and the tessellation the hand model reads its geometry from.
struct Rendered {
    RenderResult result;
    std::vector<Pixel> pixels;
    std::vector<WorldMesh> meshes;
};
Rendered render_for_check(const Scene& scene, const RenderOptions& o, CheckStats* st) {
    Rendered out{render(scene, o), {}, tessellate(scene)};
    out.pixels = pixels_to_compare(scene, out.result, &st->skipped);
    return out;
}

// Gouraud and flat shading, and per_vertex_lighting in Phong shading: the hand model at the
// three vertices (Gouraud) or the centroid (flat), interpolated with the ray's barycentrics, which
// are the perspective-correct ones, against the ambient, diffuse and specular passes.
CheckStats check_interpolated(const Scene& scene, const Mistakes& mk) {
    const bool flat = scene.shading == ShadingMode::flat;  // else lit per vertex
    RenderOptions o;
    o.passes = true;
    o.mistakes = mk;
    CheckStats st;
    const Rendered rendered = render_for_check(scene, o, &st);
    const RenderResult& r = rendered.result;
    const std::vector<Pixel>& pixels = rendered.pixels;
    const std::vector<WorldMesh>& meshes = rendered.meshes;
    const View view = make_view(scene.camera);
    for (const Pixel& px : pixels) {
        const WorldMesh& w = meshes[size_t(px.hit.mesh)];
        const auto& tri = w.triangles[size_t(px.hit.triangle)];
        Vec3d corner[3];
        for (int k = 0; k < 3; ++k) corner[k] = cast<double>(w.positions[tri[size_t(k)]]);
        const Vec3d face = normalize(cross(corner[1] - corner[0], corner[2] - corner[0]));
        auto at = [&](Vec3d p, Vec3d n) {
            const Vec3d v = view.perspective ? normalize(view.eye - p) : -view.forward;
            if (scene.two_sided && dot(n, v) < 0) n = -n;
            return hand_model(scene, *px.material, p, n, v, mk, true);
        };
        std::vector<Expect> e;
        if (flat) {
            e.push_back(at((corner[0] + corner[1] + corner[2]) / 3.0, face));
        } else {
            const bool face_normals = mk.has(Mistake::flat_normals) && curved(scene, w);
            for (int k = 0; k < 3; ++k)
                e.push_back(at(corner[k], face_normals ? face : normalize(student_vertex_normal(scene, w, tri[size_t(k)], mk))));
        }
        if (std::any_of(e.begin(), e.end(), [](const Expect& x) { return x.near_edge; })) {
            ++st.near_edge;
            continue;
        }
        // A NaN channel at one vertex is NaN everywhere it is interpolated to.
        for (int c = 0; c < 3; ++c)
            if (std::any_of(e.begin(), e.end(), [&](const Expect& x) { return x.undefined[size_t(c)]; }))
                for (Expect& x : e) x.ambient[c] = x.diffuse[c] = x.specular[c] = 0;
        // The barycentrics' error (Hit::db, summing to zero) moves an interpolated value by
        // at most sum |db_k| x the spread of its three vertex values.
        auto interpolate = [&](auto member, auto tol_member, int c, double& value, double& tol) {
            double lo = INFINITY, hi = -INFINITY;
            value = tol = 0;
            for (size_t k = 0; k < e.size(); ++k) {
                const double wk = e.size() == 1 ? 1 : px.hit.b[k];
                value += wk * (e[k].*member)[c];
                tol = std::max(tol, (e[k].*tol_member)[c]);
                lo = std::min(lo, (e[k].*member)[c]);
                hi = std::max(hi, (e[k].*member)[c]);
            }
            tol += (px.hit.db[0] + px.hit.db[1] + px.hit.db[2]) * (hi - lo) + 1e-6;
        };
        bool ok = true;
        for (int c = 0; c < 3 && ok; ++c) {
            double ea, ta, ed, td, es, ts;
            interpolate(&Expect::ambient, &Expect::tol_ambient, c, ea, ta);
            interpolate(&Expect::diffuse, &Expect::tol_diffuse, c, ed, td);
            interpolate(&Expect::specular, &Expect::tol_specular, c, es, ts);
            const double a = r.passes.ambient.at(px.x, px.y, c), d = r.passes.diffuse.at(px.x, px.y, c),
                         s = r.passes.specular.at(px.x, px.y, c);
            ok = std::abs(a - ea) <= ta && std::abs(d - ed) <= td && std::abs(s - es) <= ts;
            if (!ok)
                ADD_FAILURE() << (flat ? "flat " : "per vertex ") << describe(mk) << " pixel " << px.x << "," << px.y
                              << " channel " << c << ": ambient " << a << "/" << ea << " (" << ta << "), diffuse " << d
                              << "/" << ed << " (" << td << "), specular " << s << "/" << es << " (" << ts << ")";
        }
        if (!ok) break;
        ++st.compared;
    }
    return st;
}

// Renders with `mk` (Phong shading, passes, per light) and compares every comparable pixel with
// the hand model: the normal pass against the ray-cast geometry (expected_normal's tolerance),
// then the colour and every pass against hand_model at the rasteriser's own point and normal.
CheckStats check_against_hand(const Scene& scene, const Mistakes& mk) {
    // The student's lighting per vertex: Gouraud's hand model, whatever shading was asked.
    if (mk.has(Mistake::per_vertex_lighting)) return check_interpolated(scene, mk);
    RenderOptions o;
    o.per_light = true;
    o.mistakes = mk;
    CheckStats st;
    const Rendered rendered = render_for_check(scene, o, &st);
    const RenderResult& r = rendered.result;
    const std::vector<Pixel>& pixels = rendered.pixels;
    const std::vector<WorldMesh>& meshes = rendered.meshes;
    const std::string what = describe(mk);
    auto near3 = [&](Rgbd actual, Rgbd expected, Rgbd tol, const char* term, const Pixel& px) {
        for (int c = 0; c < 3; ++c) {
            const double err = actual[c] == expected[c] ? 0.0 : std::abs(actual[c] - expected[c]);  // +inf equals +inf
            st.worst_ratio = std::max(st.worst_ratio, err / tol[c]);
            if (!(err <= tol[c])) {
                ADD_FAILURE() << what << ": " << term << " channel " << c << " at pixel " << px.x << "," << px.y << ": "
                              << actual[c] << " against " << expected[c] << " (tolerance " << tol[c] << ")";
                return false;
            }
        }
        return true;
    };
    for (const Pixel& px : pixels) {
        const Vec3d n = pass_vec(r.passes.normal, px.x, px.y);
        double tol_n;
        const Vec3d n_geometry = expected_normal(scene, meshes, px, mk, tol_n);
        if (scene.two_sided && std::abs(dot(n_geometry, px.v_true)) <= tol_n) {
            ++st.near_edge;  // the facing flip may go either way
            continue;
        }
        const double dn = length(n - n_geometry);
        st.worst_normal = std::max(st.worst_normal, dn / tol_n);
        if (!(dn <= tol_n)) {
            ADD_FAILURE() << what << ": normal at pixel " << px.x << "," << px.y << " off the ray-cast one by " << dn
                          << " (tolerance " << tol_n << ")";
            return st;
        }
        const Expect e = hand_model(scene, *px.material, px.p, n, px.v_true, mk, false);
        if (e.near_edge) {
            ++st.near_edge;
            continue;
        }
        ++st.compared;
        bool ok = near3(pass_rgb(r.passes.ambient, px.x, px.y), e.ambient, e.tol_ambient, "ambient", px) &&
                  near3(pass_rgb(r.passes.diffuse, px.x, px.y), e.diffuse, e.tol_diffuse, "diffuse", px) &&
                  near3(pass_rgb(r.passes.specular, px.x, px.y), e.specular, e.tol_specular, "specular", px);
        for (size_t L = 0; ok && L < scene.lights.size(); ++L) {
            ok = near3(pass_rgb(r.passes.diffuse_light[L], px.x, px.y), e.diffuse_light[L], e.tol_diffuse_light[L],
                       "diffuse_light", px) &&
                 near3(pass_rgb(r.passes.specular_light[L], px.x, px.y), e.specular_light[L], e.tol_specular_light[L],
                       "specular_light", px);
            const double lam = r.passes.lambert_light[L].at(px.x, px.y);
            if (ok && !(std::abs(lam - e.lambert[L]) <= kCosine)) {
                ADD_FAILURE() << what << ": lambert_light" << L << " at " << px.x << "," << px.y << ": " << lam
                              << " against " << e.lambert[L];
                ok = false;
            }
        }
        // The colour: the sum of the terms, or after gamma_twice / gamma_missing that sum clamped
        // to [0, 1], raised to 1/2.2 and/or decoded. gamma_twice alone is the shader's
        // pow(c, 1/2.2) of docs/mistakes.md, which keeps a colour above 1 (a linear EXR stores
        // it): clamped below at 0 only. Both curves increase, so the tolerance is
        // carried through them as an interval (the power's slope is unbounded at 0); the
        // renderer's float result adds 2e-7.
        Rgbd colour = e.colour, tol = e.tol_ambient + e.tol_diffuse + e.tol_specular;
        if (mk.has(Mistake::gamma_missing) || mk.has(Mistake::gamma_twice)) {
            const double top = mk.has(Mistake::gamma_missing) ? 1.0 : INFINITY;
            auto clamp = [&](double v) { return std::clamp(v, 0.0, top); };
            for (int c = 0; c < 3; ++c) {
                double lo = clamp(colour[c] - tol[c]), mid = clamp(colour[c]), hi = clamp(colour[c] + tol[c]);
                for (double* v : {&lo, &mid, &hi}) {
                    if (mk.has(Mistake::gamma_twice)) *v = std::pow(*v, 1 / 2.2);
                    if (mk.has(Mistake::gamma_missing)) *v = srgb_decode_ref(*v);
                }
                colour[c] = mid;
                tol[c] = std::max(hi - mid, mid - lo) + 2e-7;
            }
        }
        if (ok) ok = near3(pass_rgb(r.color, px.x, px.y), colour, tol, "colour", px);
        if (!ok) return st;
    }
    return st;
}

// ---- Scenes ----------------------------------------------------------------------------------------

Light point_light(const char* name, Vec3d p, Attenuation a, LightColours c) {
    Light l;
    l.name = name;
    l.kind = PointLight{p, a};
    l.colours = c;
    return l;
}

// A perspective camera at `eye` looking at the origin, near 0.5 and far 20 around the scenes' few
// units, width x height pixels.
Camera camera_at(Vec3d eye, double fov_y, int width, int height) {
    Camera c;
    c.eye = eye;
    c.target = {0, 0, 0};
    c.projection = PerspectiveCamera{fov_y};
    c.near = 0.5;
    c.far = 20;
    c.width = width;
    c.height = height;
    return c;
}

Material material(const char* name, Rgbd ka, Rgbd kd, Rgbd ks, double shininess, SpecularModel model, Rgbd ke = {0, 0, 0}) {
    Material m;
    m.name = name;
    m.ka = ka;
    m.kd = kd;
    m.ks = ks;
    m.ke = ke;
    m.shininess = shininess;
    m.model = model;
    return m;
}

// The scene most checks use: a coarse UV sphere (12 x 8, so that interpolated normals are visibly
// shorter than 1 and face normals visibly different) in Blinn-Phong on a ground quad in Phong
// with a fractional shininess (fast_pow01), seen in perspective from above. Lights: an attenuated
// point light carrying La, an attenuated spot light whose cone edge crosses the ground, and a
// directional light from behind the objects, so that the camera sees points with n.l < 0 for it.
// The ground is sheared, which moves no shading normal but the model-matrix one.
Scene sphere_scene() {
    Scene s;
    s.camera = camera_at({0.4, 1.1, 3.2}, 45, 96, 72);
    s.ambient = {0.04, 0.05, 0.06};
    s.materials = {material("shiny", {0.3, 0.25, 0.2}, {0.6, 0.5, 0.4}, {0.5, 0.5, 0.45}, 12, SpecularModel::blinn_phong, {0.01, 0.0, 0.02}),
                   material("matte", {0.2, 0.3, 0.2}, {0.3, 0.5, 0.35}, {0.35, 0.3, 0.3}, 7.5, SpecularModel::phong)};
    Light spot;
    spot.name = "spot";
    SpotLight sp;
    sp.position = {-1.6, 1.9, 0.9};
    sp.direction = normalize(Vec3d{0.2, -0.7, 0.1} - sp.position);
    sp.cutoff = 28;
    sp.exponent = 3;
    sp.attenuation = {1, 0, 0.08};
    spot.kind = sp;
    spot.colours = {{0.05, 0.05, 0.08}, {0.6, 0.55, 0.7}, {0.5, 0.5, 0.5}};
    Light back;
    back.name = "back";
    back.kind = DirectionalLight{normalize(Vec3d{0.25, -0.35, 0.9})};
    back.colours = {{0.02, 0.02, 0.02}, {0.35, 0.3, 0.3}, {0.6, 0.6, 0.6}};
    s.lights = {point_light("key", {1.3, 1.6, 1.7}, {1, 0.25, 0.06}, {{0.06, 0.05, 0.04}, {0.9, 0.8, 0.7}, {0.5, 0.7, 1.0}}),
                spot, back};
    Object ball, ground;
    ball.name = "ball";
    ball.shape = Sphere{{0, 0.2, 0}, 0.8, 12, 8};
    ball.material = 0;
    ground.name = "ground";
    ground.shape = Quad{{0, -0.62, 0}, {0, 1, 0}, {1, 0, 0}, {6, 6}};
    ground.material = 1;
    // A shear x += 0.4 y: the ground stays a horizontal plane with normal M^-T (0, 1, 0) =
    // (0, 1, 0), while M (0, 1, 0) = (0.4, 1, 0) tilts by 22 degrees (normals_model_matrix).
    ground.transform(0, 1) = 0.4;
    s.objects = {ball, ground};
    return s;
}

// A quad square to a perspective camera, lit by an attenuated point light in front of it (with
// La) and one behind it: its normal is constant, so here the normal-changing mistakes cannot show.
Scene plane_scene() {
    Scene s;
    s.camera = camera_at({0, 0, 3}, 40, 64, 48);
    s.ambient = {0.05, 0.05, 0.05};
    s.materials = {material("m", {0.3, 0.3, 0.3}, {0.5, 0.6, 0.7}, {0.6, 0.5, 0.4}, 37.5, SpecularModel::blinn_phong)};
    s.lights = {point_light("front", {0.3, 0.2, 1.1}, {1, 0.5, 0.2}, {{0.1, 0.08, 0.06}, {0.8, 0.8, 0.8}, {1, 1, 1}}),
                point_light("behind", {-0.4, 0.3, -0.8}, {0.5, 0, 1}, {{0.02, 0.03, 0.04}, {0.5, 0.4, 0.3}, {0.7, 0.7, 0.7}})};
    Object q;
    q.name = "plane";
    q.shape = Quad{{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {5, 5}};
    s.objects = {q};
    return s;
}

// The sphere scene through an orthographic camera: v is constant there, and 1/w = 1.
Scene ortho_scene() {
    Scene s = sphere_scene();
    s.camera.projection = OrthographicCamera{2.6};
    return s;
}

Mistakes single(Mistake m) {
    Mistakes mk;
    mk.add(m);
    if (m == Mistake::shininess_scaled) mk.shininess_factor = 0.5;
    return mk;
}

double rmse(const Image& a, const Image& b) {
    double sum = 0;
    for (size_t i = 0; i < a.size(); ++i) sum += (double(a.data()[i]) - b.data()[i]) * (double(a.data()[i]) - b.data()[i]);
    return std::sqrt(sum / double(a.size()));
}

bool all_finite(const Image& im) {
    for (size_t i = 0; i < im.size(); ++i)
        if (!std::isfinite(im.data()[i])) return false;
    return true;
}
// Finite, or +inf where `inf_allowed`; never NaN or -inf.
bool finite_or_plus_inf(const Image& im, bool inf_allowed) {
    for (size_t i = 0; i < im.size(); ++i)
        if (!std::isfinite(im.data()[i]) && !(inf_allowed && im.data()[i] == INFINITY)) return false;
    return true;
}

// ---- Names --------------------------------------------------------------------------------------------

TEST(Mistakes, NamesRoundTripAndDescribe) {
    std::map<std::string, int> seen;
    for (int i = 0; i < kMistakeCount; ++i) {
        const Mistake m = kAllMistakes[size_t(i)];
        EXPECT_EQ(int(m), i) << "kAllMistakes lists the enum in order";
        const std::string name(mistake_name(m));
        EXPECT_EQ(parse_mistake(name), m) << name;
        EXPECT_EQ(name.find_first_not_of("abcdefghijklmnopqrstuvwxyz-"), std::string::npos) << name;
        EXPECT_EQ(++seen[name], 1) << name;
        const std::string_view d = mistake_description(m);
        EXPECT_GT(d.size(), 20u) << name;
        EXPECT_EQ(d.back(), '.') << name;
        EXPECT_EQ(d.find('\n'), std::string_view::npos) << name;
    }
    EXPECT_EQ(parse_mistake("swapped-model"), Mistake::swapped_model);
    EXPECT_EQ(parse_mistake("gamma-twice"), Mistake::gamma_twice);
    EXPECT_FALSE(parse_mistake("swapped_model"));
    EXPECT_FALSE(parse_mistake(""));
    EXPECT_FALSE(parse_mistake("Swapped-Model"));
    Mistakes mk;
    EXPECT_TRUE(mk.empty());
    mk.add(Mistake::gamma_twice).add(Mistake::flat_normals);
    EXPECT_TRUE(mk.has(Mistake::gamma_twice));
    EXPECT_TRUE(mk.has(Mistake::flat_normals));
    EXPECT_FALSE(mk.has(Mistake::gamma_missing));
    mk.remove(Mistake::gamma_twice).remove(Mistake::flat_normals);
    EXPECT_TRUE(mk.empty());
}

// ---- The hand model at every pixel -----------------------------------------------------------------

TEST(Mistakes, NoMistakeMatchesTheHandModel) {
    // The yardstick itself, on the correct model, so that a disagreement below is the mistake's.
    for (const Scene& scene : {sphere_scene(), plane_scene(), ortho_scene()}) {
        const CheckStats st = check_against_hand(scene, {});
        EXPECT_GT(st.compared, 1500);
        EXPECT_LT(st.near_edge + st.skipped, st.compared / 5);
        std::printf("no mistake: %d pixels compared, %d near an edge, %d skipped; error / tolerance: normal %.2f, terms %.2f\n",
                    st.compared, st.near_edge, st.skipped, st.worst_normal, st.worst_ratio);
    }
}

TEST(Mistakes, EachMistakeMatchesTheHandModel) {
    for (const Scene& scene : {sphere_scene(), plane_scene(), ortho_scene()})
        for (Mistake m : kAllMistakes) {
            const CheckStats st = check_against_hand(scene, single(m));
            EXPECT_GT(st.compared, 1500) << mistake_name(m);
            std::printf("%-26s %5d pixels, %4d near an edge, %3d skipped; error / tolerance: normal %.2f, terms %.2f\n",
                        std::string(mistake_name(m)).c_str(), st.compared, st.near_edge, st.skipped, st.worst_normal,
                        st.worst_ratio);
        }
}

TEST(Mistakes, EveryPairMatchesTheHandModel) {
    // The grader combines up to two; every pair on the scene that shows them all.
    const Scene scene = sphere_scene();
    int pairs = 0;
    for (size_t i = 0; i < kAllMistakes.size(); ++i)
        for (size_t j = i + 1; j < kAllMistakes.size(); ++j) {
            Mistakes mk = single(kAllMistakes[i]);
            mk.add(kAllMistakes[j]);
            if (kAllMistakes[j] == Mistake::shininess_scaled) mk.shininess_factor = 2;
            const CheckStats st = check_against_hand(scene, mk);
            EXPECT_GT(st.compared, 1500) << describe(mk);
            ++pairs;
        }
    EXPECT_EQ(pairs, kMistakeCount * (kMistakeCount - 1) / 2);
}

TEST(Mistakes, ExtremesMatchTheHandModel) {
    // Shininess 5000 with the unnormalised half vector: n.(l + v) > 1 raised to 5000 passes 2^64
    // (the cap) while points away from the highlight still underflow to 0; alpha = 0 (0^0 = 1
    // everywhere it is lit, and behind with highlight_behind); a shininess factor of 0.
    for (double alpha : {5000.0, 0.0, 0.3}) {
        Scene scene = sphere_scene();
        for (Material& m : scene.materials) m.shininess = alpha;
        for (Mistakes mk : {single(Mistake::unnormalised_half_vector), single(Mistake::highlight_behind),
                            single(Mistake::swapped_model), single(Mistake::unclamped_n_dot_l)}) {
            const CheckStats st = check_against_hand(scene, mk);
            EXPECT_GT(st.compared, 1500) << describe(mk) << " alpha " << alpha;
        }
    }
    Mistakes zero = single(Mistake::shininess_scaled);
    zero.shininess_factor = 0;
    EXPECT_GT(check_against_hand(sphere_scene(), zero).compared, 1500);
}

// specular_unclamped where ks Ls is black: the student's pow(dot(r, v), alpha) still runs, and
// ks * Ls * NaN is NaN, so the pixel is black as where the row is not. The independent GLSL
// student's images were black there on 3 generated scenes (a light with Ls = 0, a material with
// ks = 0), 234 to 741 pixels the variant left lit (docs/grading.md, "Rates on an independent class").
TEST(Mistakes, SpecularUnclampedBlackensWhereTheSpecularRowIsBlack) {
    Scene scene = sphere_scene();
    for (Material& m : scene.materials) m.ks = {0, 0, 0};
    ASSERT_TRUE(mistake_changes_scene(scene, Mistake::specular_unclamped, RenderOptions{}));
    // The hand model blackens every pixel where some light's power has a negative base.
    const CheckStats st = check_against_hand(scene, single(Mistake::specular_unclamped));
    EXPECT_GT(st.compared, 1500);  // as the other hand checks on this scene: most of its 96 x 72 pixels
    RenderOptions o;
    o.mistakes = single(Mistake::specular_unclamped);
    const Image wrong = render(scene, o).color, right = render(scene).color;
    int blackened = 0;
    for (int y = 0; y < right.height(); ++y)
        for (int x = 0; x < right.width(); ++x)
            blackened += right.at(x, y, 0) + right.at(x, y, 1) + right.at(x, y, 2) > 0 &&
                         wrong.at(x, y, 0) + wrong.at(x, y, 1) + wrong.at(x, y, 2) == 0;
    // Not vacuous: the matte Phong ball's lit side has r.v < 0 away from the mirror direction.
    EXPECT_GT(blackened, 100);
}

// The two forms of a spot light's loop (mistake_forms): `spot * (diffuse + specular)` carries
// the NaN outside the cone (0 x NaN), `if (outside) continue;` leaves the light out there. The
// independent GLSL student wrote the second and was left unnamed on the example's floor
// (docs/grading.md, "Why the independent images differed from the variants").
TEST(Mistakes, SpecularUnclampedHasASecondFormWhereASpotLightSkipsOutsideItsCone) {
    // The spot alone: with the others, their own r.v < 0 blackens the same pixels in both forms.
    Scene scene = sphere_scene();
    std::erase_if(scene.lights, [](const Light& l) { return l.name != "spot"; });
    const std::vector<Mistakes> forms = mistake_forms(scene, single(Mistake::specular_unclamped));
    ASSERT_EQ(forms.size(), 2u);
    EXPECT_FALSE(forms[0].skip_outside_cone);
    EXPECT_TRUE(forms[1].skip_outside_cone);
    // No spot light, or no NaN: one form, and no second render for a grader to make.
    EXPECT_EQ(mistake_forms(plane_scene(), single(Mistake::specular_unclamped)).size(), 1u);
    EXPECT_EQ(mistake_forms(scene, single(Mistake::swapped_model)).size(), 1u);
    EXPECT_EQ(mistake_forms(scene, Mistakes{}).size(), 1u);
    // The hand model skips the spot light beyond its cone.
    EXPECT_GT(check_against_hand(scene, forms[1]).compared, 1500);  // as the other hand checks on this scene
    RenderOptions a, b;
    a.mistakes = forms[0];
    b.mistakes = forms[1];
    const Image in_a = render(scene, a).color, in_b = render(scene, b).color;
    auto black = [](const Image& im, int x, int y) { return im.at(x, y, 0) == 0 && im.at(x, y, 1) == 0 && im.at(x, y, 2) == 0; };
    int only_in_a = 0, otherwise_different = 0;
    for (int y = 0; y < in_a.height(); ++y)
        for (int x = 0; x < in_a.width(); ++x) {
            const bool differ = in_a.at(x, y, 0) != in_b.at(x, y, 0) || in_a.at(x, y, 1) != in_b.at(x, y, 1) ||
                                in_a.at(x, y, 2) != in_b.at(x, y, 2);
            if (!differ) continue;
            if (black(in_a, x, y)) ++only_in_a;
            else ++otherwise_different;
        }
    std::printf("sphere scene, the spot alone: %d pixels black in the first form only\n", only_in_a);
    // Skipping takes NaN away and nothing else: the forms differ only where the first is black.
    EXPECT_EQ(otherwise_different, 0);
    // Not vacuous: the spot's cone edge crosses the matte Phong ground, whose r.v < 0 for the
    // spot on lit ground outside the cone (479 of the 6,912 pixels when written); 20 is more than
    // the pixels along the cone's edge, where float rounding alone could flip the cone test.
    EXPECT_GT(only_in_a, 20);
}

// unnormalised_half_vector where the power passes float's range (2^128) and ks Ls has a black
// channel: the student's ks * Ls * pow(...) is 0 x inf = NaN in that channel, which the window
// writes as 0, while the other channels saturate. The independent GLSL student's images held
// 400 to 6165 such black pixels on 3 generated scenes (a light with Ls = 0, ks = 0, shininess
// 173 to 413) that the variant, which capped the power at 2^64, left lit (docs/grading.md,
// "Rates on an independent class").
TEST(Mistakes, UnnormalisedHalfVectorPowerPastFloatMakesBlackChannelsNaN) {
    Scene scene = sphere_scene();
    for (Material& m : scene.materials) m.shininess = 400, m.model = SpecularModel::blinn_phong;
    for (Light& l : scene.lights) l.colours.Ls.g = 0;  // green: ks Ls = 0 for every light
    scene.lights[2].colours.Ls = {0, 0, 0};             // a light with no specular row at all
    ASSERT_TRUE(mistake_changes_scene(scene, Mistake::unnormalised_half_vector, RenderOptions{}));
    // As the other hand checks on this scene: most of its 96 x 72 pixels.
    EXPECT_GT(check_against_hand(scene, single(Mistake::unnormalised_half_vector)).compared, 1500);
    RenderOptions o;
    o.mistakes = single(Mistake::unnormalised_half_vector);
    const Image wrong = render(scene, o).color, right = render(scene).color;
    int green_zeroed = 0;
    for (int y = 0; y < right.height(); ++y)
        for (int x = 0; x < right.width(); ++x) green_zeroed += right.at(x, y, 1) > 0 && wrong.at(x, y, 1) == 0;
    // Not vacuous: n.(l + v) > 2^(128/400) = 1.25 inside the highlights' wide disc.
    EXPECT_GT(green_zeroed, 20);
    scene.shading = ShadingMode::gouraud;
    EXPECT_GT(check_interpolated(scene, single(Mistake::unnormalised_half_vector)).compared, 1000);
}

// normals_model_matrix on a non-uniformly scaled ball: the student's vertex shader writes
// vNormal = mat3(model) * aNormal unnormalised, so |M n_object| (here 0.6 to 1.5) weights the
// interpolation before the fragment shader normalises. The independent GLSL student's low_poly
// image lay 2771 pixels more than 2 steps away from the variant that normalised per vertex
// (docs/grading.md, "Rates on an independent class"). Phong shading checks the normal pass
// against the hand model's interpolation of the unnormalised vertex normals, Gouraud the
// terms lit with their normalised directions.
TEST(Mistakes, ModelMatrixNormalsAreInterpolatedUnnormalised) {
    Scene scene = sphere_scene();
    Object& ball = scene.objects[0];
    ball.transform(0, 0) = 1.5;
    ball.transform(1, 1) = 0.6;
    ASSERT_TRUE(mistake_changes_scene(scene, Mistake::normals_model_matrix, RenderOptions{}));
    // At least 1000 of the 96 x 72 pixels compared (the Gouraud/flat checks' bound): the ball and
    // the ground fill most of the frame, so the normal check below ran on the squashed ball.
    const CheckStats phong = check_against_hand(scene, single(Mistake::normals_model_matrix));
    EXPECT_GT(phong.compared, 1000);
    // With the student's N = vNormal left as it is, the length shows in the terms too.
    Mistakes unnormalised = single(Mistake::normals_model_matrix);
    unnormalised.add(Mistake::unnormalised_normal);
    EXPECT_GT(check_against_hand(scene, unnormalised).compared, 1000);
    scene.shading = ShadingMode::gouraud;
    EXPECT_GT(check_interpolated(scene, single(Mistake::normals_model_matrix)).compared, 1000);
}

// Gouraud and flat shading: the hand model at the three vertices (Gouraud) or the centroid (flat),
// interpolated with the ray's barycentrics, which are the perspective-correct ones.
TEST(Mistakes, GouraudAndFlatMatchTheHandModel) {
    for (ShadingMode mode : {ShadingMode::gouraud, ShadingMode::flat})
        for (Mistake m : kAllMistakes) {
            Scene scene = sphere_scene();
            scene.shading = mode;
            EXPECT_GT(check_interpolated(scene, single(m)).compared, 1000) << mistake_name(m);
        }
}

// ---- What a mistake changes, and what it does not ---------------------------------------------------

TEST(Mistakes, EachMistakeChangesASceneThatCanShowIt) {
    // rmse over all pixels and channels against the correct image. Float rounding alone stays
    // below 1e-6 here; 2e-3 is about half an 8-bit sRGB step at mid grey (code 128 is linear
    // 0.216, one code there 3.6e-3 linear), so each variant is one a grader can tell apart.
    constexpr double kFloor = 2e-3;
    const Scene scene = sphere_scene();
    const RenderResult correct = render(scene);
    for (Mistake m : kAllMistakes) {
        RenderOptions o;
        o.mistakes = single(m);
        EXPECT_TRUE(mistake_changes_scene(scene, m, o)) << mistake_name(m);
        const double e = rmse(render(scene, o).color, correct.color);
        std::printf("%-26s rmse %.4f\n", std::string(mistake_name(m)).c_str(), e);
        EXPECT_GT(e, kFloor) << mistake_name(m);
    }
}

TEST(Mistakes, AnEmptySetChangesNothing) {
    for (const Scene& scene : {sphere_scene(), plane_scene()})
        for (ShadingMode mode : {ShadingMode::phong, ShadingMode::gouraud, ShadingMode::flat}) {
            RenderOptions plain;
            plain.per_light = true;
            plain.shading = mode;
            RenderOptions touched = plain;
            touched.mistakes = Mistakes{};
            touched.mistakes.shininess_factor = 3;  // ignored without shininess_scaled in the set
            const RenderResult a = render(scene, plain), b = render(scene, touched);
            EXPECT_EQ(a.color, b.color);
            EXPECT_EQ(a.passes.diffuse, b.passes.diffuse);
            EXPECT_EQ(a.passes.specular, b.passes.specular);
            EXPECT_EQ(a.passes.ambient, b.passes.ambient);
            EXPECT_EQ(a.passes.lambert_light, b.passes.lambert_light);
        }
}

// Scenes in which some mistakes cannot show: every reference scene, and variants of the test
// scenes with the feature each mistake needs taken away.
std::vector<std::pair<std::string, Scene>> scenes_for_structural_checks() {
    std::vector<std::pair<std::string, Scene>> out;
    for (const auto& entry : std::filesystem::directory_iterator(test::source_dir() + "/reference_scenes")) {
        if (entry.path().extension() != ".json") continue;
        auto s = load_scene_file(entry.path().string());
        if (!s) {
            ADD_FAILURE() << s.error().message;
            continue;
        }
        out.push_back({entry.path().filename().string(), s.value()});
    }
    std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    out.push_back({"plane", plane_scene()});
    out.push_back({"ortho", ortho_scene()});
    Scene alpha0 = sphere_scene();
    for (Material& m : alpha0.materials) m.shininess = 0;
    out.push_back({"alpha 0", alpha0});
    Scene no_spec = sphere_scene();
    for (Material& m : no_spec.materials) m.ks = {0, 0, 0};
    out.push_back({"no specular", no_spec});
    Scene no_light = sphere_scene();
    no_light.lights.clear();
    out.push_back({"no light", no_light});
    Scene no_diffuse = sphere_scene();
    for (Material& m : no_diffuse.materials) m.kd = {0, 0, 0};
    out.push_back({"no diffuse", no_diffuse});
    Scene phong_only = sphere_scene();
    for (Material& m : phong_only.materials) m.model = SpecularModel::phong;
    out.push_back({"phong only", phong_only});
    Scene unattenuated = sphere_scene();
    unattenuated.lights = {unattenuated.lights[0]};  // the point light alone, its attenuation cleared
    std::get<PointLight>(unattenuated.lights[0].kind).attenuation = {};
    out.push_back({"unattenuated", unattenuated});
    Scene identity_view = sphere_scene();
    identity_view.camera.eye = {0, 0, 0};
    identity_view.camera.target = {0, 0, -1};
    for (Object& o : identity_view.objects) o.transform(2, 3) = -3.5;  // move the objects in front
    out.push_back({"identity view", identity_view});
    Scene same_rows = sphere_scene();
    for (Light& l : same_rows.lights) l.colours.Ls = l.colours.Ld;
    out.push_back({"Ld = Ls", same_rows});
    Scene no_la = sphere_scene();
    for (Light& l : no_la.lights) l.colours.La = {0, 0, 0};
    out.push_back({"no La", no_la});
    Scene no_ls = sphere_scene();  // ks Ls = Ls = 0: ks-ignored cannot show
    for (Light& l : no_ls.lights) l.colours.Ls = {0, 0, 0};
    out.push_back({"no Ls", no_ls});
    Scene one_light = sphere_scene();  // La_global + 0 = 0 + La_global: ambient-per-light cannot show
    one_light.lights = {one_light.lights[2]};
    one_light.lights[0].colours.La = {0, 0, 0};
    out.push_back({"one light without La", one_light});
    Scene rigid = sphere_scene();  // a rotation and a uniform scale: normals-model-matrix cannot show
    {
        Mat4& M = rigid.objects[1].transform;
        M = Mat4{};
        const double c = 2 * std::cos(0.3), s = 2 * std::sin(0.3);
        M(0, 0) = c, M(0, 2) = s, M(2, 0) = -s, M(2, 2) = c, M(1, 1) = 2;
    }
    out.push_back({"rigid ground", rigid});
    Scene no_ke = sphere_scene();
    for (Material& m : no_ke.materials) m.ke = {0, 0, 0};
    out.push_back({"no ke", no_ke});
    Scene spot_exponent_0 = sphere_scene();
    std::get<SpotLight>(spot_exponent_0.lights[1].kind).exponent = 0;
    out.push_back({"spot exponent 0", spot_exponent_0});
    Scene no_spot = sphere_scene();
    no_spot.lights.erase(no_spot.lights.begin() + 1);
    out.push_back({"no spot", no_spot});

    Scene flat = sphere_scene();
    flat.shading = ShadingMode::flat;
    out.push_back({"flat", flat});
    Scene gouraud = sphere_scene();
    gouraud.shading = ShadingMode::gouraud;
    out.push_back({"gouraud", gouraud});
    return out;
}

TEST(Mistakes, NotChangingTheSceneMeansTheSameImage) {
    int unchanged = 0, changed = 0;
    std::map<Mistake, int> unchanged_per_mistake;
    for (const auto& [name, scene] : scenes_for_structural_checks()) {
        const RenderResult correct = render(scene);
        for (Mistake m : kAllMistakes) {
            RenderOptions o;
            o.mistakes = single(m);
            o.mistakes.shininess_factor = 2;
            if (mistake_changes_scene(scene, m, o)) {
                ++changed;
                continue;
            }
            ++unchanged;
            ++unchanged_per_mistake[m];
            const RenderResult r = render(scene, o);
            if (m == Mistake::unnormalised_normal) {
                // Quads and boxes: (n/w)/(1/w) against n/|n| for a constant unit n, a few ulp
                // of n, amplified by the shininess (<= 500 in the reference scenes) in the
                // highlight: 2e-4 of the value.
                for (size_t i = 0; i < r.color.size(); ++i)
                    ASSERT_NEAR(r.color.data()[i], correct.color.data()[i], 2e-4 * std::abs(correct.color.data()[i]) + 1e-6)
                        << name << " " << mistake_name(m);
            } else {
                EXPECT_EQ(r.color, correct.color) << name << ": " << mistake_name(m)
                                                  << " said to change nothing, rmse " << rmse(r.color, correct.color);
            }
        }
    }
    std::printf("%d scene x mistake pairs said unchanged (all rendered and compared), %d said changed\n", unchanged, changed);
    // Every mistake has at least one scene it cannot show, so each branch above ran.
    for (Mistake m : kAllMistakes) {
        if (m != Mistake::gamma_missing && m != Mistake::gamma_twice) {
            EXPECT_GT(unchanged_per_mistake[m], 0) << mistake_name(m);
        }
    }
}

TEST(Mistakes, EachCatalogueMistakeHasTheSceneItCannotShow) {
    // The scene built to lack what each mistake needs (scenes_for_structural_checks); the test
    // above renders every such pair and holds it to a bit-identical image.
    const std::map<Mistake, std::string> cannot_show = {
        {Mistake::reflect_wrong_sign, "no specular"},        // no specular term to reflect
        {Mistake::half_vector_minus_view, "phong only"},     // no Blinn-Phong material
        {Mistake::per_vertex_lighting, "gouraud"},           // lit per vertex as asked
        {Mistake::eye_space_world_lights, "identity view"},  // eye space is world space
        {Mistake::normals_model_matrix, "rigid ground"},     // M M^T = 4 I: the same direction
        {Mistake::ks_ignored, "no Ls"},                      // ks Ls = Ls = 0
        {Mistake::spot_exponent_ignored, "spot exponent 0"},
        {Mistake::cutoff_as_angle, "no spot"},
        {Mistake::specular_unclamped, "no light"},           // no pow at all (a black row still has one)
        {Mistake::view_from_origin, "identity view"},        // the eye is the origin
        {Mistake::emission_missing, "no ke"},
        {Mistake::ambient_per_light, "one light without La"},  // 1 x La_global = La_global + 0
    };
    std::map<std::string, Scene> scenes;
    for (auto& [name, scene] : scenes_for_structural_checks()) scenes[name] = scene;
    for (const auto& [m, name] : cannot_show) {
        ASSERT_TRUE(scenes.count(name)) << name;
        EXPECT_FALSE(mistake_changes_scene(scenes[name], m)) << mistake_name(m) << " on " << name;
        EXPECT_TRUE(mistake_changes_scene(sphere_scene(), m)) << mistake_name(m);
    }
}

TEST(Mistakes, NoMistakeOrPairGivesNaNOrInf) {
    // The sphere scene, and one with the stiff cases: a light on the surface with a = 0
    // (1/0 there), shininess 5000 and 0.05, a spot exponent of 0. The one +inf: the unnormalised
    // half vector's power past float's range, lit per fragment, as GLSL's pow gives it (per
    // vertex it stops at 2^64: an interpolated infinity would be NaN).
    Scene stiff = sphere_scene();
    stiff.materials[0].shininess = 5000;
    stiff.materials[1].shininess = 0.05;
    std::get<SpotLight>(stiff.lights[1].kind).exponent = 0;
    stiff.lights.push_back(point_light("on the ground", {0.3, -0.62, 0.4}, {0, 0, 1}, {{0.1, 0.1, 0.1}, {1, 1, 1}, {1, 1, 1}}));
    for (const Scene& scene : {sphere_scene(), stiff})
        for (size_t i = 0; i < kAllMistakes.size(); ++i)
            for (size_t j = i; j < kAllMistakes.size(); ++j) {
                Mistakes mk = single(kAllMistakes[i]);
                mk.add(kAllMistakes[j]);
                mk.shininess_factor = 4;
                for (ShadingMode mode : {ShadingMode::phong, ShadingMode::gouraud}) {
                    RenderOptions o;
                    o.per_light = true;
                    o.mistakes = mk;
                    o.shading = mode;
                    const RenderResult r = render(scene, o);
                    const RenderPasses& p = r.passes;
                    const bool inf = mk.has(Mistake::unnormalised_half_vector) && mode == ShadingMode::phong &&
                                     !mk.has(Mistake::per_vertex_lighting);
                    bool finite = finite_or_plus_inf(r.color, inf) && all_finite(p.ambient) && all_finite(p.diffuse) &&
                                  finite_or_plus_inf(p.specular, inf) && all_finite(p.normal);
                    for (size_t L = 0; L < scene.lights.size(); ++L)
                        finite = finite && all_finite(p.diffuse_light[L]) && finite_or_plus_inf(p.specular_light[L], inf) &&
                                 all_finite(p.lambert_light[L]);
                    ASSERT_TRUE(finite) << describe(mk) << (mode == ShadingMode::phong ? " (Phong)" : " (Gouraud)");
                }
            }
}

TEST(Mistakes, PassesStillSumToTheColour) {
    // With 2 x 2 samples (the resolve path) and several materials per tile row (the merge path):
    // colour == ambient + diffuse + specular up to float rounding (a few additions, each
    // box-filtered: 4 ulp, 5e-7 relative), and each total the sum of its per-light passes.
    for (Mistake m : kAllMistakes) {
        if (m == Mistake::gamma_missing || m == Mistake::gamma_twice) continue;  // colour only
        RenderOptions o;
        o.aa = 2;
        o.per_light = true;
        o.mistakes = single(m);
        const Scene scene = sphere_scene();
        const RenderResult r = render(scene, o);
        for (size_t i = 0; i < r.color.size(); ++i) {
            const double sum = double(r.passes.ambient.data()[i]) + r.passes.diffuse.data()[i] + r.passes.specular.data()[i];
            ASSERT_NEAR(r.color.data()[i], sum, 5e-7 * std::max(1.0, std::abs(sum))) << mistake_name(m);
            double d = 0, s = 0;
            for (size_t L = 0; L < scene.lights.size(); ++L) {
                d += r.passes.diffuse_light[L].data()[i];
                s += r.passes.specular_light[L].data()[i];
            }
            ASSERT_NEAR(r.passes.diffuse.data()[i], d, 5e-7 * std::max(1.0, std::abs(d))) << mistake_name(m);
            ASSERT_NEAR(r.passes.specular.data()[i], s, 5e-7 * std::max(1.0, std::abs(s))) << mistake_name(m);
        }
    }
}

TEST(Mistakes, ImagesDoNotDependOnTheThreadCount) {
    Mistakes mk;
    mk.add(Mistake::attenuated_ambient).add(Mistake::fixed_view_vector).add(Mistake::unnormalised_normal);
    for (ShadingMode mode : {ShadingMode::phong, ShadingMode::gouraud}) {
        RenderOptions one, two;
        one.threads = 1;
        two.threads = 2;
        one.mistakes = two.mistakes = mk;
        one.shading = two.shading = mode;
        one.passes = two.passes = true;
        const Scene scene = sphere_scene();
        const RenderResult a = render(scene, one), b = render(scene, two);
        EXPECT_EQ(a.color, b.color);
        EXPECT_EQ(a.passes.ambient, b.passes.ambient);
    }
}

TEST(Mistakes, TheAnalyticReferenceRefusesThem) {
    Scene scene = plane_scene();
    RenderOptions o;
    o.mistakes.add(Mistake::no_attenuation);
    auto r = render_analytic(scene, o);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("mistake"), std::string::npos) << r.error().message;
    EXPECT_EQ(r.error().message.find('\n'), std::string::npos);
    EXPECT_TRUE(render_analytic(scene, {}));
}

// ---- The CLI ----------------------------------------------------------------------------------------

TEST(Mistakes, TheRenderCommandTakesThem) {
    const std::string dir = test::make_temp_dir("mistakes");
    const std::string scene = test::source_dir() + "/reference_scenes/two_lights.json";
    const std::string cli = test::cli_path() + " render " + scene + " -q -o ";
    auto ok = test::run(cli + dir + "/a.exr --mistake swapped-model --mistake shininess-scaled --shininess-factor 0.25");
    ASSERT_EQ(ok.exit_code, 0) << ok.output;
    // The file is the library's render with the same options.
    auto loaded = load_scene_file(scene);
    ASSERT_TRUE(loaded);
    RenderOptions o;
    o.mistakes.add(Mistake::swapped_model).add(Mistake::shininess_scaled);
    o.mistakes.shininess_factor = 0.25;
    auto image = read_image(dir + "/a.exr");
    ASSERT_TRUE(image);
    EXPECT_EQ(image.value(), render(loaded.value(), o).color);

    // The spot loop's second form (docs/mistakes.md, specular-unclamped): the library's render
    // with skip_outside_cone, and not form A's, which the spot light's scene tells apart.
    // The example's floor: 3,574 pixels black in form A only (docs/mistakes.md).
    const std::string spot = test::source_dir() + "/examples/assignment/scenes/floor.json";
    auto spot_scene = load_scene_file(spot);
    ASSERT_TRUE(spot_scene);
    auto skip = test::run(test::cli_path() + " render " + spot + " -q -o " + dir + "/b.exr --mistake specular-unclamped --skip-outside-cone");
    ASSERT_EQ(skip.exit_code, 0) << skip.output;
    RenderOptions form_b;
    form_b.mistakes.add(Mistake::specular_unclamped);
    form_b.mistakes.skip_outside_cone = true;
    RenderOptions form_a = form_b;
    form_a.mistakes.skip_outside_cone = false;
    auto b_image = read_image(dir + "/b.exr");
    ASSERT_TRUE(b_image);
    ASSERT_EQ(mistake_forms(*spot_scene, form_a.mistakes).size(), 2u) << "the scene must show the two forms";
    EXPECT_EQ(b_image.value(), render(*spot_scene, form_b).color);
    EXPECT_FALSE(b_image.value() == render(*spot_scene, form_a).color);

    struct Bad {
        std::string args, says;
    };
    for (const Bad& bad : {Bad{"--mistake nope", "nope"}, Bad{"--skip-outside-cone", "--mistake specular-unclamped"},
                           Bad{"--mistake gamma-twice --skip-outside-cone", "--skip-outside-cone"}, Bad{"--mistake swapped_model", "swapped_model"},
                           Bad{"--shininess-factor 2", "shininess-scaled"},
                           Bad{"--mistake shininess-scaled", "--shininess-factor"},
                           Bad{"--mistake shininess-scaled --shininess-factor -1", "-1"},
                           Bad{"--mistake flat-normals --analytic", "analytic"}}) {
        auto r = test::run(cli + dir + "/b.exr " + bad.args);
        EXPECT_EQ(r.exit_code, 2) << bad.args << ": " << r.output;
        EXPECT_NE(r.output.find(bad.says), std::string::npos) << r.output;
        EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    }
}

// gamma-twice is the shader line of docs/mistakes.md, fragColor = pow(color, 1/2.2): where the
// correct linear colour exceeds 1 (two_lights' highlights reach 1.23), the power does too, and a
// linear EXR stores it. The variant clamped to 1 first, as an 8-bit file does, which left the
// shader class's gamma-twice images on linear-exr 409-791 pixels grossly outside its band
// (docs/grading.md, "Rates on shader submissions"). Checked against the correct render's own
// pixels raised to 1/2.2 (float pow: 1e-6 relative).
TEST(Mistakes, GammaTwiceKeepsAColourAboveOne) {
    auto loaded = load_scene_file(test::source_dir() + "/examples/assignment/scenes/two_lights.json");
    ASSERT_TRUE(loaded) << loaded.error().message;
    Scene scene = *loaded;
    scene.camera.width = scene.camera.height = 64;
    RenderOptions o;
    const Image correct = render(scene, o).color;
    o.mistakes.add(Mistake::gamma_twice);
    const Image twice = render(scene, o).color;
    int above = 0;
    for (size_t i = 0; i < correct.size(); ++i) {
        const double c = correct.data()[i];
        if (!(c > 1)) continue;
        ++above;
        EXPECT_NEAR(twice.data()[i], std::pow(c, 1 / 2.2), 1e-6 * std::pow(c, 1 / 2.2)) << i;
    }
    EXPECT_GT(above, 0);  // the scene must show it: some highlight channel above 1
}

}  // namespace
}  // namespace phongref
