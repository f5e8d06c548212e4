// The analytic reference: the model of docs/shading.md evaluated in double precision on the
// exact spheres and planes, one ray through each sample position the rasteriser uses. It is
// the yardstick for tessellation and interpolation error, so it shares nothing with the
// rasteriser but the camera (scene/camera.h) and the formulas (shading/phong.h).
#include <chrono>
#include <cmath>
#include <optional>

#include "base/parallel.h"
#include "analytic/raycast.h"
#include "scene/camera.h"
#include "shading/phong.h"

namespace phongref {

namespace {

struct ExactSphere {
    Vec3d center;
    double radius;
};
// A parallelogram c + a e_u + b e_v, |a|, |b| <= 1/2, with unit normal n (the transformed
// rectangle of a Quad; any affine transform keeps it a parallelogram).
struct ExactQuad {
    Vec3d center, e_u, e_v, n;
};
struct ExactObject {
    std::variant<ExactSphere, ExactQuad> shape;
    int material;
};

struct Hit {
    double t = INFINITY;
    Vec3d p, n;  // geometric unit normal (outward)
    int material = -1;
};

// |t|^2 (d.d) + 2t (d.(o - c)) + |o - c|^2 - r^2 = 0, with unit d. The discriminant is formed
// as r^2 - |f - (f.d) d|^2, f = o - c: the squared distance from the centre to the ray's closest
// point, subtracted from r^2. The textbook b^2 - c subtracts two numbers of size |f|^2 and
// loses about log2(|f|^2 / r^2) bits (at |f| = 4e4, r = 1: 1.6e9, so 2e-7 of the discriminant
// and a normal off by as much: docs/stability.md's known_far_narrow_blinn5000). The roots are then q = -(b + sign(b)
// sqrt(disc)) and c / q, which avoids the cancellation of -b + sqrt(disc) at grazing hits.
// After E. Haines, J. Guenther, T. Akenine-Moller, "Precision Improvements for Ray/Sphere
// Intersection", Ray Tracing Gems (2019), chapter 7.
void intersect(const ExactSphere& s, const Ray& ray, double t_min, double t_max, int material, Hit& hit) {
    const Vec3d f = ray.origin - s.center;
    const double b = dot(ray.dir, f);
    const double c = dot(f, f) - s.radius * s.radius;
    const Vec3d closest = f - b * ray.dir;  // f minus its projection on d: centre to the ray, perpendicular
    const double disc = s.radius * s.radius - dot(closest, closest);
    if (disc < 0) return;
    const double q = -(b + std::copysign(std::sqrt(disc), b));
    double t0 = q, t1 = q != 0 ? c / q : -b;
    if (t0 > t1) std::swap(t0, t1);
    for (double t : {t0, t1}) {
        if (t >= t_min && t <= t_max && t < hit.t) {
            hit.t = t;
            hit.p = ray.origin + t * ray.dir;
            // Normalised rather than divided by r: p carries the rounding of o + t d (about
            // |o| 2^-53), which would leave |n| off 1 by as much over r.
            hit.n = normalize(hit.p - s.center);
            hit.material = material;
            return;
        }
    }
}

void intersect(const ExactQuad& q, const Ray& ray, double t_min, double t_max, int material, Hit& hit) {
    const double denom = dot(ray.dir, q.n);
    if (denom == 0) return;
    const double t = dot(q.center - ray.origin, q.n) / denom;
    if (!(t >= t_min && t <= t_max && t < hit.t)) return;
    const Vec3d p = ray.origin + t * ray.dir;
    // Coordinates in the (e_u, e_v) basis by the dual basis: a = (d . (e_v x n)) / (e_u . (e_v x n)).
    const Vec3d d = p - q.center;
    const Vec3d du = cross(q.e_v, q.n), dv = cross(q.n, q.e_u);
    const double a = dot(d, du) / dot(q.e_u, du), b = dot(d, dv) / dot(q.e_v, dv);
    if (std::abs(a) > 0.5 || std::abs(b) > 0.5) return;
    hit.t = t;
    hit.p = p;
    hit.n = q.n;
    hit.material = material;
}

Expected<std::vector<ExactObject>> exact_objects(const Scene& scene) {
    std::vector<ExactObject> out;
    for (size_t i = 0; i < scene.objects.size(); ++i) {
        const Object& o = scene.objects[i];
        const std::string where = "object " + std::to_string(i) + (o.name.empty() ? "" : " ('" + o.name + "')");
        if (const auto* s = std::get_if<Sphere>(&o.shape)) {
            // Only similarities keep a sphere a sphere: M^T M = s^2 I on the 3x3 block.
            const Mat4& m = o.transform;
            Vec3d col[3];
            for (int c = 0; c < 3; ++c) col[c] = {m(0, c), m(1, c), m(2, c)};
            const double s2 = dot(col[0], col[0]);
            const double tol = 1e-9 * s2;
            for (int a = 0; a < 3; ++a)
                for (int b = 0; b < 3; ++b)
                    if (std::abs(dot(col[a], col[b]) - (a == b ? s2 : 0.0)) > tol)
                        return Error{where + ": the analytic mode needs a sphere transform without shear or non-uniform scale"};
            out.push_back({ExactSphere{transform_point(m, s->center), s->radius * std::sqrt(s2)}, o.material});
        } else if (const auto* q = std::get_if<Quad>(&o.shape)) {
            const Vec3d v = cross(q->normal, q->u);
            ExactQuad e;
            e.center = transform_point(o.transform, q->center);
            e.e_u = transform_vector(o.transform, q->u * q->size[0]);
            e.e_v = transform_vector(o.transform, v * q->size[1]);
            e.n = normalize(transform_vector(normal_matrix(o.transform), q->normal));
            out.push_back({e, o.material});
        } else {
            return Error{where + ": the analytic mode ray-casts spheres and planes only; this object is a " +
                         (std::holds_alternative<Box>(o.shape) ? std::string("box") : std::string("mesh"))};
        }
    }
    return out;
}

}  // namespace

Expected<RenderResult> render_analytic(const Scene& scene, const RenderOptions& options) {
    const auto start = std::chrono::steady_clock::now();
    // The reference answers "what is right"; a mistaken image comes from the rasteriser only,
    // and ignoring the request would hand back a correct image labelled as a mistaken one.
    if (!options.mistakes.empty())
        return Error{"the analytic mode renders the model as specified; mistakes (--mistake) are options of the rasteriser only"};
    if (options.shading && *options.shading != ShadingMode::phong)
        return Error{"the analytic mode evaluates the model per sample (Phong shading); flat and Gouraud need a mesh"};
    auto objects = exact_objects(scene);
    if (!objects) return objects.error();
    const Camera& cam = scene.camera;
    const CameraFrame frame = camera_frame(cam);
    const int aa = std::max(1, options.aa);
    const bool passes = options.passes || options.per_light, per_light = options.per_light;
    const int w = cam.width, h = cam.height;
    const size_t lights = scene.lights.size();
    // ke + ka (La_global + sum La_i) per material, and kd Ld, ks Ls, att and spot per point
    // inside shade_light: every formula from shading/phong.h.
    const Rgbd La = la_total(scene);
    std::vector<Rgbd> ambient;
    for (const Material& m : scene.materials) ambient.push_back(ambient_term(m, La));

    RenderResult r;
    r.color = Image(w, h, 3);
    RenderPasses& p = r.passes;
    if (passes) {
        p.ambient = p.diffuse = p.specular = p.normal = Image(w, h, 3);
        p.depth = Image(w, h, 1, INFINITY);
        p.coverage = Image(w, h, 1);
        for (size_t L = 0; per_light && L < lights; ++L) {
            p.diffuse_light.emplace_back(w, h, 3);
            p.specular_light.emplace_back(w, h, 3);
            p.lambert_light.emplace_back(w, h, 1);
        }
    }
    const double inv_samples = 1.0 / double(aa * aa);
    parallel_for(h, resolve_thread_count(options.threads), [&](int y, int) {
        std::vector<double> lam(lights), dl(3 * lights), sl(3 * lights);
        for (int x = 0; x < w; ++x) {
            Rgbd color, amb, dif, spe;
            Vec3d normal;
            double depth = INFINITY, cover = 0;
            std::fill(lam.begin(), lam.end(), 0.0);
            std::fill(dl.begin(), dl.end(), 0.0);
            std::fill(sl.begin(), sl.end(), 0.0);
            for (int j = 0; j < aa; ++j)
                for (int i = 0; i < aa; ++i) {
                    const double sx = x + (i + 0.5) / aa, sy = y + (j + 0.5) / aa;
                    const Ray ray = primary_ray(cam, frame, sx, sy);
                    // Same depth range as the rasteriser's near and far clipping planes.
                    const double along = dot(ray.dir, frame.forward);
                    const double t_min = std::holds_alternative<PerspectiveCamera>(cam.projection) ? cam.near / along : cam.near;
                    const double t_max = std::holds_alternative<PerspectiveCamera>(cam.projection) ? cam.far / along : cam.far;
                    Hit hit;
                    for (const ExactObject& o : *objects) {
                        Hit candidate;
                        std::visit([&](const auto& s) { intersect(s, ray, t_min, t_max, o.material, candidate); }, o.shape);
                        if (candidate.material < 0 || candidate.t >= hit.t) continue;
                        if (!scene.two_sided && dot(candidate.n, ray.dir) > 0) continue;  // culled back face
                        hit = candidate;
                    }
                    if (hit.material < 0) continue;
                    const Material& m = scene.materials[hit.material];
                    SurfacePoint<double> sp{hit.p, hit.n, -ray.dir};
                    if (dot(sp.n, sp.v) < 0) sp.n = -sp.n;  // two-sided: face the viewer
                    const Rgbd a = ambient[hit.material];
                    Rgbd d, s;
                    for (size_t L = 0; L < lights; ++L) {
                        const LightTerms<double> t = shade_light(scene.lights[L], m, sp);
                        d += t.diffuse;
                        s += t.specular;
                        if (per_light) {
                            lam[L] += t.n_dot_l;
                            for (int c = 0; c < 3; ++c) {
                                dl[3 * L + c] += t.diffuse[c];
                                sl[3 * L + c] += t.specular[c];
                            }
                        }
                    }
                    color += a + d + s;
                    amb += a;
                    dif += d;
                    spe += s;
                    normal += sp.n;
                    cover += 1;
                    depth = std::min(depth, hit.t * along);
                }
            for (int c = 0; c < 3; ++c) r.color.at(x, y, c) = float(color[c] * inv_samples);
            if (!passes) continue;
            for (int c = 0; c < 3; ++c) {
                p.ambient.at(x, y, c) = float(amb[c] * inv_samples);
                p.diffuse.at(x, y, c) = float(dif[c] * inv_samples);
                p.specular.at(x, y, c) = float(spe[c] * inv_samples);
                p.normal.at(x, y, c) = float(normal[c] * inv_samples);
            }
            p.depth.at(x, y) = float(depth);
            p.coverage.at(x, y) = float(cover * inv_samples);
            for (size_t L = 0; per_light && L < lights; ++L) {
                p.lambert_light[L].at(x, y) = float(lam[L] * inv_samples);
                for (int c = 0; c < 3; ++c) {
                    p.diffuse_light[L].at(x, y, c) = float(dl[3 * L + c] * inv_samples);
                    p.specular_light[L].at(x, y, c) = float(sl[3 * L + c] * inv_samples);
                }
            }
        }
    });
    r.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
}

}  // namespace phongref
