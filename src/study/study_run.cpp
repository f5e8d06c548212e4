#include "study/study_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>

#include "blender/blender_export.h"
#include "crossval/blender_runner.h"
#include "crossval/povray_runner.h"
#include "crossval/subprocess.h"
#include "povray/povray_export.h"
#include "analytic/raycast.h"
#include "raster/render.h"

namespace phongref {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Median wall time and spread of the repeats, set on the point, plus start-up.
void set_times(StudyPoint& p, const std::vector<double>& wall, double startup) {
    p.repeats = int(wall.size());
    p.wall_seconds = median(wall);
    const auto [lo, hi] = std::minmax_element(wall.begin(), wall.end());
    p.spread = p.wall_seconds > 0 ? (*hi - *lo) / p.wall_seconds : 0;
    p.compute_seconds = std::max(0.0, p.wall_seconds - startup);
    // Half the time or more is the process starting: the knob does not decide the cost there.
    p.startup_bound = startup > 0 && startup >= 0.5 * p.wall_seconds;
}

void set_errors(StudyPoint& p, const Image& test, const Image& ref, const Image& mask) {
    p.covered = error_stats(test, ref, &mask);
    p.whole = error_stats(test, ref, nullptr);
}

// A mask that is also 0 where the image under test does not fill the pixel (raster coverage).
Image and_mask(const Image& mask, const Image& coverage) {
    Image m = mask;
    for (int y = 0; y < m.height(); ++y)
        for (int x = 0; x < m.width(); ++x)
            if (!(coverage.at(x, y) >= 1.0f)) m.at(x, y) = 0;
    return m;
}

StudyPoint failed_point(const std::string& scene, const std::string& renderer, const std::string& knob,
                        const std::string& variant, double value, const std::string& why) {
    StudyPoint p;
    p.scene = scene, p.renderer = renderer, p.knob = knob, p.variant = variant, p.value = value;
    p.covered.rmse = p.covered.max_abs = p.covered.p99_abs = NAN;
    p.whole = p.covered;
    p.wall_seconds = p.compute_seconds = NAN;
    p.note = "failed: " + one_line(why);
    return p;
}

std::string box_name(int f) { return "box " + std::to_string(f) + "x" + std::to_string(f); }

}  // namespace

Expected<StudyReferences> make_references(const Scene& scene, const KnobRange& range, int threads) {
    StudyReferences r;
    RenderOptions o;
    o.shading = ShadingMode::phong;
    o.threads = threads;
    o.passes = true;
    auto c = render_analytic(scene, o);
    if (!c) return c.error();
    r.centres = std::move(c->color);
    r.centres_diffuse = std::move(c->passes.diffuse);
    r.centres_coverage = c->passes.coverage;
    r.centres_mask = interior_mask(c->passes.coverage, c->passes.depth);
    r.box_grid = std::max(1, range.reference_aa);
    o.aa = r.box_grid;
    auto b = render_analytic(scene, o);
    if (!b) return b.error();
    r.box = std::move(b->color);
    r.box_mask = interior_mask(b->passes.coverage, b->passes.depth);
    o.aa = std::max(1, r.box_grid / 2);
    o.passes = false;
    auto half = render_analytic(scene, o);
    if (!half) return half.error();
    r.box_floor = error_stats(half->color, r.box).rmse;
    r.box_floor_covered = error_stats(half->color, r.box, &r.box_mask).rmse;
    for (size_t i = 0; i < r.centres.size(); ++i) r.peak = std::max(r.peak, double(r.centres.data()[i]));
    return r;
}

Expected<double> phongref_startup_seconds(const std::string& exe, int repeats) {
    if (exe.empty()) return 0.0;
    WorkDir w;
    if (auto ok = open_work_dir(w, "", false, "study-phongref"); !ok) return ok.error();
    std::vector<double> t;
    for (int i = 0; i < std::max(1, repeats); ++i) {
        const auto start = Clock::now();
        ProcessOptions po;
        po.label = "phongref", po.working_dir = w.path, po.home = w.path, po.log_path = w.path + "/version.log";
        po.timeout_seconds = 60, po.poll_milliseconds = 1;
        auto st = run_process({exe, "--version"}, po);
        if (!st) return st.error();
        t.push_back(since(start));
    }
    return median(t);
}

std::vector<StudyPoint> study_phongref(const std::string& name, const Scene& scene, const StudyReferences& refs,
                                       const StudyOptions& options) {
    std::vector<StudyPoint> out;
    const KnobRange& range = options.range;
    double startup = 0;
    if (auto s = phongref_startup_seconds(options.phongref_exe, range.repeats)) startup = *s;
    auto done = [&](const StudyPoint& p) {
        out.push_back(p);
        if (options.progress) {
            char line[200];
            std::snprintf(line, sizeof line, "%s %s %s=%g %s: rmse %.3g in %.3g s", name.c_str(), p.renderer.c_str(),
                          p.knob.c_str(), p.value, p.variant.c_str(), p.covered.rmse, p.wall_seconds);
            options.progress(line);
        }
    };
    // Times `repeats` renders of f (which returns the image): the first, untimed, run gives the
    // image and its coverage, so that the timed ones need no passes.
    auto timed = [&](auto&& f) {
        std::vector<double> wall;
        for (int i = 0; i < std::max(1, range.repeats); ++i) {
            const auto start = Clock::now();
            f(false);
            wall.push_back(since(start) + startup);
        }
        return wall;
    };
    // The study's frames reuse one set of buffers, as a renderer drawing frame after frame does,
    // so that the timed renders do not measure first touches of fresh pages (render.h).
    RenderContext context;
    const std::pair<ShadingMode, const char*> modes[] = {
        {ShadingMode::flat, "flat"}, {ShadingMode::gouraud, "gouraud"}, {ShadingMode::phong, "phong"}};
    // After an interrupt (stop_children_on_signals) the points not yet rendered are reported as
    // stopped, so that the study still writes what is complete, soon.
    auto stopped = [&](const std::string& renderer, const std::string& knob, const std::string& variant, double value) {
        if (!interrupt_requested()) return false;
        done(failed_point(name, renderer, knob, variant, value, interrupt_cause()));
        return true;
    };
    for (auto [mode, mode_name] : modes)
        for (int seg : range.segments) {
            if (stopped("phongref-raster", "segments", mode_name, seg)) continue;
            const Scene s = with_segments(scene, seg);
            RenderOptions o;
            o.shading = mode;
            o.threads = options.threads;
            o.passes = true;
            const RenderResult first = render(s, o, context);
            o.passes = false;
            StudyPoint p;
            p.scene = name, p.renderer = "phongref-raster", p.knob = "segments", p.variant = mode_name, p.value = seg;
            p.reference = "centres";
            set_errors(p, first.color, refs.centres, and_mask(refs.centres_mask, first.passes.coverage));
            set_times(p, timed([&](bool) { (void)render(s, o, context); }), startup);
            done(p);
        }
    const Scene aa_scene = with_segments(scene, range.aa_segments);
    for (int aa : range.aa) {
        if (stopped("phongref-raster", "aa", "phong, segments " + std::to_string(range.aa_segments), aa)) continue;
        RenderOptions o;
        o.shading = ShadingMode::phong;
        o.threads = options.threads;
        o.aa = aa;
        o.passes = true;
        const RenderResult first = render(aa_scene, o, context);
        o.passes = false;
        StudyPoint p;
        p.scene = name, p.renderer = "phongref-raster", p.knob = "aa", p.value = aa;
        p.variant = "phong, segments " + std::to_string(range.aa_segments);
        p.reference = box_name(refs.box_grid);
        set_errors(p, first.color, refs.box, and_mask(refs.box_mask, first.passes.coverage));
        set_times(p, timed([&](bool) { (void)render(aa_scene, o, context); }), startup);
        done(p);
    }
    for (int aa : range.aa) {
        if (stopped("phongref-analytic", "aa", "exact", aa)) continue;
        RenderOptions o;
        o.shading = ShadingMode::phong;
        o.threads = options.threads;
        o.aa = aa;
        auto first = render_analytic(scene, o);
        StudyPoint p;
        p.scene = name, p.renderer = "phongref-analytic", p.knob = "aa", p.variant = "exact", p.value = aa;
        p.reference = box_name(refs.box_grid);
        if (!first) {
            done(failed_point(name, p.renderer, p.knob, p.variant, aa, first.error().message));
            continue;
        }
        set_errors(p, first->color, refs.box, refs.box_mask);
        set_times(p, timed([&](bool) { (void)render_analytic(scene, o); }), startup);
        done(p);
    }
    return out;
}

// ---------------------------------------------------------------------------------------------
// POV-Ray, each run through povray_runner's run_povray_file: the study times repeated runs of
// one file with +A settings, which the runner's batch (povray_arguments: -A) does not take.

namespace {

struct PovPoint {
    Image image;
    std::vector<double> wall;  // per repeat, every pass's process summed
    int processes = 0;
};

// Exports `scene`, renders every pass `repeats` times, sums the passes (a channel-restricted
// pass adds only its channel) and divides by the exposure, as povray_runner does.
Expected<PovPoint> povray_point(const std::string& program, const std::string& dir, const std::string& tag,
                                const Scene& scene, const PovrayOptions& po, const std::vector<std::string>& extra,
                                int repeats, double timeout) {
    auto exported = write_povray_files(scene, (fs::path(dir) / (tag + ".pov")).string(), po);
    if (!exported) return exported.error();
    const int w = scene.camera.width, h = scene.camera.height;
    PovPoint p;
    p.image = Image(w, h, 3);
    p.processes = int(exported->passes.size());
    p.wall.assign(size_t(std::max(1, repeats)), 0.0);
    for (size_t i = 0; i < exported->passes.size(); ++i) {
        const PovrayPass& pass = exported->passes[i];
        const std::string pov = i == 0 ? tag + ".pov" : tag + "." + pass.name + ".pov";
        const std::string png = tag + "." + std::to_string(i) + ".png";
        for (int r = 0; r < std::max(1, repeats); ++r) {
            auto s = run_povray_file(program, dir, pov, png, w, h, extra, timeout);
            if (!s) return s.error();
            p.wall[size_t(r)] += *s;
        }
        auto img = read_rgb_output((fs::path(dir) / png).string(), w, h, /*linear_png=*/true, "povray");
        if (!img) return img.error();
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                for (int c = 0; c < 3; ++c)
                    if (pass.channel < 0 || pass.channel == c) p.image.at(x, y, c) += float(img->at(x, y, c) / exported->exposure);
        std::error_code ec;
        fs::remove(fs::path(dir) / pov, ec);  // mesh2 files at 2048 segments are ~300 MB
    }
    return p;
}

}  // namespace

Expected<double> povray_startup_seconds(int repeats, double timeout_seconds) {
    auto program = find_povray();
    if (!program) return program.error();
    WorkDir w;
    if (auto ok = open_work_dir(w, "", false, "study-povray"); !ok) return ok.error();
    if (auto ok = prepare_povray_dir(w.path); !ok) return ok.error();
    // A camera and nothing else, one pixel: what every run pays before its first ray.
    if (!write_all(w.path + "/trivial.pov", "#version 3.7;\nglobal_settings { assumed_gamma 1.0 }\ncamera { location <0,0,-1> look_at <0,0,0> }\n"))
        return Error{"povray: cannot write " + w.path + "/trivial.pov"};
    std::vector<double> t;
    for (int i = 0; i < std::max(1, repeats); ++i) {
        auto s = run_povray_file(*program, w.path, "trivial.pov", "trivial.png", 1, 1, {}, timeout_seconds);
        if (!s) return s.error();
        t.push_back(*s);
    }
    return median(t);
}

Expected<std::vector<StudyPoint>> study_povray(const std::string& name, const Scene& scene, const StudyReferences& refs,
                                               const StudyOptions& options, double startup) {
    auto program = find_povray();
    if (!program) return program.error();
    WorkDir w;
    if (auto ok = open_work_dir(w, "", false, "study-povray"); !ok) return ok.error();
    if (auto ok = prepare_povray_dir(w.path); !ok) return ok.error();
    const KnobRange& range = options.range;
    std::vector<StudyPoint> out;
    PovrayOptions po;
    // The brightest reference value at 0.9 of the PNG's range, as the POV-Ray adapter does.
    po.exposure = refs.peak > 0.9 ? 0.9 / refs.peak : 1.0;
    auto add = [&](const std::string& knob, const std::string& variant, double value, const Scene& s, bool analytic,
                   const std::vector<std::string>& extra, bool box) {
        PovrayOptions o = po;
        o.analytic = analytic;
        char tag[64];
        std::snprintf(tag, sizeof tag, "p%zu", out.size());
        // After an interrupt, not even exported (a mesh2 file at 2048 segments is ~300 MB).
        auto r = interrupt_requested() ? Expected<PovPoint>(Error{"povray: " + interrupt_cause()})
                                       : povray_point(*program, w.path, tag, s, o, extra, range.repeats, options.timeout_seconds);
        if (!r) {
            out.push_back(failed_point(name, "povray", knob, variant, value, r.error().message));
        } else {
            StudyPoint p;
            p.scene = name, p.renderer = "povray", p.knob = knob, p.variant = variant, p.value = value;
            p.reference = box ? box_name(refs.box_grid) : "centres";
            set_errors(p, r->image, box ? refs.box : refs.centres, box ? refs.box_mask : refs.centres_mask);
            set_times(p, r->wall, startup * r->processes);
            out.push_back(p);
        }
        if (options.progress) {
            const StudyPoint& p = out.back();
            char line[200];
            std::snprintf(line, sizeof line, "%s povray %s=%g %s: rmse %.3g in %.3g s", name.c_str(), knob.c_str(), value,
                          variant.c_str(), p.covered.rmse, p.wall_seconds);
            options.progress(line);
        }
    };
    for (int seg : range.segments) add("segments", "mesh2", seg, with_segments(scene, seg), false, {}, false);
    // The exact primitives are the reference's own model, Phong shading, whatever the scene's
    // shading: a flat or Gouraud scene has no exact-sphere form (the analytic rule), and the
    // reference is the smooth model for every knob (docs/study.md).
    Scene smooth = scene;
    smooth.shading = ShadingMode::phong;
    add("exact", "sphere", 1, smooth, true, {}, false);
    // +A0.0: every pixel supersampled (threshold 0), -J: no jitter, so the grid is regular as
    // the reference's is (POV-Ray 3.7 reference, "Anti-Aliasing Options").
    for (int d : range.povray_method1)
        add("aa-method1", "sphere", d, smooth, true, {"+A0.0", "+AM1", "+R" + std::to_string(d), "-J"}, true);
    for (int d : range.povray_method2)
        add("aa-method2", "sphere", d, smooth, true, {"+A0.0", "+AM2", "+R" + std::to_string(d), "-J"}, true);
    return out;
}

// ---------------------------------------------------------------------------------------------
// Cycles, through blender_runner: one Blender process renders every job of the scene.

Expected<double> blender_startup_seconds(int repeats, double timeout_seconds) {
    Scene trivial;
    trivial.camera.width = trivial.camera.height = 1;
    trivial.materials.push_back(Material{});
    BlenderOptions bo;
    bo.mode = BlenderMode::exact;
    auto e = export_blender(trivial, bo);
    if (!e) return e.error();
    std::vector<double> t;
    for (int i = 0; i < std::max(1, repeats); ++i) {
        BlenderBatch batch;
        batch.scripts.push_back({"trivial", e->script, "", ""});
        batch.jobs.push_back({"trivial", "all", -1, 1, ""});
        BlenderRunOptions ro;
        ro.timeout_seconds = timeout_seconds;
        auto run = run_blender_batch(batch, ro);
        if (!run) return run.error();
        if (!run->jobs[0].error.empty()) return Error{"blender: the trivial scene failed: " + run->jobs[0].error};
        t.push_back(run->wall_seconds);
    }
    return median(t);
}

Expected<std::vector<StudyPoint>> study_cycles(const std::string& name, const Scene& scene, const StudyReferences& refs,
                                               const StudyOptions& options, double startup) {
    const KnobRange& range = options.range;
    const int repeats = std::max(1, range.repeats);
    BlenderBatch batch;
    struct Slot { std::string knob, variant; double value; };
    std::vector<Slot> slots;           // per point
    std::vector<std::vector<size_t>> jobs_of;  // per point: its jobs
    std::vector<std::string> export_errors;    // per point: non-empty if its export failed
    auto add_script = [&](const std::string& script, const Scene& s, BlenderMode mode) -> std::string {
        BlenderOptions bo;
        bo.mode = mode;
        auto e = export_blender(s, bo);
        if (!e) return e.error().message;
        batch.scripts.push_back({script, e->script, "", ""});
        return {};
    };
    auto add_point = [&](const Slot& slot, const std::string& script, const char* pass, int samples, const std::string& err) {
        slots.push_back(slot);
        export_errors.push_back(err);
        jobs_of.emplace_back();
        if (!err.empty()) return;
        for (int r = 0; r < repeats; ++r) {
            jobs_of.back().push_back(batch.jobs.size());
            batch.jobs.push_back({script, pass, -1, samples,
                                  script + ".s" + std::to_string(samples) + ".r" + std::to_string(r) + ".exr"});
        }
    };
    for (int seg : range.cycles_segments) {
        const std::string script = "exact_" + std::to_string(seg);
        const std::string err = add_script(script, with_segments(scene, seg), BlenderMode::exact);
        add_point({"segments", "exact", double(seg)}, script, "all", 1, err);
    }
    {
        // At the finest exact-mode tessellation, so that the facets' error stays below the term's.
        int seg = range.aa_segments;
        for (int v : range.cycles_segments) seg = std::max(seg, v);
        const std::string err = add_script("physical", with_segments(scene, seg), BlenderMode::physical);
        for (int n : range.cycles_samples) add_point({"samples", "physical", double(n)}, "physical", "diffuse", n, err);
    }
    BlenderRunOptions ro;
    ro.timeout_seconds = options.timeout_seconds;
    ro.threads = options.threads;
    auto run = batch.jobs.empty() ? Expected<BlenderBatchRun>(BlenderBatchRun{}) : run_blender_batch(batch, ro);
    std::vector<StudyPoint> out;
    if (!run && interrupt_requested()) {  // every point stopped: each says so in study.json
        for (const Slot& s : slots) out.push_back(failed_point(name, "cycles", s.knob, s.variant, s.value, run.error().message));
        return out;
    }
    if (!run) return run.error();
    const Image* last_physical = nullptr;
    std::vector<std::pair<size_t, const Image*>> physical_images;  // (index in out, image)
    for (size_t i = 0; i < slots.size(); ++i) {
        const Slot& s = slots[i];
        if (!export_errors[i].empty()) {
            out.push_back(failed_point(name, "cycles", s.knob, s.variant, s.value, export_errors[i]));
            continue;
        }
        std::vector<double> wall;
        std::string err;
        const BlenderJobResult* image = nullptr;
        for (size_t j : jobs_of[i]) {
            const BlenderJobResult& r = run->jobs[j];
            if (!r.error.empty()) {
                err = r.error;
                break;
            }
            // One process renders every job; each point's wall time is what a process of its own
            // would take: the trivial run's start-up plus the job's own seconds inside Blender.
            wall.push_back(startup + r.seconds);
            image = &r;
        }
        if (!err.empty() || !image) {
            out.push_back(failed_point(name, "cycles", s.knob, s.variant, s.value, err.empty() ? "no job ran" : err));
            continue;
        }
        StudyPoint p;
        p.scene = name, p.renderer = "cycles", p.knob = s.knob, p.variant = s.variant, p.value = s.value;
        p.reference = "centres";
        if (s.variant == "physical") {
            // Physical mode is meant to reproduce the diffuse term exactly (its light powers are
            // mapped so that Cycles' Lambert result is phongref's); its Glossy highlight is a
            // stand-in shaped like the model's, not the model (docs/blender.md).
            p.term = "diffuse";
            set_errors(p, image->image, refs.centres_diffuse, refs.centres_mask);
            if (last_physical) {
                const double change = error_stats(image->image, *last_physical).rmse;
                char note[160];
                std::snprintf(note, sizeof note, "rmse change from the previous sample count %.3g%s", change,
                              change == 0 ? " (no sampling noise: lights of radius 0, no bounces)" : "");
                p.note = note;
            }
            last_physical = &image->image;
            physical_images.push_back({out.size(), &image->image});
        } else {
            set_errors(p, image->image, refs.centres, refs.centres_mask);
        }
        set_times(p, wall, startup);
        out.push_back(p);
        if (options.progress) {
            char line[200];
            std::snprintf(line, sizeof line, "%s cycles %s=%g %s: rmse %.3g in %.3g s", name.c_str(), s.knob.c_str(),
                          s.value, s.variant.c_str(), p.covered.rmse, p.wall_seconds);
            options.progress(line);
        }
    }
    // Noise: the distance to the most-sampled image (the sample counts come in increasing order),
    // over the covered pixels, where the image does not depend on the tessellation's silhouette.
    if (physical_images.size() >= 2) {
        const Image& most = *physical_images.back().second;
        for (size_t k = 0; k + 1 < physical_images.size(); ++k)
            out[physical_images[k].first].noise = error_stats(*physical_images[k].second, most, &refs.centres_mask).rmse;
    }
    return out;
}

double study_floor(const StudyPoint& p, const StudyReferences& refs, bool whole) {
    const bool box = p.reference.rfind("box", 0) == 0;
    if (box) return whole ? refs.box_floor : refs.box_floor_covered;
    // float storage of the reference and the image: half an ulp of the peak, each.
    double floor = std::max(refs.peak, 1e-30) * 0x1p-24;
    // POV-Ray: half a 16-bit step of its PNG, over the exposure.
    if (p.renderer == "povray") floor = std::max(floor, 0.5 / 65535.0 / (refs.peak > 0.9 ? 0.9 / refs.peak : 1.0));
    return floor;
}

std::vector<OrderFit> fit_orders(const std::vector<StudyPoint>& points, const StudyReferences& refs) {
    std::map<std::tuple<std::string, std::string, std::string, std::string>, std::vector<const StudyPoint*>> curves;
    std::vector<std::tuple<std::string, std::string, std::string, std::string>> order;
    for (const StudyPoint& p : points) {
        auto key = std::make_tuple(p.scene, p.renderer, p.knob, p.variant);
        if (!curves.count(key)) order.push_back(key);
        curves[key].push_back(&p);
    }
    std::vector<OrderFit> fits;
    for (const auto& key : order) {
        const auto& c = curves[key];
        for (bool whole : {false, true}) {
            std::vector<double> v, e;
            for (const StudyPoint* p : c) {
                const double rmse = whole ? p->whole.rmse : p->covered.rmse;
                if (std::isfinite(rmse)) v.push_back(p->value), e.push_back(rmse);
            }
            OrderFit f;
            if (std::get<2>(key) == "aa-method2") {
                f.why = "the knob is a recursion depth, not a grid side: no order in it";
            } else if (std::get<2>(key) == "exact") {
                f.why = "a single setting";
            } else {
                f = fit_order(v, e, study_floor(*c.front(), refs, whole));
            }
            std::tie(f.scene, f.renderer, f.knob, f.variant) = key;
            f.error = whole ? "whole rmse" : "covered rmse";
            fits.push_back(f);
        }
        std::vector<double> v, noise;
        // One sample is left out: Cycles takes the first point of its sampling pattern, the same
        // every run, so a 1-sample image has no sampling noise to fall (measured 3e-6 against 2e-5
        // at 4 samples on shading_phong).
        for (const StudyPoint* p : c)
            if (std::isfinite(p->noise) && p->value > 1) v.push_back(p->value), noise.push_back(p->noise);
        if (!v.empty()) {
            // Sampling noise has no floor of its own but float rounding: 2^-24 of the peak.
            OrderFit f = fit_order(v, noise, refs.peak * 0x1p-24);
            std::tie(f.scene, f.renderer, f.knob, f.variant) = key;
            f.error = "noise";
            fits.push_back(f);
        }
    }
    return fits;
}

}  // namespace phongref
