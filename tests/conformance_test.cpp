// The conformance matrix: light kind x specular model x attenuation case x spot exponent x sides x
// shininess class. In every cell, phong.h's double result at a surface point is the yardstick, term
// by term (ambient; per light diffuse, specular and n.l), for
//   a. the rasteriser's SIMD kernels (render, float),
//   b. the analytic reference (render_analytic, double),
//   c. the numbers the POV-Ray export writes, put into POV-Ray 3.7's documented lighting formulas,
//   d. the SCENE data of the Blender export, put into docs/blender.md's exact-mode formula and its
//      physical-mode mapping.
// No external renderer runs here: the expressions are checked, the renderers themselves are
// exercised by the crossval tests.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "blender/blender_export.h"
#include "povray/povray_export.h"
#include "analytic/raycast.h"
#include "raster/render.h"
#include "scene/camera.h"
#include "base/format.h"
#include "shading/fast_pow.h"
#include "shading/phong.h"
#include "support.h"

namespace phongref {
namespace {

constexpr double kPi = 3.14159265358979323846;

// ---- Tolerances -----------------------------------------------------------------------------------
//
// Every comparison allows |actual - expected| <= abs + rel |expected| + spread, where spread is the
// change of the term when each cosine in it (n.l, r.v or n.h, -l.s) moves by the path's cosine
// error dc: colour att (spot dS + S dspot + dS dspot), with dS = the largest change of
// clamp(c)^alpha over [c - dc, c + dc] (power_spread below). That is the conditioning of x^alpha
// itself, so alpha = 5000, or alpha = 0.05 near c = 0, get what they need and no more.

// a. Rasteriser, float. The sample position the kernels see is eye + w dir in float (the plane
// below faces the camera, so 1/w is exact: the depth pass matches the exact distance, checked),
// then l = (p_light - p)/d, v = -dir/|dir| and the interpolated n are unit float vectors, each
// component within ~3 ulp (2^-24 = 6e-8 relative each); a dot product of two of them adds ~3 ulp,
// and p's own rounding (1 ulp of |p| <= 3) moves l by < 2.4e-7 / d, d >= 1.2. So a cosine is off
// by at most ~6e-7: 1e-6 (measured: 1.5e-7 at alpha = 5000, where the power shows it best).
constexpr double kKernelCosine = 1e-6;
// Products of float factors (colour, att from a + b d + c d^2, spot, n.l; ~10 roundings, 6e-7)
// plus fast_pow01's own relative error (about 1e-6, docs/shading.md "Powers in the rasteriser"):
// 2e-6.
constexpr double kKernelRelative = 2e-6;
// FTZ/DAZ and fast_exp2 flush results below 2^-126 to zero (docs/shading.md "Precision").
constexpr double kKernelAbsolute = 1.2e-38;
// A cosine within this of a discontinuity (the cone edge -l.s = cos(cutoff), the lit test n.l = 0)
// may fall on either side in float: such a point is not compared for that light (counted).
constexpr double kKernelEdge = 10 * kKernelCosine;

// b. Analytic reference: double throughout, with the same ray and plane as here; only the
// rounding of each pass to float shows (2^-24 relative; below 2^-126 flushed to 0, as its
// workers run with FTZ/DAZ like the rasteriser's), and double rounding of the cosines (1e-15)
// amplified by the exponent.
constexpr double kAnalyticRelative = 1.2e-7;
constexpr double kAnalyticAbsolute = 1.2e-38;
constexpr double kAnalyticCosine = 1e-14;

// c, d. Exporter expressions evaluated in double from the numbers the exports write (shortest
// round-trip decimals, so the same doubles): the formulas differ from phong.h's only in their
// order of operations (R.l against r.v, 1/(1/alpha) as the exponent, partial fractions and fade
// terms against 1/(a + b d + c d^2)), a few ulp each: 1e-12 relative, cosines 1e-14.
constexpr double kExpressionRelative = 1e-12;
constexpr double kExpressionCosine = 1e-14;
constexpr double kExpressionAbsolute = 1e-300;
constexpr double kExpressionEdge = 1e-9;
// The POV-Ray export's stated largest relative error of an approximated attenuation is measured on
// a grid of 2049 distances; between grid points the error curve may rise by a hair more.
constexpr double kFadeErrorSlack = 1.01;

// ---- The matrix -----------------------------------------------------------------------------------

enum class Kind { point, directional, spot };
const char* kind_name(Kind k) { return k == Kind::point ? "point" : k == Kind::spot ? "spot" : "directional"; }

struct AttenuationCase {
    const char* name;
    Attenuation k;
};
// One of each of map_attenuation's cases (docs/povray.md): exact single terms, exact partial
// fractions, the tiny-fade-distance a = 0 mapping and the fitted double and complex roots.
const AttenuationCase kAttenuations[] = {
    {"none", {1, 0, 0}},          {"constant", {2, 0, 0}},      {"linear", {1, 0.5, 0}},
    {"quadratic", {1, 0, 0.3}},   {"a=0", {0, 0.3, 0.6}},       {"real roots", {1, 3, 1}},
    {"double root", {1, 2, 1}},   {"complex roots", {1, 0.5, 0.25}},
};
// Spot exponents: 0 (spot = 1 inside the cone), fractional (fast_pow01), whole (pow_int), large.
const double kSpotExponents[] = {0, 0.5, 8, 50};
// Shininess classes: 0 < alpha < 1 (small, so that 0^alpha = 0 against a wrong 2^(-126 alpha)
// shows), a whole number (pow_int), a non-integer (fast_pow01), and one past pow_int's 4096
// (fast_pow01, a highlight a few pixels wide).
const double kShininess[] = {0.05, 10, 37.5, 5000};

struct Cell {
    Kind kind;
    SpecularModel model;
    int attenuation = 0, exponent = 0, shininess = 0;
    bool two_sided = true;
    int colours = 0;  // which colour set (below), varied across the cells
    std::string name() const {
        std::string s = std::string(kind_name(kind)) + " " + (model == SpecularModel::phong ? "phong" : "blinn-phong");
        if (kind != Kind::directional) s += " att=" + std::string(kAttenuations[attenuation].name);
        if (kind == Kind::spot) s += " e=" + format_shortest(kSpotExponents[exponent]);
        s += two_sided ? " two-sided" : " one-sided";
        s += " alpha=" + format_shortest(kShininess[shininess]);
        s += " colours=" + std::to_string(colours);
        return s;
    }
};

// Every combination whose dimensions mean something for the light kind: the attenuation applies
// to point and spot lights, the exponent to spot lights only.
std::vector<Cell> all_cells() {
    std::vector<Cell> cells;
    for (Kind kind : {Kind::point, Kind::directional, Kind::spot})
        for (SpecularModel model : {SpecularModel::phong, SpecularModel::blinn_phong})
            for (int a = 0; a < (kind == Kind::directional ? 1 : 8); ++a)
                for (int e = 0; e < (kind == Kind::spot ? 4 : 1); ++e)
                    for (bool two_sided : {false, true})
                        for (int s = 0; s < 4; ++s) {
                            Cell c{kind, model, a, e, s, two_sided, 0};
                            // The colour set cycles with the sum of the indices, so that stepping
                            // along any one dimension steps through the sets.
                            c.colours = (int(kind) + int(model) + a + e + int(two_sided) + s) % 4;
                            cells.push_back(c);
                        }
    return cells;
}

// A perspective camera on two quads in the plane z = 0 meeting at x = 0: A (x < 0) faces the
// camera, B (x > 0) faces away, so that B is culled one-sided and lit through the two-sided flip.
// Light 0 is the cell's light, its highlight on A; light 1 an unattenuated point light whose
// highlight is on B. Both carry La, so the ambient sum has three addends. The plane is square to
// the view axis: its 1/w is then constant, so the rasteriser's 1/256-sample vertex snapping
// (docs/rasteriser.md) moves no sample position, and the kernels' inputs differ from the exact
// surface point by float rounding alone (seen obliquely, from (0.2, 0.6, 3), the snapping moved
// the samples by ~2e-3 px, 5e-6 relative in depth: a geometric error the render tests bound).
constexpr int kWidth = 32, kHeight = 16;

Scene make_scene(const Cell& cell) {
    Scene s;
    s.camera.eye = {0, 0, 3};
    s.camera.target = {0, 0, 0};
    s.camera.projection = PerspectiveCamera{30};
    s.camera.near = 0.1;
    s.camera.far = 100;
    s.camera.width = kWidth;
    s.camera.height = kHeight;
    s.two_sided = cell.two_sided;
    s.ambient = {0.1, 0.08, 0.06};

    Material m;
    m.name = "m";
    m.ka = {0.3, 0.25, 0.2};
    m.kd = {0.6, 0.5, 0.4};
    m.ks = {0.5, 0.5, 0.5};
    m.ke = {0.02, 0.01, 0.03};
    m.shininess = kShininess[cell.shininess];
    m.model = cell.model;

    Light l0, l1;
    l0.name = "cell";
    l0.colours = {{0.05, 0.04, 0.03}, {0.9, 0.8, 0.7}, {1.08, 0.96, 0.84}};  // Ls = 1.2 Ld
    l1.name = "fill";
    l1.kind = PointLight{{1.0, -0.4, 2.0}, {}};
    l1.colours = {{0.02, 0.03, 0.01}, {0.3, 0.25, 0.2}, {0.36, 0.3, 0.24}};  // Ls = 1.2 Ld
    // The colour sets exercise each of the POV-Ray export's decompositions (docs/povray.md):
    // 0: one main pass (Ls = k Ld for every light, ks grey); 1: ks not grey (specular_r/g/b
    // passes); 2: Ls not a multiple of Ld (a separate specular pass); 3: a kd channel 0 where
    // ka La + ke is not (a separate ambient pass).
    if (cell.colours == 1) m.ks = {0.5, 0.3, 0.1};
    if (cell.colours == 2) l0.colours.Ls = {0.5, 0.9, 1.1};
    if (cell.colours == 3) m.kd = {0.6, 0, 0.4};

    const Vec3d p0{-0.5, 0.3, 1.2};
    switch (cell.kind) {
        case Kind::point: l0.kind = PointLight{p0, kAttenuations[cell.attenuation].k}; break;
        case Kind::directional:
            // Mirror direction of the view ray to (-0.3, 0.3, 0): the highlight is on A.
            l0.kind = DirectionalLight{normalize(Vec3d{0.3, -0.3, -3})};
            break;
        case Kind::spot: {
            SpotLight sp;
            sp.position = {-0.5, 0.3, 1.4};
            sp.direction = normalize(Vec3d{-0.3, 0.1, 0} - sp.position);
            sp.cutoff = 35;  // the cone's edge crosses both quads
            sp.exponent = kSpotExponents[cell.exponent];
            sp.attenuation = kAttenuations[cell.attenuation].k;
            l0.kind = sp;
            break;
        }
    }
    s.lights = {l0, l1};
    s.materials = {m};
    Object a, b;
    a.name = "A";
    a.shape = Quad{{-2, 0, 0}, {0, 0, 1}, {1, 0, 0}, {4, 4}};
    b.name = "B";
    b.shape = Quad{{2, 0, 0}, {0, 0, -1}, {1, 0, 0}, {4, 4}};
    s.objects = {a, b};
    return s;
}

// ---- phong.h at the pixels ------------------------------------------------------------------------

struct LightExpect {
    LightTerms<double> t;
    double att = 1, spot = 1;       // the two scalar factors separately
    double cos_spec = 0;            // r.v or n.h (clamped by the model before the power)
    double cos_spot = 1;            // -l.s, spot lights only
    double distance = INFINITY;
    bool spot_light = false;
    double cos_cutoff_value = -2;
};
struct PointExpect {
    int x = 0, y = 0;
    bool surface = false;  // false: the ray meets nothing the scene draws (B one-sided)
    int object = -1;
    Vec3d p, n_geometric;
    SurfacePoint<double> sp;
    double depth = 0;      // along the view axis
    Rgbd ambient;
    LightExpect light[2];
};

// The pixel's surface point: the primary ray (scene/camera.h) against the plane z = 0, with t as the
// analytic reference computes it for a quad (dot(c - o, n) / dot(d, n)).
std::vector<PointExpect> expected_points(const Scene& scene) {
    const Camera& cam = scene.camera;
    const CameraFrame f = camera_frame(cam);
    std::vector<PointExpect> out;
    for (int y = 0; y < cam.height; ++y)
        for (int x = 0; x < cam.width; ++x) {
            const Ray ray = primary_ray(cam, f, x + 0.5, y + 0.5);
            PointExpect e;
            e.x = x, e.y = y;
            const Vec3d n0{0, 0, 1};
            const double t = dot(Vec3d{0, 0, 0} - ray.origin, n0) / dot(ray.dir, n0);
            e.p = ray.origin + t * ray.dir;
            // The seam x = 0, where float rounding decides which quad covers the pixel: left out.
            if (std::abs(e.p.x) < 0.1) continue;
            e.object = e.p.x < 0 ? 0 : 1;
            e.n_geometric = e.object == 0 ? Vec3d{0, 0, 1} : Vec3d{0, 0, -1};
            e.depth = t * dot(ray.dir, f.forward);
            const Vec3d v = -ray.dir;
            const bool front = dot(e.n_geometric, v) > 0;
            e.surface = front || scene.two_sided;
            if (e.surface) {
                e.sp = {e.p, front ? e.n_geometric : -e.n_geometric, v};
                const Material& m = scene.materials[0];
                e.ambient = ambient_term(scene, m);
                for (int L = 0; L < 2; ++L) {
                    const Light& light = scene.lights[size_t(L)];
                    LightExpect& le = e.light[L];
                    le.t = shade_light(light, m, e.sp);
                    const LightSample<double> ls = sample_light(light, e.p);
                    le.distance = ls.distance;
                    if (const auto* s = std::get_if<SpotLight>(&light.kind)) {
                        le.spot_light = true;
                        le.cos_spot = -dot(ls.l, s->direction);
                        le.cos_cutoff_value = cos_cutoff(*s);
                        le.spot = spot_factor(*s, ls.l);
                    }
                    std::visit(
                        [&](const auto& k) {
                            if constexpr (!std::is_same_v<std::decay_t<decltype(k)>, DirectionalLight>)
                                le.att = light_attenuation(k.attenuation, ls.distance);
                        },
                        light.kind);
                    const Vec3d n = e.sp.n, l = ls.l;
                    le.cos_spec = m.model == SpecularModel::phong ? dot(reflect(l, n), v) : dot(n, normalize(l + v));
                }
            }
            out.push_back(e);
        }
    return out;
}

// The largest change of clamp(x, 0, 1)^e when x moves by at most dx: the conditioning of the power.
double power_spread(double x, double e, double dx) {
    auto f = [&](double c) { return std::pow(std::min(std::max(c, 0.0), 1.0), e); };
    const double mid = f(x);
    return std::max(std::abs(f(x + dx) - mid), std::abs(mid - f(x - dx)));
}

struct PathTolerance {
    double cosine, relative, absolute, edge;
};
constexpr PathTolerance kKernel{kKernelCosine, kKernelRelative, kKernelAbsolute, kKernelEdge};
constexpr PathTolerance kAnalytic{kAnalyticCosine, kAnalyticRelative, kAnalyticAbsolute, kExpressionEdge};
constexpr PathTolerance kExpression{kExpressionCosine, kExpressionRelative, kExpressionAbsolute, kExpressionEdge};

// Whether a light's terms at this point lie too close to a discontinuity to compare on this path.
bool near_edge(const PointExpect& e, int L, const Scene& scene, const PathTolerance& tol) {
    const LightExpect& le = e.light[L];
    if (le.spot_light && std::abs(le.cos_spot - le.cos_cutoff_value) < tol.edge) return true;
    const LightSample<double> ls = sample_light(scene.lights[size_t(L)], e.p);
    return std::abs(dot(e.sp.n, ls.l)) < tol.edge;
}

// Tolerance of one channel of a light's diffuse or specular term.
double term_tolerance(const PointExpect& e, int L, const Scene& scene, bool specular, int c, double expected,
                      const PathTolerance& tol) {
    const LightExpect& le = e.light[L];
    const Light& light = scene.lights[size_t(L)];
    const Material& m = scene.materials[0];
    if (!(le.t.n_dot_l > 0)) return tol.absolute;  // unlit: exactly 0 on every path
    const double colour = specular ? ks_Ls(m, light)[c] : kd_Ld(m, light)[c];
    const double g = specular ? std::pow(std::min(std::max(le.cos_spec, 0.0), 1.0), m.shininess) : le.t.n_dot_l;
    const double dg = specular ? power_spread(le.cos_spec, m.shininess, tol.cosine) : tol.cosine;
    double spot = 1, dspot = 0;
    if (le.spot_light) {
        const double e_spot = std::get<SpotLight>(light.kind).exponent;
        spot = le.spot;
        dspot = power_spread(le.cos_spot, e_spot, tol.cosine);
    }
    return tol.absolute + tol.relative * std::abs(expected) +
           std::abs(colour) * le.att * (spot * dg + g * dspot + dg * dspot);
}

// ---- Recording ------------------------------------------------------------------------------------

// Worst errors of one path over the matrix, and the first failures in full.
struct Tally {
    explicit Tally(const char* name) : path(name) {}
    const char* path;
    long comparisons = 0, skipped = 0, failures = 0;
    double worst_ratio = 0;  // max |err| / tolerance, over values above the float flush (1e-30)
    std::string worst_where;
    // max |err| / |expected| per kind of term (ambient, diffuse, specular, n.l, colour, other),
    // where |expected| >= 1e-3 of the term's scale
    std::map<std::string, double> worst_relative;
    static std::string kind_of(const std::string& what) {
        for (const char* k : {"ambient", "diffuse", "specular", "n.l", "colour", "coverage"})
            if (what.find(k) != std::string::npos) return k;
        return "other";
    }
    void check(const std::string& cell, const PointExpect& e, const std::string& what, double expected, double actual,
               double tolerance, double scale) {
        ++comparisons;
        const double err = std::abs(actual - expected);
        const double ratio = err <= tolerance ? (tolerance > 0 ? err / tolerance : 0) : (tolerance > 0 ? err / tolerance : INFINITY);
        if (!(ratio <= 1)) {
            if (++failures <= 12) {
                std::string where;
                if (e.x >= 0)
                    where = " pixel (" + std::to_string(e.x) + ", " + std::to_string(e.y) + ") point (" +
                            format_shortest(e.p.x) + ", " + format_shortest(e.p.y) + ", " + format_shortest(e.p.z) + ")";
                ADD_FAILURE() << path << ": cell [" << cell << "]" << where << " " << what << ": expected (phong.h) "
                              << format_shortest(expected) << ", actual " << format_shortest(actual) << ", |error| "
                              << err << " > tolerance " << tolerance;
            }
        }
        if ((ratio > worst_ratio || std::isnan(ratio)) && std::max(std::abs(expected), std::abs(actual)) > 1e-30) {
            worst_ratio = ratio;
            worst_where = cell + (e.x >= 0 ? " pixel (" + std::to_string(e.x) + ", " + std::to_string(e.y) + ") " : " ") + what;
        }
        if (std::abs(expected) >= 1e-3 * scale && expected != 0) {
            double& w = worst_relative[kind_of(what)];
            w = std::max(w, err / std::abs(expected));
        }
    }
    void report() const {
        std::string relative;
        for (const auto& [k, v] : worst_relative) {
            char b[64];
            std::snprintf(b, sizeof b, " %s %.2g", k.c_str(), v);
            relative += b;
        }
        std::printf("[conformance] %s: %ld comparisons, %ld skipped at discontinuities; worst |error|/tolerance %.3g "
                    "(%s); worst relative error:%s\n",
                    path, comparisons, skipped, worst_ratio, worst_where.c_str(), relative.c_str());
        EXPECT_EQ(failures, 0) << path << ": " << failures << " comparisons out of tolerance";
    }
};

const char* kChannel[3] = {"r", "g", "b"};

// Compares one path's per-point terms. `get(e, what, L, c)` gives the path's value of a term:
// what = 0 ambient, 1 diffuse, 2 specular, 3 n.l (c ignored), 4 total colour; L the light (-1
// for the sums over lights). `available(what, L)` says which the path provides. Missing surface:
// every term must be exactly 0.
constexpr int kAmbient = 0, kDiffuse = 1, kSpecular = 2, kLambert = 3, kColour = 4;
bool every_term(int, int) { return true; }

template <class Get, class Available = bool (*)(int, int)>
void compare_terms(Tally& tally, const std::string& cell, const Scene& scene, const std::vector<PointExpect>& points,
                   const PathTolerance& tol, bool with_lambert, Get&& get, Available available = every_term) {
    for (const PointExpect& e : points) {
        auto compare = [&](const std::string& what, double expected, int term, int L, int c, double tolerance) {
            if (available(term, L)) tally.check(cell, e, what, expected, get(e, term, L, c), tolerance, 1);
        };
        if (!e.surface) {
            for (int term : {kAmbient, kDiffuse, kSpecular, kColour})
                for (int c = 0; c < 3; ++c) compare("no surface: term " + std::to_string(term), 0, term, -1, c, tol.absolute);
            continue;
        }
        bool skip_light[2];
        for (int L = 0; L < 2; ++L) {
            skip_light[L] = near_edge(e, L, scene, tol);
            if (skip_light[L]) ++tally.skipped;
        }
        Rgbd total = e.ambient, total_tol;
        for (int c = 0; c < 3; ++c) {
            compare(std::string("ambient ") + kChannel[c], e.ambient[c], kAmbient, -1, c, tol.absolute + tol.relative * e.ambient[c]);
            total_tol[c] = tol.absolute + tol.relative * e.ambient[c];
        }
        Rgbd sum_tol[2];  // diffuse, specular
        for (int L = 0; L < 2; ++L) {
            const LightExpect& le = e.light[L];
            const std::string light = "light " + std::to_string(L) + " ";
            for (int c = 0; c < 3; ++c) {
                const double dt = term_tolerance(e, L, scene, false, c, le.t.diffuse[c], tol);
                const double st = term_tolerance(e, L, scene, true, c, le.t.specular[c], tol);
                total[c] += le.t.diffuse[c] + le.t.specular[c];
                total_tol[c] += dt + st;
                sum_tol[0][c] += dt;
                sum_tol[1][c] += st;
                if (skip_light[L]) continue;
                compare(light + "diffuse " + kChannel[c], le.t.diffuse[c], kDiffuse, L, c, dt);
                compare(light + "specular " + kChannel[c], le.t.specular[c], kSpecular, L, c, st);
            }
            if (with_lambert && !skip_light[L])
                compare(light + "n.l", le.t.n_dot_l, kLambert, L, 0, tol.absolute + tol.relative * le.t.n_dot_l + tol.cosine);
        }
        if (skip_light[0] || skip_light[1]) continue;
        for (int c = 0; c < 3; ++c) {
            const double d = e.light[0].t.diffuse[c] + e.light[1].t.diffuse[c];
            const double s = e.light[0].t.specular[c] + e.light[1].t.specular[c];
            compare(std::string("diffuse sum ") + kChannel[c], d, kDiffuse, -1, c, sum_tol[0][c] + tol.relative * d);
            compare(std::string("specular sum ") + kChannel[c], s, kSpecular, -1, c, sum_tol[1][c] + tol.relative * s);
            compare(std::string("colour ") + kChannel[c], total[c], kColour, -1, c, total_tol[c] + tol.relative * total[c]);
        }
    }
}

// ---- a, b: the renderers --------------------------------------------------------------------------

double pass_value(const RenderResult& r, int x, int y, int what, int L, int c) {
    const RenderPasses& p = r.passes;
    switch (what) {
        case 0: return p.ambient.at(x, y, c);
        case 1: return L < 0 ? p.diffuse.at(x, y, c) : p.diffuse_light[size_t(L)].at(x, y, c);
        case 2: return L < 0 ? p.specular.at(x, y, c) : p.specular_light[size_t(L)].at(x, y, c);
        case 3: return p.lambert_light[size_t(L)].at(x, y);
        default: return r.color.at(x, y, c);
    }
}

RenderOptions pass_options() {
    RenderOptions o;
    o.passes = true;
    o.per_light = true;
    o.threads = 1;
    return o;
}

TEST(Conformance, MatrixClassesTakeTheKernelPathsTheyName) {
    // The matrix's classes are what they claim to be in src/shading/fast_pow.h's terms.
    EXPECT_EQ(repeated_squaring_exponent(kShininess[0]), -1);  // 0 < alpha < 1: fast_pow01
    EXPECT_EQ(repeated_squaring_exponent(kShininess[1]), 10);  // whole: repeated squaring
    EXPECT_EQ(repeated_squaring_exponent(kShininess[2]), -1);  // non-integer: fast_pow01
    EXPECT_EQ(repeated_squaring_exponent(kShininess[3]), -1);  // past 4096: fast_pow01
    EXPECT_EQ(repeated_squaring_exponent(kSpotExponents[0]), 0);
    EXPECT_EQ(repeated_squaring_exponent(kSpotExponents[1]), -1);
    EXPECT_EQ(repeated_squaring_exponent(kSpotExponents[2]), 8);
    EXPECT_EQ(repeated_squaring_exponent(kSpotExponents[3]), 50);
    // 0^alpha on the fast_pow01 path is std::pow's: 0 for alpha > 0, 1 for alpha = 0. It was
    // 2^(-126 alpha) (0.0127 at alpha = 0.05: the kernels lit r.v <= 0 with it).
    for (float alpha : {0.01f, 0.05f, 0.5f, 37.5f}) {
        EXPECT_EQ(fast_pow01(0.0f, alpha), 0.0f) << alpha;
        EXPECT_EQ(fast_pow01(f32x16{}, alpha)[0], 0.0f) << alpha;
    }
    EXPECT_EQ(fast_pow01(0.0f, 0.0f), 1.0f);
    EXPECT_EQ(fast_pow01(f32x16{}, 0.0f)[0], 1.0f);
    // The attenuation cases are the ones their names say (discriminant of c d^2 + b d + a).
    for (const AttenuationCase& a : kAttenuations) {
        const double disc = a.k.b * a.k.b - 4 * a.k.a * a.k.c;
        const std::string n = a.name;
        if (n == "real roots") {
            EXPECT_GT(disc, 0);
        }
        if (n == "double root") {
            EXPECT_EQ(disc, 0);
        }
        if (n == "complex roots") {
            EXPECT_LT(disc, 0);
        }
        if (n == "a=0") {
            EXPECT_EQ(a.k.a, 0);
        }
    }
    // point: 2 models x 8 attenuations x 2 sides x 4 shininess = 128; spot: the same x 4 exponents
    // = 512; directional: 2 x 2 x 4 = 16.
    EXPECT_EQ(all_cells().size(), 656u);
}

TEST(Conformance, RasteriserKernelsMatchPhongH) {
    Tally tally{"a. rasteriser (SIMD kernels, float)"};
    double worst_depth = 0;
    int lit_highlights = 0;
    const std::vector<Cell> cells = all_cells();
    for (const Cell& cell : cells) {
        const Scene scene = make_scene(cell);
        const std::vector<PointExpect> points = expected_points(scene);
        const RenderResult r = render(scene, pass_options());
        const std::string name = cell.name();
        double peak = 0;
        for (const PointExpect& e : points) {
            const float coverage = r.passes.coverage.at(e.x, e.y);
            if (!e.surface) {
                tally.check(name, e, "coverage", 0, coverage, 0, 1);
                continue;
            }
            tally.check(name, e, "coverage", 1, coverage, 0, 1);
            worst_depth = std::max(worst_depth, std::abs(r.passes.depth.at(e.x, e.y) - e.depth) / e.depth);
            peak = std::max(peak, e.light[0].t.specular[0]);
        }
        if (peak > 1e-3) ++lit_highlights;
        compare_terms(tally, name, scene, points, kKernel, true,
                      [&](const PointExpect& e, int what, int L, int c) { return pass_value(r, e.x, e.y, what, L, c); });
    }
    std::printf("[conformance] rasteriser: largest relative depth error %.3g (the sample position the kernels see); "
                "light 0's highlight above 1e-3 in %d of %zu cells\n",
                worst_depth, lit_highlights, cells.size());
    // The plane faces the camera, so the depth is exact up to one float rounding: the premise of
    // kKernelCosine.
    EXPECT_LE(worst_depth, 1.2e-7) << "the position reconstruction the kernel tolerance assumes";
    // A highlight above 1e-3 in most cells (not where the spot cone or alpha = 5000 between pixel
    // centres hides it), or the specular comparisons would prove little.
    EXPECT_GT(lit_highlights, int(cells.size()) / 2);
    tally.report();
}

TEST(Conformance, AnalyticReferenceMatchesPhongH) {
    Tally tally{"b. analytic reference (double)"};
    for (const Cell& cell : all_cells()) {
        const Scene scene = make_scene(cell);
        const std::vector<PointExpect> points = expected_points(scene);
        auto r = render_analytic(scene, pass_options());
        ASSERT_TRUE(r) << r.error().message;
        const std::string name = cell.name();
        for (const PointExpect& e : points)
            tally.check(name, e, "coverage", e.surface ? 1 : 0, r->passes.coverage.at(e.x, e.y), 0, 1);
        compare_terms(tally, name, scene, points, kAnalytic, true,
                      [&](const PointExpect& e, int what, int L, int c) { return pass_value(*r, e.x, e.y, what, L, c); });
    }
    tally.report();
}

// ---- c: POV-Ray ---------------------------------------------------------------------------------

// The SDL as tokens (numbers, words, punctuation), each tagged with the object the preceding
// "// object i" comment names (-1 before the first).
struct Token {
    std::string text;
    int object = -1;
};
std::vector<Token> sdl_tokens(const std::string& sdl) {
    std::vector<Token> out;
    int object = -1;
    size_t pos = 0;
    while (pos < sdl.size()) {
        const size_t end = std::min(sdl.find('\n', pos), sdl.size());
        std::string line = sdl.substr(pos, end - pos);
        pos = end + 1;
        if (line.rfind("// object ", 0) == 0) object = std::stoi(line.substr(10));
        if (const size_t c = line.find("//"); c != std::string::npos) line.resize(c);
        for (size_t i = 0; i < line.size();) {
            const char ch = line[i];
            if (std::isspace(static_cast<unsigned char>(ch))) {
                ++i;
            } else if (std::isalpha(static_cast<unsigned char>(ch)) || ch == '_' || ch == '#') {
                size_t j = i + 1;
                while (j < line.size() && (std::isalnum(static_cast<unsigned char>(line[j])) || line[j] == '_')) ++j;
                out.push_back({line.substr(i, j - i), object});
                i = j;
            } else if (std::isdigit(static_cast<unsigned char>(ch)) || ch == '-' || ch == '.' || ch == '+') {
                size_t j = i + 1;
                while (j < line.size() && (std::isalnum(static_cast<unsigned char>(line[j])) || line[j] == '.' ||
                                           ((line[j] == '-' || line[j] == '+') && (line[j - 1] == 'e' || line[j - 1] == 'E'))))
                    ++j;
                out.push_back({line.substr(i, j - i), object});
                i = j;
            } else {
                out.push_back({std::string(1, ch), object});
                ++i;
            }
        }
    }
    return out;
}

struct TokenReader {
    const std::vector<Token>& t;
    size_t i = 0;
    bool done() const { return i >= t.size(); }
    const std::string& peek() const {
        static const std::string empty;
        return done() ? empty : t[i].text;
    }
    std::string next() { return done() ? std::string() : t[i++].text; }
    void expect(const std::string& s) {
        const std::string got = next();
        if (got != s) throw std::runtime_error("expected '" + s + "', got '" + got + "'");
    }
    double number() {
        const std::string s = next();
        size_t used = 0;
        const double v = std::stod(s, &used);
        if (used != s.size()) throw std::runtime_error("not a number: " + s);
        return v;
    }
    Vec3d vector() {
        expect("<");
        Vec3d v;
        v.x = number();
        expect(",");
        v.y = number();
        expect(",");
        v.z = number();
        expect(">");
        return v;
    }
    // `rgb x` or `rgb <r, g, b>`, or a bare 0 (ambient_light 0).
    Rgbd colour() {
        if (peek() != "rgb") {
            const double g = number();
            return {g, g, g};
        }
        next();
        if (peek() == "<") {
            const Vec3d v = vector();
            return {v.x, v.y, v.z};
        }
        const double g = number();
        return {g, g, g};
    }
    void skip_block() {  // after its opening '{'
        for (int depth = 1; depth > 0 && !done();) {
            const std::string s = next();
            depth += s == "{" ? 1 : s == "}" ? -1 : 0;
        }
    }
};

// What one pass file says, in POV-Ray 3.7's terms and defaults (finish ambient 0.1, diffuse 0.6,
// phong_size 40, roughness 0.05; ambient_light 1).
struct PovLight {
    Vec3d location;
    Rgbd colour;
    bool parallel = false, spotlight = false;
    Vec3d point_at;
    double fade_distance = 0, fade_power = 0;
    double radius = 0, falloff = 0, tightness = 0;
};
struct PovSurface {
    bool present = false;
    Vec3d normal;
    Rgbd pigment{0, 0, 0};
    Rgbd ambient{0.1, 0.1, 0.1}, emission{0, 0, 0};
    double diffuse = 0.6, phong = 0, phong_size = 40, specular = 0, roughness = 0.05;
};
struct PovScene {
    Rgbd ambient_light{1, 1, 1};
    std::vector<PovLight> lights;
    PovSurface objects[2];
    int channel = -1;
};

PovScene parse_pass(const PovrayPass& pass) {
    const std::vector<Token> tokens = sdl_tokens(pass.sdl);
    TokenReader r{tokens};
    PovScene s;
    s.channel = pass.channel;
    while (!r.done()) {
        const int object = tokens[r.i].object;
        const std::string w = r.next();
        if (w == "global_settings") {
            r.expect("{");
            while (r.peek() != "}") {
                const std::string k = r.next();
                if (k == "ambient_light") s.ambient_light = r.colour();
                else if (k == "assumed_gamma") r.number();
                else throw std::runtime_error("global_settings: " + k);
            }
            r.next();
        } else if (w == "camera") {
            r.expect("{");
            r.skip_block();
        } else if (w == "light_source") {
            r.expect("{");
            PovLight l;
            l.location = r.vector();
            while (r.peek() != "}") {
                const std::string k = r.next();
                if (k == "color") l.colour = r.colour();
                else if (k == "parallel") l.parallel = true;
                else if (k == "point_at") l.point_at = r.vector();
                else if (k == "fade_distance") l.fade_distance = r.number();
                else if (k == "fade_power") l.fade_power = r.number();
                else if (k == "spotlight") l.spotlight = true;
                else if (k == "radius") l.radius = r.number();
                else if (k == "falloff") l.falloff = r.number();
                else if (k == "tightness") l.tightness = r.number();
                else throw std::runtime_error("light_source: " + k);
            }
            r.next();
            s.lights.push_back(l);
        } else if (w == "mesh2") {
            if (object < 0 || object > 1) throw std::runtime_error("mesh2 outside an object");
            PovSurface& o = s.objects[object];
            o.present = true;
            r.expect("{");
            while (r.peek() != "}") {
                const std::string k = r.next();
                if (k == "vertex_vectors" || k == "normal_vectors" || k == "face_indices") {
                    r.expect("{");
                    const int n = int(r.number());
                    for (int i = 0; i < n; ++i) {
                        r.expect(",");
                        const Vec3d v = r.vector();
                        if (k == "normal_vectors" && i == 0) o.normal = v;
                    }
                    r.expect("}");
                } else if (k == "texture") {
                    r.expect("{");
                    while (r.peek() != "}") {
                        const std::string b = r.next();
                        r.expect("{");
                        if (b == "pigment") {
                            o.pigment = r.colour();
                            r.expect("}");
                        } else if (b == "finish") {
                            while (r.peek() != "}") {
                                const std::string f = r.next();
                                if (f == "diffuse") o.diffuse = r.number();
                                else if (f == "ambient") o.ambient = r.colour();
                                else if (f == "emission") o.emission = r.colour();
                                else if (f == "phong") o.phong = r.number();
                                else if (f == "phong_size") o.phong_size = r.number();
                                else if (f == "specular") o.specular = r.number();
                                else if (f == "roughness") o.roughness = r.number();
                                else throw std::runtime_error("finish: " + f);
                            }
                            r.next();
                        } else {
                            throw std::runtime_error("texture: " + b);
                        }
                    }
                    r.next();
                } else if (k == "no_shadow") {
                } else {
                    throw std::runtime_error("mesh2: " + k);
                }
            }
            r.next();
        } else if (w == "#version") {
            r.number();
            r.expect(";");
        } else {
            throw std::runtime_error("unexpected '" + w + "'");
        }
    }
    return s;
}

// POV-Ray 3.7's lighting of one pass at a surface point (docs/povray.md, docs/shading.md glossary):
//   ambient  = pigment ambient ambient_light;  emission = pigment emission
//   per light_source, where n.l > 0 (POV-Ray skips a light "on far side of surface from camera"),
//   with colour C times fade 2/(1 + (d/fade_distance)^fade_power) and, for a spotlight with
//   radius = falloff, cos(angle)^tightness inside the cone and 0 outside:
//     diffuse  = diffuse pigment C (n.l)                                   (brilliance 1)
//     phong    = phong C max(R.l, 0)^phong_size, R the view ray reflected about n
//     specular = specular C max(n.h, 0)^(1/roughness), h = normalize(l + v)
// n is the mesh's normal turned towards the viewer (POV-Ray does that itself); a parallel light
// shines along point_at - location.
struct PovTerms {
    Rgbd ambient, diffuse, specular;
};
PovTerms povray_shade(const PovScene& s, int object, Vec3d p, Vec3d v) {
    PovTerms t;
    const PovSurface& o = s.objects[object];
    if (!o.present) return t;
    Vec3d n = normalize(o.normal);
    if (dot(n, v) < 0) n = -n;
    t.ambient = o.pigment * o.ambient * s.ambient_light + o.pigment * o.emission;
    for (const PovLight& L : s.lights) {
        Vec3d l;
        Rgbd C = L.colour;
        if (L.parallel) {
            l = -normalize(L.point_at - L.location);
        } else {
            const Vec3d to = L.location - p;
            const double d = length(to);
            l = to / d;
            if (L.fade_power > 0 && L.fade_distance > 0) C = C * (2 / (1 + std::pow(d / L.fade_distance, L.fade_power)));
        }
        if (L.spotlight) {
            const double cos_angle = dot(-l, normalize(L.point_at - L.location));
            const double cos_edge = std::cos(L.falloff * kPi / 180);
            if (!(L.radius == L.falloff)) throw std::runtime_error("spotlight with a soft edge");
            C = cos_angle >= cos_edge ? C * std::pow(cos_angle, L.tightness) : Rgbd{0, 0, 0};
        }
        const double n_dot_l = dot(n, l);
        if (!(n_dot_l > 0)) continue;
        t.diffuse += o.pigment * C * (o.diffuse * n_dot_l);
        if (o.phong > 0) {
            const Vec3d ray = -v;
            const Vec3d R = ray - n * (2 * dot(ray, n));
            const double c = dot(R, l);
            if (c > 0) t.specular += C * (o.phong * std::pow(c, o.phong_size));
        }
        if (o.specular > 0) {
            const double c = dot(n, normalize(l + v));
            if (c > 0) t.specular += C * (o.specular * std::pow(c, 1 / o.roughness));
        }
    }
    return t;
}

// The export's image at p: every pass summed (a channel-restricted pass adds only its channel),
// divided by the exposure.
Rgbd povray_image(const std::vector<PovScene>& passes, double exposure, int object, Vec3d p, Vec3d v) {
    Rgbd sum;
    for (const PovScene& s : passes) {
        const PovTerms t = povray_shade(s, object, p, v);
        const Rgbd all = t.ambient + t.diffuse + t.specular;
        for (int c = 0; c < 3; ++c)
            if (s.channel < 0 || s.channel == c) sum[c] += all[c];
    }
    for (int c = 0; c < 3; ++c) sum[c] /= exposure;
    return sum;
}

TEST(Conformance, PovrayExportExpressionsMatchPhongH) {
    Tally tally{"c. POV-Ray export (3.7 formulas on the written numbers)"};
    Tally fade_tally{"c. POV-Ray approximated attenuation (stated max_relative_error)"};
    constexpr double kExposure = 0.5;
    double worst_fade = 0, worst_fade_share = 0;  // |mapped / att - 1|, and that over the stated error
    std::set<std::string> whole_image_passes[4];  // per colour set: the passes of the whole-image export
    for (const Cell& cell : all_cells()) {
        const Scene scene = make_scene(cell);
        std::vector<PointExpect> points = expected_points(scene);
        const std::string name = cell.name();
        // One export per term the runner asks for: the whole image, ambient, each light's diffuse
        // and specular, and their sums over lights. Where the attenuation is fitted (double and
        // complex roots) every export refits it (~20 ms, 160 cells), and the fit depends only on
        // the light and the geometry, not on the term: those cells take light 0's diffuse and
        // specular exports only, which carry the fitted fade terms (the other cells check how the
        // exports compose).
        const std::string att = kAttenuations[cell.attenuation].name;
        const bool fitted = cell.kind != Kind::directional && (att == "double root" || att == "complex roots");
        std::vector<std::pair<int, int>> requests;  // (term, light)
        if (fitted) {
            requests = {{kDiffuse, 0}, {kSpecular, 0}};
        } else {
            requests = {{kColour, -1}, {kAmbient, -1}, {kDiffuse, -1}, {kSpecular, -1},
                        {kDiffuse, 0}, {kDiffuse, 1},  {kSpecular, 0}, {kSpecular, 1}};
        }
        auto terms_of = [](int term) {
            return term == kAmbient ? PovrayTerms::ambient
                   : term == kDiffuse ? PovrayTerms::diffuse
                   : term == kSpecular ? PovrayTerms::specular
                                       : PovrayTerms::all;
        };
        std::map<std::pair<int, int>, std::vector<PovScene>> parsed;
        FadeMapping fade0;
        for (const auto& [term, light] : requests) {
            PovrayOptions o;
            o.terms = terms_of(term);
            o.light = light;
            o.exposure = kExposure;
            const auto ex = export_povray(scene, o);
            ASSERT_TRUE(ex) << ex.error().message;
            std::vector<PovScene> passes;
            try {
                for (const PovrayPass& pass : ex->passes) passes.push_back(parse_pass(pass));
            } catch (const std::exception& err) {
                FAIL() << name << ": cannot read the SDL: " << err.what();
            }
            parsed[{term, light}] = std::move(passes);
            fade0 = ex->attenuation[0];
            if (term == kColour) {
                std::string names;
                for (const PovrayPass& pass : ex->passes) names += (names.empty() ? "" : " ") + pass.name;
                whole_image_passes[cell.colours].insert(names);
            }
        }
        // Where the mapping approximates, POV-Ray renders phong.h's light-0 terms times
        // (mapped fade) * (a + b d + c d^2); the stated error bounds that factor.
        const bool approximated = fade0.max_relative_error > 0;
        const Attenuation* k0 = nullptr;
        if (const auto* pl = std::get_if<PointLight>(&scene.lights[0].kind)) k0 = &pl->attenuation;
        if (const auto* sl = std::get_if<SpotLight>(&scene.lights[0].kind)) k0 = &sl->attenuation;
        if (approximated) {
            for (PointExpect& e : points) {
                if (!e.surface) continue;
                const double dd = e.light[0].distance;
                const double ratio = evaluate_fade(fade0, dd) * attenuation_denominator(k0->a, k0->b, k0->c, dd, dd * dd);
                worst_fade = std::max(worst_fade, std::abs(ratio - 1));
                worst_fade_share = std::max(worst_fade_share, std::abs(ratio - 1) / fade0.max_relative_error);
                fade_tally.check(name, e, "mapped attenuation / att - 1", 0, ratio - 1,
                                 fade0.max_relative_error * kFadeErrorSlack + 1e-12, 1);
                LightExpect& le = e.light[0];
                le.t.diffuse = le.t.diffuse * ratio;
                le.t.specular = le.t.specular * ratio;
                le.att *= ratio;
            }
        }
        // Each export's image at every point, once.
        std::map<std::pair<int, int>, std::vector<Rgbd>> images;
        for (const auto& [key, passes] : parsed) {
            std::vector<Rgbd>& im = images[key];
            for (const PointExpect& e : points)
                im.push_back(povray_image(passes, kExposure, e.object, e.p, -normalize(e.p - scene.camera.eye)));
        }
        auto get = [&](const PointExpect& e, int term, int L, int c) {
            return images.at({term, term == kAmbient || term == kColour ? -1 : L})[size_t(&e - points.data())][c];
        };
        auto available = [&](int term, int L) {
            return images.count({term, term == kAmbient || term == kColour ? -1 : L}) != 0;
        };
        compare_terms(tally, name, scene, points, kExpression, false, get, available);
    }
    std::printf("[conformance] POV-Ray: largest relative error of an approximated attenuation over the points %.3g, "
                "%.9g of the error the export states\n",
                worst_fade, worst_fade_share);
    // Each colour set makes the decomposition it is there for (make_scene).
    const std::set<std::string> want[4] = {{"main"}, {"main specular_r specular_g specular_b"}, {"main specular"}, {"main ambient"}};
    for (int k = 0; k < 4; ++k) EXPECT_EQ(whole_image_passes[k], want[k]) << "colour set " << k;
    tally.report();
    fade_tally.report();
}

// ---- d: Blender -----------------------------------------------------------------------------------

// The SCENE literal as a Python value: numbers, strings, booleans, lists/tuples and dicts.
struct Py {
    enum Type { number, string, boolean, list, dict } type = number;
    double n = 0;
    std::string s;
    std::vector<Py> items;  // a list's items, or a dict's values in the order of keys
    // Keys apart from the values: a vector of pair<string, Py> would need Py complete inside its
    // own definition (std::pair is not one of the containers that allow that; Clang refuses it).
    std::vector<std::string> keys;
    const Py& operator[](const std::string& key) const {
        for (size_t k = 0; k < keys.size(); ++k)
            if (keys[k] == key) return items[k];
        throw std::runtime_error("SCENE has no key '" + key + "'");
    }
    const Py& operator[](size_t i) const { return items.at(i); }
    bool has(const std::string& key) const { return std::find(keys.begin(), keys.end(), key) != keys.end(); }
    Vec3d vec() const { return {items.at(0).n, items.at(1).n, items.at(2).n}; }
    Rgbd rgb() const { return {items.at(0).n, items.at(1).n, items.at(2).n}; }
};

struct PyParser {
    const std::string& src;
    size_t i = 0;
    void space() {
        while (i < src.size() && std::isspace(static_cast<unsigned char>(src[i]))) ++i;
    }
    bool eat(const std::string& s) {
        space();
        if (src.compare(i, s.size(), s) == 0) {
            i += s.size();
            return true;
        }
        return false;
    }
    std::string quoted() {  // at the opening quote
        std::string out;
        ++i;
        while (i < src.size() && src[i] != '\'') {
            if (src[i] == '\\') ++i;
            out += src[i++];
        }
        ++i;
        return out;
    }
    Py value() {
        space();
        Py v;
        if (eat("{")) {
            v.type = Py::dict;
            while (!eat("}")) {
                space();
                const std::string key = quoted();
                if (!eat(":")) throw std::runtime_error("SCENE: ':' expected");
                v.keys.push_back(key);
                v.items.push_back(value());
                eat(",");
            }
        } else if (eat("[") || eat("(")) {
            const char close = src[i - 1] == '[' ? ']' : ')';
            v.type = Py::list;
            while (!eat(std::string(1, close))) {
                v.items.push_back(value());
                eat(",");
            }
        } else if (eat("True")) {
            v.type = Py::boolean;
            v.n = 1;
        } else if (eat("False")) {
            v.type = Py::boolean;
            v.n = 0;
        } else if (src.compare(i, 2, "b'") == 0) {
            ++i;
            v.type = Py::string;
            v.s = quoted();
            if (!eat(".decode('utf-8', 'replace')")) throw std::runtime_error("SCENE: decode expected");
        } else if (src[i] == '\'') {
            v.type = Py::string;
            v.s = quoted();
        } else if (eat("floats(") || eat("ints(")) {  // mesh arrays: base64 of float32 or uint32
            const bool floats = src.compare(i - 7, 7, "floats(") == 0;
            space();
            v.type = Py::list;
            for (uint32_t w : test::decode_base64_words(quoted())) {
                Py item;
                float f;
                std::memcpy(&f, &w, 4);
                item.n = floats ? double(f) : double(w);
                v.items.push_back(item);
            }
            if (!eat(")")) throw std::runtime_error("SCENE: ')' expected");
        } else if (eat("float('inf')")) {
            v.n = INFINITY;
        } else if (eat("float('-inf')")) {
            v.n = -INFINITY;
        } else {
            size_t used = 0;
            v.n = std::stod(src.substr(i, 40), &used);
            i += used;
        }
        return v;
    }
};

Py parse_scene_literal(const std::string& script) {
    const size_t at = script.find("\nSCENE = ");
    if (at == std::string::npos) throw std::runtime_error("no SCENE in the script");
    PyParser p{script, at + 9};
    return p.value();
}

struct BlenderTerms {
    Rgbd ambient, diffuse[2], specular[2];
    bool present = false;
};

// v = normalize(Incoming), n = the mesh's normal attribute, turned towards v on two-sided scenes;
// on one-sided scenes a back face (the winding's normal away from v) is a Transparent BSDF.
bool blender_surface(const Py& scene, int object, Vec3d p, Vec3d eye, Vec3d& n, Vec3d& v, const Py*& material) {
    const Py& mesh = scene["meshes"][size_t(object)];
    const Py& pos = mesh["positions"];
    auto vertex = [&](size_t i) { return Vec3d{pos[3 * i].n, pos[3 * i + 1].n, pos[3 * i + 2].n}; };
    const Py& tri = mesh["triangles"];
    const Vec3d a = vertex(size_t(tri[0].n)), b = vertex(size_t(tri[1].n)), c = vertex(size_t(tri[2].n));
    const Vec3d face = cross(b - a, c - a);
    v = normalize(eye - p);
    const bool two_sided = scene["two_sided"].n != 0;
    if (!two_sided && dot(face, v) < 0) return false;
    const Py& nn = mesh["normals"];
    n = normalize(Vec3d{nn[0].n, nn[1].n, nn[2].n});
    if (two_sided && dot(n, v) < 0) n = -n;
    material = &scene["materials"][size_t(mesh["material"].n)];
    return true;
}

// docs/blender.md, exact mode: the formula as nodes, with SCENE's constants.
BlenderTerms blender_exact(const Py& scene, int object, Vec3d p, Vec3d eye) {
    BlenderTerms t;
    Vec3d n, v;
    const Py* mp = nullptr;
    if (!blender_surface(scene, object, p, eye, n, v, mp)) return t;
    const Py& m = *mp;
    t.present = true;
    t.ambient = m["ambient"].rgb();
    for (const Py& light : scene["lights"].items) {
        const size_t i = size_t(light["index"].n);
        const Rgbd kd_ld = m["kd_Ld"][i].rgb(), ks_ls = m["ks_Ls"][i].rgb();
        Vec3d l;
        double factor = 1;
        if (light["type"].s == "directional") {
            l = light["l"].vec();
        } else {
            const Vec3d to = light["position"].vec() - p;
            const double d = length(to);
            l = normalize(to);
            const Py& k = light["attenuation"];
            const double a = k[0].n, b = k[1].n, c = k[2].n;
            if (!(a == 1 && b == 0 && c == 0)) factor = 1 / (a + d * (b + c * d));
            if (light["type"].s == "spot") {
                const double cos_angle = dot(l, -light["direction"].vec());
                const Vec3d chord = l + light["direction"].vec();
                const double inside = 1 - (dot(chord, chord) > light["spot_chord2_max"].n ? 1 : 0);
                double spot = inside;
                if (light["exponent"].n != 0) spot = inside * std::pow(std::max(cos_angle, 0.0), light["exponent"].n);
                factor *= spot;
            }
        }
        const double n_dot_l = dot(n, l);
        const double gate = (n_dot_l > 0 ? 1 : 0) * factor;
        t.diffuse[i] = kd_ld * (gate * n_dot_l);
        double cosine;
        if (m["model"].s == "phong") cosine = dot(n * (n_dot_l * 2) - l, v);
        else cosine = dot(n, normalize(l + v));
        const double S = std::pow(std::min(std::max(cosine, 0.0), 1.0), m["shininess"].n);
        t.specular[i] = ks_ls * (gate * S);
    }
    return t;
}

// docs/blender.md, physical mode, diffuse and ambient: a light of colour C is colour C/max(C) with
// power 4 pi^2 max(C) (point, spot) or sun strength pi max(C). Cycles returns albedo P N cos /
// (4 pi^2 d^2) for a point light of power P whose node tree gives emission strength N: the Light
// Falloff node's Constant d^2, divided by a + Linear (b + c Linear) with Linear = d where
// attenuated; a spot light inside its cone (half-angle spot_size / 2) multiplies by its own cosine
// to the axis, times the node tree's cosine^(e - 1). A sun gives albedo S cos / pi.
BlenderTerms blender_physical_diffuse(const Py& scene, int object, Vec3d p, Vec3d eye, double point_power,
                                      double sun_strength) {
    BlenderTerms t;
    Vec3d n, v;
    const Py* mp = nullptr;
    if (!blender_surface(scene, object, p, eye, n, v, mp)) return t;
    const Py& m = *mp;
    t.present = true;
    t.ambient = m["ambient"].rgb();  // the Emission shader, strength 1
    const Rgbd albedo = m["kd"].rgb();
    for (const Py& light : scene["lights"].items) {
        const size_t i = size_t(light["index"].n);
        const Rgbd Ld = light["Ld"].rgb();
        const double mx = max_channel(Ld);
        if (!(mx > 0)) continue;
        const Rgbd colour = Ld * (1 / mx);
        Vec3d l;
        double radiance;  // per unit albedo and colour, before the cosine of incidence
        if (light["type"].s == "directional") {
            l = -light["direction"].vec();
            radiance = sun_strength * mx / kPi;
        } else {
            const Vec3d to = light["position"].vec() - p;
            const double d = length(to);
            l = to / d;
            double strength = d * d;  // Light Falloff, Constant output, Strength 1
            const Py& k = light["attenuation"];
            const double a = k[0].n, b = k[1].n, c = k[2].n;
            if (!(a == 1 && b == 0 && c == 0)) strength = strength / (a + d * (b + c * d));
            if (light["type"].s == "spot") {
                const double cos_axis = dot(-l, light["direction"].vec());
                const double half = std::min(2 * light["cutoff"].n, kPi) / 2;
                double spot = cos_axis > std::cos(half) ? cos_axis : 0;  // Cycles' spot_attenuation, blend 0
                if (light["exponent_extra"].n != 0) spot *= std::pow(std::max(cos_axis, 0.0), light["exponent_extra"].n);
                strength *= spot;
            }
            radiance = point_power * mx * strength / (4 * kPi * kPi * d * d);
        }
        const double n_dot_l = dot(n, l);
        if (n_dot_l > 0) t.diffuse[i] = albedo * colour * (radiance * n_dot_l);
    }
    return t;
}

TEST(Conformance, BlenderExportExpressionsMatchPhongH) {
    Tally exact_tally{"d. Blender export, exact mode (docs/blender.md formula on SCENE)"};
    Tally physical_tally{"d. Blender export, physical mode (ambient, diffuse: power and falloff mapping)"};
    Tally glossy_tally{"d. Blender export, physical mode (Glossy roughness -> exponent)"};
    for (const Cell& cell : all_cells()) {
        const Scene scene = make_scene(cell);
        std::vector<PointExpect> points = expected_points(scene);
        const std::string name = cell.name();
        Py exact, physical;
        double point_power = 0, sun_strength = 0;
        try {
            BlenderOptions o;
            o.mode = BlenderMode::exact;
            const auto ex = export_blender(scene, o);
            ASSERT_TRUE(ex) << ex.error().message;
            exact = parse_scene_literal(ex->script);
            ASSERT_EQ(exact["mode"].s, "exact");
            o.mode = BlenderMode::physical;
            const auto ph = export_blender(scene, o);
            ASSERT_TRUE(ph) << ph.error().message;
            physical = parse_scene_literal(ph->script);
            ASSERT_EQ(physical["mode"].s, "physical");
            // The script's constants, as written (docs/blender.md, "Point light power", "Directional light").
            ASSERT_NE(ph->script.find("\nPOINT_POWER = 4.0 * PI * PI\n"), std::string::npos);
            ASSERT_NE(ph->script.find("\nSUN_STRENGTH = PI\n"), std::string::npos);
            point_power = 4.0 * kPi * kPi;
            sun_strength = kPi;
        } catch (const std::exception& err) {
            FAIL() << name << ": cannot read SCENE: " << err.what();
        }
        const Vec3d eye = scene.camera.eye;
        std::vector<BlenderTerms> exact_terms, physical_terms;
        for (const PointExpect& e : points) {
            exact_terms.push_back(blender_exact(exact, e.object, e.p, eye));
            physical_terms.push_back(blender_physical_diffuse(physical, e.object, e.p, eye, point_power, sun_strength));
        }
        compare_terms(exact_tally, name, scene, points, kExpression, false,
                      [&](const PointExpect& e, int what, int L, int c) {
                          const BlenderTerms& t = exact_terms[size_t(&e - points.data())];
                          const Rgbd d = t.diffuse[0] + t.diffuse[1], s = t.specular[0] + t.specular[1];
                          switch (what) {
                              case 0: return t.ambient[c];
                              case 1: return L < 0 ? d[c] : t.diffuse[L][c];
                              case 2: return L < 0 ? s[c] : t.specular[L][c];
                              default: return (t.ambient + d + s)[c];
                          }
                      });
        // Physical mode: only the ambient and diffuse terms are the model's (the Glossy lobe's
        // magnitude is not Blinn-Phong's); the specular expectation is replaced by 0 and its
        // mapping is checked through the exponent below.
        for (PointExpect& e : points)
            for (LightExpect& le : e.light) le.t.specular = {};
        compare_terms(physical_tally, name, scene, points, kExpression, false,
                      [&](const PointExpect& e, int what, int L, int c) {
                          const BlenderTerms& t = physical_terms[size_t(&e - points.data())];
                          const Rgbd d = t.diffuse[0] + t.diffuse[1];
                          switch (what) {
                              case 0: return t.ambient[c];
                              case 1: return L < 0 ? d[c] : t.diffuse[L][c];
                              case 2: return 0.0;
                              default: return (t.ambient + d)[c];
                          }
                      });
        // Glossy BSDF (Ashikhmin-Shirley): Cycles' exponent 2 / alpha_r^2 - 2 with alpha_r =
        // roughness^2 must give alpha (Blinn-Phong) or 4 alpha (Phong; docs/blender.md "Specular lobe").
        const Material& m = scene.materials[0];
        const double r = physical["materials"][0]["roughness"].n;
        const double exponent = 2 / (r * r * r * r) - 2;
        const double want = m.model == SpecularModel::phong ? 4 * m.shininess : m.shininess;
        PointExpect none;
        none.x = -1;  // not a pixel: one check per cell
        glossy_tally.check(name, none, "Glossy exponent", want, exponent, 1e-12 * want, want);
    }
    exact_tally.report();
    physical_tally.report();
    glossy_tally.report();
}

}  // namespace
}  // namespace phongref
