#include "crossval/crossval.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "crossval/povray_runner.h"
#include "povray/povray_export.h"
#include "raster/render.h"
#include "scene/camera.h"
#include "scene/tessellate.h"

namespace phongref {

namespace fs = std::filesystem;

namespace {

// Silhouette margin: pixels within 1 px of a partly covered pixel are left out of the masked
// metrics. A silhouette pixel's single sample may hit the object in one renderer and miss in the
// other (same triangles, different intersection arithmetic), and its neighbours' normals come
// from the grazing end of the interpolation.
constexpr int kErodePx = 1;
// Highlights weaker than this share of phongref's strongest specular value are not compared:
// their sub-pixel fit is dominated by 16-bit quantisation (1.5e-5) and tessellation ripple.
constexpr double kHighlightMinPeakShare = 0.05;
// Two peaks closer than this are one highlight (and the check is about placement, not count).
constexpr int kHighlightSeparationPx = 6;
// Diffuse values below this are not used as the denominator of a relative deviation.
constexpr double kDiffuseFloor = 1e-4;
// A kink in 1/depth larger than this share of 1/depth marks a fold. A smooth sphere 1 unit in
// radius 4 units away, 100 px across, bends 1/depth by < 1e-3 per pixel away from its silhouette;
// a leg 0.2 units in front of a body 3.5 units away jumps it by ~5%.
constexpr double kDepthKink = 0.01;
// Brightest expected value after exposure (see the exports below).
constexpr double kExposurePeak = 0.5;

double luminance(const Image& im, int x, int y) {
    return 0.2126 * im.at(x, y, 0) + 0.7152 * im.at(x, y, 1) + 0.0722 * im.at(x, y, 2);
}

bool has_ambient(const Scene& s) {
    Rgbd la = s.ambient;
    for (const Light& l : s.lights) la += l.colours.La;
    for (const Object& o : s.objects) {
        const Material& m = s.materials[o.material];
        if (!is_black(m.ke) || !is_black(m.ka * la)) return true;
    }
    return false;
}
bool light_has(const Scene& s, bool specular) {
    for (const Light& l : s.lights)
        if (!is_black(specular ? l.colours.Ls : l.colours.Ld)) return true;
    return false;
}
bool material_has(const Scene& s, bool specular) {
    for (const Object& o : s.objects)
        if (!is_black(specular ? s.materials[o.material].ks : s.materials[o.material].kd)) return true;
    return false;
}

nlohmann::json metrics_json(const ImageMetrics& m) {
    nlohmann::json j;
    to_json(j, m);
    return j;
}

void fail(CrossvalReport& r, bool& flag, const std::string& what) {
    flag = false;
    r.failures.push_back(what);
}

std::string num(double v) {
    std::ostringstream s;
    s.precision(3);
    s << v;
    return s.str();
}

// Projected pixel bounds of one world mesh (vertices in front of the camera only).
bool projected_bounds(const Camera& cam, const WorldMesh& mesh, double& x0, double& y0, double& x1, double& y1) {
    const Mat4 pv = projection_matrix(cam) * view_matrix(cam);
    x0 = y0 = 1e300;
    x1 = y1 = -1e300;
    for (const Vec3& p : mesh.positions) {
        const Vec3d q = cast<double>(p);
        const double w = pv(3, 0) * q.x + pv(3, 1) * q.y + pv(3, 2) * q.z + pv(3, 3);
        if (!(w > 0)) continue;
        const Vec3d ndc = transform_point(pv, q);
        const double sx = (ndc.x + 1) * 0.5 * cam.width, sy = (1 - ndc.y) * 0.5 * cam.height;
        x0 = std::min(x0, sx), x1 = std::max(x1, sx), y0 = std::min(y0, sy), y1 = std::max(y1, sy);
    }
    x0 = std::max(x0, 0.0), y0 = std::max(y0, 0.0);
    x1 = std::min(x1, double(cam.width)), y1 = std::min(y1, double(cam.height));
    return x1 - x0 >= 3 && y1 - y0 >= 3;
}

// POV-Ray's and phongref's diffuse along one row or column of pixel centres, restricted to the
// masked pixels (the line runs across silhouettes, which the mask excludes).
LineProfile line_profile(const Image& pov, const Image& ref, const Image& mask, int object, bool row, double x0,
                         double y0, double x1, double y1) {
    LineProfile lp;
    lp.object = object;
    lp.orientation = row ? "row" : "column";
    std::vector<double> a, b;
    if (row) {
        const int y = std::clamp(int(std::floor(0.5 * (y0 + y1))), 0, ref.height() - 1);
        const int xa = std::clamp(int(std::floor(x0)), 0, ref.width() - 1), xb = std::clamp(int(std::ceil(x1)) - 1, 0, ref.width() - 1);
        lp.x0 = xa + 0.5, lp.x1 = xb + 0.5, lp.y0 = lp.y1 = y + 0.5;
        const int n = xb - xa + 1;
        const auto pa = sample_line(pov, -1, lp.x0, lp.y0, lp.x1, lp.y1, n), pb = sample_line(ref, -1, lp.x0, lp.y0, lp.x1, lp.y1, n);
        for (int i = 0; i < n; ++i)
            if (mask.at(xa + i, y) != 0) a.push_back(pa[i]), b.push_back(pb[i]);
    } else {
        const int x = std::clamp(int(std::floor(0.5 * (x0 + x1))), 0, ref.width() - 1);
        const int ya = std::clamp(int(std::floor(y0)), 0, ref.height() - 1), yb = std::clamp(int(std::ceil(y1)) - 1, 0, ref.height() - 1);
        lp.x0 = lp.x1 = x + 0.5, lp.y0 = ya + 0.5, lp.y1 = yb + 0.5;
        const int n = yb - ya + 1;
        const auto pa = sample_line(pov, -1, lp.x0, lp.y0, lp.x1, lp.y1, n), pb = sample_line(ref, -1, lp.x0, lp.y0, lp.x1, lp.y1, n);
        for (int i = 0; i < n; ++i)
            if (mask.at(x, ya + i) != 0) a.push_back(pa[i]), b.push_back(pb[i]);
    }
    if (!a.empty()) lp.deviation = compare_profiles(a, b, kFalloffCosFloor);
    return lp;
}

// POV-Ray cannot light once per face (flat) or per vertex (Gouraud); it lights every pixel. The
// comparison therefore runs against phongref rendering what POV-Ray can: flat -> the same facets
// with their face normal as every vertex normal, lit per pixel; Gouraud -> phong shading. The
// difference between phongref's own two renders is reported as the substitution's error.
std::optional<Scene> lit_per_pixel(const Scene& s, std::string& reason) {
    if (s.shading == ShadingMode::phong) return std::nullopt;
    Scene out = s;
    out.shading = ShadingMode::phong;
    if (s.shading == ShadingMode::gouraud) {
        reason = "gouraud shading: compared with phongref's phong shading of the same mesh";
        return out;
    }
    reason = "flat shading: compared with phongref's phong shading of the same facets with face normals";
    for (Object& o : out.objects) {
        const TriangleMesh tm = tessellate(o.shape);
        TriangleMesh facets;
        for (const auto& t : tm.triangles) {
            const Vec3d p0 = tm.positions[t[0]], p1 = tm.positions[t[1]], p2 = tm.positions[t[2]];
            const Vec3d c = cross(p1 - p0, p2 - p0);
            const double len = length(c);
            const Vec3d n = len > 0 ? c / len : Vec3d{0, 1, 0};  // degenerate faces cover no pixel
            const uint32_t base = uint32_t(facets.positions.size());
            for (const Vec3d& p : {p0, p1, p2}) facets.positions.push_back(p), facets.normals.push_back(n);
            facets.triangles.push_back({base, base + 1, base + 2});
        }
        o.shape = std::move(facets);
    }
    return out;
}

// 1 where the pixel and its 8 neighbours show the same object in POV-Ray's id pass: occlusion
// boundaries inside covered areas (a sphere in front of a plane) are silhouettes too.
Image same_object_mask(const Image& id_pass, int objects) {
    const int w = id_pass.width(), h = id_pass.height();
    Image ids(w, h, 1), mask(w, h, 1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) ids.at(x, y) = std::round(id_pass.at(x, y, 1) * (objects + 1));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            bool same = true;
            for (int dy = -1; dy <= 1 && same; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
                    if (ids.at(xx, yy) != ids.at(x, y)) same = false;
                }
            mask.at(x, y) = same ? 1.0f : 0.0f;
        }
    return mask;
}

// 1 where the inverse depth (linear in screen space on any plane) has no kink at the pixel or its
// neighbours: folds of one object in front of itself (a cow's leg over its body) are
// silhouettes as well, which neither the coverage nor the object id shows.
Image depth_edge_mask(const Image& depth) {
    const int w = depth.width(), h = depth.height();
    Image kink(w, h, 1), mask(w, h, 1, 1.0f);
    auto inv = [&](int x, int y) { return 1.0 / double(depth.at(x, y)); };  // 0 where empty (+inf)
    for (int y = 1; y + 1 < h; ++y)
        for (int x = 1; x + 1 < w; ++x) {
            const double c = inv(x, y);
            const double dx = std::abs(inv(x - 1, y) - 2 * c + inv(x + 1, y));
            const double dy = std::abs(inv(x, y - 1) - 2 * c + inv(x, y + 1));
            if (std::max(dx, dy) > kDepthKink * c) kink.at(x, y) = 1;
        }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx >= 0 && yy >= 0 && xx < w && yy < h && kink.at(xx, yy) != 0) mask.at(x, y) = 0;
                }
    return mask;
}

double max_value(const Image& im) {
    double m = 0;
    for (size_t i = 0; i < im.size(); ++i) m = std::max(m, double(im.data()[i]));
    return m;
}

}  // namespace

void apply_scene_thresholds(const CrossvalThresholds& t, const ThresholdFields& f) {
    const std::pair<const std::optional<double>*, double*> fields[] = {
        {&t.rmse, f.rmse},         {&t.max_abs, f.max_abs},           {&t.pixel_share, f.pixel_share},
        {&t.falloff_rel, f.falloff_rel}, {&t.highlight_px, f.highlight_px}, {&t.highlight_width_rel, f.highlight_width_rel}};
    for (const auto& [value, field] : fields)
        if (*value) *field = **value;
}

ResolvedThresholds resolve_thresholds(const CrossvalThresholds& t) {
    ResolvedThresholds r;
    apply_scene_thresholds(t, {&r.rmse, &r.max_abs, &r.pixel_share, &r.falloff_rel, &r.highlight_px, &r.highlight_width_rel});
    return r;
}

Expected<bool> check_crossval_input(const Scene& scene, const CrossvalOptions& options) {
    PovrayOptions po;
    po.analytic = options.analytic;
    po.terms = PovrayTerms::coverage;  // cheapest export that runs every validity check
    auto e = export_povray(scene, po);
    if (!e) return e.error();
    if (options.phongref_scene) {
        const Camera& a = scene.camera;
        const Camera& b = options.phongref_scene->camera;
        if (a.width != b.width || a.height != b.height)
            return Error{"crossval: the phongref scene's image size differs from the POV-Ray scene's"};
    }
    return true;
}

Expected<CrossvalReport> crossval_povray(const Scene& scene, const CrossvalOptions& options) {
    const auto t_start = std::chrono::steady_clock::now();
    if (auto ok = check_crossval_input(scene, options); !ok) return ok.error();
    const Scene& ref_scene = options.phongref_scene ? *options.phongref_scene : scene;
    CrossvalReport report;
    report.scene_label = options.scene_label;
    report.width = scene.camera.width;
    report.height = scene.camera.height;
    report.analytic = options.analytic;
    report.thresholds = resolve_thresholds(scene.crossval);
    const ResolvedThresholds& th = report.thresholds;

    // ---- phongref, with passes, lit per pixel as POV-Ray lights (lit_per_pixel).
    std::string substitute_reason;
    const std::optional<Scene> substitute = lit_per_pixel(ref_scene, substitute_reason);
    RenderOptions rop;
    rop.threads = options.threads;
    rop.passes = true;
    rop.per_light = true;
    RenderResult ref;
    const auto t_ref = std::chrono::steady_clock::now();
    if (options.analytic) {
        auto r = render_analytic(ref_scene, rop);
        if (!r) return r.error();
        ref = std::move(*r);
    } else {
        ref = render(substitute ? *substitute : ref_scene, rop);
    }
    report.phongref_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_ref).count();
    if (substitute && !options.analytic) {
        RenderOptions plain;
        plain.threads = options.threads;
        const RenderResult own = render(ref_scene, plain);
        auto m = compare_images(ref.color, own.color, th.pixel_threshold, nullptr);
        if (!m) return Error{"crossval: " + m.error().message};
        report.substitution = substitute_reason;
        report.substitution_metrics = *m;
    }

    // ---- Exports: the whole image as `phongref export` writes it, then term by term.
    struct Job {
        std::string name;
        PovrayOptions po;
    };
    std::vector<Job> jobs;
    jobs.push_back({"full", {options.analytic, PovrayTerms::all, -1}});
    jobs.push_back({"coverage", {options.analytic, PovrayTerms::coverage, -1}});
    const bool amb = has_ambient(scene), dif = light_has(scene, false) && material_has(scene, false),
               spe = light_has(scene, true) && material_has(scene, true);
    if (amb) jobs.push_back({"ambient", {options.analytic, PovrayTerms::ambient, -1}});
    if (dif) jobs.push_back({"diffuse", {options.analytic, PovrayTerms::diffuse, -1}});
    if (spe) jobs.push_back({"specular", {options.analytic, PovrayTerms::specular, -1}});
    std::vector<int> diffuse_light_job(scene.lights.size(), -1);
    if (dif)
        for (size_t i = 0; i < scene.lights.size(); ++i) {
            if (is_black(scene.lights[i].colours.Ld)) continue;
            if (scene.lights.size() == 1) {
                diffuse_light_job[i] = -2;  // the diffuse pass itself
                continue;
            }
            diffuse_light_job[i] = int(jobs.size());
            jobs.push_back({"diffuse_light" + std::to_string(i), {options.analytic, PovrayTerms::diffuse, int(i)}});
        }
    // Exposure: phongref's brightest value of the same terms at half of the PNG's range, so that
    // a POV-Ray image up to twice as bright (a check that should fail) is still not clipped.
    auto reference_for = [&](const Job& j) -> const Image* {
        switch (j.po.terms) {
            case PovrayTerms::all: return &ref.color;
            case PovrayTerms::ambient: return &ref.passes.ambient;
            case PovrayTerms::diffuse:
                return j.po.light >= 0 && size_t(j.po.light) < ref.passes.diffuse_light.size() ? &ref.passes.diffuse_light[j.po.light]
                                                                                               : &ref.passes.diffuse;
            case PovrayTerms::specular: return &ref.passes.specular;
            case PovrayTerms::coverage: return nullptr;
        }
        return nullptr;
    };
    std::vector<PovrayExport> exports;
    std::vector<std::string> names;
    for (Job& j : jobs) {
        if (const Image* r = reference_for(j)) {
            const double peak = max_value(*r);
            if (peak > kExposurePeak) j.po.exposure = kExposurePeak / peak;
        }
        auto e = export_povray(scene, j.po);
        if (!e) return e.error();
        exports.push_back(std::move(*e));
        names.push_back(j.name);
        for (const PovrayPass& p : exports.back().passes) report.povray_passes.push_back(j.name + "." + p.name);
    }
    report.export_notes = exports[0].notes;
    report.export_max_relative_error = exports[0].max_relative_error;
    auto find_job = [&](const std::string& n) -> int {
        for (size_t i = 0; i < jobs.size(); ++i)
            if (jobs[i].name == n) return int(i);
        return -1;
    };

    // ---- POV-Ray (all passes in parallel, while nothing else runs: timings stay honest).
    PovrayRunOptions ro;
    ro.timeout_seconds = options.timeout_seconds;
    if (!options.out_dir.empty()) ro.work_dir = (fs::path(options.out_dir) / "povray").string();
    auto runs = run_povray_exports(exports, names, ro);
    if (!runs) return runs.error();
    report.povray_wall_seconds = runs->front().wall_seconds;
    for (size_t i = 0; i < runs->size(); ++i) {
        for (const auto& p : (*runs)[i].passes) report.povray_process_seconds += p.seconds;
        if (jobs[i].po.terms != PovrayTerms::coverage) report.povray_saturated_samples += (*runs)[i].saturated_samples;
    }
    if (report.povray_saturated_samples > 0)
        fail(report, report.whole_image_passed,
             "POV-Ray's output reached the PNG maximum in " + std::to_string(report.povray_saturated_samples) +
                 " samples (clipped even after exposure)");

    // ---- Mask from both renderers' coverage.
    const Image& cov_pov_rgb = (*runs)[find_job("coverage")].image;
    Image cov_pov(report.width, report.height, 1);
    for (int y = 0; y < report.height; ++y)
        for (int x = 0; x < report.width; ++x) cov_pov.at(x, y) = cov_pov_rgb.at(x, y, 0);
    Image mask = silhouette_mask(ref.passes.coverage, cov_pov, kErodePx);
    const Image same_object = same_object_mask(cov_pov_rgb, int(scene.objects.size()));
    const Image no_fold = depth_edge_mask(ref.passes.depth);
    for (size_t i = 0; i < mask.size(); ++i) mask.data()[i] *= same_object.data()[i] * no_fold.data()[i];
    for (int y = 0; y < report.height; ++y)
        for (int x = 0; x < report.width; ++x) {
            const bool a = ref.passes.coverage.at(x, y) >= kFullCoverage, b = cov_pov.at(x, y) >= kFullCoverage;
            report.coverage_disagreements += a != b;
            report.masked_pixels += mask.at(x, y) != 0;
        }
    // An empty mask leaves nothing to compare: black against black must not pass.
    const bool nothing_masked = report.masked_pixels == 0;
    if (nothing_masked) fail(report, report.whole_image_passed, "nothing to compare: no pixel inside the mask");

    // ---- Whole-image metrics per term.
    const Image zero(report.width, report.height, 3);
    auto term_image = [&](const std::string& n) -> const Image& {
        const int j = find_job(n);
        return j >= 0 ? (*runs)[j].image : zero;
    };
    struct TermPair {
        const char* name;
        const Image& pov;
        const Image& ref;
    };
    const TermPair pairs[] = {{"total", term_image("full"), ref.color},
                              {"ambient", term_image("ambient"), ref.passes.ambient},
                              {"diffuse", term_image("diffuse"), ref.passes.diffuse},
                              {"specular", term_image("specular"), ref.passes.specular}};
    for (const TermPair& p : pairs) {
        TermComparison tc;
        tc.term = p.name;
        auto u = compare_images(p.pov, p.ref, th.pixel_threshold, nullptr);
        if (!u) return Error{"crossval: " + u.error().message};
        tc.unmasked = *u;
        if (nothing_masked) {  // failed above, once; the unmasked figures stay for information
            tc.passed = false;
            report.terms.push_back(std::move(tc));
            continue;
        }
        auto m = compare_images(p.pov, p.ref, th.pixel_threshold, &mask);
        if (!m) return Error{"crossval: " + m.error().message};
        tc.masked = *m;
        if (tc.masked.rmse > th.rmse)
            tc.passed = false, report.failures.push_back(tc.term + ": rmse " + num(tc.masked.rmse) + " > " + num(th.rmse));
        if (tc.masked.max_abs > th.max_abs)
            tc.passed = false, report.failures.push_back(tc.term + ": max_abs " + num(tc.masked.max_abs) + " > " +
                                                         num(th.max_abs) + " at (" + std::to_string(tc.masked.worst_x) +
                                                         ", " + std::to_string(tc.masked.worst_y) + ")");
        if (tc.masked.share_over_threshold > th.pixel_share)
            tc.passed = false, report.failures.push_back(tc.term + ": share of pixels over " + num(th.pixel_threshold) +
                                                         " is " + num(tc.masked.share_over_threshold) + " > " + num(th.pixel_share));
        report.whole_image_passed = report.whole_image_passed && tc.passed;
        report.terms.push_back(std::move(tc));
    }

    // ---- Diffuse falloff, per light, over the whole per-light diffuse pass.
    // A light with a diffuse term that cannot be checked is recorded as not applicable (with the
    // reason). The diffuse term is lit when some light's diffuse, in either renderer, reaches
    // masked pixels at cos > kFalloffCosFloor; a lit term with no light checked fails the run
    // (nothing vouched for the falloff). Not lit: a light behind or grazing every surface.
    bool any_lit = false, any_falloff_checked = false;
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        if (diffuse_light_job[i] == -1) continue;  // no diffuse term from this light
        if (i >= ref.passes.lambert_light.size() || i >= ref.passes.diffuse_light.size()) {
            FalloffCheck na;
            na.light = int(i);
            na.applicable = false;
            na.reason = "phongref rendered no per-light diffuse pass for this light";
            report.falloff.push_back(na);
            any_lit = true;  // unknown: assume lit, so that this alone never passes
            continue;
        }
        const Image& pov = diffuse_light_job[i] == -2 ? term_image("diffuse") : (*runs)[diffuse_light_job[i]].image;
        const Image& ref_d = ref.passes.diffuse_light[i];
        const Image& cos = ref.passes.lambert_light[i];
        FalloffCheck fc;
        fc.light = int(i);
        Image normalised(report.width, report.height, 1);
        int lit = 0;  // masked pixels at cos > floor that either renderer lights
        for (int y = 0; y < report.height; ++y)
            for (int x = 0; x < report.width; ++x) {
                if (mask.at(x, y) == 0) continue;
                const double r = luminance(ref_d, x, y), c = cos.at(x, y);
                if (!(c > kFalloffCosFloor)) continue;
                const double p = luminance(pov, x, y);
                lit += r > kDiffuseFloor || p > kDiffuseFloor;
                if (!(r > kDiffuseFloor)) continue;
                normalised.at(x, y) = float(p * c / r);
                if (std::abs(p / r - 1) > fc.max_rel_deviation)
                    fc.max_rel_deviation = std::abs(p / r - 1), fc.worst_x = x, fc.worst_y = y;
                ++fc.samples;
            }
        any_lit = any_lit || lit > 0;
        if (fc.samples < 2) {
            fc.applicable = false;
            if (lit == 0)
                fc.reason = "the light reaches no masked pixel at cos > " + num(kFalloffCosFloor) + " (behind or grazing)";
            else
                fc.reason = "of " + std::to_string(lit) + " masked pixel(s) lit at cos > " + num(kFalloffCosFloor) + ", " +
                            std::to_string(fc.samples) + " have phongref's diffuse > " + num(kDiffuseFloor) + " (2 needed)";
            report.falloff.push_back(fc);
            continue;
        }
        any_falloff_checked = true;
        auto fit = fit_falloff(normalised, 0, cos, kFalloffCosFloor, &mask);
        if (fit) {
            fc.fit = *fit;
        } else {
            fc.passed = false;
            report.failures.push_back("falloff light " + std::to_string(i) + ": " + fit.error().message);
        }
        const std::string who = "falloff light " + std::to_string(i) + ": ";
        if (std::abs(fc.fit.scale - 1) > th.falloff_rel)
            fc.passed = false, report.failures.push_back(who + "scale " + num(fc.fit.scale) + ", expected 1 within " + num(th.falloff_rel));
        if (std::abs(fc.fit.exponent - 1) > th.falloff_rel)
            fc.passed = false, report.failures.push_back(who + "exponent " + num(fc.fit.exponent) + ", expected 1 within " + num(th.falloff_rel));
        if (fc.max_rel_deviation > th.falloff_rel)
            fc.passed = false, report.failures.push_back(who + "largest relative deviation " + num(fc.max_rel_deviation) + " > " + num(th.falloff_rel));
        report.falloff_passed = report.falloff_passed && fc.passed;
        report.falloff.push_back(fc);
    }
    if (any_lit && !any_falloff_checked)
        fail(report, report.falloff_passed,
             "falloff: the scene has a lit diffuse term but no light could be checked (see each light's reason)");
    // ---- Diffuse profiles along a row and a column through each object.
    if (dif) {
        const auto meshes = tessellate(ref_scene);
        for (size_t oi = 0; oi < meshes.size(); ++oi) {
            double x0, y0, x1, y1;
            if (!projected_bounds(ref_scene.camera, meshes[oi], x0, y0, x1, y1)) continue;
            for (bool row : {true, false}) {
                LineProfile lp = line_profile(term_image("diffuse"), ref.passes.diffuse, mask, int(oi), row, x0, y0, x1, y1);
                if (lp.deviation.samples_compared == 0) continue;
                report.line_max_rel_deviation = std::max(report.line_max_rel_deviation, lp.deviation.max_rel_deviation);
                report.lines.push_back(lp);
            }
        }
        if (report.lines.empty())
            report.lines_reason = nothing_masked ? "no pixel inside the mask"
                                                 : "no row or column through an object's centre has masked diffuse samples";
        if (report.line_max_rel_deviation > th.falloff_rel)
            fail(report, report.falloff_passed,
                 "falloff profiles: largest relative deviation " + num(report.line_max_rel_deviation) + " > " + num(th.falloff_rel));
    }

    // ---- Highlights on the specular pass.
    HighlightCheck& hc = report.highlights;
    if (spe) {
        const Image& pov = term_image("specular");
        double peak = 0, pov_peak = 0;
        for (int y = 0; y < report.height; ++y)
            for (int x = 0; x < report.width; ++x) {
                peak = std::max(peak, luminance(ref.passes.specular, x, y));
                pov_peak = std::max(pov_peak, luminance(pov, x, y));
            }
        // phongref's peak sets the threshold; if phongref shows no highlight at all, POV-Ray's does,
        // so that highlights only POV-Ray shows are still found (and fail the count check).
        if (!(peak > 0)) peak = pov_peak;
        hc.applicable = true;
        if (peak > 0) {
            const double min_peak = kHighlightMinPeakShare * peak;
            hc.phongref = find_highlights(ref.passes.specular, -1, min_peak, kHighlightSeparationPx);
            hc.povray = find_highlights(pov, -1, min_peak, kHighlightSeparationPx);
            hc.matches = match_highlights(hc.phongref, hc.povray);
            for (const HighlightMatch& m : hc.matches) {
                hc.max_distance_px = std::max(hc.max_distance_px, m.distance_px);
                hc.max_width_rel = std::max(hc.max_width_rel, std::isnan(m.width_rel_diff) ? INFINITY : std::abs(m.width_rel_diff));
            }
            // width_rel_diff is (phongref - povray) / povray from match_highlights(a = phongref, b = povray).
            if (hc.phongref.size() != hc.povray.size())
                fail(report, hc.passed, "highlights: phongref has " + std::to_string(hc.phongref.size()) + ", POV-Ray " +
                                            std::to_string(hc.povray.size()));
            if (hc.max_distance_px > th.highlight_px)
                fail(report, hc.passed, "highlights: centres " + num(hc.max_distance_px) + " px apart > " + num(th.highlight_px));
            if (hc.max_width_rel > th.highlight_width_rel)
                fail(report, hc.passed, "highlights: FWHM differs by " + num(hc.max_width_rel) + " > " + num(th.highlight_width_rel));
        }
        report.highlights_passed = hc.passed;
    }

    report.passed = report.whole_image_passed && report.falloff_passed && report.highlights_passed;

    // ---- Files.
    if (!options.out_dir.empty()) {
        const fs::path dir(options.out_dir);
        auto put = [&](const std::string& name, const Image& im) -> Expected<bool> {
            auto ok = write_image((dir / name).string(), im);
            if (!ok) return ok.error();
            report.files.push_back(name);
            return true;
        };
        if (auto ok = export_scene_povray(scene, (dir / "scene.pov").string(), {options.analytic, PovrayTerms::all, -1}); !ok)
            return ok.error();
        report.files.push_back("scene.pov");
        for (size_t i = 1; i < exports[0].passes.size(); ++i) report.files.push_back("scene." + exports[0].passes[i].name + ".pov");
        for (const TermPair& p : pairs) {
            if (std::string(p.name) != "total" && find_job(p.name) < 0) continue;
            if (auto ok = put(std::string("heat_") + p.name + ".png", heat_map(p.pov, p.ref, options.heat_scale)); !ok) return ok.error();
            if (auto ok = put(std::string("povray_") + p.name + ".exr", p.pov); !ok) return ok.error();
            if (auto ok = put(std::string("phongref_") + p.name + ".exr", p.ref); !ok) return ok.error();
        }
        report.files.push_back("report.json");
        report.total_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
        const std::string json = report_json(report);
        const fs::path tmp = dir / "report.json.tmp";
        {
            std::ofstream f(tmp, std::ios::binary);
            f << json;
            if (!f) return Error{(dir / "report.json").string() + ": cannot write"};
        }
        std::error_code ec;
        fs::rename(tmp, dir / "report.json", ec);
        if (ec) return Error{(dir / "report.json").string() + ": cannot write: " + ec.message()};
    }
    report.total_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    return report;
}

std::string report_json(const CrossvalReport& r) {
    using nlohmann::json;
    json j;
    j["format"] = "phongref-crossval-1";
    j["renderer"] = "povray";
    j["scene"] = r.scene_label;
    j["width"] = r.width;
    j["height"] = r.height;
    j["analytic"] = r.analytic;
    j["passed"] = r.passed;
    j["checks"] = {{"whole_image", r.whole_image_passed}, {"falloff", r.falloff_passed}, {"highlights", r.highlights_passed}};
    j["failures"] = r.failures;
    const ResolvedThresholds& t = r.thresholds;
    j["thresholds"] = {{"rmse", t.rmse},           {"max_abs", t.max_abs},
                       {"pixel_share", t.pixel_share}, {"pixel_threshold", t.pixel_threshold},
                       {"falloff_rel", t.falloff_rel}, {"highlight_px", t.highlight_px},
                       {"highlight_width_rel", t.highlight_width_rel}};
    j["export"] = {{"notes", r.export_notes}, {"max_relative_error", r.export_max_relative_error},
                   {"povray_passes", r.povray_passes}};
    j["mask"] = {{"erode_px", kErodePx}, {"masked_pixels", r.masked_pixels},
                 {"coverage_disagreements", r.coverage_disagreements}};
    j["povray_saturated_samples"] = r.povray_saturated_samples;
    if (!r.substitution.empty())
        j["substitution"] = {{"what", r.substitution}, {"metrics", metrics_json(r.substitution_metrics)}};
    json terms = json::array();
    for (const TermComparison& tc : r.terms)
        terms.push_back({{"term", tc.term}, {"passed", tc.passed}, {"masked", metrics_json(tc.masked)},
                         {"unmasked", metrics_json(tc.unmasked)}});
    j["terms"] = terms;
    json falloff = json::array();
    for (const FalloffCheck& f : r.falloff)
        falloff.push_back({{"light", f.light},
                           {"scale", f.fit.scale},
                           {"exponent", f.fit.exponent},
                           {"fit_max_rel_deviation", f.fit.max_rel_deviation},
                           {"fit_rms_rel_deviation", f.fit.rms_rel_deviation},
                           {"max_rel_deviation", f.max_rel_deviation},
                           {"samples", f.samples},
                           {"worst_pixel", {f.worst_x, f.worst_y}},
                           {"applicable", f.applicable},
                           {"reason", f.reason},
                           {"passed", f.passed}});
    json lines = json::array();
    for (const LineProfile& l : r.lines)
        lines.push_back({{"object", l.object},
                         {"orientation", l.orientation},
                         {"from", {l.x0, l.y0}},
                         {"to", {l.x1, l.y1}},
                         {"max_rel_deviation", l.deviation.max_rel_deviation},
                         {"worst_index", l.deviation.worst_index},
                         {"samples", l.deviation.samples_compared}});
    j["falloff"] = {{"lights", falloff}, {"lines", lines}, {"line_max_rel_deviation", r.line_max_rel_deviation},
                    {"lines_reason", r.lines_reason}, {"cos_floor", kFalloffCosFloor}};
    auto hl = [](const Highlight& h) {
        return json{{"x", h.x},           {"y", h.y},           {"peak", h.peak},
                    {"fwhm", h.fwhm},     {"fwhm_x", h.fwhm_x}, {"fwhm_y", h.fwhm_y},
                    {"pixels_above_half", h.pixels_above_half}, {"width_clipped", h.width_clipped}};
    };
    json hp = json::array(), hv = json::array(), hm = json::array();
    for (const Highlight& h : r.highlights.phongref) hp.push_back(hl(h));
    for (const Highlight& h : r.highlights.povray) hv.push_back(hl(h));
    for (const HighlightMatch& m : r.highlights.matches) {
        const bool paired = m.index_b >= 0;
        hm.push_back({{"phongref", m.index_a},
                      {"povray", m.index_b},
                      {"distance_px", paired ? json(m.distance_px) : json("inf")},
                      {"width_rel_diff", paired ? json(m.width_rel_diff) : json("nan")}});
    }
    j["highlights"] = {{"applicable", r.highlights.applicable},
                       {"phongref", hp},
                       {"povray", hv},
                       {"matches", hm},
                       {"max_distance_px", r.highlights.max_distance_px},
                       {"max_width_rel", std::isfinite(r.highlights.max_width_rel) ? json(r.highlights.max_width_rel) : json("inf")},
                       {"min_peak_share", kHighlightMinPeakShare},
                       {"passed", r.highlights.passed}};
    j["seconds"] = {{"phongref", r.phongref_seconds},
                    {"povray_wall", r.povray_wall_seconds},
                    {"povray_processes", r.povray_process_seconds},
                    {"total", r.total_seconds}};
    j["files"] = r.files;
    return j.dump(2) + "\n";
}

std::string report_summary(const CrossvalReport& r) {
    std::ostringstream s;
    s << "crossval povray" << (r.analytic ? " (analytic)" : "") << ": " << (r.scene_label.empty() ? "scene" : r.scene_label)
      << " " << r.width << "x" << r.height << ": " << (r.passed ? "PASS" : "FAIL") << "\n";
    for (const TermComparison& t : r.terms)
        s << "  " << t.term << ": rmse " << num(t.masked.rmse) << ", max abs " << num(t.masked.max_abs) << ", psnr "
          << num(t.masked.psnr) << " dB, over " << num(r.thresholds.pixel_threshold) << ": "
          << num(100 * t.masked.share_over_threshold) << "%" << (t.passed ? "" : "  FAIL") << "\n";
    for (const FalloffCheck& f : r.falloff)
        if (!f.applicable) s << "  falloff light " << f.light << ": not checked: " << f.reason << "\n";
        else s << "  falloff light " << f.light << ": cos law scale " << num(f.fit.scale) << ", exponent " << num(f.fit.exponent)
          << ", max rel dev " << num(f.max_rel_deviation) << " at (" << f.worst_x << ", " << f.worst_y << ")"
          << (f.passed ? "" : "  FAIL") << "\n";
    if (!r.lines.empty()) s << "  falloff profiles: " << r.lines.size() << " lines, max rel dev " << num(r.line_max_rel_deviation) << "\n";
    if (!r.lines_reason.empty()) s << "  falloff profiles: none: " << r.lines_reason << "\n";
    if (r.highlights.applicable)
        s << "  highlights: " << r.highlights.phongref.size() << " phongref / " << r.highlights.povray.size()
          << " POV-Ray, max distance " << num(r.highlights.max_distance_px) << " px, max FWHM diff "
          << num(r.highlights.max_width_rel) << (r.highlights.passed ? "" : "  FAIL") << "\n";
    for (const std::string& n : r.export_notes) s << "  note: " << n << "\n";
    if (!r.substitution.empty())
        s << "  substitution: " << r.substitution << " (rmse " << num(r.substitution_metrics.rmse) << ", max abs "
          << num(r.substitution_metrics.max_abs) << " from phongref's own image)\n";
    for (const std::string& f : r.failures) s << "  failed: " << f << "\n";
    s << "  time: phongref " << num(r.phongref_seconds) << " s, POV-Ray " << num(r.povray_wall_seconds) << " s wall ("
      << r.povray_passes.size() << " passes)\n";
    return s.str();
}

}  // namespace phongref
