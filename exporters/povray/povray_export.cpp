#include "povray/povray_export.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <ostream>
#include <sstream>
#include <limits>

#include "scene/camera.h"
#include "scene/tessellate.h"
#include "base/format.h"
#include "base/text_file.h"
#include "shading/phong.h"

namespace phongref {

namespace {

bool finite3(double a, double b, double c) { return std::isfinite(a) && std::isfinite(b) && std::isfinite(c); }
std::string triple(double a, double b, double c) {
    std::string s = "(";
    s += format_shortest(a);
    s += ", ";
    s += format_shortest(b);
    s += ", ";
    s += format_shortest(c);
    s += ")";
    return s;
}

// The first non-finite vertex, normal or colour the SDL would carry, named; empty if none.
std::string first_nonfinite(const Scene& scene, const std::vector<WorldMesh>& meshes) {
    auto object_name = [&](int i) {
        return i >= 0 && size_t(i) < scene.objects.size() ? "object \"" + scene.objects[size_t(i)].name + "\"" : "object " + std::to_string(i);
    };
    for (const WorldMesh& m : meshes) {
        for (size_t v = 0; v < m.positions.size(); ++v)
            if (const Vec3& p = m.positions[v]; !finite3(p.x, p.y, p.z))
                return object_name(m.object) + " vertex " + std::to_string(v) + " " + triple(p.x, p.y, p.z);
        for (size_t v = 0; v < m.normals.size(); ++v)
            if (const Vec3& n = m.normals[v]; !finite3(n.x, n.y, n.z))
                return object_name(m.object) + " normal " + std::to_string(v) + " " + triple(n.x, n.y, n.z);
    }
    auto colour = [](const Rgbd& c) { return finite3(c.r, c.g, c.b); };
    if (!colour(scene.ambient)) return "the scene's ambient colour " + triple(scene.ambient.r, scene.ambient.g, scene.ambient.b);
    for (size_t i = 0; i < scene.materials.size(); ++i) {
        const Material& m = scene.materials[i];
        const std::pair<const char*, const Rgbd*> cs[] = {{"ka", &m.ka}, {"kd", &m.kd}, {"ks", &m.ks}, {"ke", &m.ke}};
        for (const auto& [name, c] : cs)
            if (!colour(*c)) return "material " + std::to_string(i) + " " + name + " " + triple(c->r, c->g, c->b);
        if (!std::isfinite(m.shininess)) return "material " + std::to_string(i) + " shininess " + format_shortest(m.shininess);
    }
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        const LightColours& l = scene.lights[i].colours;
        const std::pair<const char*, const Rgbd*> cs[] = {{"La", &l.La}, {"Ld", &l.Ld}, {"Ls", &l.Ls}};
        for (const auto& [name, c] : cs)
            if (!colour(*c)) return "light " + std::to_string(i) + " " + name + " " + triple(c->r, c->g, c->b);
    }
    return {};
}

// ---- Text ---------------------------------------------------------------------------------------

// The SDL text of one export's numbers, counting the non-finite ones it was asked to write:
// the export fails instead of returning text POV-Ray would misread. A field of the export's
// context (Context::text), passed explicitly, so that exports on any threads count apart.
// Appending (not operator+ chains on temporaries) also avoids g++ 12's false -Wrestrict.
struct SdlText {
    long nonfinite = 0;
    std::string number(double v) {
        if (!std::isfinite(v)) ++nonfinite;
        return format_shortest(v);
    }
    std::string number(float v) {
        if (!std::isfinite(v)) ++nonfinite;
        return format_shortest(v);
    }
    template <class V>
    std::string vector(V v, const char* separator) {
        std::string s = "<";
        s += number(v.x);
        s += separator;
        s += number(v.y);
        s += separator;
        s += number(v.z);
        s += '>';
        return s;
    }
    std::string vec(Vec3d v) { return vector(v, ", "); }
    std::string vecf(Vec3 v) { return vector(v, ","); }
    std::string rgb(Rgbd c) {
        if (c.r == c.g && c.g == c.b) return "rgb " + number(c.r);
        return "rgb <" + number(c.r) + ", " + number(c.g) + ", " + number(c.b) + ">";
    }
};

// ---- Scene analysis -----------------------------------------------------------------------------

bool is_grey(Rgbd c) { return c.r == c.g && c.g == c.b; }

// k with b == k * a in every channel, if one exists (a channel where both are 0 fits any k).
std::optional<double> common_ratio(Rgbd a, Rgbd b, std::optional<double> k) {
    for (int c = 0; c < 3; ++c) {
        if (a[c] == 0) {
            if (b[c] != 0) return std::nullopt;
            continue;
        }
        const double r = b[c] / a[c];
        if (!k) k = r;
        else if (std::abs(r - *k) > 1e-12 * std::max(1.0, std::abs(*k))) return std::nullopt;
    }
    return k ? k : std::optional<double>(1.0);
}

// Closest distance from p to triangle abc (Ericson, Real-Time Collision Detection, 5.1.5).
double point_triangle_distance(Vec3d p, Vec3d a, Vec3d b, Vec3d c) {
    const Vec3d ab = b - a, ac = c - a, ap = p - a;
    const double d1 = dot(ab, ap), d2 = dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return length(p - a);
    const Vec3d bp = p - b;
    const double d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return length(p - b);
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return length(p - (a + ab * (d1 / (d1 - d3))));
    const Vec3d cp = p - c;
    const double d5 = dot(ab, cp), d6 = dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return length(p - c);
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return length(p - (a + ac * (d2 / (d2 - d6))));
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
        return length(p - (b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))));
    const double denom = 1 / (va + vb + vc);
    return length(p - (a + ab * (vb * denom) + ac * (vc * denom)));
}

struct Range {
    double lo = std::numeric_limits<double>::infinity(), hi = 0;
};

Range distance_range(Vec3d p, const std::vector<WorldMesh>& meshes) {
    Range r;
    for (const WorldMesh& m : meshes) {
        for (const Vec3& v : m.positions) r.hi = std::max(r.hi, length(cast<double>(v) - p));
        for (const auto& t : m.triangles)
            r.lo = std::min(r.lo, point_triangle_distance(p, cast<double>(m.positions[t[0]]),
                                                          cast<double>(m.positions[t[1]]),
                                                          cast<double>(m.positions[t[2]])));
    }
    if (!(r.lo <= r.hi)) r = {0, 0};
    return r;
}

struct Bounds {
    Vec3d lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
};
Bounds scene_bounds(const std::vector<WorldMesh>& meshes) {
    Bounds b;
    for (const WorldMesh& m : meshes)
        for (const Vec3& v : m.positions)
            for (int i = 0; i < 3; ++i) {
                b.lo[i] = std::min(b.lo[i], double(v[i]));
                b.hi[i] = std::max(b.hi[i], double(v[i]));
            }
    if (b.lo.x > b.hi.x) b = {{-1, -1, -1}, {1, 1, 1}};
    return b;
}

// ---- Attenuation --------------------------------------------------------------------------------

// 2 / (1 + (d / f)^p): POV-Ray 3.7's light fade (lighting.cpp, Attenuate_Light).
double fade(double d, double f, double p) { return 2.0 / (1.0 + std::pow(d / f, p)); }

// A fade distance small enough that 2 / (1 + (d/f)^p) = 2 (f/d)^p to relative (f/d)^p <= 1e-9
// over the scene, but above POV-Ray's 1e-10 "no fade" guard.
double tiny_fade_distance(double d_min, double p) {
    return std::max(std::max(d_min, 1e-3) * std::pow(1e-9, 1.0 / p), 1e-8);
}

// 1 / (alpha + beta d) with alpha > 0: exact with fade_power 1 (docs/povray.md, "Attenuation").
FadeTerm linear_term(double alpha, double beta, double weight) {
    if (beta == 0) return {weight / alpha, 0, 0};
    return {weight / (2 * alpha), alpha / beta, 1};
}

// Best single fade term s * 2 / (1 + (d/f)^p) for attenuation k over [lo, hi], minimising the
// largest relative error: grid over (log f, p), then pattern search; for given (f, p) the best s
// makes the extreme ratios symmetric about 1.
FadeMapping fit_single_fade(const Attenuation& k, double lo, double hi) {
    constexpr int kSamples = 257;  // the error curve is smooth; 257 points resolve it to < 1e-4 relative
    std::vector<double> ds(kSamples), target(kSamples);
    lo = std::max(lo, 1e-6);
    hi = std::max(hi, lo * 1.0001);
    for (int i = 0; i < kSamples; ++i) {
        ds[i] = lo + (hi - lo) * i / (kSamples - 1);
        target[i] = attenuation_denominator(k, ds[i]);
    }
    auto evaluate = [&](double log_f, double p, double* s_out) {
        double rmin = 1e300, rmax = 0;
        const double f = std::exp(log_f);
        for (int i = 0; i < kSamples; ++i) {
            const double r = fade(ds[i], f, p) * target[i];
            rmin = std::min(rmin, r);
            rmax = std::max(rmax, r);
        }
        if (s_out) *s_out = 2.0 / (rmin + rmax);
        return (rmax - rmin) / (rmax + rmin);
    };
    double best_lf = 0, best_p = 2, best = 1e300;
    const double mid = std::log(0.5 * (lo + hi));
    for (int i = 0; i <= 60; ++i)
        for (int j = 0; j <= 60; ++j) {
            const double lf = mid - 8 + 16.0 * i / 60, p = 0.25 + 3.75 * j / 60;
            const double e = evaluate(lf, p, nullptr);
            if (e < best) best = e, best_lf = lf, best_p = p;
        }
    for (double step_f = 0.25, step_p = 0.06; step_f > 1e-7;) {
        bool improved = false;
        for (auto [df, dp] : {std::pair{step_f, 0.0}, {-step_f, 0.0}, {0.0, step_p}, {0.0, -step_p}}) {
            if (best_p + dp <= 0.01) continue;
            const double e = evaluate(best_lf + df, best_p + dp, nullptr);
            if (e < best) best = e, best_lf += df, best_p += dp, improved = true;
        }
        if (!improved) step_f *= 0.5, step_p *= 0.5;
    }
    double s = 1;
    evaluate(best_lf, best_p, &s);
    FadeMapping m;
    m.terms = {{s, std::exp(best_lf), best_p}};
    m.max_relative_error = best;
    return m;
}

// Two or three fade terms with fixed (f, p) from a grid and least-squares weights, the
// combination with the smallest largest relative error. A sum of fade terms can follow
// 1/(a + b d + c d^2) over a finite range far better than one term; weights of both signs are
// allowed (negative lights), but a combination whose terms cancel by more than
// kMaxCancellation is refused, so that POV-Ray's single-precision colours (~6e-8) lose no more
// than ~1e-6 relative.
FadeMapping fit_fade_sum(const Attenuation& k, double lo, double hi) {
    constexpr int kSamples = 129;
    constexpr double kMaxCancellation = 16;
    lo = std::max(lo, 1e-6);
    hi = std::max(hi, lo * 1.0001);
    std::vector<double> ds(kSamples), A(kSamples);
    for (int i = 0; i < kSamples; ++i) {
        ds[i] = lo + (hi - lo) * i / (kSamples - 1);
        A[i] = attenuation_denominator(k, ds[i]);
    }
    struct Basis {
        double f, p;
        std::vector<double> v;  // phi(d_i) * A(d_i)
    };
    std::vector<Basis> basis;
    constexpr int kGrid = 12;  // fade distances lo/8 .. 8 hi, geometric
    for (int g = 0; g < kGrid; ++g)
        for (double p : {1.0, 2.0}) {
            Basis b{lo / 8 * std::pow(64 * hi / lo, double(g) / (kGrid - 1)), p, std::vector<double>(kSamples)};
            for (int i = 0; i < kSamples; ++i) b.v[i] = fade(ds[i], b.f, p) * A[i];
            basis.push_back(std::move(b));
        }
    FadeMapping best;
    best.max_relative_error = 1e300;
    auto try_set = [&](const std::vector<int>& idx) {
        const int n = int(idx.size());
        double M[3][4] = {};
        for (int r = 0; r < n; ++r) {
            for (int c = 0; c < n; ++c)
                for (int i = 0; i < kSamples; ++i) M[r][c] += basis[idx[r]].v[i] * basis[idx[c]].v[i];
            for (int i = 0; i < kSamples; ++i) M[r][3] += basis[idx[r]].v[i];
        }
        for (int c = 0; c < n; ++c) {  // Gaussian elimination with partial pivoting
            int piv = c;
            for (int r = c + 1; r < n; ++r)
                if (std::abs(M[r][c]) > std::abs(M[piv][c])) piv = r;
            std::swap(M[c], M[piv]);
            if (std::abs(M[c][c]) < 1e-300) return;
            for (int r = 0; r < n; ++r) {
                if (r == c) continue;
                const double q = M[r][c] / M[c][c];
                for (int cc = c; cc < 4; ++cc) M[r][cc] -= q * M[c][cc];
            }
        }
        double w[3];
        for (int r = 0; r < n; ++r) w[r] = M[r][3] / M[r][r];
        double err = 0, cancel = 0;
        for (int i = 0; i < kSamples; ++i) {
            double sum = 0, mag = 0;
            for (int r = 0; r < n; ++r) sum += w[r] * basis[idx[r]].v[i], mag += std::abs(w[r] * basis[idx[r]].v[i]);
            err = std::max(err, std::abs(sum - 1));
            cancel = std::max(cancel, mag / std::abs(sum));
        }
        if (!(err < best.max_relative_error) || cancel > kMaxCancellation) return;
        best.max_relative_error = err;
        best.terms.clear();
        for (int r = 0; r < n; ++r) best.terms.push_back({w[r], basis[idx[r]].f, basis[idx[r]].p});
    };
    const int nb = int(basis.size());
    for (int i = 0; i < nb; ++i)
        for (int j = i + 1; j < nb; ++j) {
            try_set({i, j});
            for (int l = j + 1; l < nb; ++l) try_set({i, j, l});
        }
    if (best.terms.empty()) best.max_relative_error = 0;
    return best;
}

}  // namespace

std::string sdl_number(double v) { return format_shortest(v); }
std::string sdl_number(float v) { return format_shortest(v); }

std::string sdl_comment_text(const std::string& text) {
    std::string out;
    for (unsigned char ch : text) {
        if (ch >= 0x20 && ch < 0x7f && ch != '\\' && ch != '/' && ch != '*' && ch != '"' && ch != '#') {
            out += char(ch);
        } else {
            char buffer[8];
            std::snprintf(buffer, sizeof buffer, "\\x%02X", ch);
            out += buffer;
        }
    }
    return out;
}

const char* to_string(PovrayTerms t) {
    switch (t) {
        case PovrayTerms::all: return "all";
        case PovrayTerms::ambient: return "ambient";
        case PovrayTerms::diffuse: return "diffuse";
        case PovrayTerms::specular: return "specular";
        case PovrayTerms::coverage: return "coverage";
    }
    return "?";
}

double povray_roughness(double shininess) { return shininess > 0 ? 1 / shininess : 1e300; }

double evaluate_fade(const FadeMapping& m, double d) {
    double s = 0;
    for (const FadeTerm& t : m.terms) s += t.fade_power == 0 ? t.weight : t.weight * fade(d, t.fade_distance, t.fade_power);
    return s;
}

// Cases, with A(d) = a + b d + c d^2 (a, b, c >= 0, not all 0):
//   c = 0, a > 0:     1/(a + b d), fade_power 1, exact.
//   b = 0, a, c > 0:  fade_power 2, fade_distance sqrt(a/c), weight 1/(2a), exact.
//   a = 0:            d (b + c d): 1/(b d) and 1/(c d^2) with a tiny fade distance (relative error
//                     <= 1e-9); both b, c > 0: partial fractions 1/(b d) - (c/b) / (b + c d).
//   real distinct roots: A = c (d + r1)(d + r2), 1/A = (1/(d+r1) - 1/(d+r2)) / (c (r2 - r1)):
//                     two fade_power-1 lights, the second with negative colour, exact.
//   double or complex roots: no finite sum of fade terms with real parameters is exact; the best
//                     single term s * 2/(1 + (d/f)^p) over the scene's distances, error stated.
FadeMapping map_attenuation(const Attenuation& k, double d_min, double d_max) {
    FadeMapping m;
    const double a = k.a, b = k.b, c = k.c;
    if (c == 0 && a > 0) {
        m.terms = {linear_term(a, b, 1)};
        m.method = b == 0 ? "constant" : "fade_power 1 (exact)";
        return m;
    }
    if (b == 0 && a > 0) {
        m.terms = {{1 / (2 * a), std::sqrt(a / c), 2}};
        m.method = "fade_power 2 (exact)";
        return m;
    }
    if (a == 0) {
        if (c == 0 || b == 0) {
            const double p = c == 0 ? 1 : 2, coef = c == 0 ? b : c;
            const double f = tiny_fade_distance(d_min, p);
            m.terms = {{1 / (2 * coef * std::pow(f, p)), f, p}};
            m.max_relative_error = std::pow(f / std::max(d_min, 1e-3), p);
            m.method = "fade_power " + format_shortest(p) + " with fade_distance " + format_shortest(f) +
                       " (2 (f/d)^p for 1/(coef d^p), relative error <= " + format_shortest(m.max_relative_error) + ")";
            return m;
        }
        const double f = tiny_fade_distance(d_min, 1);
        m.terms = {{1 / (2 * b * f), f, 1}, linear_term(b, c, -c / b)};
        // The first term's relative error (f/d) grows by (b + c d)/b on the smaller total.
        m.max_relative_error = f / std::max(d_min, 1e-3) + f * c / b;
        m.method = "partial fractions 1/(b d) - (c/b)/(b + c d): two lights, the second with negative colour";
        return m;
    }
    const double disc = b * b - 4 * a * c;
    if (disc > 0) {
        const double sq = std::sqrt(disc);
        // Roots of c d^2 + b d + a are -r1 and -r2; the stable pair of formulas (Numerical Recipes 5.6).
        const double q = 0.5 * (b + sq);
        const double r1 = a / q, r2 = q / c;  // 0 < r1 < r2
        const double w = 1 / (c * (r2 - r1));
        m.terms = {linear_term(r1, 1, w), linear_term(r2, 1, -w)};
        // Cancellation: the two terms are each up to (d + r2)/(r2 - r1) times their difference;
        // POV-Ray computes in double, so the loss stays near 1e-16 times that.
        m.method = "partial fractions over the real roots " + format_shortest(-r1) + ", " + format_shortest(-r2) +
                   ": two fade_power-1 lights, the second with negative colour (exact)";
        return m;
    }
    m = fit_single_fade(k, d_min, d_max);
    FadeMapping sum = fit_fade_sum(k, d_min, d_max);
    if (!sum.terms.empty() && sum.max_relative_error < m.max_relative_error) m = sum;
    // The stated error, on a grid 16 times finer than the fits' own samples.
    m.max_relative_error = 0;
    constexpr int kCheck = 2049;
    for (int i = 0; i < kCheck; ++i) {
        const double d = d_min + (d_max - d_min) * i / (kCheck - 1);
        m.max_relative_error = std::max(m.max_relative_error, std::abs(evaluate_fade(m, d) * attenuation_denominator(k, d) - 1));
    }
    std::string terms;
    for (const FadeTerm& t : m.terms)
        terms += (terms.empty() ? "" : ", ") + std::string("weight ") + format_shortest(t.weight) + " fade_distance " +
                 format_shortest(t.fade_distance) + " fade_power " + format_shortest(t.fade_power);
    m.method = std::string(disc == 0 ? "double root" : "complex roots") + ": approximated by " +
               std::to_string(m.terms.size()) + (m.terms.size() == 1 ? " light" : " lights at the same place") + " (" +
               terms + ") fitted over distances [" + format_shortest(d_min) + ", " + format_shortest(d_max) + "]";
    return m;
}

std::vector<std::string> povray_arguments(const std::string& pov, const std::string& png, int width, int height) {
    // -D: no display; -A: no antialiasing, so one ray through each pixel centre; +FN16: 16-bit
    // PNG; File_Gamma=1.0 with assumed_gamma 1.0 in the file: linear output (docs/povray.md, "linear light").
    return {"-D", "+I" + pov, "+O" + png, "+FN16", "File_Gamma=1.0", "+W" + std::to_string(width),
            "+H" + std::to_string(height), "-A", "+WT2"};
}

namespace {

using PassSpec = PovrayPassSpec;

struct Context {
    const Scene& scene;
    const PovrayOptions& options;
    std::vector<WorldMesh> meshes;
    std::vector<FadeMapping> fades;  // per scene light
    Bounds bounds;
    SdlText text;  // the export's numbers, and how many were not finite
};

std::string camera_sdl(Context& ctx) {
    const Camera& cam = ctx.scene.camera;
    const CameraFrame f = camera_frame(cam);
    const double aspect = aspect_ratio(cam);
    std::string s = "camera {\n";
    // Explicit basis, no look_at: POV-Ray's ray through the centre of pixel (i, j) is then
    // direction + ((i + 0.5)/W - 0.5) right + (0.5 - (j + 0.5)/H) up, the OpenGL look-at ray,
    // with the scene's right-handed coordinates unchanged (right = forward x up, not mirrored).
    if (const auto* p = std::get_if<PerspectiveCamera>(&cam.projection)) {
        s += "  perspective\n  location " + ctx.text.vec(f.eye) + "\n  direction " + ctx.text.vec(f.forward) + "\n  right " +
             ctx.text.vec(f.right * aspect) + "\n  up " + ctx.text.vec(f.up) + "\n";
        // Horizontal angle (POV-Ray's `angle` is horizontal at any aspect ratio): sets the
        // direction's length to 0.5 |right| / tan(angle / 2) = 0.5 / tan(fov_y / 2).
        s += "  angle " + ctx.text.number(horizontal_fov(cam, *p)) + "\n";
    } else {
        const double h = std::get<OrthographicCamera>(cam.projection).height;
        s += "  orthographic\n  location " + ctx.text.vec(f.eye) + "\n  direction " + ctx.text.vec(f.forward) + "\n  right " +
             ctx.text.vec(f.right * (h * aspect)) + "\n  up " + ctx.text.vec(f.up * h) + "\n";
    }
    return s + "}\n";
}

bool light_in_pass(const PassSpec& p, int i) { return p.light < 0 || p.light == i; }

std::string lights_sdl(Context& ctx, const PassSpec& pass) {
    std::string s;
    if (!(pass.diffuse || pass.specular)) return s;
    for (size_t i = 0; i < ctx.scene.lights.size(); ++i) {
        if (!light_in_pass(pass, int(i))) continue;
        const Light& light = ctx.scene.lights[i];
        // The light's colour: Ld when the pass has diffuse (highlights then use spec_scale Ld = Ls).
        const Rgbd colour = (pass.colour_is_ls || !pass.diffuse ? light.colours.Ls : light.colours.Ld) *
                            ctx.options.exposure;
        if (is_black(colour)) continue;
        const std::string label = "// light " + std::to_string(i) + " \"" + sdl_comment_text(light.name) + "\"\n";
        if (const auto* d = std::get_if<DirectionalLight>(&light.kind)) {
            // Parallel light: constant direction point_at - location; placed outside the scene's
            // bounds so that every object is in front of it. No fade (att = 1).
            const Vec3d centre = (ctx.bounds.lo + ctx.bounds.hi) * 0.5;
            const double radius = length(ctx.bounds.hi - ctx.bounds.lo) + 1;
            const Vec3d from = centre - d->direction * (10 * radius);
            s += label + "light_source { " + ctx.text.vec(from) + " color " + ctx.text.rgb(colour) + " parallel point_at " +
                 ctx.text.vec(from + d->direction) + " }\n";
            continue;
        }
        const Vec3d position = std::visit(
            [](const auto& k) -> Vec3d {
                if constexpr (std::is_same_v<std::decay_t<decltype(k)>, DirectionalLight>) return {};
                else return k.position;
            },
            light.kind);
        for (const FadeTerm& t : ctx.fades[i].terms) {
            s += label + "light_source { " + ctx.text.vec(position) + " color " + ctx.text.rgb(colour * t.weight);
            if (t.fade_power != 0)
                s += " fade_distance " + ctx.text.number(t.fade_distance) + " fade_power " + ctx.text.number(t.fade_power);
            if (const auto* sp = std::get_if<SpotLight>(&light.kind)) {
                // radius == falloff: a hard edge at the cutoff half-angle; tightness: cos^exponent.
                s += " spotlight radius " + ctx.text.number(sp->cutoff) + " falloff " + ctx.text.number(sp->cutoff) +
                     " tightness " + ctx.text.number(sp->exponent) + " point_at " + ctx.text.vec(sp->position + sp->direction);
            }
            s += " }\n";
        }
    }
    return s;
}

std::string texture_sdl(Context& ctx, const PassSpec& pass, const Material& m, bool has_lights, int object) {
    const Rgbd la = la_total(ctx.scene) * ctx.options.exposure;
    Rgbd pigment{0, 0, 0};
    std::string finish;
    if (pass.coverage) {
        // Red 1, green the object's id, blue its eye-space depth over coverage_depth_range: a
        // function pigment ramps blue from 0 to 1 and emission passes each channel through.
        const CameraFrame f = camera_frame(ctx.scene.camera);
        const double range = coverage_depth_range(ctx.scene.camera, ctx.meshes);
        const std::string depth = "((x - " + ctx.text.number(f.eye.x) + ") * " + ctx.text.number(f.forward.x) + " + (y - " +
                                  ctx.text.number(f.eye.y) + ") * " + ctx.text.number(f.forward.y) + " + (z - " + ctx.text.number(f.eye.z) +
                                  ") * " + ctx.text.number(f.forward.z) + ") / " + ctx.text.number(range);
        return "texture { pigment { function { " + depth + " } color_map { [0 rgb <1, 1, 0>] [1 rgb <1, 1, 1>] } } "
               "finish { emission rgb <1, " + ctx.text.number(double(object + 1) / double(ctx.scene.objects.size() + 1)) +
               ", 1> diffuse 0 } }";
    } else if (pass.diffuse) {
        pigment = m.kd;
        if (has_lights && !is_black(m.kd)) finish += " diffuse " + ctx.text.number(pass.diffuse_scale);
        if (pass.ambient) {
            // POV-Ray ambient = pigment * ambient * ambient_light: divide by kd per channel
            // (the pass exists only where kd_c = 0 implies ka_c La_c = ke_c = 0).
            auto over_kd = [&](Rgbd x) {
                Rgbd r;
                for (int c = 0; c < 3; ++c) r[c] = m.kd[c] != 0 ? x[c] / m.kd[c] : 0;
                return r;
            };
            if (!is_black(la)) finish += " ambient " + ctx.text.rgb(over_kd(m.ka));
            if (!is_black(m.ke)) finish += " emission " + ctx.text.rgb(over_kd(m.ke * ctx.options.exposure));
        }
    } else if (pass.ambient) {
        pigment = {1, 1, 1};
        if (!is_black(la)) finish += " ambient " + ctx.text.rgb(m.ka);
        if (!is_black(m.ke)) finish += " emission " + ctx.text.rgb(m.ke * ctx.options.exposure);
    }
    if (pass.specular && has_lights) {
        const double amount = (pass.channel >= 0 ? m.ks[pass.channel] : m.ks.r) * pass.spec_scale;
        if (amount != 0) {
            if (m.model == SpecularModel::phong) {
                // phong = amount * max(R.l, 0)^phong_size, the model's (r.v)^alpha (docs/povray.md).
                finish += " phong " + ctx.text.number(amount) + " phong_size " + ctx.text.number(m.shininess);
            } else {
                finish += " specular " + ctx.text.number(amount) + " roughness " + ctx.text.number(povray_roughness(m.shininess));
            }
        }
    }
    if (!finish.empty() && finish[0] == ' ') finish.erase(0, 1);
    std::string s = "texture { pigment { " + ctx.text.rgb(pigment) + " }";
    if (!finish.empty()) s += " finish { " + finish + " }";
    return s + " }";
}

void append_mesh(std::ostream& s, const WorldMesh& mesh, bool smooth, const std::string& texture,
                 Context& ctx) {
    // Back-face culling for one-sided scenes: POV-Ray has none, so the triangles the rasteriser
    // would cull from this camera are left out (front-facing: (p0 - eye).face_normal < 0).
    std::vector<std::array<uint32_t, 3>> tris;
    const CameraFrame f = camera_frame(ctx.scene.camera);
    const bool ortho = std::holds_alternative<OrthographicCamera>(ctx.scene.camera.projection);
    for (const auto& t : mesh.triangles) {
        if (!ctx.scene.two_sided) {
            const Vec3d p0 = cast<double>(mesh.positions[t[0]]);
            const Vec3d n = cross(cast<double>(mesh.positions[t[1]]) - p0, cast<double>(mesh.positions[t[2]]) - p0);
            const Vec3d view = ortho ? f.forward : p0 - f.eye;
            if (!(dot(view, n) < 0)) continue;
        }
        tris.push_back(t);
    }
    if (tris.empty()) return;
    // Written to the stream line by line, never built as one string: a 4096 x 4096 sphere is a
    // 2.4 GB file, and building it in memory took 7.9 GB (docs/cli.md, "Limits").
    s << "mesh2 {\n  vertex_vectors { " << mesh.positions.size();
    for (const Vec3& p : mesh.positions) s << ",\n    " << ctx.text.vecf(p);
    s << " }\n";
    if (smooth) {
        s << "  normal_vectors { " << mesh.normals.size();
        for (const Vec3& n : mesh.normals) s << ",\n    " << ctx.text.vecf(n);
        s << " }\n";
    }
    s << "  face_indices { " << tris.size();
    for (const auto& t : tris) s << ",\n    <" << t[0] << "," << t[1] << "," << t[2] << ">";
    s << " }\n  " << texture << "\n  no_shadow\n}\n";
}

std::string matrix_sdl(Context& ctx, const Mat4& m) {
    // POV-Ray's matrix acts on row vectors: <m00 m01 m02, m10 ..., translation> = our columns.
    std::string s = "matrix <";
    for (int col = 0; col < 4; ++col)
        for (int row = 0; row < 3; ++row) s += (col || row ? ", " : "") + ctx.text.number(m(row, col));
    return s + ">";
}

void write_sdl(std::ostream& out, Context& ctx, const PassSpec& pass, const std::string& header) {
    const Scene& scene = ctx.scene;
    std::string s = header;
    s += "#version 3.7;\n";
    const Rgbd la = la_total(scene) * ctx.options.exposure;
    // ambient_light: La_global + sum La_i when the pass carries ambient; 0 otherwise, because
    // POV-Ray's default finish has ambient 0.1. A pass with a black pigment needs neither.
    std::string global = "assumed_gamma 1.0";
    const bool black_pigment = pass.specular && !pass.diffuse && !pass.ambient && !pass.coverage;
    if (pass.ambient && !is_black(la)) global += " ambient_light " + ctx.text.rgb(la);
    else if (!black_pigment) global += " ambient_light 0";
    s += "global_settings { " + global + " }\n";
    s += camera_sdl(ctx);
    const std::string lights = pass.coverage ? std::string() : lights_sdl(ctx, pass);
    s += lights;
    const bool has_lights = !lights.empty();
    for (size_t oi = 0; oi < scene.objects.size(); ++oi) {
        const Object& o = scene.objects[oi];
        const Material& m = scene.materials[o.material];
        const std::string texture = texture_sdl(ctx, pass, m, has_lights, int(oi));
        s += "// object " + std::to_string(oi) + " \"" + sdl_comment_text(o.name) + "\", material \"" +
             sdl_comment_text(m.name) + "\"\n";
        if (ctx.options.analytic) {
            if (const auto* sph = std::get_if<Sphere>(&o.shape)) {
                // The texture after the matrix: in world space, so the coverage pass's depth
                // function reads world coordinates (the other passes' textures are uniform).
                s += "sphere { " + ctx.text.vec(sph->center) + ", " + ctx.text.number(sph->radius) + "\n  " + matrix_sdl(ctx, o.transform) +
                     "\n  " + texture + "\n  no_shadow\n}\n";
            } else {
                const Quad& q = std::get<Quad>(o.shape);
                const Vec3d w = cross(q.normal, q.u);
                const Vec3d hu = q.u * (0.5 * q.size[0]), hw = w * (0.5 * q.size[1]);
                const Vec3d corners[4] = {q.center - hu - hw, q.center + hu - hw, q.center + hu + hw, q.center - hu + hw};
                s += "polygon { 4";
                for (const Vec3d& c : corners) s += ", " + ctx.text.vec(transform_point(o.transform, c));
                s += "\n  " + texture + "\n  no_shadow\n}\n";
            }
            continue;
        }
        const bool smooth = scene.shading != ShadingMode::flat;
        out << s;
        s.clear();
        append_mesh(out, ctx.meshes[oi], smooth, texture, ctx);
    }
    out << s;
}

std::string build_sdl(Context& ctx, const PassSpec& pass, const std::string& header) {
    std::ostringstream s;
    write_sdl(s, ctx, pass, header);
    return std::move(s).str();
}

// Where the passes go: into PovrayPass::sdl (null), or each handed to this as it is made, its
// text written by the function it is given (export_scene_povray streams them to files).
using PassSink = std::function<Expected<bool>(size_t index, const PovrayPass& pass,
                                              const std::function<void(std::ostream&)>& write)>;

}  // namespace

namespace {

// Attenuation per light: the fade terms, and a note where they are not one exact term.
void fit_attenuations(Context& ctx, PovrayExport& out) {
    const Scene& scene = ctx.scene;
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        const Light& light = scene.lights[i];
        const Attenuation* k = attenuation_of(light);
        FadeMapping m;
        if (!is_attenuated(light)) {
            m.terms = {{1, 0, 0}};
        } else {
            const Range r = distance_range(*position_of(light), ctx.meshes);
            m = map_attenuation(*k, r.lo, r.hi);
            if (m.terms.size() > 1 || m.max_relative_error > 0) {
                std::string line = "light " + std::to_string(i) + " \"" + sdl_comment_text(light.name) +
                                   "\": attenuation 1/(" + format_shortest(k->a) + " + " + format_shortest(k->b) + " d + " +
                                   format_shortest(k->c) + " d^2): " + m.method;
                if (m.max_relative_error > 0)
                    line += "; largest relative error of the attenuation " + format_shortest(m.max_relative_error) +
                            " over distances [" + format_shortest(r.lo) + ", " + format_shortest(r.hi) + "]";
                out.notes.push_back(line);
            }
        }
        out.max_relative_error = std::max(out.max_relative_error, m.max_relative_error);
        ctx.fades.push_back(m);
        out.attenuation.push_back(std::move(m));
    }
}

// What the scene uses, and whether one POV-Ray file's lights and finishes can carry it.
struct SceneUse {
    std::vector<bool> used;  // per material: some object has it
    bool has_ambient = false, has_specular = false, ks_grey = true, ambient_fits = true;
    std::string ambient_reason, ks_reason, ls_reason;
    std::optional<double> ratio, inverse_ratio;  // Ls = ratio Ld, Ld = inverse_ratio Ls, for every light
    bool ls_fits = true, ld_fits = true;
};

// Materials: ambient the pigment cannot scale (kd_c = 0), highlights that are not grey.
void materials_use(const Scene& scene, SceneUse& u) {
    // The reasons' colours are finite: first_nonfinite refused the scene otherwise, so this
    // text counts nothing that the export's own count would miss.
    SdlText text;
    const Rgbd la = la_total(scene);
    for (size_t mi = 0; mi < scene.materials.size(); ++mi) {
        if (!u.used[mi]) continue;
        const Material& m = scene.materials[mi];
        const Rgbd amb = ambient_term(m, la);
        if (!is_black(amb)) u.has_ambient = true;
        for (int c = 0; c < 3; ++c)
            if (m.kd[c] == 0 && amb[c] != 0 && u.ambient_fits) {
                u.ambient_fits = false;
                u.ambient_reason = "material \"" + sdl_comment_text(m.name) + "\" has kd channel " + std::to_string(c) +
                                   " = 0 where ka La + ke is not";
            }
        if (!is_black(m.ks)) {
            u.has_specular = true;
            if (!is_grey(m.ks) && u.ks_grey) {
                u.ks_grey = false;
                u.ks_reason = "material \"" + sdl_comment_text(m.name) + "\" has ks " + text.rgb(m.ks) + ", not grey";
            }
        }
    }
}

// Lights: whether Ls is one common multiple of Ld (or Ld of Ls) over the pass's lights.
void lights_use(const Scene& scene, const PovrayOptions& options, SceneUse& u) {
    SdlText text;  // finite colours, as in materials_use
    bool any_ls = false;
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        if (options.light >= 0 && options.light != int(i)) continue;
        const LightColours& c = scene.lights[i].colours;
        if (!is_black(c.Ls)) any_ls = true;
        if (u.ld_fits) {
            auto q = common_ratio(c.Ls, c.Ld, u.inverse_ratio);
            if (q) u.inverse_ratio = q;
            else u.ld_fits = false;
        }
        auto r = common_ratio(c.Ld, c.Ls, u.ratio);
        if (!r) {
            if (u.ls_fits)
                u.ls_reason = "light \"" + sdl_comment_text(scene.lights[i].name) + "\" has Ls " + text.rgb(c.Ls) +
                              " not a common multiple of Ld " + text.rgb(c.Ld);
            u.ls_fits = false;
        } else {
            u.ratio = r;
        }
    }
    u.has_specular = u.has_specular && any_ls;
}

SceneUse scene_use(const Scene& scene, const PovrayOptions& options) {
    SceneUse u;
    u.used.assign(scene.materials.size(), false);
    for (const Object& o : scene.objects) u.used[o.material] = true;
    materials_use(scene, u);
    lights_use(scene, options, u);
    return u;
}

// The specular passes: one, or one per channel some used material's ks has.
void add_specular_passes(const Scene& scene, const PovrayOptions& options, const SceneUse& u, const std::string& prefix,
                         std::vector<PassSpec>& specs) {
    if (u.ks_grey) {
        specs.push_back({.name = prefix, .specular = true, .light = options.light});
        return;
    }
    const char* suffix[3] = {"_r", "_g", "_b"};
    for (int c = 0; c < 3; ++c) {
        bool any = false;
        for (size_t mi = 0; mi < scene.materials.size(); ++mi) any = any || (u.used[mi] && scene.materials[mi].ks[c] != 0);
        if (any) specs.push_back({.name = prefix + suffix[c], .specular = true, .channel = c, .light = options.light});
    }
}

// The whole image: a main pass, plus ambient and specular passes where it cannot carry them.
void plan_whole_image(const Scene& scene, const PovrayOptions& options, const SceneUse& u, PovrayPassPlan& plan) {
    const bool has_diffuse = true;  // the main pass always carries the diffuse term (maybe black)
    // One light colour C_i serves both terms when Ls_i = k Ld_i (C = Ld, highlight amount k ks)
    // or Ld_i = k Ls_i (C = Ls, diffuse amount k), k the same for every light.
    const bool by_ls = !u.ls_fits && u.ld_fits;
    const bool spec_in_main = u.has_specular && u.ks_grey && (u.ls_fits || u.ld_fits);
    const bool amb_in_main = u.has_ambient && u.ambient_fits;
    PassSpec main{.name = "main", .ambient = amb_in_main, .diffuse = has_diffuse, .specular = spec_in_main,
                  .spec_scale = u.ls_fits ? u.ratio.value_or(1) : 1, .light = options.light};
    if (spec_in_main && by_ls) main.colour_is_ls = true, main.diffuse_scale = u.inverse_ratio.value_or(1);
    plan.passes.push_back(main);
    if (u.has_ambient && !u.ambient_fits) {
        plan.notes.push_back("ambient: " + u.ambient_reason + "; POV-Ray's ambient and emission are scaled by the pigment, so "
                             "they are rendered in a separate pass \"ambient\" with a white pigment and summed: exact");
        plan.passes.push_back({.name = "ambient", .ambient = true});
    }
    if (u.has_specular && !spec_in_main) {
        if (!u.ks_grey)
            plan.notes.push_back("specular: " + u.ks_reason + "; POV-Ray's highlight is an amount times the light colour, so "
                                 "it is rendered in one pass per channel (amount ks_c, light colour Ls) and summed: exact");
        else
            plan.notes.push_back("specular: " + u.ls_reason + "; a POV-Ray light has one colour, so the highlights are rendered "
                                 "in a separate pass \"specular\" with the lights coloured Ls and summed: exact");
        add_specular_passes(scene, options, u, "specular", plan.passes);
    }
}

// Scene-wide notes about what POV-Ray does differently and cannot be decomposed.
void difference_notes(const Context& ctx, std::vector<std::string>& notes) {
    const Scene& scene = ctx.scene;
    if (scene.shading == ShadingMode::gouraud)
        notes.push_back("shading gouraud: POV-Ray interpolates normals per pixel (phong shading); not representable, the "
                        "difference is not bounded by the exporter (crossval compares against phongref's phong shading and "
                        "reports the gouraud difference separately)");
    if (scene.shading == ShadingMode::flat)
        notes.push_back("shading flat: POV-Ray lights every pixel of a facet with its face normal, phongref each face once at its "
                        "centroid; not representable, the difference is not bounded by the exporter (crossval compares against "
                        "phongref's per-pixel lit facets and reports the flat difference separately)");
    if (!scene.two_sided)
        notes.push_back("two_sided false: back-facing triangles left out (POV-Ray has no culling); POV-Ray still flips shading "
                        "normals that face away from the viewer, which differs at silhouette pixels only");
    const CameraFrame f = camera_frame(scene.camera);
    double zmin = 1e300, zmax = -1e300;
    for (const WorldMesh& m : ctx.meshes)
        for (const Vec3& p : m.positions) {
            const double z = dot(cast<double>(p) - f.eye, f.forward);
            zmin = std::min(zmin, z), zmax = std::max(zmax, z);
        }
    if (zmin < scene.camera.near || zmax > scene.camera.far)
        notes.push_back("camera: geometry reaches outside the near/far range [" + format_shortest(scene.camera.near) + ", " +
                        format_shortest(scene.camera.far) + "] (depths [" + format_shortest(zmin) + ", " + format_shortest(zmax) +
                        "]); POV-Ray does not clip, so the images differ where phongref clips");
    std::vector<bool> used(scene.materials.size(), false);
    for (const Object& o : scene.objects) used[o.material] = true;
    for (size_t mi = 0; mi < scene.materials.size(); ++mi)
        if (used[mi] && !is_black(scene.materials[mi].ks) && scene.materials[mi].shininess == 0)
            notes.push_back("material \"" + sdl_comment_text(scene.materials[mi].name) +
                            "\": shininess 0 written as phong_size 0 / roughness 1e300; POV-Ray gives 0 where the cosine is <= 0, "
                            "phongref 1 (pow(0, 0))");
}

// Header of pass pi's file: what it is, how to render it, what else to sum (and, in the first,
// every note).
std::string pass_header(const Scene& scene, const std::vector<PassSpec>& specs, size_t pi, const PovrayExport& out) {
    const PassSpec& p = specs[pi];
    std::string h = "// phongref export for POV-Ray 3.7, pass \"" + p.name + "\" (";
    std::string terms;
    if (p.coverage) terms += " coverage";
    if (p.ambient) terms += " ambient";
    if (p.diffuse) terms += " diffuse";
    if (p.specular) terms += " specular";
    h += terms.substr(terms.empty() ? 0 : 1);
    if (p.light >= 0) h += ", light " + std::to_string(p.light) + " only";
    if (p.channel >= 0) h += std::string(", channel ") + "RGB"[p.channel] + " only";
    h += ")\n";
    if (!scene.description.empty()) h += "// scene: " + sdl_comment_text(scene.description) + "\n";
    h += "// render: povray";
    for (const std::string& a : povray_arguments("<this file>", "<out>.png", out.width, out.height)) h += " " + a;
    h += "\n";
    if (pi == 0 && specs.size() > 1) {
        h += "// the image is the sum in linear light of this pass and, next to this file as <stem>.<pass>.pov:\n";
        for (size_t j = 1; j < specs.size(); ++j)
            h += "//   " + specs[j].name + (specs[j].channel >= 0 ? std::string(" (channel ") + "RGB"[specs[j].channel] + " only)" : "") + "\n";
    }
    if (pi == 0)
        for (const std::string& n : out.notes) h += "// note: " + n + "\n";
    return h;
}

// Each pass's SDL, into out.passes or through the sink; stops at the first pass that wrote a
// non-finite number (the count in ctx.text says so).
Expected<bool> emit_passes(Context& ctx, const std::vector<PassSpec>& specs, PovrayExport& out, const PassSink* sink) {
    for (size_t pi = 0; pi < specs.size(); ++pi) {
        const PassSpec& p = specs[pi];
        const std::string h = pass_header(ctx.scene, specs, pi, out);
        if (!sink) {
            out.passes.push_back({p.name, build_sdl(ctx, p, h), p.channel});
            continue;
        }
        out.passes.push_back({p.name, {}, p.channel});
        const long before = ctx.text.nonfinite;
        auto ok = (*sink)(pi, out.passes.back(), [&](std::ostream& os) { write_sdl(os, ctx, p, h); });
        if (!ok) return ok.error();
        if (ctx.text.nonfinite != before) break;  // reported by the caller, which drops what was written
    }
    return true;
}

}  // namespace

Expected<bool> check_povray_export(const Scene& scene, const PovrayOptions& options) {
    if (options.light < -1)
        return Error{"povray export: light " + std::to_string(options.light) + " is invalid (-1 for every light, else an index)"};
    if (options.light >= int(scene.lights.size()))
        return Error{"povray export: light " + std::to_string(options.light) + " out of range (scene has " +
                     std::to_string(scene.lights.size()) + ")"};
    if (!(options.exposure > 0) || !std::isfinite(options.exposure))
        return Error{"povray export: exposure must be positive and finite"};
    if (options.analytic) {
        if (scene.shading != ShadingMode::phong)
            return Error{"povray export: analytic mode needs phong shading (render_analytic's rule)"};
        for (const Object& o : scene.objects)
            if (!std::holds_alternative<Sphere>(o.shape) && !std::holds_alternative<Quad>(o.shape))
                return Error{"povray export: analytic mode supports only spheres and quads; object \"" + o.name +
                             "\" is neither"};
    }
    return true;
}

PovrayPassPlan plan_povray_passes(const Scene& scene, const PovrayOptions& options) {
    const SceneUse u = scene_use(scene, options);
    PovrayPassPlan plan;
    switch (options.terms) {
        case PovrayTerms::coverage: plan.passes.push_back({.name = "coverage", .coverage = true}); break;
        case PovrayTerms::ambient: plan.passes.push_back({.name = "ambient", .ambient = true}); break;
        case PovrayTerms::diffuse: plan.passes.push_back({.name = "diffuse", .diffuse = true, .light = options.light}); break;
        case PovrayTerms::specular:
            if (!u.ks_grey) plan.notes.push_back("specular: " + u.ks_reason + "; POV-Ray's highlight is an amount times the light colour, "
                                                 "so one pass per channel (amount ks_c, light colour Ls) renders it: exact");
            add_specular_passes(scene, options, u, "specular", plan.passes);
            break;
        case PovrayTerms::all: plan_whole_image(scene, options, u, plan); break;
    }
    return plan;
}

static Expected<PovrayExport> export_povray_to(const Scene& scene, const PovrayOptions& options, const PassSink* sink) {
    if (auto ok = check_povray_export(scene, options); !ok) return ok.error();
    Context ctx{scene, options, tessellate(scene), {}, {}, {}};
    if (const std::string bad = first_nonfinite(scene, ctx.meshes); !bad.empty())
        return Error{"povray export: " + bad + " is not finite"};
    ctx.bounds = scene_bounds(ctx.meshes);
    PovrayExport out;
    out.width = scene.camera.width;
    out.height = scene.camera.height;
    out.exposure = options.exposure;
    fit_attenuations(ctx, out);
    PovrayPassPlan plan = plan_povray_passes(scene, options);
    out.notes.insert(out.notes.end(), plan.notes.begin(), plan.notes.end());
    difference_notes(ctx, out.notes);
    if (auto ok = emit_passes(ctx, plan.passes, out, sink); !ok) return ok.error();
    // Whatever the checks above missed (a camera or light position, a colour times the exposure).
    if (ctx.text.nonfinite != 0)
        return Error{"povray export: " + std::to_string(ctx.text.nonfinite) +
                     " number(s) in the SDL would not be finite (a scene value or a value derived from it overflows)"};
    return out;
}

Expected<PovrayExport> export_povray(const Scene& scene, const PovrayOptions& options) {
    return export_povray_to(scene, options, nullptr);
}

Expected<PovrayExport> write_povray_files(const Scene& scene, const std::string& out_path, const PovrayOptions& options) {
    namespace fs = std::filesystem;
    const fs::path out(out_path);
    const fs::path dir = out.has_parent_path() ? out.parent_path() : fs::path(".");
    // Every pass's file or none: each is written to a temporary name and renamed only when all
    // are complete (a failing later pass used to leave the first .pov behind).
    OutputBatch batch;
    const PassSink sink = [&](size_t i, const PovrayPass& p, const std::function<void(std::ostream&)>& write) {
        const fs::path target = i == 0 ? out : dir / (out.stem().string() + "." + p.name + ".pov");
        return write_file_atomically(target.string(), [&](const std::string& temp, std::string& cause) {
            std::ofstream f(temp, std::ios::binary);
            if (f) write(f);
            f.close();
            if (!f) cause = std::string("cannot write") + (errno ? std::string(": ") + std::strerror(errno) : "");
            return bool(f);
        });
    };
    auto exported = export_povray_to(scene, options, &sink);
    if (!exported) return exported.error();
    if (auto ok = batch.commit(); !ok) return ok.error();
    return exported;
}

Expected<bool> export_scene_povray(const Scene& scene, const std::string& out_path, const PovrayOptions& options) {
    auto written = write_povray_files(scene, out_path, options);
    if (!written) return written.error();
    return true;
}

}  // namespace phongref
