#include "study/study_output.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include "base/format.h"
#include "runreport/html_page.h"
#include "base/text_file.h"

namespace phongref {

namespace {

// The study's CSV and SVG figures; any non-finite value is "nan" there.
std::string num(double v) { return std::isfinite(v) ? format_figure(v, "%.6g") : "nan"; }


nlohmann::json stats_json(const ErrorStats& s) {
    return {{"rmse", s.rmse}, {"max_abs", s.max_abs}, {"p99_abs", s.p99_abs}, {"pixels", s.pixels}};
}

std::string curve_name(const StudyPoint& p) {
    std::string n = p.renderer + " " + p.knob;
    if (!p.variant.empty()) n += " (" + p.variant + ")";
    if (p.term != "total") n += ", " + p.term + " term";
    return n;
}

}  // namespace

double timing_noise(const StudyRun& run) {
    std::vector<double> s;
    for (const SceneStudy& sc : run.scenes)
        for (const StudyPoint& p : sc.points)
            if (p.repeats > 1 && std::isfinite(p.spread)) s.push_back(p.spread);
    return median(s);
}

std::string study_csv(const StudyRun& run) {
    std::string out =
        "scene,renderer,knob,variant,value,reference,term,covered_rmse,covered_max_abs,covered_p99_abs,covered_pixels,"
        "whole_rmse,whole_max_abs,whole_p99_abs,noise_rmse,wall_seconds,seconds_excluding_startup,time_spread,repeats,"
        "startup_bound,note\n";
    for (const SceneStudy& sc : run.scenes)
        for (const StudyPoint& p : sc.points) {
            out += csv_field(p.scene) + "," + p.renderer + "," + p.knob + "," + csv_field(p.variant) + "," + num(p.value) +
                   "," + csv_field(p.reference) + "," + p.term + "," + num(p.covered.rmse) + "," + num(p.covered.max_abs) +
                   "," + num(p.covered.p99_abs) + "," + std::to_string(p.covered.pixels) + "," + num(p.whole.rmse) + "," +
                   num(p.whole.max_abs) + "," + num(p.whole.p99_abs) + "," + num(p.noise) + "," + num(p.wall_seconds) + "," +
                   num(p.compute_seconds) + "," + num(p.spread) + "," + std::to_string(p.repeats) + "," +
                   (p.startup_bound ? "true" : "false") + "," + csv_field(p.note) + "\n";
        }
    return out;
}

nlohmann::json study_json(const StudyRun& run) {
    nlohmann::json j;
    j["format"] = kStudyFormat;
    j["range"] = run.range;
    j["repeats"] = run.repeats;
    j["machine"] = {{"cores", run.cores}, {"timing_noise", timing_noise(run)},
                    {"timing_noise_means", "median over points of (max - min) / median of the repeats' wall seconds"}};
    j["renderers"] = nlohmann::json::array();
    for (const StudyRenderer& r : run.renderers) {
        nlohmann::json e = {{"name", r.name}, {"startup_seconds", r.startup_seconds}};
        if (!r.unavailable.empty()) e["unavailable"] = r.unavailable;
        j["renderers"].push_back(e);
    }
    j["notes"] = run.notes;
    j["scenes"] = nlohmann::json::array();
    for (const SceneStudy& sc : run.scenes) {
        nlohmann::json s = {{"name", sc.name}, {"path", sc.path}, {"description", sc.description},
                            {"width", sc.width}, {"height", sc.height},
                            {"reference", {{"centres", "analytic mode, one ray through each pixel centre"},
                                           {"box_grid", sc.box_grid}, {"box_floor_rmse", sc.box_floor}, {"box_floor_covered_rmse", sc.box_floor_covered},
                                           {"peak", sc.peak}}}};
        s["points"] = nlohmann::json::array();
        for (const StudyPoint& p : sc.points) {
            nlohmann::json e = {{"renderer", p.renderer}, {"knob", p.knob}, {"variant", p.variant}, {"value", p.value},
                                {"reference", p.reference}, {"term", p.term}, {"covered", stats_json(p.covered)},
                                {"whole", stats_json(p.whole)}, {"wall_seconds", p.wall_seconds},
                                {"seconds_excluding_startup", p.compute_seconds}, {"time_spread", p.spread},
                                {"repeats", p.repeats}, {"startup_bound", p.startup_bound}};
            if (std::isfinite(p.noise)) e["noise_rmse"] = p.noise;
            if (!p.note.empty()) e["note"] = p.note;
            s["points"].push_back(e);
        }
        s["orders"] = nlohmann::json::array();
        for (const OrderFit& f : sc.orders) {
            nlohmann::json e = {{"renderer", f.renderer}, {"knob", f.knob}, {"variant", f.variant}, {"error", f.error}};
            if (f.points > 0) e.update({{"order", f.order}, {"r2", f.r2}, {"from", f.from}, {"to", f.to}, {"points", f.points}});
            if (!f.why.empty()) e["why"] = f.why;
            s["orders"].push_back(e);
        }
        j["scenes"].push_back(s);
    }
    j["wall_seconds"] = run.wall_seconds;
    return j;
}


namespace {

// The plot's frame: two panels (covered pixels, whole image) side by side sharing a log time
// axis, each with its own log error axis, and a legend to their right.
struct SvgFrame {
    double panel_w = 470, ph = 440, left = 80, gap = 90, top = 70, legend_w = 360;
    double x0 = 0, x1 = 1;  // decades of the time axis
    double y0[2] = {0, 0}, y1[2] = {1, 1};  // decades of each panel's error axis
    double X(int k, double t) const { return left + k * (panel_w + gap) + (std::log10(t) - x0) / (x1 - x0) * panel_w; }
    double Y(int k, double e) const { return top + (y1[k] - std::log10(e)) / (y1[k] - y0[k]) * ph; }
};

double panel_error(const StudyPoint& p, int k) { return k ? p.whole.rmse : p.covered.rmse; }

// Axes spanning every point with a time and a positive error, and every renderer's start-up.
SvgFrame svg_frame(const SceneStudy& sc, const StudyRun& run) {
    SvgFrame fr;
    double tmin = INFINITY, tmax = 0;
    double emin[2] = {INFINITY, INFINITY}, emax[2] = {0, 0};
    for (const StudyPoint& p : sc.points) {
        if (!(p.wall_seconds > 0)) continue;
        for (int k = 0; k < 2; ++k)
            if (std::isfinite(panel_error(p, k)) && panel_error(p, k) > 0) {
                tmin = std::min(tmin, p.wall_seconds), tmax = std::max(tmax, p.wall_seconds);
                emin[k] = std::min(emin[k], panel_error(p, k)), emax[k] = std::max(emax[k], panel_error(p, k));
            }
    }
    for (const StudyRenderer& r : run.renderers)
        if (r.unavailable.empty() && r.startup_seconds > 0) tmin = std::min(tmin, r.startup_seconds), tmax = std::max(tmax, r.startup_seconds);
    if (!(tmax > 0)) tmin = 1e-3, tmax = 1;
    fr.x0 = std::floor(std::log10(tmin)), fr.x1 = std::max(fr.x0 + 1, std::ceil(std::log10(tmax)));
    for (int k = 0; k < 2; ++k) {
        if (!(emax[k] > 0)) emin[k] = 1e-6, emax[k] = 1;
        fr.y0[k] = std::floor(std::log10(emin[k]));
        fr.y1[k] = std::max(fr.y0[k] + 1, std::ceil(std::log10(emax[k])));
    }
    return fr;
}

// The points of each curve (curve_name), curves in the order they first appear.
struct SvgCurves {
    std::vector<std::string> order;
    std::map<std::string, std::vector<const StudyPoint*>> points;
};
SvgCurves svg_curves(const SceneStudy& sc) {
    SvgCurves c;
    for (const StudyPoint& p : sc.points) {
        const std::string n = curve_name(p);
        if (!c.points.count(n)) c.order.push_back(n);
        c.points[n].push_back(&p);
    }
    return c;
}

const char* curve_colour(size_t ci) {
    static const char* palette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
                                    "#e377c2", "#7f7f7f", "#bcbd22", "#17becf", "#000000", "#aa3377"};
    return palette[ci % (sizeof palette / sizeof *palette)];
}

// Panel k's grid, box and axis titles.
std::string svg_axes(const SvgFrame& fr, int k, const StudyRun& run) {
    char b[512];
    std::string s;
    const double pl = fr.left + k * (fr.panel_w + fr.gap), top = fr.top, ph = fr.ph, panel_w = fr.panel_w;
    for (double e = fr.x0; e <= fr.x1; ++e) {
        const double x = fr.X(k, std::pow(10, e));
        std::snprintf(b, sizeof b, "<line x1=\"%.1f\" y1=\"%g\" x2=\"%.1f\" y2=\"%g\" stroke=\"#ddd\"/>\n"
                                   "<text x=\"%.1f\" y=\"%g\" text-anchor=\"middle\">1e%d</text>\n",
                      x, top, x, top + ph, x, top + ph + 16, int(e));
        s += b;
    }
    for (double e = fr.y0[k]; e <= fr.y1[k]; ++e) {
        const double y = fr.Y(k, std::pow(10, e));
        std::snprintf(b, sizeof b, "<line x1=\"%g\" y1=\"%.1f\" x2=\"%g\" y2=\"%.1f\" stroke=\"#ddd\"/>\n"
                                   "<text x=\"%g\" y=\"%.1f\" text-anchor=\"end\">1e%d</text>\n",
                      pl, y, pl + panel_w, y, pl - 6, y + 4, int(e));
        s += b;
    }
    std::snprintf(b, sizeof b, "<rect x=\"%g\" y=\"%g\" width=\"%g\" height=\"%g\" fill=\"none\" stroke=\"black\"/>\n", pl,
                  top, panel_w, ph);
    s += b;
    std::snprintf(b, sizeof b, "<text x=\"%g\" y=\"%g\" font-size=\"13\">%s</text>\n", pl, top - 8,
                  k ? "whole image (silhouettes included)" : "covered pixels (interior of every surface)");
    s += b;
    std::snprintf(b, sizeof b,
                  "<text x=\"%g\" y=\"%g\" text-anchor=\"middle\">wall time per image [s] (median of %d repeat%s, "
                  "start-up included)</text>\n",
                  pl + panel_w / 2, top + ph + 36, run.repeats, run.repeats == 1 ? "" : "s");
    s += b;
    std::snprintf(b, sizeof b,
                  "<text transform=\"translate(%g %g) rotate(-90)\" text-anchor=\"middle\">rmse %s "
                  "[linear RGB, 1 = full scale]</text>\n",
                  pl - 52, top + ph / 2, k ? "over the whole image" : "over covered pixels");
    s += b;
    return s;
}

// Panel k's start-up lines (no run of that renderer can lie left of its line) and curves.
std::string svg_curves_of_panel(const SvgFrame& fr, int k, const StudyRun& run, const SvgCurves& curves) {
    char b[512];
    std::string s;
    const double top = fr.top, ph = fr.ph;
    for (const StudyRenderer& r : run.renderers) {
        if (!r.unavailable.empty() || !(r.startup_seconds > 0)) continue;
        const double x = fr.X(k, r.startup_seconds);
        std::snprintf(b, sizeof b,
                      "<line x1=\"%.1f\" y1=\"%g\" x2=\"%.1f\" y2=\"%g\" stroke=\"#888\" stroke-dasharray=\"4 3\"/>\n"
                      "<text x=\"%.1f\" y=\"%g\" fill=\"#666\" font-size=\"10\" transform=\"rotate(-90 %.1f %g)\">%s start-up</text>\n",
                      x, top, x, top + ph, x - 3, top + ph - 4, x - 3, top + ph - 4, xml_escape(r.name).c_str());
        s += b;
    }
    for (size_t ci = 0; ci < curves.order.size(); ++ci) {
        const char* colour = curve_colour(ci);
        std::string pts, marks;
        for (const StudyPoint* p : curves.points.at(curves.order[ci])) {
            const double e = panel_error(*p, k);
            if (!std::isfinite(e) || !(e > 0) || !(p->wall_seconds > 0)) continue;
            std::snprintf(b, sizeof b, "%.1f,%.1f ", fr.X(k, p->wall_seconds), fr.Y(k, e));
            pts += b;
            std::snprintf(b, sizeof b,
                          "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"3.5\" stroke=\"%s\" fill=\"%s\"><title>%s = %g: rmse %.3g, %.3g s%s</title></circle>\n",
                          fr.X(k, p->wall_seconds), fr.Y(k, e), colour, p->startup_bound ? "white" : colour,
                          xml_escape(p->knob).c_str(), p->value, e, p->wall_seconds,
                          p->startup_bound ? " (start-up bound)" : "");
            marks += b;
        }
        if (!pts.empty())
            s += std::string("<polyline fill=\"none\" stroke=\"") + colour + "\" stroke-width=\"1.5\" points=\"" + pts + "\"/>\n";
        s += marks;
    }
    return s;
}

// The legend, with each curve's fitted orders (covered, whole) where there are some.
std::string svg_legend(const SvgFrame& fr, const SvgCurves& curves, const SceneStudy& sc) {
    char b[512];
    std::string s;
    const double lx = fr.left + 2 * fr.panel_w + fr.gap + 16;
    double ly = fr.top + 4;
    for (size_t ci = 0; ci < curves.order.size(); ++ci) {
        const char* colour = curve_colour(ci);
        const StudyPoint& first = *curves.points.at(curves.order[ci]).front();
        std::string label = curves.order[ci];
        std::string fitted;
        for (const OrderFit& f : sc.orders)
            if (f.points > 0 && f.renderer == first.renderer && f.knob == first.knob && f.variant == first.variant) {
                std::snprintf(b, sizeof b, "%s%s %.2f", fitted.empty() ? "" : ", ", f.error == "whole rmse" ? "whole" : f.error == "noise" ? "noise" : "covered", f.order);
                fitted += b;
            }
        std::snprintf(b, sizeof b, "<line x1=\"%g\" y1=\"%.1f\" x2=\"%g\" y2=\"%.1f\" stroke=\"%s\" stroke-width=\"2\"/>\n", lx, ly,
                      lx + 18, ly, colour);
        s += b;
        std::snprintf(b, sizeof b, "<text x=\"%g\" y=\"%.1f\" font-size=\"11\">", lx + 22, ly + 4);
        s += b + xml_escape(label) + "</text>\n";
        ly += 14;
        if (!fitted.empty()) {
            std::snprintf(b, sizeof b, "<text x=\"%g\" y=\"%.1f\" font-size=\"10\" fill=\"#444\">order: ", lx + 22, ly + 2);
            s += b + xml_escape(fitted) + "</text>\n";
            ly += 13;
        }
        ly += 3;
    }
    ly += 8;
    s += "<circle cx=\"" + num(lx + 9) + "\" cy=\"" + num(ly) + "\" r=\"3.5\" stroke=\"black\" fill=\"white\"/>";
    s += "<text x=\"" + num(lx + 22) + "\" y=\"" + num(ly + 4) + "\" font-size=\"11\">start-up bound (start-up &#8805; half the time)</text>\n";
    ly += 16;
    s += "<text x=\"" + num(lx) + "\" y=\"" + num(ly + 4) + "\" font-size=\"11\">order: slope of log rmse against log knob</text>\n";
    return s;
}

}  // namespace

std::string study_svg(const SceneStudy& sc, const StudyRun& run) {
    const SvgFrame fr = svg_frame(sc, run);
    const double W = fr.left + 2 * fr.panel_w + fr.gap + fr.legend_w, H = fr.top + fr.ph + 70;
    char b[512];
    std::string s;
    std::snprintf(b, sizeof b,
                  "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%g\" height=\"%g\" viewBox=\"0 0 %g %g\" "
                  "font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n",
                  W, H, W, H);
    s += b;
    s += "<text x=\"" + num(fr.left) + "\" y=\"24\" font-size=\"15\">Work-precision: " + xml_escape(sc.name) + " (" +
         std::to_string(sc.width) + " x " + std::to_string(sc.height) + " px)</text>\n";
    s += "<text x=\"" + num(fr.left) + "\" y=\"42\" fill=\"#555\">" + xml_escape(sc.description.substr(0, 160)) + "</text>\n";
    const SvgCurves curves = svg_curves(sc);
    for (int k = 0; k < 2; ++k) s += svg_axes(fr, k, run) + svg_curves_of_panel(fr, k, run, curves);
    s += svg_legend(fr, curves, sc);
    s += "</svg>\n";
    return s;
}

std::string orders_table(const StudyRun& run) {
    std::string out;
    char b[400];
    std::snprintf(b, sizeof b, "%-20s %-18s %-11s %-26s %-13s %8s %6s  %s\n", "scene", "renderer", "knob", "variant", "error",
                  "order", "r2", "range / why");
    out += b;
    for (const SceneStudy& sc : run.scenes)
        for (const OrderFit& f : sc.orders) {
            if (f.points > 0)
                std::snprintf(b, sizeof b, "%-20s %-18s %-11s %-26s %-13s %8.2f %6.3f  %g..%g (%d points)%s%s\n", sc.name.c_str(),
                              f.renderer.c_str(), f.knob.c_str(), f.variant.c_str(), f.error.c_str(), f.order, f.r2, f.from, f.to, f.points,
                              f.why.empty() ? "" : "; ", f.why.c_str());
            else
                std::snprintf(b, sizeof b, "%-20s %-18s %-11s %-26s %-13s %8s %6s  %s\n", sc.name.c_str(), f.renderer.c_str(),
                              f.knob.c_str(), f.variant.c_str(), f.error.c_str(), "-", "-", f.why.c_str());
            out += b;
        }
    return out;
}

Expected<bool> write_study(const std::string& dir, const StudyRun& run) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) return Error{dir + ": cannot create the folder: " + ec.message()};
    const std::filesystem::path d(dir);
    if (auto ok = write_text_file_atomically((d / "study.csv").string(), study_csv(run)); !ok) return ok;
    const nlohmann::json doc = study_json(run);
    if (auto ok = write_text_file_atomically((d / "study.json").string(), doc.dump(2) + "\n"); !ok) return ok;
    for (const SceneStudy& sc : run.scenes)
        if (auto ok = write_text_file_atomically((d / (sc.name + ".svg")).string(), study_svg(sc, run)); !ok) return ok;
    // index.html: the study's section in the folder's cross-validation page, or a page of its own.
    return write_index_html(dir, nullptr, &doc);
}

}  // namespace phongref
