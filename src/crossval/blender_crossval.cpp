#include "crossval/blender_crossval.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "blender/blender_export.h"
#include "crossval/blender_runner.h"
#include "crossval/crossval.h"
#include "raster/render.h"
#include "scene/camera.h"
#include "shading/phong.h"

namespace phongref {

BlenderThresholds with_scene_thresholds(BlenderThresholds t, const CrossvalThresholds& s) {
    apply_scene_thresholds(s, {&t.exact_rmse, &t.exact_max_abs, &t.exact_pixel_share, &t.falloff_rel, &t.highlight_px,
                               &t.highlight_width_rel});
    return t;
}

namespace fs = std::filesystem;

namespace {

// Highlights: local maxima above this share of the image's brightest specular value count (the
// Glossy lobe and Blinn-Phong differ in magnitude, so each image is measured against its own
// maximum); maxima closer than kHighlightSeparationPx are one highlight.
constexpr double kHighlightMinPeakShare = 0.25;
constexpr int kHighlightSeparationPx = 8;
// Silhouette margin left out of the whole-image comparison (as the POV-Ray comparison does).
constexpr int kErodePx = 1;
// Falloff ratio I_blender / I_phongref only where phongref's value is well above float noise.
constexpr double kFalloffMinValue = 1e-5;

// Where Cycles' Diffuse BSDF deliberately departs from the Lambert law of the shading normal, so
// the falloff check leaves the pixel out (docs/blender.md, "What Cycles changes"):
// - ensure_valid_reflection (Cycles kernel/closure/bsdf_util.h): with R = 2 (n.I) n - I, when
//   Ng.R < min(0.9 Ng.I, 0.01) the shading normal is bent towards Ng (grazing views of smooth
//   normals on coarse facets);
// - a light below the geometric face (Ng.l <= 0) is evaluated as transmission, which a Diffuse
//   BSDF does not have, however positive n.l is (the terminator of smooth normals on facets).
// Ng comes from Blender's geometric_normal pass (encoded (Ng + 1) / 2, turned to the viewer).
bool cycles_alters_lambert(const Scene& scene, int light, const CameraFrame& frame, const RenderResult& pr,
                           const Image& geometric_normal, int x, int y) {
    const Ray ray = primary_ray(scene.camera, frame, x + 0.5, y + 0.5);
    const Vec3d n{pr.passes.normal.at(x, y, 0), pr.passes.normal.at(x, y, 1), pr.passes.normal.at(x, y, 2)};
    Vec3d ng{2.0 * geometric_normal.at(x, y, 0) - 1.0, 2.0 * geometric_normal.at(x, y, 1) - 1.0,
             2.0 * geometric_normal.at(x, y, 2) - 1.0};
    ng = normalize(ng);
    const Vec3d i = -ray.dir;
    const Vec3d r = n * (2.0 * dot(n, i)) - i;
    if (dot(ng, r) < std::min(0.9 * dot(ng, i), 0.01)) return true;
    // Light direction at the visible point: p from the eye-space depth along the view axis.
    const double depth = pr.passes.depth.at(x, y);
    const Vec3d p = ray.origin + ray.dir * (depth / dot(ray.dir, frame.forward));
    const LightSample<double> ls = sample_light(scene.lights[size_t(light)], p);
    return dot(ng, ls.l) <= 0;
}

double luminance(const Image& im, int x, int y) {
    return 0.2126 * im.at(x, y, 0) + 0.7152 * im.at(x, y, 1) + 0.0722 * im.at(x, y, 2);
}

bool any(Rgbd c) { return c.r != 0 || c.g != 0 || c.b != 0; }

double max_of(const Image& im) {
    double m = 0;
    for (int y = 0; y < im.height(); ++y)
        for (int x = 0; x < im.width(); ++x) m = std::max(m, luminance(im, x, y));
    return m;
}

struct CasePlan {
    int exact_all = -1, coverage = -1, specular = -1, geometric_normal = -1, ambient = -1;
    std::vector<std::pair<int, int>> diffuse;  // (light, job index)
    std::vector<std::string> notes;
    double max_roughness = 0;
    bool specular_present = false;
};

std::string fixed_name(size_t i, const char* what) {
    char b[64];
    std::snprintf(b, sizeof b, "scene%03zu.%s", i, what);
    return b;
}

// The materials some object uses.
std::vector<bool> used_materials(const Scene& s) {
    std::vector<bool> used(s.materials.size(), false);
    for (const Object& o : s.objects)
        if (o.material >= 0 && size_t(o.material) < used.size()) used[size_t(o.material)] = true;
    return used;
}

void check_falloff(const Scene& scene, int light, const Image& blender, const Image& geometric_normal,
                   const RenderResult& pr, const Image& mask, const BlenderThresholds& t, BlenderCrossvalReport& rep) {
    BlenderFalloffCheck fc;
    fc.light = light;
    const Image& ip = pr.passes.diffuse_light[size_t(light)];
    const Image& cosine = pr.passes.lambert_light[size_t(light)];
    const int w = ip.width(), h = ip.height();
    Image ratio_cos(w, h, 1), fit_mask(w, h, 1);
    const CameraFrame frame = camera_frame(scene.camera);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double c = cosine.at(x, y);
            const double p = luminance(ip, x, y);
            if (mask.at(x, y) == 0 || !(c > kFalloffCosFloor) || !(p > kFalloffMinValue)) continue;
            if (cycles_alters_lambert(scene, light, frame, pr, geometric_normal, x, y)) {
                ++fc.excluded;
                continue;
            }
            const double ratio = luminance(blender, x, y) / p;
            ratio_cos.at(x, y) = float(ratio * c);
            fit_mask.at(x, y) = 1;
            const double dev = std::abs(ratio - 1);
            if (dev > fc.max_rel_deviation || fc.worst_x < 0) fc.max_rel_deviation = dev, fc.worst_x = x, fc.worst_y = y;
        }
    int lit = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) lit += fit_mask.at(x, y) != 0;
    char line[256];
    if (lit < 2) {  // nothing lit above the cosine floor (light behind, grazing light): nothing to fit
        fc.applicable = false;
        rep.falloff.push_back(fc);
        return;
    }
    auto fit = fit_falloff(ratio_cos, 0, cosine, kFalloffCosFloor, &fit_mask);
    if (!fit) {
        fc.passed = false;
        rep.failures.push_back("falloff light " + std::to_string(light) + ": " + fit.error().message);
    } else {
        fc.fit = *fit;
        fc.passed = std::abs(fc.fit.scale - 1) <= t.falloff_fit_rel && std::abs(fc.fit.exponent - 1) <= t.falloff_fit_rel &&
                    fc.max_rel_deviation <= t.falloff_rel;
        if (!fc.passed) {
            std::snprintf(line, sizeof line,
                          "falloff light %d: scale %.6g exponent %.6g (max |x - 1| %.3g), max relative deviation %.3g at "
                          "(%d, %d) (max %.3g)",
                          light, fc.fit.scale, fc.fit.exponent, t.falloff_fit_rel, fc.max_rel_deviation, fc.worst_x,
                          fc.worst_y, t.falloff_rel);
            rep.failures.push_back(line);
        }
    }
    rep.falloff_passed = rep.falloff_passed && fc.passed;
    rep.falloff.push_back(fc);
}

void check_highlights(const Image& blender, const RenderResult& pr, const BlenderThresholds& t, BlenderCrossvalReport& rep) {
    BlenderHighlightCheck& hc = rep.highlights;
    const double mp = max_of(pr.passes.specular), mb = max_of(blender);
    hc.phongref = find_highlights(pr.passes.specular, -1, kHighlightMinPeakShare * mp, kHighlightSeparationPx);
    hc.blender = find_highlights(blender, -1, kHighlightMinPeakShare * mb, kHighlightSeparationPx);
    hc.matches = match_highlights(hc.phongref, hc.blender);
    char line[256];
    if (hc.phongref.empty()) {
        hc.passed = false;
        rep.failures.push_back("highlights: phongref's specular pass has no highlight");
    }
    // Matching pairs each of phongref's highlights with a Blender one; a surplus Blender highlight
    // (a glint phongref does not have) is only caught by the counts.
    if (hc.blender.size() != hc.phongref.size()) {
        hc.passed = false;
        std::snprintf(line, sizeof line, "highlights: phongref has %zu, Blender %zu", hc.phongref.size(),
                      hc.blender.size());
        rep.failures.push_back(line);
    }
    for (const HighlightMatch& m : hc.matches) {
        hc.max_distance_px = std::max(hc.max_distance_px, m.distance_px);
        if (m.index_b >= 0) hc.max_width_rel = std::max(hc.max_width_rel, std::abs(m.width_rel_diff));
        const Highlight& a = hc.phongref[size_t(m.index_a)];
        if (m.index_b < 0) {
            hc.passed = false;
            std::snprintf(line, sizeof line, "highlight at (%.2f, %.2f): no Blender highlight", a.x, a.y);
            rep.failures.push_back(line);
            continue;
        }
        const Highlight& b = hc.blender[size_t(m.index_b)];
        if (m.distance_px > t.highlight_px || std::abs(m.width_rel_diff) > t.highlight_width_rel) {
            hc.passed = false;
            std::snprintf(line, sizeof line,
                          "highlight: phongref (%.2f, %.2f) fwhm %.3g, Blender (%.2f, %.2f) fwhm %.3g: distance %.3g px "
                          "(max %.3g), width %+.3g (max %.3g)",
                          a.x, a.y, a.fwhm, b.x, b.y, b.fwhm, m.distance_px, t.highlight_px, m.width_rel_diff,
                          t.highlight_width_rel);
            rep.failures.push_back(line);
        }
    }
    rep.highlights_passed = hc.passed;
}

}  // namespace

Expected<std::vector<BlenderCrossvalReport>> crossval_blender(const std::vector<BlenderCrossvalCase>& cases,
                                                              const BlenderCrossvalOptions& options) {
    BlenderBatch batch;
    std::vector<CasePlan> plans(cases.size());
    auto add_job = [&](const std::string& script, const char* pass, int light) {
        BlenderJob j;
        j.script = script;
        j.pass = pass;
        j.light = light;
        j.samples = options.samples;
        batch.jobs.push_back(j);
        return int(batch.jobs.size() - 1);
    };
    for (size_t i = 0; i < cases.size(); ++i) {
        const Scene& s = cases[i].scene;
        CasePlan& plan = plans[i];
        BlenderOptions eo;
        eo.mode = BlenderMode::exact;
        auto exact = export_blender(s, eo);
        if (!exact) return Error{cases[i].label + ": " + exact.error().message};
        plan.notes = exact->notes;
        batch.scripts.push_back({fixed_name(i, "exact"), std::move(exact->script)});
        plan.coverage = add_job(fixed_name(i, "exact"), "coverage", -1);
        if (options.exact) plan.exact_all = add_job(fixed_name(i, "exact"), "all", -1);
        if (!options.physical) continue;
        eo.mode = BlenderMode::physical;
        auto physical = export_blender(s, eo);
        if (!physical) return Error{cases[i].label + ": " + physical.error().message};
        for (const std::string& n : physical->notes)
            if (std::find(plan.notes.begin(), plan.notes.end(), n) == plan.notes.end()) plan.notes.push_back(n);
        batch.scripts.push_back({fixed_name(i, "physical"), std::move(physical->script)});
        const std::vector<bool> used = used_materials(s);
        bool kd = false, ks = false;
        for (size_t m = 0; m < s.materials.size(); ++m) {
            if (!used[m]) continue;
            kd = kd || any(s.materials[m].kd);
            if (any(s.materials[m].ks)) {
                ks = true;
                plan.max_roughness = std::max(plan.max_roughness, blender_glossy_roughness(s.materials[m]));
            }
        }
        bool ls = false;
        if (kd) plan.geometric_normal = add_job(fixed_name(i, "physical"), "geometric_normal", -1);
        bool ambient = false;
        for (size_t m = 0; m < s.materials.size(); ++m) ambient = ambient || (used[m] && any(ambient_term(s, s.materials[m])));
        if (ambient) plan.ambient = add_job(fixed_name(i, "physical"), "ambient", -1);
        for (size_t l = 0; l < s.lights.size(); ++l) {
            if (kd && any(s.lights[l].colours.Ld))
                plan.diffuse.push_back({int(l), add_job(fixed_name(i, "physical"), "diffuse", int(l))});
            ls = ls || any(s.lights[l].colours.Ls);
        }
        plan.specular_present = ks && ls;
        if (plan.specular_present && plan.max_roughness <= kMaxHighlightRoughness)
            plan.specular = add_job(fixed_name(i, "physical"), "specular", -1);
    }
    BlenderRunOptions ro;
    ro.timeout_seconds = options.timeout_seconds;
    ro.threads = options.threads;
    if (!options.out_dir.empty()) ro.work_dir = options.out_dir;
    auto run = run_blender_batch(batch, ro);
    if (!run) return run.error();

    std::vector<BlenderCrossvalReport> reports;
    for (size_t i = 0; i < cases.size(); ++i) {
        const CasePlan& plan = plans[i];
        BlenderCrossvalReport rep;
        rep.scene_label = cases[i].label;
        rep.thresholds = with_scene_thresholds(options.thresholds, cases[i].scene.crossval);
        rep.export_notes = plan.notes;
        rep.blender_wall_seconds = run->wall_seconds;
        const Scene& ps = cases[i].phongref_scene ? *cases[i].phongref_scene : cases[i].scene;
        rep.width = ps.camera.width;
        rep.height = ps.camera.height;
        RenderOptions po;
        po.passes = true;
        po.per_light = true;
        po.threads = options.threads;
        po.shading = ShadingMode::phong;  // Cycles shades per pixel (export note for flat/gouraud)
        const RenderResult pr = render(ps, po);
        rep.phongref_seconds = pr.stats.seconds;
        auto job = [&](int index) -> const BlenderJobResult& { return run->jobs[size_t(index)]; };
        for (int index : {plan.coverage, plan.exact_all, plan.specular, plan.geometric_normal, plan.ambient})
            if (index >= 0) rep.blender_job_seconds += job(index).seconds;
        for (const auto& d : plan.diffuse) rep.blender_job_seconds += job(d.second).seconds;
        const Image& blender_coverage = job(plan.coverage).image;
        if (!same_shape(blender_coverage, pr.color)) {
            rep.passed = false;
            rep.failures.push_back("Blender's image is " + std::to_string(blender_coverage.width()) + "x" +
                                   std::to_string(blender_coverage.height()) + ", phongref's " +
                                   std::to_string(pr.color.width()) + "x" + std::to_string(pr.color.height()));
            reports.push_back(std::move(rep));
            continue;
        }
        Image mask = silhouette_mask(pr.passes.coverage, blender_coverage, kErodePx);
        // Occlusion boundaries (another object within kErodePx in Blender's object-index image)
        // are silhouettes too: where two surfaces touch, which one a pixel centre sees is decided
        // by float rounding of depth in either renderer.
        const int w = mask.width(), h = mask.height();
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const float id = blender_coverage.at(x, y, 1);
                for (int dy = -kErodePx; dy <= kErodePx; ++dy)
                    for (int dx = -kErodePx; dx <= kErodePx; ++dx) {
                        const int xx = x + dx, yy = y + dy;
                        if (xx >= 0 && yy >= 0 && xx < w && yy < h && blender_coverage.at(xx, yy, 1) != id) mask.at(x, y) = 0;
                    }
            }
        for (int y = 0; y < mask.height(); ++y)
            for (int x = 0; x < mask.width(); ++x) {
                rep.masked_pixels += mask.at(x, y) != 0;
                const bool a = pr.passes.coverage.at(x, y) >= kFullCoverage, b = blender_coverage.at(x, y, 0) >= 0.5f;
                rep.coverage_disagreements += a != b;
            }
        const BlenderThresholds& t = rep.thresholds;
        if (plan.exact_all >= 0) {
            rep.exact_run = true;
            const Image& bl = job(plan.exact_all).image;
            auto masked = compare_images(bl, pr.color, t.pixel_threshold, &mask);
            auto unmasked = compare_images(bl, pr.color, t.pixel_threshold);
            if (!masked) {
                rep.exact_passed = false;
                rep.failures.push_back("exact: " + masked.error().message);
            } else {
                rep.exact_masked = *masked;
                if (unmasked) rep.exact_unmasked = *unmasked;
                rep.exact_passed = masked->rmse <= t.exact_rmse && masked->max_abs <= t.exact_max_abs &&
                                   masked->share_over_threshold <= t.exact_pixel_share;
                if (!rep.exact_passed) {
                    char line[256];
                    std::snprintf(line, sizeof line,
                                  "exact: rmse %.3g (max %.3g), max |difference| %.3g at (%d, %d) (max %.3g), share over "
                                  "%.3g: %.3g (max %.3g)",
                                  masked->rmse, t.exact_rmse, masked->max_abs, masked->worst_x, masked->worst_y,
                                  t.exact_max_abs, t.pixel_threshold, masked->share_over_threshold, t.exact_pixel_share);
                    rep.failures.push_back(line);
                }
            }
            if (!options.out_dir.empty()) {
                const std::string heat = (fs::path(options.out_dir) / fixed_name(i, "exact.heat.png")).string();
                if (write_image(heat, heat_map(bl, pr.color, options.heat_scale))) rep.files.push_back(heat);
            }
        }
        if (plan.ambient >= 0) {
            // The Emission term (not sampled as a light) against phongref's ambient pass: a
            // constant per material, so the exact mode's figures apply.
            rep.ambient_run = true;
            auto masked = compare_images(job(plan.ambient).image, pr.passes.ambient, t.pixel_threshold, &mask);
            if (!masked) {
                rep.ambient_passed = false;
                rep.failures.push_back("ambient: " + masked.error().message);
            } else {
                rep.ambient_masked = *masked;
                rep.ambient_passed = masked->rmse <= t.exact_rmse && masked->max_abs <= t.exact_max_abs &&
                                     masked->share_over_threshold <= t.exact_pixel_share;
                if (!rep.ambient_passed) {
                    char line[200];
                    std::snprintf(line, sizeof line, "ambient (physical): rmse %.3g (max %.3g), max |difference| %.3g at (%d, %d) (max %.3g)",
                                  masked->rmse, t.exact_rmse, masked->max_abs, masked->worst_x, masked->worst_y, t.exact_max_abs);
                    rep.failures.push_back(line);
                }
            }
        }
        for (const auto& [light, index] : plan.diffuse) check_falloff(ps, light, job(index).image, job(plan.geometric_normal).image, pr, mask, t, rep);
        rep.highlights.roughness = plan.max_roughness;
        if (!plan.specular_present) {
            rep.highlights.reason = "no specular term";
        } else if (plan.specular < 0) {
            char line[160];
            std::snprintf(line, sizeof line, "Glossy roughness %.3g > %.3g: the Cycles lobe's peak drifts from Blinn-Phong's",
                          plan.max_roughness, kMaxHighlightRoughness);
            rep.highlights.reason = line;
        } else if (!(max_of(pr.passes.specular) > 0)) {
            rep.highlights.reason = "phongref's specular pass is black (no light reaches a specular surface)";
        } else {
            rep.highlights.applicable = true;
            check_highlights(job(plan.specular).image, pr, t, rep);
        }
        if (!options.out_dir.empty())
            for (const BlenderJobResult& j : run->jobs)
                if (j.path.find(fixed_name(i, "")) != std::string::npos) rep.files.push_back(j.path);
        // A report that compared nothing (exact mode off, and no ambient term, no lit diffuse
        // surface and no applicable highlight) must not pass.
        const bool any_falloff = std::any_of(rep.falloff.begin(), rep.falloff.end(),
                                             [](const BlenderFalloffCheck& f) { return f.applicable; });
        if (!rep.exact_run && !rep.ambient_run && !any_falloff && !rep.highlights.applicable)
            rep.failures.push_back("nothing to compare: no exact, ambient, falloff or highlight check applies");
        rep.passed = rep.exact_passed && rep.ambient_passed && rep.falloff_passed && rep.highlights_passed &&
                     rep.failures.empty();
        reports.push_back(std::move(rep));
    }
    return reports;
}

Expected<BlenderCrossvalReport> crossval_blender(const Scene& scene, const std::string& label,
                                                 const BlenderCrossvalOptions& options) {
    std::vector<BlenderCrossvalCase> cases{{scene, std::nullopt, label}};
    auto r = crossval_blender(cases, options);
    if (!r) return r.error();
    return std::move(r->front());
}

std::string blender_report_json(const BlenderCrossvalReport& r) {
    using nlohmann::json;
    json j;
    j["renderer"] = "blender-cycles";
    j["scene"] = r.scene_label;
    j["width"] = r.width;
    j["height"] = r.height;
    j["export_notes"] = r.export_notes;
    const BlenderThresholds& t = r.thresholds;
    j["thresholds"] = {{"exact_rmse", t.exact_rmse},       {"exact_max_abs", t.exact_max_abs},
                       {"exact_pixel_share", t.exact_pixel_share}, {"pixel_threshold", t.pixel_threshold},
                       {"falloff_rel", t.falloff_rel},     {"falloff_fit_rel", t.falloff_fit_rel},     {"highlight_px", t.highlight_px},
                       {"highlight_width_rel", t.highlight_width_rel}};
    if (r.exact_run) j["exact"] = {{"masked", r.exact_masked}, {"unmasked", r.exact_unmasked}, {"passed", r.exact_passed}};
    if (r.ambient_run) j["ambient"] = {{"masked", r.ambient_masked}, {"passed", r.ambient_passed}};
    j["coverage_disagreements"] = r.coverage_disagreements;
    j["masked_pixels"] = r.masked_pixels;
    json falloff = json::array();
    for (const BlenderFalloffCheck& f : r.falloff)
        falloff.push_back({{"light", f.light},
                           {"applicable", f.applicable},
                           {"excluded", f.excluded},
                           {"scale", f.fit.scale},
                           {"exponent", f.fit.exponent},
                           {"fit_max_rel_deviation", f.fit.max_rel_deviation},
                           {"max_rel_deviation", f.max_rel_deviation},
                           {"samples", f.fit.samples},
                           {"worst", {f.worst_x, f.worst_y}},
                           {"passed", f.passed}});
    j["falloff"] = falloff;
    const BlenderHighlightCheck& h = r.highlights;
    json hl = {{"applicable", h.applicable}, {"roughness", h.roughness}, {"passed", h.passed}};
    if (!h.applicable) hl["reason"] = h.reason;
    json matches = json::array();
    for (const HighlightMatch& m : h.matches) {
        json e = {{"phongref", {h.phongref[size_t(m.index_a)].x, h.phongref[size_t(m.index_a)].y}}};
        if (m.index_b >= 0) {
            e["blender"] = {h.blender[size_t(m.index_b)].x, h.blender[size_t(m.index_b)].y};
            e["distance_px"] = m.distance_px;
            e["width_rel_diff"] = m.width_rel_diff;
            e["fwhm_phongref"] = h.phongref[size_t(m.index_a)].fwhm;
            e["fwhm_blender"] = h.blender[size_t(m.index_b)].fwhm;
        }
        matches.push_back(e);
    }
    hl["matches"] = matches;
    hl["max_distance_px"] = h.max_distance_px;
    hl["max_width_rel"] = h.max_width_rel;
    j["highlights"] = hl;
    j["seconds"] = {{"phongref", r.phongref_seconds}, {"blender_jobs", r.blender_job_seconds},
                    {"blender_process_wall", r.blender_wall_seconds}};
    j["files"] = r.files;
    j["passed"] = r.passed;
    j["failures"] = r.failures;
    return j.dump(2);
}

std::string blender_report_summary(const BlenderCrossvalReport& r) {
    char line[512];
    std::string s = r.scene_label + ": " + (r.passed ? "PASS" : "FAIL") + "\n";
    if (r.exact_run) {
        std::snprintf(line, sizeof line, "  exact: rmse %.3g, max %.3g at (%d, %d), %lld masked pixels, %lld coverage disagreements\n",
                      r.exact_masked.rmse, r.exact_masked.max_abs, r.exact_masked.worst_x, r.exact_masked.worst_y,
                      (long long)r.masked_pixels, (long long)r.coverage_disagreements);
        s += line;
    }
    if (r.ambient_run) {
        std::snprintf(line, sizeof line, "  ambient (physical, Emission): rmse %.3g, max %.3g\n", r.ambient_masked.rmse,
                      r.ambient_masked.max_abs);
        s += line;
    }
    for (const BlenderFalloffCheck& f : r.falloff) {
        if (!f.applicable) {
            s += "  falloff light " + std::to_string(f.light) + ": not checked (no lit pixel above the cosine floor)\n";
            continue;
        }
        std::snprintf(line, sizeof line, "  falloff light %d: scale %.6f, exponent %.6f, max relative deviation %.3g (%d pixels, %d left out)\n",
                      f.light, f.fit.scale, f.fit.exponent, f.max_rel_deviation, f.fit.samples, f.excluded);
        s += line;
    }
    if (r.highlights.applicable) {
        std::snprintf(line, sizeof line, "  highlights: %zu, max distance %.3g px, max width difference %.3g (roughness %.3g)\n",
                      r.highlights.matches.size(), r.highlights.max_distance_px, r.highlights.max_width_rel,
                      r.highlights.roughness);
        s += line;
    } else {
        s += "  highlights: not checked (" + r.highlights.reason + ")\n";
    }
    std::snprintf(line, sizeof line, "  seconds: phongref %.3f, Blender jobs %.3f (process %.3f)\n", r.phongref_seconds,
                  r.blender_job_seconds, r.blender_wall_seconds);
    s += line;
    for (const std::string& f : r.failures) s += "  failure: " + f + "\n";
    return s;
}

}  // namespace phongref
