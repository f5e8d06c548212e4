// The probes of a shader submission: switched scenes, phongref's renders of them, the student's
// drawings, the measured change and its least-squares fit on the model's terms.
// Not for: the criteria (grade/measure.cpp) or the contained run (shader_run.cpp).
#include "shader_grade/probes.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <set>

#include "base/format.h"
#include "base/parallel.h"
#include "glsl/glsl_export.h"
#include "image/image.h"
#include "raster/render.h"
#include "scene/text_sanitize.h"

namespace phongref {
namespace fs = std::filesystem;

namespace {

template <class... Args>
std::string fmt(const char* f, Args... args) { return format_sentence(f, args...); }

std::string light_label(const Scene& scene, int i) {
    std::string s = "light " + std::to_string(i + 1);
    if (size_t(i) < scene.lights.size() && !scene.lights[size_t(i)].name.empty()) s += " '" + scene.lights[size_t(i)].name + "'";
    return s;
}

// Why a switch leaves the scene as it is (ProbeRender::same_scene).
std::string same_scene_reason(const Scene& scene, const Probe& p) {
    switch (p.kind) {
        case ProbeKind::kd_zero: return "every material's kd is 0 already";
        case ProbeKind::ks_zero: return "every material's ks is 0 already";
        case ProbeKind::Ld_zero: return "every light's Ld is 0 already";
        case ProbeKind::Ls_zero: return "every light's Ls is 0 already";
        case ProbeKind::La_zero: return "no light has an La row";
        case ProbeKind::shininess_doubled: return "every material's shininess is 0";
        case ProbeKind::attenuation_off: return "no point or spot light is attenuated";
        case ProbeKind::light_off: return light_label(scene, p.light) + " is black already";
    }
    return "";
}

// Whether the switch removes term `diffuse` (else specular) of light i in the model.
bool removes(const Probe& p, bool diffuse, int light) {
    switch (p.kind) {
        case ProbeKind::kd_zero:
        case ProbeKind::Ld_zero: return diffuse;
        case ProbeKind::ks_zero:
        case ProbeKind::Ls_zero: return !diffuse;
        case ProbeKind::light_off: return light == p.light;
        default: return false;
    }
}

// The first three channels of a drawing as the encoding shows it; empty when its size is not the scene's.
Image drawn_shown(const Image& drawn, const Image& like, Encoding encoding) {
    if (drawn.width() != like.width() || drawn.height() != like.height() || drawn.channels() < 3) return {};
    Image out = Image::uninitialized(drawn.width(), drawn.height(), 3);
    for (size_t p = 0; p < size_t(drawn.width()) * size_t(drawn.height()); ++p)
        for (size_t c = 0; c < 3; ++c) out.data()[3 * p + c] = drawn.data()[p * size_t(drawn.channels()) + c];
    return displayable(out, encoding);
}

// How far v lies outside [lo, hi] (0 inside; a non-finite v is infinitely far).
double outside(double v, double lo, double hi) {
    if (!std::isfinite(v)) return INFINITY;
    return std::max({lo - v, v - hi, 0.0});
}

// The share of the difference's sum of squares the fitted terms must explain to be named: a
// term switched wrongly is the whole difference (100% on the test's buggy shaders, clipped pixels
// left out), while a change of shape (a wrong exponent) leaves half of it unexplained.
constexpr double kFitExplains = 0.9;

// One column of the fit: a term of phongref's render as it is (b null), or what the switch
// changes of it (a - b: unswitched less switched).
struct Column {
    const Image* a = nullptr;
    const Image* b = nullptr;
    ProbeTerm term;
};

std::vector<Column> fit_columns(const ProbeScene& ps, const ProbeRender& pr) {
    const RenderPasses& b = ps.base.render.passes;
    const Scene& scene = ps.scene->scene;
    std::vector<Column> changed, kept;
    changed.push_back({&b.ambient, &pr.passes.ambient, {"the ambient term", true, -1, {}}});
    kept.push_back({&b.ambient, nullptr, {"the ambient term", false, -1, {}}});
    for (size_t i = 0; i < b.diffuse_light.size() && i < pr.passes.diffuse_light.size(); ++i) {
        const std::string l = " of " + light_label(scene, int(i));
        changed.push_back({&b.diffuse_light[i], &pr.passes.diffuse_light[i], {"the diffuse term" + l, true, int(i), {}}});
        changed.push_back({&b.specular_light[i], &pr.passes.specular_light[i], {"the specular term" + l, true, int(i), {}}});
        kept.push_back({&b.diffuse_light[i], nullptr, {"the diffuse term" + l, false, int(i), {}}});
        kept.push_back({&b.specular_light[i], nullptr, {"the specular term" + l, false, int(i), {}}});
    }
    // What the switch changes comes first: a kept term the same as its change (a term the switch
    // removes) is then left out as a combination of the columns before it.
    changed.insert(changed.end(), kept.begin(), kept.end());
    return changed;
}

// The least-squares weights of the columns in one channel of the difference over the pixels
// `use`: normal equations, columns taken in order by an incremental Cholesky factorisation, one
// that is (nearly) a combination of those before it left out (weight 0). Returns the explained
// and the total sum of squares.
std::pair<double, double> fit_channel(const std::vector<Column>& cols, const Image& e, const std::vector<size_t>& use, size_t c,
                                      std::vector<double>& coef, std::vector<double>& norm2) {
    const size_t m = cols.size();
    std::vector<double> g(m * m, 0.0), rhs(m, 0.0), x(m);
    double ee = 0;
    for (size_t p : use) {
        const size_t k = 3 * p + c;
        for (size_t j = 0; j < m; ++j) x[j] = cols[j].a->data()[k] - (cols[j].b ? cols[j].b->data()[k] : 0.0f);
        const double ev = e.data()[k];
        ee += ev * ev;
        for (size_t j = 0; j < m; ++j) {
            if (x[j] == 0) continue;
            rhs[j] += x[j] * ev;
            for (size_t i = 0; i <= j; ++i) g[j * m + i] += x[j] * x[i];
        }
    }
    std::vector<size_t> acc;
    std::vector<std::vector<double>> L;  // rows of the factor over the accepted columns
    for (size_t j = 0; j < m; ++j) {
        const double gjj = g[j * m + j];
        norm2[j] = gjj;
        if (!(gjj > 1e-20)) continue;
        std::vector<double> y(acc.size() + 1, 0.0);
        double d = gjj;
        for (size_t a = 0; a < acc.size(); ++a) {
            double s = g[j * m + acc[a]];  // acc[a] < j: the lower triangle holds it
            for (size_t k = 0; k < a; ++k) s -= L[a][k] * y[k];
            y[a] = s / L[a][a];
            d -= y[a] * y[a];
        }
        if (d <= 1e-6 * gjj) continue;  // within 0.1% of the span of the accepted columns (in norm)
        y[acc.size()] = std::sqrt(d);
        acc.push_back(j);
        L.push_back(std::move(y));
    }
    const size_t n = acc.size();
    std::vector<double> z(n), w(n);
    for (size_t a = 0; a < n; ++a) {
        double s = rhs[acc[a]];
        for (size_t k = 0; k < a; ++k) s -= L[a][k] * z[k];
        z[a] = s / L[a][a];
    }
    for (size_t a = n; a-- > 0;) {
        double s = z[a];
        for (size_t k = a + 1; k < n; ++k) s -= L[k][a] * w[k];
        w[a] = s / L[a][a];
    }
    std::fill(coef.begin(), coef.end(), 0.0);
    double explained = 0;
    for (size_t a = 0; a < n; ++a) coef[acc[a]] = w[a], explained += z[a] * z[a];
    return {explained, ee};
}

// The difference `e` (3 channels) fitted per channel on the columns (a wrong colour, kd for ks,
// scales each channel by its own factor). Fills r.terms and r.explained.
void fit_terms(const std::vector<Column>& cols, const Image& e, const std::vector<size_t>& use, ProbeResult& r) {
    const size_t m = cols.size();
    std::vector<std::array<double, 3>> coef(m), norm2(m);
    double explained = 0, total = 0;
    std::vector<double> cc(m), nn(m);
    for (size_t c = 0; c < 3; ++c) {
        const auto [x, t] = fit_channel(cols, e, use, c, cc, nn);
        explained += x, total += t;
        for (size_t j = 0; j < m; ++j) coef[j][c] = cc[j], norm2[j][c] = nn[j];
    }
    r.explained = total > 0 ? std::min(1.0, explained / total) : 0;
    // Terms are named only when together they explain the difference (kFitExplains); a partial
    // fit names nothing, as the diagnosis names no mistake that does not explain the image.
    if (r.explained < kFitExplains) return;
    // The terms that matter: a weight of at least 0.05 in some channel and at least 5% of the
    // explained sum of squares, the largest three (a sentence names no more).
    std::vector<std::pair<double, ProbeTerm>> parts;
    for (size_t j = 0; j < m; ++j) {
        double part = 0, most = 0;
        for (size_t c = 0; c < 3; ++c) part += coef[j][c] * coef[j][c] * norm2[j][c], most = std::max(most, std::abs(coef[j][c]));
        if (most < 0.05 || part < 0.05 * explained) continue;
        ProbeTerm t = cols[j].term;
        t.coefficient = coef[j];
        parts.push_back({part, t});
    }
    std::stable_sort(parts.begin(), parts.end(), [](const auto& u, const auto& v) { return u.first > v.first; });
    for (size_t k = 0; k < parts.size() && k < 3; ++k) r.terms.push_back(parts[k].second);
}

}  // namespace

std::string probe_name(const Probe& p) {
    switch (p.kind) {
        case ProbeKind::kd_zero: return "kd = 0";
        case ProbeKind::ks_zero: return "ks = 0";
        case ProbeKind::Ld_zero: return "Ld = 0";
        case ProbeKind::Ls_zero: return "Ls = 0";
        case ProbeKind::La_zero: return "La = 0";
        case ProbeKind::shininess_doubled: return "shininess x 2";
        case ProbeKind::attenuation_off: return "attenuation off";
        case ProbeKind::light_off: return "light " + std::to_string(p.light + 1) + " off";
    }
    return "";
}

std::vector<Probe> scene_probes(const Scene& scene) {
    std::vector<Probe> out;
    for (ProbeKind k : {ProbeKind::kd_zero, ProbeKind::ks_zero, ProbeKind::Ld_zero, ProbeKind::Ls_zero, ProbeKind::La_zero,
                        ProbeKind::shininess_doubled, ProbeKind::attenuation_off})
        out.push_back({k, -1});
    if (scene.lights.size() >= 2)
        for (int i = 0; i < int(scene.lights.size()) && i < kMaxLightProbes; ++i) out.push_back({ProbeKind::light_off, i});
    return out;
}

Scene switched_scene(const Scene& scene, const Probe& p) {
    Scene s = scene;
    for (Material& m : s.materials) {
        if (p.kind == ProbeKind::kd_zero) m.kd = {0, 0, 0};
        if (p.kind == ProbeKind::ks_zero) m.ks = {0, 0, 0};
        if (p.kind == ProbeKind::shininess_doubled) m.shininess *= 2;
    }
    for (size_t i = 0; i < s.lights.size(); ++i) {
        LightColours& c = s.lights[i].colours;
        if (p.kind == ProbeKind::Ld_zero) c.Ld = {0, 0, 0};
        if (p.kind == ProbeKind::Ls_zero) c.Ls = {0, 0, 0};
        if (p.kind == ProbeKind::La_zero) c.La = {0, 0, 0};
        if (p.kind == ProbeKind::light_off && int(i) == p.light) c = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
        if (p.kind == ProbeKind::attenuation_off) {
            if (auto* pl = std::get_if<PointLight>(&s.lights[i].kind)) pl->attenuation = {};
            if (auto* sl = std::get_if<SpotLight>(&s.lights[i].kind)) sl->attenuation = {};
        }
    }
    return s;
}

ProbeScene prepare_probe_scene(const AssignmentScene& scene, Encoding encoding, double tolerance, const std::string& dir, int threads) {
    ProbeScene ps;
    ps.scene = &scene;
    ps.encoding = encoding;
    ps.tolerance = tolerance;
    ps.base = make_reference(scene, encoding);
    GlslExportOptions eo;
    eo.passes = {"total"};  // as grade_shader_class exports: the one pass the probes read
    const fs::path root(dir);
    if (auto w = write_glsl_folder(scene.scene, (root / "scene").string(), eo); w) ps.export_dir = (root / "scene").string();
    else ps.export_error = w.error().message;
    const std::vector<Probe> probes = scene_probes(scene.scene);
    ps.probes.resize(probes.size());
    parallel_for(int(probes.size()), resolve_thread_count(threads), [&](int item, int) {
        const size_t k = size_t(item);
        ProbeRender& pr = ps.probes[k];
        pr.probe = probes[k];
        AssignmentScene sw{scene.name, scene.file, scene.image, switched_scene(scene.scene, pr.probe), {}};
        pr.same_scene = sw.scene == scene.scene;
        if (pr.same_scene) return;
        for (const Scene& alt : scene.alternatives) sw.alternatives.push_back(switched_scene(alt, pr.probe));
        RenderOptions o;
        o.passes = true;
        o.per_light = true;
        o.threads = 1;  // the probes are rendered in parallel instead
        RenderResult rr = render(sw.scene, o);
        pr.shown = displayable(rr.color, encoding);
        pr.band = tolerance_band(sw, Mistakes{}, encoding, &rr.color);
        pr.passes.ambient = std::move(rr.passes.ambient);
        pr.passes.diffuse_light = std::move(rr.passes.diffuse_light);
        pr.passes.specular_light = std::move(rr.passes.specular_light);
        const fs::path out = root / ("probe-" + std::to_string(k));
        if (auto w = write_glsl_folder(sw.scene, out.string(), eo); w) pr.export_dir = out.string();
        else pr.export_error = w.error().message;
    });
    return ps;
}

ProbeResult measure_probe(const ProbeScene& ps, const ProbeRender& pr, const Image& drawn_base, const Image& drawn_switched) {
    ProbeResult r;
    r.verdict = "cannot-show";
    const Image& r0 = ps.base.shown;
    const Image i0 = drawn_shown(drawn_base, r0, ps.encoding), ip = drawn_shown(drawn_switched, r0, ps.encoding);
    if (i0.size() == 0 || ip.size() == 0 || pr.shown.size() != r0.size()) {
        r.verdict = "not-drawn";
        return r;
    }
    const Image& rp = pr.shown;
    const Band &b0 = ps.base.band, &bp = pr.band;
    Image e = Image::uninitialized(r0.width(), r0.height(), 3);
    int64_t shows = 0, differs = 0, unswitched = 0, switched = 0;
    std::vector<size_t> use;  // pixels for the fit: no value clipped by the encoding
    const size_t pixels = size_t(r0.width()) * size_t(r0.height());
    for (size_t p = 0; p < pixels; ++p) {
        if (ps.base.surface.data()[p] == 0) continue;
        ++r.surface;
        bool d = false, s = false, clipped = false;
        double largest = 0;
        for (size_t c = 3 * p; c < 3 * p + 3; ++c) {
            // The student's change less phongref's; a correct drawing of each scene lies in its
            // band, so its difference lies in [lower, upper].
            const double change = double(i0.data()[c]) - ip.data()[c], model = double(r0.data()[c]) - rp.data()[c];
            const double lower = (b0.lo.data()[c] - r0.data()[c]) - (bp.hi.data()[c] - rp.data()[c]);
            const double upper = (b0.hi.data()[c] - r0.data()[c]) - (bp.lo.data()[c] - rp.data()[c]);
            e.data()[c] = float(change - model);  // pixels with a non-finite value stay out of the fit (clipped)
            const double diff = change - model;  // NaN or infinite from a drawing: infinitely far
            if (outside(diff, lower, upper) > 0) d = true, largest = std::max(largest, std::isfinite(diff) ? std::abs(diff) : INFINITY);
            if (outside(-model, lower, upper) > 0) s = true;  // a drawing whose change is 0 would differ here
            for (const Image* im : {&r0, &rp, &i0, &ip})
                clipped = clipped || !std::isfinite(im->data()[c]) || (ps.encoding == Encoding::srgb_png && im->data()[c] >= 1.0f);
        }
        shows += s;
        differs += d;
        if (d) {
            const int x = int(p % size_t(r0.width())), y = int(p / size_t(r0.width()));
            PixelRegion& g = r.region;
            if (g.pixels == 0) g.x0 = g.x1 = x, g.y0 = g.y1 = y;
            g.x0 = std::min(g.x0, x), g.x1 = std::max(g.x1, x), g.y0 = std::min(g.y0, y), g.y1 = std::max(g.y1, y);
            ++g.pixels;
            r.largest = g.outside = std::max(r.largest, largest);
        }
        unswitched += pixel_band_excess(ip, b0, p) > 0;
        switched += pixel_band_excess(i0, bp, p) > 0;
        if (!clipped) use.push_back(p);
    }
    r.shows = outside_share(shows, r.surface);
    r.share = outside_share(differs, r.surface);
    r.unswitched_share = outside_share(unswitched, r.surface);
    r.switched_share = outside_share(switched, r.surface);
    // Each of the two drawings may leave the overall tolerance outside its band and still be
    // correct, so a change is told apart only beyond twice it.
    const double allowed = 2 * ps.tolerance;
    if (r.share > allowed) {
        r.verdict = "differs";
        fit_terms(fit_columns(ps, pr), e, use, r);
    } else if (r.shows > allowed) {
        r.verdict = "agrees";
    }
    return r;
}

namespace {

// A weight per channel in words: one figure when the channels agree within 0.02 (a grey
// factor), else the three.
std::string weights(const std::array<double, 3>& k, double sign, double offset) {
    // A weight that rounds to 0 is written 0.00, never -0.00.
    const auto w = [&](double v) { return std::abs(offset + sign * v) < 0.005 ? 0.0 : offset + sign * v; };
    const double r = w(k[0]), g = w(k[1]), b = w(k[2]);
    if (std::max({r, g, b}) - std::min({r, g, b}) <= 0.02) return fmt("%.2f x", (r + g + b) / 3);
    return fmt("%.2f (red), %.2f (green), %.2f (blue) x", r, g, b);
}

// One fitted term in words: what the student's change holds of it.
std::string term_words(const Probe& probe, const ProbeTerm& t) {
    const auto& k = t.coefficient;
    const bool removed = t.light >= 0 && removes(probe, t.term.find("diffuse") != std::string::npos, t.light);
    if (t.changed && removed && std::max({k[0], k[1], k[2]}) < 0)
        return "still has " + weights(k, -1, 0) + " " + t.term + ", which " + probe_name(probe) + " removes";
    if (t.changed) return "changes " + t.term + " by " + weights(k, 1, 1) + " phongref's change of it";
    const bool loses = k[0] + k[1] + k[2] > 0;
    return std::string("also ") + (loses ? "loses " : "gains ") + weights(k, loses ? 1 : -1, 0) + " " + t.term + ", which " +
           probe_name(probe) + (removed ? " removes too" : " keeps");
}

}  // namespace

std::string probe_message(const ProbeScene& ps, const ProbeRender& pr, const ProbeResult& r) {
    const std::string probe = probe_name(pr.probe), name = "Probe " + probe + ": ";
    const double allowed = 2 * ps.tolerance;
    if (pr.same_scene) return name + "the scene cannot show it: " + same_scene_reason(ps.scene->scene, pr.probe) + ".";
    if (r.verdict == "cannot-show")
        return name + fmt("the scene cannot show it: phongref's render changes beyond what correct drawings may differ by on "
                          "%.2f%% of the surface (it must on more than %.2f%%), so a drawing that ignored the switch would "
                          "look the same; yours differs from phongref's change on %.2f%%.",
                          100 * r.shows, 100 * allowed, 100 * r.share);
    if (r.verdict == "agrees")
        return name + fmt("your image changes as phongref's does: it differs from phongref's change on %.2f%% of the surface "
                          "(%lld pixels; allowed %.2f%%), where the change shows on %.2f%%.",
                          100 * r.share, (long long)r.surface, 100 * allowed, 100 * r.shows);
    std::string s = name + "with " + probe + " your image ";
    for (size_t k = 0; k < r.terms.size(); ++k) s += (k ? "; " : "") + term_words(pr.probe, r.terms[k]);
    if (r.terms.empty()) s += "changes differently from phongref's";
    s += fmt(": your change differs from phongref's on %.2f%% of the surface (of %lld pixels; allowed %.2f%%), within x %d to %d, "
             "y %d to %d, by up to %.3g",
             100 * r.share, (long long)r.surface, 100 * allowed, r.region.x0, r.region.x1, r.region.y0, r.region.y1, r.largest);
    if (!r.terms.empty() && r.terms[0].light >= 0) s += " (" + light_label(ps.scene->scene, r.terms[0].light) + ")";
    if (r.shows <= allowed) s += fmt(", where phongref's render changes on %.2f%% of it", 100 * r.shows);
    s += r.terms.empty() ? fmt("; no combination of phongref's terms explains it (the best explains %.0f%%)", 100 * r.explained)
                         : fmt("; these terms explain %.0f%% of the difference", 100 * r.explained);
    // Two band tests that need no fit: the drawing is phongref's render of the other scene.
    if (r.shows > allowed && r.unswitched_share <= ps.tolerance) {
        s += fmt(". Your drawing with %s lies inside the band of phongref's render of the scene as it is on all but %.2f%% of "
                 "the surface: you draw with %s what phongref draws without it",
                 probe.c_str(), 100 * r.unswitched_share, probe.c_str());
        // The one reading of that measurement for the shininess: a shader whose exponent is
        // half the uniform draws 2 alpha as the model draws alpha.
        if (pr.probe.kind == ProbeKind::shininess_doubled) s += ", as a shader that uses half the shininess does";
    }
    if (r.shows > allowed && r.switched_share <= ps.tolerance)
        s += fmt(". Your drawing of the scene itself lies inside the band of phongref's render with %s on all but %.2f%% of the "
                 "surface: you draw the scene as phongref draws it with %s",
                 probe.c_str(), 100 * r.switched_share, probe.c_str());
    return s + ".";
}

std::vector<ProbeResult> probe_student(const ProbeScene& ps, const std::string& vertex, const std::string& fragment,
                                       const ShaderRunOptions& run, const std::string& work_dir) {
    ShaderRunOptions ro = run;
    ro.passes = {"total"};
    // Drawing 0 is the scene as it is, drawing k + 1 probe k's scene (none for a switch that
    // leaves the scene as it is). After a drawing times out, no other is started: a pair that
    // loops on every switched scene costs the CPU limit once, not once per probe.
    const size_t n = ps.probes.size() + 1;
    std::vector<Image> drawn(n);
    std::vector<std::string> why(n);
    // Every drawing by one contained child (run_student_shaders_on_scenes: the pair validated and
    // compiled once, as for the grade's scenes), in order; a child that ends early leaves the
    // drawings after it to the next child or to its outcome.
    std::vector<ShaderScene> scenes;
    std::vector<size_t> which;  // scenes[i] is drawing which[i]
    for (size_t k = 0; k < n; ++k) {
        if (k > 0 && ps.probes[k - 1].same_scene) continue;
        const std::string& folder = k == 0 ? ps.export_dir : ps.probes[k - 1].export_dir;
        if (folder.empty()) why[k] = "the scene could not be exported: " + (k == 0 ? ps.export_error : ps.probes[k - 1].export_error);
        else scenes.push_back({folder, (fs::path(work_dir) / std::to_string(k)).string()}), which.push_back(k);
    }
    const std::vector<ShaderRun> runs = run_student_shaders_on_scenes(scenes, vertex, fragment, ro);
    for (size_t i = 0; i < scenes.size(); ++i) {
        const size_t k = which[i];
        const ShaderRun& r = runs[i];
        std::string& w = why[k];
        if (r.outcome != ShaderOutcome::rendered) w = std::string("your shaders: ") + shader_outcome_name(r.outcome) + ": " + r.message;
        else if (auto im = read_image((fs::path(scenes[i].out_dir) / "total.exr").string()); im) drawn[k] = std::move(*im);
        else w = "the drawing could not be read: " + im.error().message;
        std::error_code ec;
        fs::remove_all(scenes[i].out_dir, ec);
        while (!w.empty() && (w.back() == '.' || w.back() == ' ')) w.pop_back();
    }
    // Every drawing after the first that failed counts as skipped (a crash restarts the child on
    // the next one, but the report does not depend on how many children it took).
    for (size_t k = 0, first = n; k < n; ++k) {
        if (first == n && !why[k].empty()) first = k;
        else if (first < k && !(k > 0 && ps.probes[k - 1].same_scene)) why[k] = "skipped after an earlier drawing failed";
    }
    std::vector<ProbeResult> out;
    for (size_t k = 0; k < ps.probes.size(); ++k) {
        const ProbeRender& pr = ps.probes[k];
        ProbeResult r;
        r.verdict = "cannot-show";  // a switch that changes nothing in the scene: nothing is drawn
        if (!pr.same_scene) {
            std::string w = !why[0].empty() ? "the scene as it is: " + why[0] : why[k + 1];
            if (w.empty()) r = measure_probe(ps, pr, drawn[0], drawn[k + 1]);
            if (w.empty() && r.verdict == "not-drawn") w = "the drawing is not of the scene's size";
            if (!w.empty()) {
                r = ProbeResult{};
                r.verdict = "not-drawn";
                r.message = "Probe " + probe_name(pr.probe) + ": not drawn: " + w + ".";
            }
        }
        r.probe = probe_name(pr.probe);
        if (r.message.empty()) r.message = probe_message(ps, pr, r);
        out.push_back(std::move(r));
    }
    std::error_code ec;
    fs::remove_all(work_dir, ec);
    return out;
}

Expected<bool> probe_failing_students(ShaderClassGrade& out, const std::string& submissions, const std::vector<std::string>& folders,
                                      const ShaderRunOptions& run, const std::string& work_dir, int threads) {
    const fs::path work(work_dir);
    std::error_code ec;
    if (fs::create_directories(work, ec); ec) return Error{work_dir + ": cannot create: " + ec.message()};
    const std::vector<size_t> folder_of = student_folders(out.grades, folders);
    struct Job {
        size_t student, scene, folder;
    };
    std::vector<Job> jobs;
    std::set<size_t> scenes;
    for (size_t i = 0; i < out.grades.students.size(); ++i) {
        const StudentGrade& st = out.grades.students[i];
        if (folder_of[i] == kNoFolder) continue;
        for (size_t si = 0; si < st.scenes.size() && si < out.graded.scenes.size(); ++si) {
            const SceneGrade& g = st.scenes[si];
            const bool drawn = std::none_of(g.problems.begin(), g.problems.end(),
                                            [](const SubmissionProblem& p) { return p.problem == ImageProblem::missing; });
            if (!g.graded || !drawn || !(g.possible > 0) || g.score >= g.possible) continue;
            jobs.push_back({i, si, folder_of[i]});
            scenes.insert(si);
            break;  // one scene per student bounds the cost
        }
    }
    // Scene by scene, so that phongref's renders of one scene's probes are all that is held.
    const double tolerance = overall_tolerance(out.graded.rubric);
    const int workers = resolve_thread_count(threads);
    for (size_t si : scenes) {
        const ProbeScene ps = prepare_probe_scene(out.graded.scenes[si], out.graded.encoding, tolerance,
                                                  (work / ("scene-" + std::to_string(si))).string(), workers);
        std::vector<const Job*> here;
        for (const Job& j : jobs)
            if (j.scene == si) here.push_back(&j);
        // Students in parallel, each student's probes drawn one after another by its one child.
        parallel_for(int(here.size()), workers, [&](int item, int) {
            const Job& j = *here[size_t(item)];
            const fs::path src = fs::path(submissions) / folders[j.folder];
            SceneGrade& g = out.grades.students[j.student].scenes[j.scene];
            g.probes = probe_student(ps, (src / out.graded.shaders.vertex).string(), (src / out.graded.shaders.fragment).string(), run,
                                     (work / ("student-" + std::to_string(j.folder))).string());
            for (const ProbeResult& r : g.probes) g.feedback.push_back(r.message);
        });
        fs::remove_all(work / ("scene-" + std::to_string(si)), ec);
    }
    return true;
}

}  // namespace phongref
