#include "grade/fit.h"

#include <algorithm>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>

#include "base/format.h"
#include "masks/masks.h"
#include "raster/render.h"
#include "raster/shade_kernels.h"
#include "scene/camera.h"
#include "scene/tessellate.h"
#include "shading/phong.h"

namespace phongref {

const char* fit_group_name(FitGroup g) {
    switch (g) {
        case FitGroup::transfer: return "transfer";
        case FitGroup::shininess: return "shininess";
        case FitGroup::colours: return "colours";
        case FitGroup::attenuation: return "attenuation";
        case FitGroup::light_position: return "light-position";
    }
    return "?";
}

namespace {

// What a fit changes: which group, which light, from which mistakes.
struct Spec {
    FitGroup group;
    int light = -1;
    Mistakes start;
};

// The value a grader compares in: the 8-bit file's encoded value for PNG (quantisation is
// uniform there, so every residual has the same noise), the linear value for EXR.
// By a table of 2^14 + 1 points linearly interpolated: a trial encodes every sample, and
// srgb_encode's std::pow per value was most of a fit's time. The interpolation error is below
// h^2/8 max|f''| = 1.1e-6 (h = 2^-14, |f''| <= 2400 just above the curve's linear toe), far under
// the 8-bit step of 4e-3; the table (64 KiB) stays in the second-level cache.
float fast_srgb_encode(float v) {
    constexpr int kN = 1 << 14;
    static const std::vector<float> table = [] {
        std::vector<float> t(kN + 2);
        for (int i = 0; i <= kN + 1; ++i) t[size_t(i)] = srgb_encode(std::min(1.0f, float(i) / kN));
        return t;
    }();
    const float x = std::clamp(v, 0.0f, 1.0f) * kN;
    const int i = std::min(int(x), kN - 1);
    const float f = x - float(i);
    return table[size_t(i)] + f * (table[size_t(i) + 1] - table[size_t(i)]);
}

// A non-finite value is 0 (NaN, as GL writes it to a unorm), except +inf in an 8-bit file, which
// saturates (an EXR's infinity is never fitted: fit_image leaves such samples' fits out).
float encoded(float linear, Encoding e) {
    if (e == Encoding::srgb_png && linear == INFINITY) return 1;
    if (!std::isfinite(linear)) return 0;
    return e == Encoding::srgb_png ? fast_srgb_encode(linear) : linear;
}

// How many of the samples' values are not finite.
size_t infinite_samples(const Image& image, const std::vector<uint32_t>& px) {
    size_t n = 0;
    for (uint32_t p : px)
        for (size_t c = 0; c < 3; ++c) n += !std::isfinite(image.data()[3 * size_t(p) + c]);
    return n;
}

// The power law a student applies in place of the sRGB curve, as the grader reads the file back:
// the code c^(1/gamma) decoded as sRGB (PNG), or the value c^(1/gamma) itself (EXR).
float power_law_encoded(float linear, double gamma, Encoding e) {
    const float c = std::isfinite(linear) ? std::max(linear, 0.0f) : 0.0f;
    const float p = float(std::pow(double(e == Encoding::srgb_png ? std::min(c, 1.0f) : c), 1.0 / gamma));
    return p;
}
float power_law_linear(float linear, double gamma, Encoding e) {
    const float p = power_law_encoded(linear, gamma, e);
    return e == Encoding::srgb_png ? srgb_decode(p) : p;
}


// The scene and mistakes a trial renders. The colour scales fold into the material: the
// ambient term ke + ka La scales with ke and ka, the diffuse kd Ld with kd, the specular ks Ls
// with ks, so every light's Ld (Ls) is taken as scaled alike (the image cannot tell kd from Ld).
void apply(const Spec& s, const std::vector<double>& x, Scene& scene, Mistakes& m) {
    m = s.start;
    switch (s.group) {
        case FitGroup::transfer:
            m.remove(Mistake::gamma_missing).remove(Mistake::gamma_twice);
            break;
        case FitGroup::shininess:
            m.add(Mistake::shininess_scaled);
            m.shininess_factor = x[0];
            break;
        case FitGroup::colours:
            for (Material& mat : scene.materials)
                for (int c = 0; c < 3; ++c) {
                    mat.ke[c] *= x[size_t(c)];
                    mat.ka[c] *= x[size_t(c)];
                    mat.kd[c] *= x[size_t(3 + c)];
                    mat.ks[c] *= x[size_t(6 + c)];
                }
            break;
        case FitGroup::attenuation:
            if (Attenuation* a = attenuation_of(scene.lights[size_t(s.light)])) *a = {x[0], x[1], x[2]};
            break;
        case FitGroup::light_position:
            std::visit(
                [&](auto& k) {
                    using K = std::decay_t<decltype(k)>;
                    if constexpr (!std::is_same_v<K, DirectionalLight>) k.position = k.position + Vec3d{x[0], x[1], x[2]};
                },
                scene.lights[size_t(s.light)].kind);
            break;
    }
}

// The pixels a fit iterates on: every compared pixel where phongref's render has a specular
// term (the highlights, a small share of the image, and where shininess shows), then the others
// at an even stride up to kFitSamples. Chosen from the reference alone: a choice by the
// student's values (where they leave the band, say) would pick pixels by their quantisation
// error and bias the fit.
std::vector<uint32_t> pick_samples(const SceneReference& ref) {
    std::vector<uint32_t> highlight, rest;
    const Image& sp = ref.render.passes.specular;
    for (size_t p = 0; p < ref.compared.size(); ++p) {
        if (ref.compared.data()[p] == 0) continue;
        // 1e-3 linear: three 8-bit sRGB steps above black, a specular term the file can show.
        const bool lit = sp.size() && sp.data()[3 * p] + sp.data()[3 * p + 1] + sp.data()[3 * p + 2] > 1e-3f;
        (lit ? highlight : rest).push_back(uint32_t(p));
    }
    std::vector<uint32_t> out;
    auto take = [&](const std::vector<uint32_t>& from, size_t n) {
        if (from.empty() || n == 0) return;
        const double stride = std::max(1.0, double(from.size()) / double(n));
        for (double i = 0; i < double(from.size()); i += stride) out.push_back(from[size_t(i)]);
    };
    take(highlight, kFitSamples / 2);
    take(rest, size_t(kFitSamples) - out.size());
    std::sort(out.begin(), out.end());
    return out;
}

using Model = std::function<void(const std::vector<double>& x, std::vector<float>& out)>;

// Symmetric eigenvalues by cyclic Jacobi rotations (Golub and Van Loan, Matrix Computations,
// 4th ed., 8.5): the matrices here are at most 9 x 9.
std::vector<double> eigenvalues(std::vector<double> a, size_t n) {
    for (int sweep = 0; sweep < 50; ++sweep) {
        double off = 0;
        for (size_t i = 0; i < n; ++i)
            for (size_t j = i + 1; j < n; ++j) off += a[i * n + j] * a[i * n + j];
        if (off < 1e-30) break;
        for (size_t p = 0; p < n; ++p)
            for (size_t q = p + 1; q < n; ++q) {
                if (std::abs(a[p * n + q]) < 1e-300) continue;
                const double theta = (a[q * n + q] - a[p * n + p]) / (2 * a[p * n + q]);
                const double t = (theta >= 0 ? 1 : -1) / (std::abs(theta) + std::sqrt(theta * theta + 1));
                const double c = 1 / std::sqrt(t * t + 1), s = t * c;
                for (size_t k = 0; k < n; ++k) {
                    const double akp = a[k * n + p], akq = a[k * n + q];
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for (size_t k = 0; k < n; ++k) {
                    const double apk = a[p * n + k], aqk = a[q * n + k];
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
            }
    }
    std::vector<double> out(n);
    for (size_t i = 0; i < n; ++i) out[i] = a[i * n + i];
    return out;
}

// Solves a x = b (n x n, symmetric positive definite) by Cholesky; false when it is not.
bool cholesky_solve(std::vector<double> a, size_t n, std::vector<double>& b) {
    for (size_t j = 0; j < n; ++j) {
        double d = a[j * n + j];
        for (size_t k = 0; k < j; ++k) d -= a[j * n + k] * a[j * n + k];
        if (!(d > 0)) return false;
        a[j * n + j] = std::sqrt(d);
        for (size_t i = j + 1; i < n; ++i) {
            double s = a[i * n + j];
            for (size_t k = 0; k < j; ++k) s -= a[i * n + k] * a[j * n + k];
            a[i * n + j] = s / a[j * n + j];
        }
    }
    for (size_t i = 0; i < n; ++i) {
        double s = b[i];
        for (size_t k = 0; k < i; ++k) s -= a[i * n + k] * b[k];
        b[i] = s / a[i * n + i];
    }
    for (size_t i = n; i-- > 0;) {
        double s = b[i];
        for (size_t k = i + 1; k < n; ++k) s -= a[k * n + i] * b[k];
        b[i] = s / a[i * n + i];
    }
    return true;
}

struct Bounds {
    std::vector<double> lo, hi, step;  // step: the finite difference's
};

double cost_of(const std::vector<float>& model, const std::vector<float>& target, std::vector<double>* r = nullptr) {
    double s = 0;
    if (r) r->resize(model.size());
    for (size_t i = 0; i < model.size(); ++i) {
        const double d = double(model[i]) - double(target[i]);
        if (r) (*r)[i] = d;
        s += d * d;
    }
    return s;
}

// The Jacobian by forward differences (backward at an upper bound), column-major, m x k.
void jacobian(const Model& f, const std::vector<double>& x, const std::vector<float>& fx, const Bounds& b, std::vector<double>& J,
              int& trials) {
    const size_t k = x.size(), m = fx.size();
    J.assign(m * k, 0);
    std::vector<float> g;
    for (size_t j = 0; j < k; ++j) {
        std::vector<double> y = x;
        double h = b.step[j];
        if (y[j] + h > b.hi[j]) h = -h;
        y[j] += h;
        f(y, g);
        ++trials;
        for (size_t i = 0; i < m; ++i) J[j * m + i] = (double(g[i]) - double(fx[i])) / h;
    }
}

// The uncertainty at the solution over the parameters the image depends on (active): J (m x k,
// column-major), the residuals r and A = J^T J there.
void uncertainty(const std::vector<double>& J, const std::vector<double>& r, const std::vector<double>& A, const std::vector<bool>& active,
                 const std::vector<float>& target, Encoding enc, FitResult& out) {
    const size_t k = active.size(), m = target.size();
    std::vector<size_t> idx;
    for (size_t p = 0; p < k; ++p)
        if (active[p]) idx.push_back(p);
    const size_t n = idx.size();
    out.determined = false;
    for (FitParameter& p : out.parameters) p.determined = false;
    if (n == 0 || m <= n) return;
    std::vector<double> N(n * n);
    for (size_t i = 0; i < n; ++i)
        for (size_t j = 0; j < n; ++j)
            N[i * n + j] = A[idx[i] * k + idx[j]] / std::sqrt(A[idx[i] * k + idx[i]] * A[idx[j] * k + idx[j]]);
    const std::vector<double> ev = eigenvalues(N, n);
    if (*std::min_element(ev.begin(), ev.end()) < kMinEigenvalue) {
        if (out.note.empty()) out.note = "J^T J is ill-conditioned: the image cannot tell these values apart";
        return;
    }
    // The residuals are not independent: the student's 8-bit rounding error is a function of
    // the true value, the same over a smooth region of one colour, so m residuals do not average
    // it away and s^2 (J^T J)^-1 claims too much (a kd scale of 0.6 came out 0.60091 +- 0.00004,
    // 25 sigma off, because the flat ambient-only region's one rounding error set the ambient
    // scale and the diffuse scale followed it). The covariance is a sandwich A^-1 (S_r + S_q)
    // A^-1 over clusters g, the residuals of one channel and one code of the file (the values
    // that can share a rounding error): S_r = sum_g u_g u_g^T with u_g = J_g^T r_g, the
    // cluster-robust estimate of what the residuals show (Liang and Zeger 1986; Cameron and
    // Miller, "A Practitioner's Guide to Cluster-Robust Inference", J. Human Resources 50(2),
    // 2015), times G / (G - 1); and S_q = sum_g (q^2 / 3) w_g w_g^T with w_g = J_g^T 1, one
    // rounding error uniform in [-q, q] (q half the encoding's step) shared by the whole
    // cluster, which the residuals cannot show where a parameter fits that cluster exactly.
    double q = 0.5 / 255;
    if (enc == Encoding::linear_exr) {
        double mean = 0;
        for (float t : target) mean += std::abs(double(t));
        q = std::ldexp(mean / double(std::max<size_t>(m, 1)), -12);  // half of half-float's 2^-11, at the mean value
    }
    std::vector<uint32_t> key(m);
    for (size_t i = 0; i < m; ++i) {
        float t = target[i];
        uint32_t bits;
        std::memcpy(&bits, &t, sizeof bits);
        // PNG: the 8-bit code; EXR: sign, exponent and 10 mantissa bits, half-float's code.
        key[i] = uint32_t(i % 3) << 29 | (enc == Encoding::srgb_png ? uint32_t(std::lround(std::clamp(t, 0.0f, 1.0f) * 255)) : bits >> 13 & 0x1fffffff);
    }
    std::vector<size_t> order(m);
    for (size_t i = 0; i < m; ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](size_t x, size_t y) { return key[x] < key[y]; });
    std::vector<double> Sr(n * n, 0), Sq(n * n, 0), u(n), w(n);
    size_t groups = 0;
    for (size_t a0 = 0; a0 < m;) {
        size_t a1 = a0;
        std::fill(u.begin(), u.end(), 0.0);
        std::fill(w.begin(), w.end(), 0.0);
        for (; a1 < m && key[order[a1]] == key[order[a0]]; ++a1)
            for (size_t j = 0; j < n; ++j) {
                u[j] += J[idx[j] * m + order[a1]] * r[order[a1]];
                w[j] += J[idx[j] * m + order[a1]];
            }
        for (size_t i = 0; i < n; ++i)
            for (size_t j = 0; j < n; ++j) {
                Sr[i * n + j] += u[i] * u[j];
                Sq[i * n + j] += q * q / 3 * w[i] * w[j];
            }
        ++groups;
        a0 = a1;
    }
    std::vector<double> S(n * n);
    for (size_t i = 0; i < n * n; ++i) S[i] = Sr[i] * double(groups) / double(std::max<size_t>(groups - 1, 1)) + Sq[i];
    if (groups < 2) return;
    std::vector<double> Asub(n * n);
    for (size_t i = 0; i < n; ++i)
        for (size_t j = 0; j < n; ++j) Asub[i * n + j] = A[idx[i] * k + idx[j]];
    // A^-1 column by column, then the diagonal of A^-1 S A^-1.
    std::vector<double> Ainv(n * n);
    for (size_t i = 0; i < n; ++i) {
        std::vector<double> e(n, 0);
        e[i] = 1;
        if (!cholesky_solve(Asub, n, e)) return;
        for (size_t j = 0; j < n; ++j) Ainv[j * n + i] = e[j];
    }
    for (size_t i = 0; i < n; ++i) {
        double v = 0;
        for (size_t a1 = 0; a1 < n; ++a1)
            for (size_t b1 = 0; b1 < n; ++b1) v += Ainv[i * n + a1] * S[a1 * n + b1] * Ainv[b1 * n + i];
        out.parameters[idx[i]].sigma = std::sqrt(v);
        out.parameters[idx[i]].determined = true;
    }
    out.determined = true;
}

// Levenberg-Marquardt with Marquardt's scaling: (J^T J + lambda diag(J^T J)) d = -J^T r, lambda
// divided by 3 after a step that lowers the cost and multiplied by 4 after one that does not
// (Nocedal and Wright, ch. 10.3; Marquardt 1963). At the solution, the covariance: s^2 (J^T J)^-1 in
// the textbook, cluster-robust here (below).
void levenberg_marquardt(const Model& f, std::vector<double> x, const Bounds& b, const std::vector<float>& target, Encoding enc,
                         FitResult& out) {
    const size_t k = x.size(), m = target.size();
    std::vector<float> fx, ft;
    f(x, fx);
    ++out.trials;
    std::vector<double> r, J;
    double cost = cost_of(fx, target, &r);
    out.rms_start = std::sqrt(cost / double(std::max<size_t>(m, 1)));
    double lambda = 1e-3;
    std::vector<bool> active(k, true);
    std::vector<double> A(k * k), g(k);
    auto normal_equations = [&]() {
        jacobian(f, x, fx, b, J, out.trials);
        for (size_t p = 0; p < k; ++p) {
            g[p] = 0;
            for (size_t i = 0; i < m; ++i) g[p] += J[p * m + i] * r[i];
            for (size_t q = 0; q <= p; ++q) {
                double s = 0;
                for (size_t i = 0; i < m; ++i) s += J[p * m + i] * J[q * m + i];
                A[p * k + q] = A[q * k + p] = s;
            }
            // A parameter that moves no sampled value by a float step is not seen by the image.
            active[p] = A[p * k + p] > 1e-12 * double(m);
        }
    };
    for (out.iterations = 0; out.iterations < kMaxIterations; ++out.iterations) {
        normal_equations();
        std::vector<size_t> idx;
        for (size_t p = 0; p < k; ++p)
            if (active[p]) idx.push_back(p);
        if (idx.empty()) {
            out.converged = true;
            out.note = "the image does not depend on these values";
            break;
        }
        // At a minimum the residual is orthogonal to every column: the cosine below 1e-4.
        double worst_cos = 0;
        for (size_t p : idx) worst_cos = std::max(worst_cos, std::abs(g[p]) / std::sqrt(A[p * k + p] * std::max(cost, 1e-300)));
        if (worst_cos < 1e-4) {
            out.converged = true;
            break;
        }
        bool stepped = false, small = false;
        while (lambda < 1e8) {
            const size_t n = idx.size();
            std::vector<double> M(n * n), d(n);
            for (size_t i = 0; i < n; ++i) {
                d[i] = -g[idx[i]];
                for (size_t j = 0; j < n; ++j) M[i * n + j] = A[idx[i] * k + idx[j]];
                M[i * n + i] *= 1 + lambda;
            }
            if (!cholesky_solve(M, n, d)) {
                lambda *= 4;
                continue;
            }
            std::vector<double> y = x;
            double rel = 0;
            for (size_t i = 0; i < n; ++i) {
                const size_t p = idx[i];
                y[p] = std::clamp(x[p] + d[i], b.lo[p], b.hi[p]);
                rel = std::max(rel, std::abs(y[p] - x[p]) / b.step[p]);
            }
            f(y, ft);
            ++out.trials;
            std::vector<double> rt;
            const double ct = cost_of(ft, target, &rt);
            if (ct < cost) {
                small = (cost - ct) < 1e-10 * cost || rel < 1e-3;  // the step well under a finite-difference step
                x = y, fx = ft, r = rt, cost = ct;
                lambda = std::max(lambda / 3, 1e-9);
                stepped = true;
                break;
            }
            lambda *= 4;
        }
        // No step lowers the cost, down to 1e-8 of the Gauss-Newton step: the cost is at its
        // minimum to its own float precision (the quantised image is not smooth below an 8-bit
        // step, so the gradient test above need not hold there).
        if (!stepped) {
            out.converged = true;
            break;
        }
        if (small) {
            out.converged = true;
            normal_equations();
            break;
        }
    }
    if (!out.converged && out.note.empty()) out.note = "no convergence within " + std::to_string(kMaxIterations) + " iterations";
    out.rms = std::sqrt(cost / double(std::max<size_t>(m, 1)));
    for (size_t p = 0; p < k; ++p) out.parameters[p].value = x[p];
    uncertainty(J, r, A, active, target, enc, out);
}

// Gathers `image` (3 channels) at the samples, encoded.
void gather(const Image& image, const std::vector<uint32_t>& px, Encoding e, std::vector<float>& out) {
    out.resize(px.size() * 3);
    for (size_t i = 0; i < px.size(); ++i)
        for (int c = 0; c < 3; ++c) out[3 * i + size_t(c)] = encoded(image.data()[3 * size_t(px[i]) + size_t(c)], e);
}

// The compared samples' surface as the correct render's fragment stage lit them, for a re-shade
// that skips the geometry: material, world position, unit normal (facing the viewer) and view
// vector per sample, sorted by material. Only for Phong shading (lit per pixel at 1 sample)
// and mistakes that leave these inputs alone; re_shade checks itself against a render.
struct Surface {
    std::vector<uint32_t> sample;          // index into the samples, by material
    std::vector<int> begin;                // per material + 1: where its run starts in `sample`
    std::vector<float> px, py, pz, nx, ny, nz, vx, vy, vz;  // in `sample` order
};

constexpr uint32_t kInputMistakes = Mistakes::bit(Mistake::unnormalised_normal) | Mistakes::bit(Mistake::flat_normals) |
                                    Mistakes::bit(Mistake::fixed_view_vector) | Mistakes::bit(Mistake::light_in_view_space);

Surface capture_surface(const Scene& scene, const SceneReference& ref, const std::vector<uint32_t>& px) {
    Surface s;
    const Image ids = object_id_image(scene, 1);
    const CameraFrame f = camera_frame(scene.camera);
    const bool perspective = std::holds_alternative<PerspectiveCamera>(scene.camera.projection);
    std::vector<std::vector<uint32_t>> by(scene.materials.size());
    for (size_t i = 0; i < px.size(); ++i) {
        const int id = int(ids.data()[px[i]]);
        if (id <= 0 || !std::isfinite(ref.positions.data()[3 * size_t(px[i])])) continue;  // background: no light reaches it
        by[size_t(scene.objects[size_t(id - 1)].material)].push_back(uint32_t(i));
    }
    s.begin.push_back(0);
    for (const auto& list : by) {
        for (uint32_t i : list) {
            const size_t q = 3 * size_t(px[i]);
            const Vec3d p{ref.positions.data()[q], ref.positions.data()[q + 1], ref.positions.data()[q + 2]};
            const Vec3d v = perspective ? normalize(f.eye - p) : -f.forward;
            s.sample.push_back(i);
            s.px.push_back(float(p.x)); s.py.push_back(float(p.y)); s.pz.push_back(float(p.z));
            s.nx.push_back(ref.render.passes.normal.data()[q]);
            s.ny.push_back(ref.render.passes.normal.data()[q + 1]);
            s.nz.push_back(ref.render.passes.normal.data()[q + 2]);
            s.vx.push_back(float(v.x)); s.vy.push_back(float(v.y)); s.vz.push_back(float(v.z));
        }
        s.begin.push_back(int(s.sample.size()));
    }
    return s;
}

// The scene's colour at the samples, lit by the shading code's kernels (make_kernel_light,
// shade_batch) as render() lights a fragment, the ambient term as make_context forms it, and
// the output mistakes as render() applies them; background samples are 0, as render() leaves them.
void re_shade(const Scene& scene, const Mistakes& m, const Surface& s, size_t samples, Encoding e, std::vector<float>& out) {
    out.assign(samples * 3, encoded(0, e));
    const size_t n = s.sample.size();
    std::vector<float> d[3], sp[3], am[3];
    for (int c = 0; c < 3; ++c) d[c].assign(n, 0), sp[c].assign(n, 0), am[c].assign(n, 0);
    for (size_t mi = 0; mi < scene.materials.size(); ++mi) {
        const int b = s.begin[mi], cnt = s.begin[mi + 1] - b;
        if (cnt <= 0) continue;
        const Material& mat = scene.materials[mi];
        Rgbd La = scene.ambient;
        const PointBatch pts{s.px.data() + b, s.py.data() + b, s.pz.data() + b, s.nx.data() + b, s.ny.data() + b,
                             s.nz.data() + b, s.vx.data() + b, s.vy.data() + b, s.vz.data() + b};
        const TermOutput to{d[0].data() + b, d[1].data() + b, d[2].data() + b, sp[0].data() + b, sp[1].data() + b, sp[2].data() + b,
                            nullptr, am[0].data() + b, am[1].data() + b, am[2].data() + b};
        for (const Light& light : scene.lights) {
            const KernelLight k = make_kernel_light(light, mat, m);
            if (!k.attenuated_ambient) La += light.colours.La;
            if (k.contributes()) shade_batch(k, pts, cnt, to);
        }
        const Rgb a = cast<float>(ambient_term(mat, La));
        for (int j = b; j < b + cnt; ++j) {
            const size_t i = s.sample[size_t(j)];
            for (int c = 0; c < 3; ++c) {
                float v = a[c] + am[c][size_t(j)] + d[c][size_t(j)] + sp[c][size_t(j)];
                if (m.has(Mistake::gamma_missing) || m.has(Mistake::gamma_twice)) v = std::clamp(std::isnan(v) ? 0.0f : v, 0.0f, 1.0f);
                if (m.has(Mistake::gamma_missing)) v = srgb_decode(v);
                if (m.has(Mistake::gamma_twice)) v = srgb_encode(v);
                out[3 * i + size_t(c)] = encoded(v, e);
            }
        }
    }
}

struct Job {
    const AssignmentScene& scene;
    const SceneReference& ref;
    const std::vector<WorldMesh>& meshes;
    const std::vector<uint32_t>& px;
    const std::vector<float>& target;
    const Surface* surface;  // null: no re-shade (not Phong shading)
};

RenderOptions trial_options(const Mistakes& m) {
    RenderOptions o;
    o.threads = 1;  // images are fitted in parallel instead
    o.mistakes = m;
    return o;
}

// The colour and transfer groups need no render per trial: the image is linear in the terms'
// colours before the output curve, so a trial scales the start render's ambient, diffuse and
// specular passes (the shading code's own terms) and applies the curve.
// What a start's render gives every group of it: its terms at the samples (9 floats each:
// ambient, diffuse, specular, rgb) and its colour there, encoded. The correct start's is the
// reference's own render; a variant's is one render with passes.
struct StartRender {
    std::vector<float> terms, colour;
    bool rendered = false;
    size_t infinite = 0;  // values of the colour at the samples that are not finite (before encoding)
};

StartRender start_render(const Job& job, const Mistakes& m, RenderContext& context) {
    StartRender sr;
    RenderResult rr;
    const RenderResult* from = &job.ref.render;
    if (!m.empty() || !job.ref.render.passes.ambient.size()) {
        RenderOptions o = trial_options(m);
        o.passes = true;
        rr = render(job.scene.scene, job.meshes, o, context);
        from = &rr;
        sr.rendered = true;
    }
    const size_t s = job.px.size();
    sr.terms.resize(s * 9);
    for (size_t i = 0; i < s; ++i)
        for (int c = 0; c < 3; ++c) {
            const size_t at = 3 * size_t(job.px[i]) + size_t(c);
            sr.terms[9 * i + size_t(c)] = from->passes.ambient.data()[at];
            sr.terms[9 * i + 3 + size_t(c)] = from->passes.diffuse.data()[at];
            sr.terms[9 * i + 6 + size_t(c)] = from->passes.specular.data()[at];
        }
    gather(from->color, job.px, job.ref.encoding, sr.colour);
    sr.infinite = infinite_samples(from->color, job.px);
    return sr;
}

FitResult fit_from_passes(const Job& job, const Spec& spec, const std::string& start_label, const StartRender& sr) {
    FitResult fr;
    fr.group = spec.group;
    fr.start = start_label;
    fr.start_mistakes = spec.start;
    const size_t s = job.px.size();
    const std::vector<float>& terms = sr.terms;
    const Encoding e = job.ref.encoding;
    const bool missing = spec.start.has(Mistake::gamma_missing), twice = spec.start.has(Mistake::gamma_twice);
    Model f;
    Bounds b;
    if (spec.group == FitGroup::transfer) {
        fr.parameters = {{"gamma", NAN, NAN, NAN, false}};
        f = [&, e](const std::vector<double>& x, std::vector<float>& out) {
            out.resize(s * 3);
            for (size_t i = 0; i < s; ++i)
                for (size_t c = 0; c < 3; ++c) {
                    const float lin = terms[9 * i + c] + terms[9 * i + 3 + c] + terms[9 * i + 6 + c];
                    out[3 * i + c] = power_law_encoded(lin, x[0], e);
                }
        };
        b = {{0.2}, {5.0}, {1e-3}};
        levenberg_marquardt(f, {e == Encoding::srgb_png ? 2.2 : 1.0}, b, job.target, e, fr);
        return fr;
    }
    const char* names[9] = {"ambient red", "ambient green", "ambient blue", "diffuse red", "diffuse green",
                            "diffuse blue", "specular red", "specular green", "specular blue"};
    for (const char* n : names) fr.parameters.push_back({n, NAN, NAN, 1.0, false});
    f = [&, e, missing, twice](const std::vector<double>& x, std::vector<float>& out) {
        out.resize(s * 3);
        for (size_t i = 0; i < s; ++i)
            for (size_t c = 0; c < 3; ++c) {
                float v = float(x[c] * terms[9 * i + c] + x[3 + c] * terms[9 * i + 3 + c] + x[6 + c] * terms[9 * i + 6 + c]);
                // The start variant's output mistakes, as render() applies them (raster/render.cpp).
                if (missing || twice) v = std::clamp(std::isnan(v) ? 0.0f : v, 0.0f, 1.0f);
                if (missing) v = srgb_decode(v);
                if (twice) v = srgb_encode(v);
                out[3 * i + c] = encoded(v, e);
            }
    };
    b = {std::vector<double>(9, 0.0), std::vector<double>(9, 10.0), std::vector<double>(9, 1e-3)};
    levenberg_marquardt(f, std::vector<double>(9, 1.0), b, job.target, e, fr);
    return fr;
}

// The shininess factor's sigma raised to the floor GLSL's pow allows (glsl_pow_log_error): the
// residuals and the file's rounding cannot show a deterministic difference between the
// student's driver's pow and phongref's, which the fit then reads as a factor (a factor 4 fitted
// 3.99988 +- 0.000036 on an llvmpipe image: docs/grading.md, "Rates on shader submissions").
// J by a forward difference of the fit's step, dI from each material's specular scaled by
// 1 + 100 x the uniform bound (divided by 100 again: a change well above the re-shade's float
// rounding, in the image's linear range).
void apply_pow_floor(const Job& job, const Spec& spec, const Model& f, const Bounds& b, FitResult& fr) {
    const double x = fr.parameters[0].value, h = x + b.step[0] > b.hi[0] ? -b.step[0] : b.step[0];  // as jacobian() steps
    std::vector<float> at, stepped, scaled;
    f({x}, at);
    f({x + h}, stepped);
    Scene sc = job.scene.scene;
    Mistakes m;
    apply(spec, {x}, sc, m);
    constexpr double kScale = 100;
    for (Material& mat : sc.materials) mat.ks = mat.ks * (1 + kScale * glsl_pow_log_error(x * mat.shininess).uniform);
    re_shade(sc, m, *job.surface, job.px.size(), job.ref.encoding, scaled);
    fr.trials += 3;
    std::vector<double> J(at.size()), dI(at.size());
    for (size_t i = 0; i < at.size(); ++i) {
        J[i] = (double(stepped[i]) - double(at[i])) / h;
        dI[i] = (double(scaled[i]) - double(at[i])) / kScale;
    }
    const double floor = shininess_pow_floor(x, glsl_pow_log_error(1).exponent, J, dI);  // the exponent part: the same for every alpha
    fr.parameters[0].sigma = std::max(fr.parameters[0].sigma, floor);
}

// Shininess, attenuation and light position change the lighting: each trial is a render of a
// changed copy of the scene (the tessellation reused), so the lighting stays the shading code's.
FitResult fit_by_render(const Job& job, const Spec& spec, const std::string& start_label, const StartRender& sr) {
    FitResult fr;
    fr.group = spec.group;
    fr.light = spec.light;
    fr.start = start_label;
    fr.start_mistakes = spec.start;
    const Scene& base = job.scene.scene;
    // A re-shade of the samples where it gives what a render gives (to a tenth of an 8-bit step,
    // against float rounding of ~1e-6: the positions come from the depth pass, not the view ray).
    // Elsewhere (Gouraud or flat shading, a start whose mistake changes the surface inputs) each
    // trial would be a whole render, 20 to 40 ms at 512 x 512, and a fit some hundred of them:
    // more than the class benchmark's budget (docs/grading.md, "Fits"), so the group is not fitted.
    bool shade = false;
    if (job.surface && base.shading == ShadingMode::phong && (spec.start.set & kInputMistakes) == 0) {
        std::vector<float> a;
        re_shade(base, spec.start, *job.surface, job.px.size(), job.ref.encoding, a);
        double worst = 0;
        for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, double(std::abs(a[i] - sr.colour[i])));
        shade = worst < 0.1 / 255;
    }
    Model f = [&, shade](const std::vector<double>& x, std::vector<float>& out) {
        Scene sc = base;
        Mistakes m;
        apply(spec, x, sc, m);
        if (shade) {
            re_shade(sc, m, *job.surface, job.px.size(), job.ref.encoding, out);
        } else {
            out.assign(job.target.size(), 0.0f);  // never called: the group is not fitted without a re-shade
        }
    };
    Bounds b;
    std::vector<double> x0;
    if (spec.group == FitGroup::shininess) {
        x0 = {spec.start.has(Mistake::shininess_scaled) ? spec.start.shininess_factor : 1.0};
        fr.parameters = {{"shininess factor", NAN, NAN, 1.0, false}};
        b = {{0.01}, {100.0}, {1e-3 * x0[0]}};
    } else if (spec.group == FitGroup::attenuation) {
        const Attenuation a = *attenuation_of(base.lights[size_t(spec.light)]);
        x0 = {a.a, a.b, a.c};
        fr.parameters = {{"a", NAN, NAN, a.a, false}, {"b", NAN, NAN, a.b, false}, {"c", NAN, NAN, a.c, false}};
        const double scale = std::max({a.a, a.b, a.c, 1e-3});
        b = {{0, 0, 0}, {1e6, 1e6, 1e6}, {1e-3 * scale, 1e-3 * scale, 1e-3 * scale}};
        if (x0[0] == 0 && x0[1] == 0 && x0[2] == 0) x0[0] = 1;
    } else {
        x0 = {0, 0, 0};
        const Vec3d* at = position_of(base.lights[size_t(spec.light)]);
        const Vec3d p = at ? *at : Vec3d{0, 0, 0};
        fr.parameters = {{"x", NAN, NAN, p.x, false}, {"y", NAN, NAN, p.y, false}, {"z", NAN, NAN, p.z, false}};
        // A step of 1e-3 of the light's distance to the camera's target: a float change of the image.
        const double d = std::max(1e-3, length(p - base.camera.target));
        b = {{-1e6, -1e6, -1e6}, {1e6, 1e6, 1e6}, {1e-3 * d, 1e-3 * d, 1e-3 * d}};
    }
    if (!shade) {
        for (size_t i = 0; i < x0.size(); ++i) fr.parameters[i].value = x0[i] + (spec.group == FitGroup::light_position ? fr.parameters[i].asked : 0);
        fr.note = "not fitted: the scene cannot be re-shaded per sample (Gouraud or flat shading, or a start mistake that changes "
                  "the surface), and a render per trial costs more than a fit may";
        return fr;
    }
    levenberg_marquardt(f, x0, b, job.target, job.ref.encoding, fr);
    if (spec.group == FitGroup::shininess && fr.parameters[0].determined) apply_pow_floor(job, spec, f, b, fr);
    if (spec.group == FitGroup::light_position)
        for (FitParameter& p : fr.parameters) p.value += p.asked;  // an offset fitted, a position reported
    return fr;
}

// The 1-sample band of the fitted render (make_band, as the diagnosis ranks with), through the
// fitted output curve for a transfer fit.
Band fitted_band(const AssignmentScene& as, const FitResult& fr, Encoding e, RenderContext& context) {
    Spec spec{fr.group, fr.light, fr.start_mistakes};
    std::vector<double> x;
    for (const FitParameter& p : fr.parameters) x.push_back(p.value);
    if (fr.group == FitGroup::light_position)
        for (size_t i = 0; i < 3; ++i) x[i] -= fr.parameters[i].asked;
    Scene copy = as.scene;
    Mistakes m;
    apply(spec, x, copy, m);
    Image im = render(copy, trial_options(m), context).color;
    if (fr.group == FitGroup::transfer)
        for (size_t i = 0; i < im.size(); ++i) im.data()[i] = power_law_linear(im.data()[i], x[0], e);
    return make_band(im, e);
}

// A fitted value differs from the scene's when more than 3 sigma away (3 sigma: a 0.3% chance
// for a normal error). The transfer curve's sRGB has no gamma: any determined power law differs.
bool differs(const FitParameter& p) {
    if (!p.determined) return false;
    if (std::isnan(p.asked)) return true;
    return std::abs(p.value - p.asked) > 3 * p.sigma;
}
bool any_differs(const FitResult& fr) {
    return std::any_of(fr.parameters.begin(), fr.parameters.end(), differs);
}

}  // namespace

PowLogError glsl_pow_log_error(double alpha) {
    const double ulp = std::ldexp(1.0, -23);  // a float's ULP relative to its value, at most
    PowLogError e;
    // ln S' - ln S = ln 2 (y e_log + t e_mul) + exp2's relative error, t = y log2 x = log2 S:
    // e_log <= 2^-21 absolute in [0.5, 2] (uniform: ln 2 alpha 2^-21), else 3 ULP of log2 x
    // (3 ulp |ln S|, taken for every x: a bound); e_mul <= half an ULP (ulp / 2 |ln S|);
    // exp2: (3 + 2 |t|) ULP = 3 ulp + 2 ulp |ln S| / ln 2.
    e.uniform = std::log(2.0) * std::abs(alpha) * std::ldexp(1.0, -21) + 3 * ulp;
    e.exponent = 3 * ulp + ulp / 2 + 2 * ulp / std::log(2.0);
    return e;
}

double shininess_pow_floor(double factor, double exponent, const std::vector<double>& J, const std::vector<double>& dI) {
    double jj = 0, jd = 0;
    for (size_t i = 0; i < J.size() && i < dI.size(); ++i) jj += J[i] * J[i], jd += J[i] * dI[i];
    return std::abs(factor) * exponent + (jj > 0 ? std::abs(jd) / jj : 0.0);
}

// What every fit of a scene shares, formed once per scene: the samples, the tessellation, the
// samples' surface for the re-shade and the correct start's terms.
struct FitScene {
    const AssignmentScene* scene = nullptr;
    const SceneReference* ref = nullptr;
    std::vector<uint32_t> px;
    std::vector<WorldMesh> meshes;
    std::optional<Surface> surface;
    StartRender correct;
    int renders = 0;
};

std::shared_ptr<const FitScene> prepare_fit_scene(const AssignmentScene& scene, const SceneReference& ref) {
    auto fs = std::make_shared<FitScene>();
    fs->scene = &scene;
    fs->ref = &ref;
    fs->px = pick_samples(ref);
    fs->meshes = tessellate(scene.scene);
    if (scene.scene.shading == ShadingMode::phong) {
        fs->surface = capture_surface(scene.scene, ref, fs->px);
        ++fs->renders;  // the object ids
    }
    const std::vector<float> none;
    RenderContext context;
    fs->correct = start_render(Job{scene, ref, fs->meshes, fs->px, none, nullptr}, Mistakes{}, context);
    fs->renders += fs->correct.rendered;
    return fs;
}

FitReport fit_image(const AssignmentScene& scene, const SceneReference& ref, const Image& student, const Diagnosis* diagnosis,
                    double tolerance, double gross_tolerance) {
    return fit_image(*prepare_fit_scene(scene, ref), student, diagnosis, tolerance, gross_tolerance);
}

FitReport fit_image(const FitScene& fs, const Image& student, const Diagnosis* diagnosis, double tolerance, double gross_tolerance) {
    RenderContext context;
    return fit_image(fs, student, diagnosis, tolerance, gross_tolerance, context);
}

FitReport fit_image(const FitScene& fs, const Image& student, const Diagnosis* diagnosis, double tolerance, double gross_tolerance,
                    RenderContext& context) {
    // Thread CPU time: a fit runs on one thread, and on a loaded machine wall time says more about
    // the other processes than about the fit.
    auto cpu = [] {
        timespec t{};
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
        return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
    };
    const double t0 = cpu();
    const AssignmentScene& scene = *fs.scene;
    const SceneReference& ref = *fs.ref;
    const std::vector<uint32_t>& px = fs.px;
    FitReport report;
    report.tolerance = tolerance;
    report.gross_tolerance = gross_tolerance;
    // An infinite value has no residual a least-squares fit can take (inf - inf): read as 0 it
    // would be fitted as a value the image does not hold.
    if (const size_t inf = infinite_samples(student, px); inf > 0) {
        report.not_fitted = "your image is infinite at " + std::to_string(inf) + " of the " + std::to_string(3 * px.size()) +
                            " values the fits sample, and a least-squares fit needs finite values";
        report.seconds = cpu() - t0;
        return report;
    }
    std::vector<float> target;
    gather(student, px, ref.encoding, target);
    const Job job{scene, ref, fs.meshes, px, target, fs.surface ? &*fs.surface : nullptr};
    std::vector<std::pair<Mistakes, std::string>> starts = {{Mistakes{}, "correct"}};
    if (diagnosis && !diagnosis->best.empty()) starts.push_back({diagnosis->best_mistakes, diagnosis->best_label});
    bool specular = false;
    for (const Material& m : scene.scene.materials) specular = specular || m.ks.r > 0 || m.ks.g > 0 || m.ks.b > 0;
    for (const auto& [mistakes, label] : starts) {
        const StartRender sr = mistakes.empty() ? fs.correct : start_render(job, mistakes, context);
        report.renders += sr.rendered && !mistakes.empty();
        // An EXR render that is infinite at samples the image holds finite: no fitted number of it
        // can reach the image there, and its residuals would be read from 0 (encoded()).
        if (sr.infinite > 0 && ref.encoding == Encoding::linear_exr) {
            report.start_not_fitted = "the fits from " + label + " were not made: its render is infinite at " + std::to_string(sr.infinite) +
                                      " of the " + std::to_string(3 * px.size()) + " values the fits sample, where your image is finite";
            continue;
        }
        for (FitGroup g : {FitGroup::transfer, FitGroup::colours}) report.tried.push_back(fit_from_passes(job, {g, -1, mistakes}, label, sr));
        if (specular) report.tried.push_back(fit_by_render(job, {FitGroup::shininess, -1, mistakes}, label, sr));
        for (size_t l = 0; l < scene.scene.lights.size(); ++l) {
            if (std::holds_alternative<DirectionalLight>(scene.scene.lights[l].kind)) continue;
            for (FitGroup g : {FitGroup::attenuation, FitGroup::light_position})
                report.tried.push_back(fit_by_render(job, {g, int(l), mistakes}, label, sr));
        }
    }
    // The correct render's residual, for the relative margin.
    std::vector<float> correct;
    gather(ref.render.color, px, ref.encoding, correct);
    const double rms_correct = std::sqrt(cost_of(correct, target) / double(std::max<size_t>(target.size(), 1)));
    // The candidates, best residual first: converged, determined, saying something, and clearly
    // nearer the image than the correct render, by the diagnosis's relative margin (diagnose.h:
    // a correct image's quantisation lets every fit move a little, never by half).
    std::vector<size_t> order;
    for (size_t i = 0; i < report.tried.size(); ++i) {
        const FitResult& f = report.tried[i];
        if (f.converged && f.determined && any_differs(f) && (rms_correct + kErrorFloor) >= kClearMargin * (f.rms + kErrorFloor))
            order.push_back(i);
    }
    // The correct start's fits first: an image a wrong number alone explains needs no discrete
    // mistake besides (a kd scaled by 0.7 was also explained by attenuated-ambient with the ambient
    // scaled by 1.29, on a scene where the two look alike); each start's by residual.
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
        const bool ca = report.tried[a].start_mistakes.empty(), cb = report.tried[b].start_mistakes.empty();
        return ca != cb ? ca : report.tried[a].rms < report.tried[b].rms;
    });
    // At most two tests per start: further candidates fit worse and rarely explain what these cannot.
    std::vector<size_t> tests;
    for (size_t k = 0, from_correct = 0, from_variant = 0; k < order.size(); ++k) {
        size_t& n = report.tried[order[k]].start_mistakes.empty() ? from_correct : from_variant;
        if (n < 2) tests.push_back(order[k]), ++n;
    }
    order = tests;
    // The absolute test, in that order, each against the fitted render's 1-sample band: the
    // full band (tolerance_band) contains it, so a fit that passes there passes the diagnosis's
    // test too. The full band's 4 x 4 render costs 16 renders, per fitted scene (no two images
    // share one), so a fit that would pass only with its widening is not named: the test errs
    // towards naming nothing.
    for (size_t k = 0; k < order.size() && !report.named; ++k) {
        FitResult& fr = report.tried[order[k]];
        fr.share_tolerance = tolerance;
        const Band band = fitted_band(scene, fr, ref.encoding, context);
        ++fr.renders;
        fr.share_outside = outside_share(count_outside_band(student, band, ref.compared), ref.compared_pixels);
        fr.gross_pixels = count_gross(student, band, ref.unresolved, ref.compared, gross_tolerance).pixels;
        fr.explains = within_overall(fr.share_outside, tolerance) && fr.gross_pixels == 0;
        if (fr.explains) report.named = order[k];
    }
    for (const FitResult& fr : report.tried) report.renders += fr.renders;
    report.seconds = cpu() - t0;
    return report;
}

namespace {

// "19 +- 1": the uncertainty to two significant digits, the value to the same decimals.
std::string with_sigma(double v, double s) {
    int decimals = 0;
    if (s > 0 && std::isfinite(s)) decimals = std::clamp(1 - int(std::floor(std::log10(s))), 0, 6);
    char b[96];
    std::snprintf(b, sizeof b, "%.*f +- %.*f", decimals, v, decimals, s);
    return b;
}
std::string with_widths(double widths) {
    char b[64];
    std::snprintf(b, sizeof b, "more than %g band widths outside it", widths);
    return b;
}
std::string pct_of(double share) {
    char b[32];
    std::snprintf(b, sizeof b, "%.2f%%", 100 * share);
    return b;
}
std::string num(double v) { return format_figure(v, "%g"); }

}  // namespace

std::vector<std::string> fit_sentences(const FitReport& report, const Scene& scene) {
    std::vector<std::string> out;
    if (!report.not_fitted.empty()) out.push_back("Fit: none made: " + report.not_fitted + ".");
    if (report.tried.empty()) return out;
    if (!report.named) {
        // What the fits measured, named nothing: how many of each outcome.
        int diverged = 0, undetermined = 0, skipped = 0, unexplained = 0;
        for (const FitResult& f : report.tried) {
            if (f.iterations == 0 && !f.converged) ++skipped;
            else if (!f.converged) ++diverged;
            else if (!f.determined) ++undetermined;
            else ++unexplained;
        }
        out.push_back("Fit: no fitted value explains your image. Of " + std::to_string(report.tried.size()) +
                      " fits (output curve, shininess, term colours, attenuation, light position; from the correct scene" +
                      std::string(report.tried.back().start_mistakes.empty() ? "" : " and from the nearest mistake") + "), " +
                      std::to_string(diverged) + " did not converge, " + std::to_string(undetermined) +
                      " could not determine their values from this scene" +
                      (skipped ? ", " + std::to_string(skipped) + " could not be fitted on this scene" : std::string()) + " and " +
                      std::to_string(unexplained) +
                      " converged without explaining your image (a fit is named only when a value differs from the scene's by more "
                      "than 3 sigma, the fit is twice as near your image as the correct render, and the fitted render's tolerance "
                      "band holds your image on all but " + pct_of(report.tolerance) + " of the compared surface, with no pixel " +
                      with_widths(report.gross_tolerance) + ").");
        return out;
    }
    const FitResult& fr = report.tried[*report.named];
    // A shininess fit from the shininess-scaled variant replaces that variant's factor: no other mistake.
    const bool factor_only = fr.group == FitGroup::shininess && fr.start_mistakes.set == Mistakes::bit(Mistake::shininess_scaled);
    const std::string with = fr.start == "correct" || factor_only ? "" : " together with the mistake " + fr.start;
    const std::string share = " (the fitted render's tolerance band holds your image on all but " + pct_of(fr.share_outside) + " of the compared surface)";
    const auto& P = fr.parameters;
    switch (fr.group) {
        case FitGroup::transfer:
            out.push_back("Fit: your image matches a " + with_sigma(P[0].value, P[0].sigma) + " power law c^(1/gamma) as its output curve" +
                          with + ", not the " + std::string(fr.start_mistakes.empty() ? "sRGB curve" : "curve") +
                          " the assignment asks for" + share + ".");
            break;
        case FitGroup::shininess: {
            // One shininess asked by every specular material: the figure itself; else the factor.
            double alpha = NAN;
            bool same = true;
            for (const Material& m : scene.materials)
                if (m.ks.r > 0 || m.ks.g > 0 || m.ks.b > 0) {
                    if (std::isnan(alpha)) alpha = m.shininess;
                    same = same && m.shininess == alpha;
                }
            if (same && !std::isnan(alpha))
                out.push_back("Fit: your highlights match shininess " + with_sigma(P[0].value * alpha, P[0].sigma * alpha) +
                              " where the scene asks for " + num(alpha) + with + share + ".");
            else
                out.push_back("Fit: your highlights match every material's shininess times " + with_sigma(P[0].value, P[0].sigma) +
                              " where the scene asks for its own (times 1)" + with + share + ".");
            break;
        }
        case FitGroup::colours: {
            // What scales a term alike: the product's two colours always, and a light's attenuation
            // and spot factor where they hardly vary over the lit surface (a sphere far from its
            // light: an attenuation c x 1.5 was fitted as both terms x 0.79).
            const char* terms[3] = {"ambient term (ke + ka La)",
                                    "diffuse term (kd Ld; kd, Ld and a nearly constant attenuation scale it alike, so the image cannot "
                                    "tell which is off)",
                                    "specular term (ks Ls; ks, Ls and a nearly constant attenuation scale it alike, so the image cannot "
                                    "tell which is off)"};
            for (size_t t = 0; t < 3; ++t) {
                bool any = false;
                for (size_t c = 0; c < 3; ++c) any = any || differs(P[3 * t + c]);
                if (!any) continue;
                std::string s = std::string("Fit: your ") + terms[t] + " is";
                const char* ch[3] = {"red", "green", "blue"};
                for (size_t c = 0; c < 3; ++c)
                    s += std::string(c ? "," : "") + " " +
                         (P[3 * t + c].determined ? with_sigma(P[3 * t + c].value, P[3 * t + c].sigma) : std::string("not determined")) +
                         " in " + ch[c];
                out.push_back(s + " times the scene's, which asks for 1" + with + share + ".");
            }
            break;
        }
        case FitGroup::attenuation:
            out.push_back("Fit: light '" + scene.lights[size_t(fr.light)].name + "' falls off as 1 / (a + b d + c d^2) with a = " +
                          with_sigma(P[0].value, P[0].sigma) + ", b = " + with_sigma(P[1].value, P[1].sigma) + ", c = " +
                          with_sigma(P[2].value, P[2].sigma) + " where the scene asks for a = " + num(P[0].asked) + ", b = " +
                          num(P[1].asked) + ", c = " + num(P[2].asked) + with + share + ".");
            break;
        case FitGroup::light_position:
            out.push_back("Fit: your image is lit as if light '" + scene.lights[size_t(fr.light)].name + "' were at (" +
                          with_sigma(P[0].value, P[0].sigma) + ", " + with_sigma(P[1].value, P[1].sigma) + ", " +
                          with_sigma(P[2].value, P[2].sigma) + ") where the scene puts it at (" + num(P[0].asked) + ", " +
                          num(P[1].asked) + ", " + num(P[2].asked) + ")" + with + share + ".");
            break;
    }
    return out;
}

}  // namespace phongref
