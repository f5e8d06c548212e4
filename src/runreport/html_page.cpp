#include "runreport/html_page.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <sstream>

#include "base/format.h"
#include "runreport/json_fields.h"
#include "runreport/run_doc.h"
#include "base/read_file.h"
#include "base/text_file.h"

namespace phongref {

namespace {

using nlohmann::json;


double number(const json& j, const char* key, double fallback = 0) {
    auto it = j.find(key);
    return it != j.end() && it->is_number() ? it->get<double>() : fallback;
}

std::string fmt(double v, const char* f = "%.3g") { return format_figure(v, f); }

std::string verdict(const json& r) {
    if (!text(r, "error").empty()) return "ERROR";
    return r.value("passed", false) ? "PASS" : "FAIL";
}

// Every report's anchor (its section's id, and "#" + it the summary's link) and its files'
// URLs, NAME/RENDERER/FILE: a document edited by hand can hold any text in these fields.
std::string anchor(const json& r) { return "r-" + url_escape(text(r, "name")) + "-" + url_escape(text(r, "renderer")); }
std::optional<std::string> file_url(const json& r, const std::string& file) {
    return relative_url({text(r, "name"), text(r, "renderer"), file});
}
// ATTRIBUTE='URL' for a file of the report, or nothing when its name cannot be one.
std::string url_attribute(const char* attribute, const json& r, const std::string& file) {
    const auto url = file_url(r, file);
    return url ? std::string(" ") + attribute + "='" + html_escape(*url) + "'" : std::string();
}

const char* kStyle = R"CSS(
body{font:14px/1.4 system-ui,sans-serif;margin:1.5em;color:#222;background:#fff}
h1{font-size:1.4em}h2{font-size:1.15em;margin-top:2em;border-top:1px solid #ccc;padding-top:.8em}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:2px 6px;text-align:left;vertical-align:top}
.PASS{color:#176b1c}.FAIL,.ERROR{color:#b00020;font-weight:bold}.na{color:#777}
figure{display:inline-block;margin:0 .8em .8em 0;vertical-align:top}figcaption{font-size:.85em;color:#555}
img.preview{width:256px;image-rendering:pixelated;border:1px solid #ddd}
pre{white-space:pre-wrap;background:#f6f6f6;padding:.5em}
svg{border:1px solid #ddd;background:#fff;margin:0 .8em .8em 0}
#broken{display:none;color:#b00020;font-weight:bold}
)CSS";

// The status of a kind of check in one report, as the summary table shows it (kind_status).
std::string kind_cell(const json& r, const std::string& kind) {
    const KindStatus k = kind_status(r, kind);
    if (!k.any) return "<td class=na>-</td>";
    if (!k.pass && !k.fail) return "<td class=na>n/a</td>";
    return std::string("<td class=") + (k.fail ? "FAIL>FAIL " : "PASS>PASS ") + fmt(k.share, "%.2f") + "</td>";
}

// I_external / I_phongref against n.l: Lambert's law in both is the line at 1; the band is the
// falloff threshold.
void falloff_plot(std::ostringstream& s, const json& check, double threshold) {
    const json& plot = field(field(check, "figures"), "plot", true);
    if (plot.empty()) return;
    double lo = 1 - 2 * threshold, hi = 1 + 2 * threshold;
    for (const json& p : plot)
        if (p.size() == 2 && p[1].is_number()) lo = std::min(lo, p[1].get<double>()), hi = std::max(hi, p[1].get<double>());
    const double W = 360, H = 220, L = 50, B = 30, T = 10, R = 10;
    auto X = [&](double c) { return L + c * (W - L - R); };
    auto Y = [&](double v) { return T + (hi - v) / (hi - lo) * (H - T - B); };
    s << "<figure><svg width=" << W << " height=" << H << " viewBox='0 0 " << W << " " << H << "' role=img>"
      << "<rect x=" << X(0) << " y=" << Y(1 + threshold) << " width=" << X(1) - X(0) << " height=" << Y(1 - threshold) - Y(1 + threshold)
      << " fill='#e6f2e6'/>"
      << "<line x1=" << X(0) << " x2=" << X(1) << " y1=" << Y(1) << " y2=" << Y(1) << " stroke='#176b1c'/>";
    for (const json& p : plot)
        if (p.size() == 2 && p[0].is_number() && p[1].is_number())
            s << "<circle cx=" << fmt(X(p[0].get<double>()), "%.2f") << " cy=" << fmt(Y(p[1].get<double>()), "%.2f")
              << " r=1.6 fill='#1f4fa0'/>";
    s << "<line x1=" << X(0) << " x2=" << X(1) << " y1=" << H - B << " y2=" << H - B << " stroke='#444'/>"
      << "<line x1=" << L << " x2=" << L << " y1=" << T << " y2=" << H - B << " stroke='#444'/>"
      << "<text x=" << X(0) << " y=" << H - 8 << " font-size=11>0</text><text x=" << X(1) - 8 << " y=" << H - 8
      << " font-size=11>1</text><text x=" << X(0.5) - 10 << " y=" << H - 8 << " font-size=11>n·l</text>"
      << "<text x=2 y=" << Y(hi) + 10 << " font-size=11>" << fmt(hi, "%.4g") << "</text><text x=2 y=" << Y(lo)
      << " font-size=11>" << fmt(lo, "%.4g") << "</text><text x=2 y=" << Y(1) + 4 << " font-size=11>1</text></svg>"
      << "<figcaption>" << html_escape(text(check, "name")) << ": I_external / I_phongref against n·l (" << plot.size()
      << " of the fitted pixels; band ±" << fmt(threshold) << ")</figcaption></figure>\n";
}

const json* image_for_pass(const json& r, const std::string& pass) {
    for (const json& im : field(r, "images", true))
        if (text(im, "pass") == pass) return &im;
    return nullptr;
}

// A crop of the specular previews around each highlight: phongref's centre a circle, the
// external renderer's a cross (PeakFit's coordinates are continuous, pixel i spanning [i, i + 1]).
void highlight_crops(std::ostringstream& s, const json& r, const json& check) {
    std::string pass = "specular_light" + text(check, "light");
    if (!text(check, "variant").empty()) pass += "_" + text(check, "variant");
    const json* im = image_for_pass(r, pass);
    if (!im) return;
    const int w = r.value("width", 0), h = r.value("height", 0);
    const json& pairs = field(field(check, "figures"), "pairs", true);
    int k = 0;
    for (const json& pair : pairs) {
        const json& p = field(pair, "phongref");
        if (!p.contains("x")) continue;
        const double px = number(p, "x"), py = number(p, "y");
        const double half = 12;
        const double x0 = std::clamp(std::floor(px - half), 0.0, std::max(0.0, w - 2 * half));
        const double y0 = std::clamp(std::floor(py - half), 0.0, std::max(0.0, h - 2 * half));
        for (const char* side : {"phongref_png", "external_png"}) {
            s << "<figure><svg width=192 height=192 viewBox='" << x0 << " " << y0 << " " << 2 * half << " " << 2 * half
              << "'><image" << url_attribute("href", r, text(*im, side)) << " x=0 y=0 width=" << w << " height=" << h
              << " style='image-rendering:pixelated'/>"
              << "<circle cx=" << fmt(px, "%.3f") << " cy=" << fmt(py, "%.3f")
              << " r=1.2 fill=none stroke='#00c8ff' stroke-width=0.25/>";
            if (pair.contains("external")) {
                const json& e = pair["external"];
                const double ex = number(e, "x"), ey = number(e, "y");
                s << "<path d='M" << fmt(ex - 1.2, "%.3f") << " " << fmt(ey, "%.3f") << "h2.4M" << fmt(ex, "%.3f") << " "
                  << fmt(ey - 1.2, "%.3f") << "v2.4' stroke='#ff3df5' stroke-width=0.25/>";
            }
            s << "</svg><figcaption>" << html_escape(text(check, "name")) << " #" << k << ", "
              << (std::string(side) == "phongref_png" ? "phongref" : html_escape(text(r, "renderer"))) << ": phongref's centre ○ ("
              << fmt(number(p, "x"), "%.2f") << ", " << fmt(number(p, "y"), "%.2f") << ")";
            if (pair.contains("external"))
                s << ", external + (" << fmt(number(pair["external"], "x"), "%.2f") << ", " << fmt(number(pair["external"], "y"), "%.2f")
                  << "), " << fmt(number(pair, "distance_px")) << " px apart";
            s << "</figcaption></figure>";
        }
        s << "\n";
        ++k;
    }
}

void section(std::ostringstream& s, const json& r) {
    const std::string v = verdict(r);
    s << "<section id='" << html_escape(anchor(r)) << "'><h2>" << html_escape(text(r, "scene")) << " · "
      << html_escape(text(r, "renderer")) << " · <span class=" << v << ">" << v << "</span></h2>\n";
    if (!text(r, "mutation").empty()) s << "<p>Mutation: " << html_escape(text(r, "mutation")) << "</p>\n";
    if (!text(r, "error").empty()) s << "<p class=ERROR>The external render failed:</p><pre>" << html_escape(text(r, "error")) << "</pre>\n";
    if (!text(r, "error_log").empty())
        s << "<p>The end of its log:</p><pre>" << html_escape(text(r, "error_log")) << "</pre>\n";
    for (const json& im : field(r, "images", true)) {
        s << "<div>";
        const std::pair<const char*, const char*> sides[] = {{"phongref_png", "phongref_exr"}, {"external_png", "external_exr"}};
        for (const auto& [png, exr] : sides)
            s << "<figure><a" << url_attribute("href", r, text(im, exr)) << "><img class=preview" << url_attribute("src", r, text(im, png))
              << " alt='" << html_escape(text(im, png)) << "'></a><figcaption>"
              << html_escape(std::string(png) == "phongref_png" ? "phongref" : text(r, "renderer")) << " " << html_escape(text(im, "pass"))
              << (number(im, "preview_scale", 1) != 1 ? " (shown ×" + fmt(number(im, "preview_scale", 1)) + ")" : std::string())
              << "</figcaption></figure>";
        s << "<figure><img class=preview" << url_attribute("src", r, text(im, "heat_png")) << " alt='"
          << html_escape(text(im, "heat_png")) << "'><figcaption>|difference| heat map</figcaption></figure></div>\n";
    }
    const json& checks = field(r, "checks", true);
    if (!checks.empty()) {
        s << "<table><tr><th>check</th><th>status</th><th>worst figure</th><th>share of threshold</th><th>why</th></tr>\n";
        for (const json& c : checks) {
            const std::string st = text(c, "status");
            s << "<tr><td>" << html_escape(text(c, "name")) << "</td><td class=" << (st == "pass" ? "PASS" : st == "fail" ? "FAIL" : "na")
              << ">" << html_escape(st) << "</td><td>" << html_escape(text(c, "worst")) << "</td><td>"
              << (st == "not measurable" ? std::string("-") : fmt(number(c, "threshold_share", INFINITY), "%.2f")) << "</td><td>";
            if (!text(c, "reason").empty()) s << html_escape(text(c, "reason"));
            for (const json& f : field(c, "failures", true)) s << html_escape(f.get<std::string>()) << "<br>";
            s << "</td></tr>\n";
        }
        s << "</table>\n";
    }
    const double falloff_rel = field(r, "thresholds").value("falloff_rel", 0.01);
    for (const json& c : checks) {
        if (text(c, "check") == "falloff") falloff_plot(s, c, falloff_rel);
        if (text(c, "check") == "highlights") highlight_crops(s, r, c);
    }
    auto list = [&](const char* title, const json& items) {
        if (items.empty()) return;
        s << "<p>" << title << ":</p><ul>";
        for (const json& n : items) s << "<li>" << html_escape(n.is_string() ? n.get<std::string>() : text(n, "what")) << "</li>";
        s << "</ul>\n";
    };
    list("Notes (what the export decomposed or approximated)", field(r, "notes", true));
    list("Approximations", field(r, "approximations", true));
    list("Failures", field(r, "failures", true));
    const json& sec = field(r, "seconds");
    s << "<p>Time: phongref <span class=time>" << fmt(number(sec, "phongref"), "%.2f") << "</span> s, "
      << html_escape(text(r, "renderer")) << " <span class=time>" << fmt(number(sec, "external"), "%.2f") << "</span> s. Files: <a"
      << url_attribute("href", r, "report.json") << ">report.json</a></p></section>\n";
}

// A study figure: "n/a" when it is missing (a failed point has none: NaN is not JSON).
std::string figure(const json& j, const char* key, const char* f = "%.3g") {
    auto it = j.is_object() ? j.find(key) : j.end();
    return it != j.end() && it->is_number() ? fmt(it->get<double>(), f) : std::string("n/a");
}

void study_scene(std::ostringstream& s, const json& sc) {
    const std::string name = text(sc, "name");
    const auto svg = relative_url({name + ".svg"});  // study_output.cpp writes NAME.svg
    s << "<h3 id='study-" << url_escape(name) << "'>" << html_escape(name) << " <small>("
      << html_escape(text(sc, "path")) << ", " << sc.value("width", 0) << " × " << sc.value("height", 0) << ")</small></h3>\n";
    if (!text(sc, "description").empty()) s << "<p>" << html_escape(text(sc, "description")) << "</p>\n";
    const json& ref = field(sc, "reference");
    s << "<p>Reference: the analytic mode at the pixel centres, and a " << ref.value("box_grid", 0) << " × "
      << ref.value("box_grid", 0) << " box grid for supersampled images (its own rmse " << figure(ref, "box_floor_rmse")
      << " whole, " << figure(ref, "box_floor_covered_rmse") << " covered).</p>\n"
      << "<p><img" << (svg ? " src='" + html_escape(*svg) + "'" : std::string()) << " alt='error against wall time for "
      << html_escape(name) << "' style='max-width:100%'></p>\n";
    s << "<table><tr><th>renderer</th><th>knob</th><th>variant</th><th>fitted order</th><th>range</th><th>points</th>"
         "<th>r²</th><th>error</th><th>note</th></tr>\n";
    for (const json& f : field(sc, "orders", true)) {
        const bool fitted = f.contains("order");
        s << "<tr><td>" << html_escape(text(f, "renderer")) << "</td><td>" << html_escape(text(f, "knob")) << "</td><td>"
          << html_escape(text(f, "variant")) << "</td><td>" << (fitted ? figure(f, "order", "%.2f") : "not fitted")
          << "</td><td>" << (fitted ? figure(f, "from", "%g") + " – " + figure(f, "to", "%g") : "") << "</td><td>"
          << (fitted ? html_escape(text(f, "points")) : "") << "</td><td>" << (fitted ? figure(f, "r2", "%.3f") : "") << "</td><td>"
          << html_escape(text(f, "error")) << "</td><td>" << html_escape(text(f, "why")) << "</td></tr>\n";
    }
    s << "</table>\n";
    const json& points = field(sc, "points", true);
    s << "<details><summary>" << points.size() << " points</summary><table><tr><th>renderer</th><th>knob</th>"
         "<th>variant</th><th>value</th><th>covered rmse</th><th>whole rmse</th><th>whole max abs</th><th>wall s</th>"
         "<th>s without start-up</th><th>start-up bound</th><th>note</th></tr>\n";
    for (const json& p : points)
        s << "<tr><td>" << html_escape(text(p, "renderer")) << "</td><td>" << html_escape(text(p, "knob")) << "</td><td>"
          << html_escape(text(p, "variant")) << "</td><td>" << figure(p, "value", "%g") << "</td><td>"
          << figure(field(p, "covered"), "rmse") << "</td><td>" << figure(field(p, "whole"), "rmse") << "</td><td>"
          << figure(field(p, "whole"), "max_abs") << "</td><td class=time>" << figure(p, "wall_seconds") << "</td><td class=time>"
          << figure(p, "seconds_excluding_startup") << "</td><td>" << (p.value("startup_bound", false) ? "yes" : "")
          << "</td><td>" << html_escape(text(p, "note")) << "</td></tr>\n";
    s << "</table></details>\n";
}

}  // namespace

std::string url_escape(std::string_view t) {
    static const char* kHex = "0123456789ABCDEF";
    std::string u;
    for (unsigned char c : t) {
        if ((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' || c == '.' || c == '_' || c == '~')
            u += char(c);
        else u += {'%', kHex[c >> 4], kHex[c & 15]};
    }
    return u;
}

std::optional<std::string> relative_url(std::initializer_list<std::string_view> components) {
    std::string url;
    for (std::string_view c : components) {
        if (c.empty() || c == "." || c == ".." || c.find_first_of(std::string_view("/\\\0", 3)) != std::string_view::npos) return std::nullopt;
        if (!url.empty()) url += '/';
        url += url_escape(c);
    }
    if (url.empty()) return std::nullopt;
    return url;
}

std::string html_escape(const std::string& t) {
    std::string out;
    out.reserve(t.size());
    for (char c : t) switch (c) {
            case '&': out += "&amp;"; break;
            case '<': out += "&lt;"; break;
            case '>': out += "&gt;"; break;
            case '"': out += "&quot;"; break;
            case '\'': out += "&#39;"; break;
            default: out += c;
        }
    return out;
}

std::string xml_escape(const std::string& t) {
    std::string printable = t;
    for (char& c : printable)
        if ((unsigned char)c < 0x20 || c == 0x7f) c = ' ';
    return html_escape(printable);
}

std::string csv_field(const std::string& s) {
    std::string v = s;
    // OWASP, "CSV Injection" (owasp.org/www-community/attacks/CSV_Injection): a cell that
    // begins with = + - @, TAB (0x09) or CR (0x0D) can be run as a formula by a spreadsheet;
    // a leading ' makes it text. A spreadsheet skips a leading TAB or CR before '=', so those
    // two are guarded as well.
    if (!v.empty() && (v[0] == '=' || v[0] == '+' || v[0] == '-' || v[0] == '@' || v[0] == '\t' || v[0] == '\r')) v = "'" + v;
    if (v.find_first_of(",\"\n\r") == std::string::npos) return v;
    std::string q = "\"";
    for (char c : v) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
}

std::string html_page(const json& doc, const json* study) {
    std::ostringstream s;
    const json& run = field(doc, "run");
    const json& sum = field(doc, "summary");
    s << "<!DOCTYPE html>\n<html lang=en><head><meta charset=utf-8><title>phongref crossval: " << sum.value("passed", 0) << " passed, "
      << sum.value("failed", 0) << " failed, " << sum.value("errors", 0) << " errors</title><style>" << kStyle << "</style></head><body>\n"
      << "<h1>phongref crossval</h1>\n<p>phongref " << html_escape(text(run, "phongref_version")) << " against "
      << html_escape(field(run, "renderers", true).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)) << "; options " << html_escape(field(run, "options").dump(-1, ' ', false, nlohmann::json::error_handler_t::replace))
      << ". " << sum.value("passed", 0) << " passed, " << sum.value("failed", 0) << " failed, " << sum.value("errors", 0) << " errors of "
      << field(doc, "reports", true).size() << " (" << sum.value("scenes", 0) << " scenes × " << sum.value("renderers", 0)
      << " renderers); wall <span class=time>" << fmt(doc.value("wall_seconds", 0.0), "%.1f") << "</span> s. Cells: PASS, FAIL or "
      << "n/a (not measurable) with the largest figure over its threshold among that kind's checks. <a href='crossval.json'>crossval.json</a></p>\n"
      << "<p id=broken></p>\n";
    std::vector<const json*> order;
    for (const json& r : field(doc, "reports", true)) order.push_back(&r);
    std::stable_sort(order.begin(), order.end(), [](const json* a, const json* b) {
        return (verdict(*a) != "PASS") > (verdict(*b) != "PASS");
    });
    s << "<table id=summary><tr><th>scene</th><th>renderer</th><th>result</th><th>image</th><th>falloff</th><th>highlights</th><th>first failure</th></tr>\n";
    for (const json* r : order) {
        const std::string v = verdict(*r);
        std::string why = !text(*r, "error").empty() ? text(*r, "error")
                          : field(*r, "failures", true).empty() ? std::string()
                                                                          : (*r)["failures"][0].get<std::string>();
        if (const size_t nl = why.find('\n'); nl != std::string::npos) why.resize(nl);
        s << "<tr><td><a href='#" << html_escape(anchor(*r)) << "'>" << html_escape(text(*r, "scene")) << "</a></td><td>"
          << html_escape(text(*r, "renderer")) << "</td><td class=" << v << ">" << v << "</td>" << kind_cell(*r, "image")
          << kind_cell(*r, "falloff") << kind_cell(*r, "highlights") << "<td>" << html_escape(why) << "</td></tr>\n";
    }
    s << "</table>\n";
    if (study) s << "<p><a href='#study'>Work-precision study</a> of " << field(*study, "scenes", true).size()
                 << " scene(s), after the reports.</p>\n";
    for (const json* r : order) section(s, *r);
    if (study) s << study_section(*study);
    // Opened from somewhere other than its folder, the previews do not load: say so.
    s << "<script>addEventListener('load',function(){var n=0;for(const i of document.images)if(!i.complete||i.naturalWidth===0)n++;"
         "document.body.dataset.brokenImages=n;if(n){var b=document.getElementById('broken');b.style.display='block';"
         "b.textContent=n+' image(s) did not load: open index.html from its run folder.';}});</script>\n";
    s << "</body></html>\n";
    return s.str();
}

std::string study_section(const json& study) {
    std::ostringstream s;
    const json& machine = field(study, "machine");
    s << "<section id=study><h2>Work-precision study</h2>\n<p>Error against run time for each renderer's cost knob "
         "(docs/study.md): range " << html_escape(text(study, "range")) << ", " << study.value("repeats", 0)
      << " repeat(s) per point (median), " << machine.value("cores", 0) << " cores, timing noise "
      << fmt(100 * number(machine, "timing_noise"), "%.1f") << " % (median spread of repeats); wall <span class=time>"
      << fmt(study.value("wall_seconds", 0.0), "%.1f") << "</span> s. <a href='study.csv'>study.csv</a>, "
      << "<a href='study.json'>study.json</a></p>\n<ul>\n";
    for (const json& r : field(study, "renderers", true)) {
        s << "<li>" << html_escape(text(r, "name")) << ": ";
        if (!text(r, "unavailable").empty()) s << "not studied: " << html_escape(text(r, "unavailable"));
        else s << "start-up " << figure(r, "startup_seconds") << " s";
        s << "</li>\n";
    }
    for (const json& n : field(study, "notes", true))
        if (n.is_string()) s << "<li>note: " << html_escape(n.get<std::string>()) << "</li>\n";
    s << "</ul>\n";
    for (const json& sc : field(study, "scenes", true)) study_scene(s, sc);
    s << "</section>\n";
    return s.str();
}

std::string study_page(const json& study) {
    std::ostringstream s;
    s << "<!DOCTYPE html>\n<html lang=en><head><meta charset=utf-8><title>phongref study: " << field(study, "scenes", true).size()
      << " scene(s)</title><style>" << kStyle << "</style></head><body>\n<h1>phongref study</h1>\n" << study_section(study)
      << "</body></html>\n";
    return s.str();
}

Expected<bool> check_study_doc(const json& doc) {
    if (std::string e = wrong_value(doc, "the document", "object"); !e.empty()) return Error{e};
    if (auto e = first_wrong(doc, "", {{"repeats", "number"}, {"machine", "object"}, {"wall_seconds", "number"}, {"renderers", "array"},
                                       {"notes", "array"}, {"scenes", "array"}});
        !e.empty())
        return Error{e};
    if (auto e = wrong_type(field(doc, "machine"), "machine.", "cores", "number"); !e.empty()) return Error{e};
    const json& scenes = field(doc, "scenes", true);
    for (size_t i = 0; i < scenes.size(); ++i) {
        const std::string at = "scenes[" + std::to_string(i) + "]";
        if (std::string e = wrong_value(scenes[i], at, "object"); !e.empty()) return Error{e};
        const json& sc = scenes[i];
        if (auto e = first_wrong(sc, at + ".", {{"width", "number"}, {"height", "number"}, {"reference", "object"},
                                                {"orders", "array"}, {"points", "array"}});
            !e.empty())
            return Error{e};
        if (auto e = wrong_type(field(sc, "reference"), at + ".reference.", "box_grid", "number"); !e.empty()) return Error{e};
        if (auto e = wrong_element(sc, at + ".", "points", "object"); !e.empty()) return Error{e};
        const json& points = field(sc, "points", true);
        for (size_t k = 0; k < points.size(); ++k)
            if (auto e = wrong_type(points[k], at + ".points[" + std::to_string(k) + "].", "startup_bound", "boolean"); !e.empty())
                return Error{e};
    }
    return true;
}

namespace {
// DIR/NAME as JSON of the given format, checked once by CHECK (so the page meets no field of
// another type); nullopt when the file is not there. A file that is there but unreadable, of
// another format or with a field of another type is an error naming it (its index must not
// silently drop it).
Expected<std::optional<json>> read_report(const std::string& dir, const char* name, const std::string& format,
                                          Expected<bool> (*check)(const json&)) {
    const std::string path = (std::filesystem::path(dir) / name).string();
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) return std::optional<json>();
    auto text_read = read_regular_file(path);
    if (!text_read) return text_read.error();
    json j = json::parse(*text_read, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded() || !j.is_object() || !j.contains("format") || j["format"] != format)
        return Error{path + ": not a " + format + " document; index.html not written"};
    if (auto ok = check(j); !ok) return Error{path + ": " + ok.error().message + "; index.html not written"};
    return std::optional<json>(std::move(j));
}
}  // namespace

Expected<bool> write_index_html(const std::string& dir, const json* crossval_doc, const json* study_doc) {
    std::optional<json> crossval, study;
    if (!crossval_doc) {
        auto c = read_report(dir, "crossval.json", kRunFormat, check_run_doc);
        if (!c) return c.error();
        crossval = std::move(*c);
        if (crossval) crossval_doc = &*crossval;
    }
    if (!study_doc) {
        auto st = read_report(dir, "study.json", kStudyFormat, check_study_doc);
        if (!st) return st.error();
        study = std::move(*st);
        if (study) study_doc = &*study;
    }
    const std::string path = (std::filesystem::path(dir) / "index.html").string();
    if (!crossval_doc && !study_doc) return true;
    std::string page;
    try {
        page = crossval_doc ? html_page(*crossval_doc, study_doc) : study_page(*study_doc);
    } catch (const json::exception& e) {
        // A document edited by hand can hold a field of another type than phongref writes.
        return Error{path + ": not written: crossval.json or study.json holds a field of an unexpected type (" +
                     one_line(e.what()) + ")"};
    }
    return write_text_file_atomically(path, page);
}

}  // namespace phongref
