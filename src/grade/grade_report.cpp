#include "grade/grade_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "base/format.h"
#include "runreport/html_page.h"
#include "runreport/json_fields.h"
#include "scene/safe_copy.h"
#include "base/text_file.h"
#include "scene/text_sanitize.h"

namespace phongref {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// JSON has no infinity: non-finite figures are written as strings, as compare.h's metrics are.
json number_or_text(double v) {
    if (std::isfinite(v)) return v;
    return std::isnan(v) ? "nan" : v > 0 ? "inf" : "-inf";
}

std::string fmt(double v, const char* f = "%.4g") { return format_figure(v, f); }

double num(const json& j, const char* key) {
    auto it = j.find(key);
    if (it == j.end()) return 0;
    if (it->is_number()) return it->get<double>();
    if (it->is_string()) return it->get<std::string>() == "inf" ? INFINITY : it->get<std::string>() == "-inf" ? -INFINITY : NAN;
    return 0;
}

// Every string of the document through the one sanitiser (printable_text): a student folder's
// name, an OpenImageIO message quoting its path, the assignment's title and paths are input,
// and reach JSON (nlohmann throws on bad UTF-8), the CSV, the text files, the page and the
// terminal. Iterative, so a deep document from a hostile shard cannot exhaust the stack.
void sanitize_strings(json& doc) {
    std::vector<json*> todo = {&doc};
    while (!todo.empty()) {
        json* j = todo.back();
        todo.pop_back();
        if (j->is_string()) {
            std::string& v = j->get_ref<std::string&>();
            v = printable_text(v);
        } else if (j->is_structured()) {
            for (json& child : *j) todo.push_back(&child);
        }
    }
}

// The continuous fits (grade/fit.h): every group tried, and which one the feedback names.
// No time is written: the document is the same on every run.
json fit_json(const FitReport& r) {
    json tried = json::array();
    for (const FitResult& f : r.tried) {
        json params = json::array();
        for (const FitParameter& p : f.parameters)
            params.push_back({{"name", p.name}, {"value", number_or_text(p.value)}, {"sigma", number_or_text(p.sigma)},
                              {"asked", number_or_text(p.asked)}, {"determined", p.determined}});
        tried.push_back({{"group", fit_group_name(f.group)}, {"light", f.light}, {"start", f.start}, {"converged", f.converged},
                         {"determined", f.determined}, {"iterations", f.iterations}, {"trials", f.trials}, {"renders", f.renders},
                         {"rms_start", number_or_text(f.rms_start)}, {"rms", number_or_text(f.rms)},
                         {"share_outside", number_or_text(f.share_outside)}, {"share_tolerance", number_or_text(f.share_tolerance)},
                         {"gross_pixels", f.gross_pixels}, {"explains", f.explains}, {"note", f.note}, {"parameters", params}});
    }
    json out = {{"named", r.named ? json(*r.named) : json()}, {"renders", r.renders}, {"tolerance", r.tolerance}, {"gross_tolerance", r.gross_tolerance}, {"tried", tried}};
    if (!r.not_fitted.empty()) out["not_fitted"] = r.not_fitted;
    if (!r.start_not_fitted.empty()) out["start_not_fitted"] = r.start_not_fitted;
    return out;
}

// A shader submission's probes (grade.h, ProbeResult; docs/shader-assignments.md, "Probes").
json probes_json(const std::vector<ProbeResult>& probes) {
    json out = json::array();
    for (const ProbeResult& p : probes) {
        json terms = json::array();
        for (const ProbeTerm& t : p.terms)
            terms.push_back({{"term", t.term}, {"changed", t.changed}, {"light", t.light}, {"coefficient", {number_or_text(t.coefficient[0]), number_or_text(t.coefficient[1]), number_or_text(t.coefficient[2])}}});
        out.push_back({{"probe", p.probe}, {"verdict", p.verdict}, {"surface", p.surface}, {"shows", number_or_text(p.shows)},
                       {"share", number_or_text(p.share)}, {"largest", number_or_text(p.largest)},
                       {"region", {{"x0", p.region.x0}, {"y0", p.region.y0}, {"x1", p.region.x1}, {"y1", p.region.y1}, {"pixels", p.region.pixels}}},
                       {"explained", number_or_text(p.explained)}, {"terms", terms},
                       {"unswitched_share", number_or_text(p.unswitched_share)}, {"switched_share", number_or_text(p.switched_share)},
                       {"message", p.message}});
    }
    return out;
}

json scene_json(const SceneGrade& g) {
    json s;
    s["scene"] = g.scene;
    s["image"] = fs::path(g.image_path).filename().string();
    s["graded"] = g.graded;
    s["score"] = g.score;
    s["possible"] = g.possible;
    s["problems"] = json::array();
    for (const SubmissionProblem& p : g.problems) s["problems"].push_back({{"problem", problem_name(p.problem)}, {"message", p.message}});
    s["criteria"] = json::array();
    for (const CriterionResult& c : g.criteria)
        s["criteria"].push_back({{"criterion", criterion_name(c.kind)},
                                 {"verdict", to_string(c.verdict)},
                                 {"figure", number_or_text(c.figure)},
                                 {"tolerance", c.tolerance},
                                 {"points", c.points},
                                 {"score", c.score},
                                 {"detail", c.detail},
                                 {"reason", c.reason}});
    for (const CriterionResult& c : g.criteria)  // where the outliers lie, for the page's overlay
        if (!c.regions.empty()) {
            json& regions = s["criteria"][size_t(&c - g.criteria.data())]["regions"] = json::array();
            for (const PixelRegion& r : c.regions)
                regions.push_back({{"x0", r.x0}, {"y0", r.y0}, {"x1", r.x1}, {"y1", r.y1}, {"pixels", r.pixels},
                                   {"outside", number_or_text(r.outside)}});
        }
    if (g.graded) s["metrics"] = g.metrics;
    if (g.diagnosis) {
        const Diagnosis& d = *g.diagnosis;
        json dj = {{"diagnosed", d.diagnosed}, {"best", d.best_label}, {"pair", d.pair},
                   {"error_correct", d.error_correct}, {"error_best", d.error_best}, {"margin", number_or_text(d.margin)},
                   {"pair_margin", number_or_text(d.pair_margin)}, {"explains", d.explains},
                   {"share_outside", number_or_text(d.share_outside)}, {"share_tolerance", number_or_text(d.share_tolerance)},
                   {"gross_pixels", d.gross_pixels}, {"gross_farthest", number_or_text(d.gross_farthest)},
                   {"gross_tolerance", number_or_text(d.gross_tolerance)}};
        dj["mistakes"] = json::array();
        for (Mistake m : d.best) dj["mistakes"].push_back(std::string(mistake_name(m)));
        dj["equally"] = d.equally_labels;
        if (!d.undetermined_by.empty()) dj["undetermined_by"] = d.undetermined_by;
        if (!d.ruled_out.empty()) {
            dj["ruled_out"] = json::array();
            for (const Diagnosis::Contradiction& c : d.ruled_out)
                dj["ruled_out"].push_back({{"variant", c.label}, {"scene", c.scene}, {"share_outside", number_or_text(c.share_outside)},
                                           {"share_tolerance", number_or_text(c.share_tolerance)}, {"gross_pixels", c.gross_pixels},
                                           {"gross_tolerance", number_or_text(c.gross_tolerance)}});
        }
        dj["ranking"] = json::array();
        for (const auto& [label, e] : d.ranking) dj["ranking"].push_back({{"variant", label}, {"error", e}});
        s["diagnosis"] = dj;
    }
    if (g.fit) s["fit"] = fit_json(*g.fit);
    if (!g.probes.empty()) s["probes"] = probes_json(g.probes);
    s["feedback"] = g.feedback;
    return s;
}

std::string student_text(const json& st, const std::string& title) {
    std::ostringstream t;
    t << (title.empty() ? "Assignment" : title) << ": feedback for " << text(st, "id") << "\n";
    t << "Total: " << fmt(num(st, "score"), "%.2f") << " of " << fmt(num(st, "possible"), "%.2f") << " points\n";
    for (const json& s : field(st, "scenes", true)) {
        t << "\n" << text(s, "scene") << " (" << text(s, "image") << "): " << fmt(num(s, "score"), "%.2f") << " of "
          << fmt(num(s, "possible"), "%.2f") << "\n";
        for (const json& line : field(s, "feedback", true)) t << "  - " << line.get<std::string>() << "\n";
    }
    return t.str();
}

// ---- The page -----------------------------------------------------------------------------------

const char* kStyle = R"CSS(
body{font:14px/1.4 system-ui,sans-serif;margin:1.5em;color:#222;background:#fff}
h1{font-size:1.4em}h2{font-size:1.15em;margin-top:2em;border-top:1px solid #ccc;padding-top:.8em}h3{font-size:1em}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:2px 6px;text-align:left;vertical-align:top}
.pass{color:#176b1c}.fail{color:#b00020;font-weight:bold}.na{color:#777}
figure{display:inline-block;margin:0 .8em .8em 0;vertical-align:top}figcaption{font-size:.85em;color:#555}
img.preview{width:256px;image-rendering:pixelated;border:1px solid #ddd}
svg{border:1px solid #ddd;background:#fff}
.over{position:relative;display:inline-block}.over img{display:block}.over svg.boxes{position:absolute;left:1px;top:1px;width:256px;height:calc(100% - 2px);border:0;background:none;pointer-events:none}
#broken{display:none;color:#b00020;font-weight:bold}
)CSS";

std::string verdict_class(const std::string& v) { return v == "pass" ? "pass" : v == "fail" ? "fail" : "na"; }

// The histogram of totals as a share of the possible points, ten bins of 10%.
std::string histogram_svg(const json& students) {
    int bins[10] = {};
    for (const json& st : students) {
        const double p = num(st, "possible");
        const double share = p > 0 ? num(st, "score") / p : 0;
        bins[std::clamp(int(share * 10), 0, 9)]++;
    }
    const int most = std::max(1, *std::max_element(bins, bins + 10));
    std::ostringstream s;
    const int w = 400, h = 160, bw = 36;
    s << "<svg width=" << w << " height=" << h + 30 << " role=img aria-label='histogram of totals'>";
    for (int b = 0; b < 10; ++b) {
        const int bh = bins[b] * h / most;
        s << "<rect x=" << 10 + b * (bw + 2) << " y=" << h - bh << " width=" << bw << " height=" << bh << " fill='#4a78b5'/>"
          << "<text x=" << 10 + b * (bw + 2) + bw / 2 << " y=" << h + 14 << " font-size=10 text-anchor=middle>" << b * 10 << "%</text>";
        if (bins[b]) s << "<text x=" << 10 + b * (bw + 2) + bw / 2 << " y=" << h - bh - 2 << " font-size=10 text-anchor=middle>" << bins[b] << "</text>";
    }
    s << "<text x=" << w / 2 << " y=" << h + 28 << " font-size=11 text-anchor=middle>share of the possible points</text></svg>";
    return s.str();
}

// " src='URL'" for an image under the page's folder (html_page.h: the URL is built from the
// components, percent-encoded), or nothing when a name from the document cannot be one.
std::string src(std::initializer_list<std::string_view> components) {
    const auto url = relative_url(components);
    return url ? " src='" + html_escape(*url) + "'" : std::string();
}

// The outliers criterion's regions of a scene's record (grade_report's own "regions" field).
const json* outlier_regions(const json& sc) {
    for (const json& c : field(sc, "criteria", true))
        if (text(c, "criterion") == "outliers" && c.contains("regions") && c["regions"].is_array() && !c["regions"].empty())
            return &c["regions"];
    return nullptr;
}
bool has_outlier_regions(const json& sc) { return outlier_regions(sc) != nullptr; }

// Boxes drawn over the difference image where the outliers criterion found its regions, in the
// image's pixel coordinates (a viewBox of the assignment's size), each a pixel wider all round
// so that a one-pixel region shows.
std::string outlier_boxes_svg(const json& doc, const json& sc) {
    const json* regions = outlier_regions(sc);
    const double w = num(doc, "width"), h = num(doc, "height");
    if (!regions || !(w > 0) || !(h > 0)) return {};
    std::ostringstream s;
    s << "<svg class=boxes viewBox='0 0 " << fmt(w, "%g") << " " << fmt(h, "%g") << "' preserveAspectRatio=none aria-label='outlier regions'>";
    for (const json& r : *regions) {
        const double x0 = num(r, "x0"), y0 = num(r, "y0"), x1 = num(r, "x1"), y1 = num(r, "y1");
        s << "<rect x=" << fmt(x0 - 1, "%g") << " y=" << fmt(y0 - 1, "%g") << " width=" << fmt(x1 - x0 + 3, "%g")
          << " height=" << fmt(y1 - y0 + 3, "%g") << " fill=none stroke='#00e000' stroke-width=" << fmt(std::max(1.0, w / 256), "%g")
          << "><title>" << fmt(num(r, "pixels"), "%g") << " pixels</title></rect>";
    }
    s << "</svg>";
    return s.str();
}

std::string page_html(const json& doc) {
    std::ostringstream s;
    const std::string title = text(doc, "title").empty() ? "Grades" : text(doc, "title");
    s << "<!DOCTYPE html><html lang=en><head><meta charset=utf-8><title>" << html_escape(title) << "</title><style>" << kStyle
      << "</style></head><body>\n<h1>" << html_escape(title) << "</h1>\n<p id=broken></p>\n";
    const json& students = field(doc, "students", true);
    s << "<p>" << students.size() << " students, " << field(doc, "scenes", true).size() << " scenes. Assignment: "
      << html_escape(text(doc, "assignment")) << "</p>\n";
    s << "<h2>Class overview</h2>\n" << histogram_svg(students) << "\n";
    std::map<std::string, int> mistakes;
    int problems = 0;
    for (const json& st : students)
        for (const json& sc : field(st, "scenes", true)) {
            if (const json& d = field(sc, "diagnosis"); d.value("diagnosed", false))
                for (const json& m : field(d, "mistakes", true)) mistakes[m.get<std::string>()]++;
            problems += int(field(sc, "problems", true).size());
        }
    s << "<h3>Diagnosed mistakes</h3>\n";
    if (mistakes.empty()) s << "<p>None.</p>\n";
    else {
        s << "<table><tr><th>mistake</th><th>images</th></tr>\n";
        std::vector<std::pair<int, std::string>> order;
        for (const auto& [m, k] : mistakes) order.push_back({-k, m});
        std::sort(order.begin(), order.end());
        for (const auto& [k, m] : order) s << "<tr><td>" << html_escape(m) << "</td><td>" << -k << "</td></tr>\n";
        s << "</table>\n";
    }
    s << "<p>" << problems << " problems with handed-in files.</p>\n";
    s << "<h3>Students</h3>\n<table><tr><th>student</th><th>total</th>";
    for (const json& sc : field(doc, "scenes", true)) s << "<th>" << html_escape(text(sc, "name")) << "</th>";
    s << "</tr>\n";
    for (const json& st : students) {
        s << "<tr><td><a href='#s-" << url_escape(text(st, "slug")) << "'>" << html_escape(text(st, "id")) << "</a></td><td>"
          << fmt(num(st, "score"), "%.2f") << " / " << fmt(num(st, "possible"), "%.2f") << "</td>";
        for (const json& sc : field(st, "scenes", true)) s << "<td>" << fmt(num(sc, "score"), "%.2f") << "</td>";
        s << "</tr>\n";
    }
    s << "</table>\n";
    for (const json& st : students) {
        const std::string slug = text(st, "slug");
        s << "<section id='s-" << url_escape(slug) << "'><h2>" << html_escape(text(st, "id")) << " · " << fmt(num(st, "score"), "%.2f")
          << " / " << fmt(num(st, "possible"), "%.2f") << "</h2>\n";
        for (const json& sc : field(st, "scenes", true)) {
            const std::string scene = text(sc, "scene");
            s << "<h3>" << html_escape(scene) << " · " << fmt(num(sc, "score"), "%.2f") << " / " << fmt(num(sc, "possible"), "%.2f") << "</h3>\n";
            s << "<figure><img class=preview alt='reference'" << src({"images", "reference", scene + ".png"})
              << "><figcaption>phongref</figcaption></figure>";
            if (sc.value("graded", false)) {
                s << "<figure><img class=preview alt='submission'" << src({"images", slug, scene + ".png"})
                  << "><figcaption>submission</figcaption></figure>"
                  << "<figure><span class=over><img class=preview alt='difference'" << src({"images", slug, scene + "_diff.png"})
                  << ">" << outlier_boxes_svg(doc, sc) << "</span><figcaption>|difference| (white at 0.1)"
                  << (has_outlier_regions(sc) ? "; green boxes: the outliers criterion's regions" : "") << "</figcaption></figure>\n";
                s << "<table><tr><th>criterion</th><th>verdict</th><th>points</th><th>measured</th></tr>\n";
                for (const json& c : field(sc, "criteria", true)) {
                    const std::string v = text(c, "verdict");
                    s << "<tr><td>" << html_escape(text(c, "criterion")) << "</td><td class=" << verdict_class(v) << ">" << html_escape(v)
                      << "</td><td>" << fmt(num(c, "score"), "%.2f") << " / " << fmt(num(c, "points"), "%.2f") << "</td><td>"
                      << html_escape(v == "not measurable" ? text(c, "reason") : text(c, "detail")) << "</td></tr>\n";
                }
                s << "</table>\n";
            }
            s << "<ul>";
            for (const json& line : field(sc, "feedback", true)) s << "<li>" << html_escape(line.get<std::string>()) << "</li>";
            s << "</ul>\n";
        }
        s << "</section>\n";
    }
    s << "<script>addEventListener('load',function(){var n=0;for(const i of document.images)if(!i.complete||i.naturalWidth===0)n++;"
         "document.body.dataset.brokenImages=n;if(n){var b=document.getElementById('broken');b.style.display='block';"
         "b.textContent=n+' image(s) did not load: open index.html from its grading folder.';}});</script>\n";
    s << "</body></html>\n";
    return s.str();
}

std::string gradebook_csv(const json& doc) {
    std::ostringstream s;
    s << "student";
    std::vector<std::string> criteria;
    for (const json& c : field(doc, "rubric", true)) criteria.push_back(text(c, "criterion"));
    for (const json& sc : field(doc, "scenes", true))
        for (const std::string& c : criteria) s << "," << csv_field(text(sc, "name") + ":" + c);
    s << ",total,possible\n";
    for (const json& st : field(doc, "students", true)) {
        s << csv_field(text(st, "id"));
        for (const json& sc : field(st, "scenes", true)) {
            for (const std::string& c : criteria) {
                std::string cell = "0";  // an image the rules gave no points
                for (const json& r : field(sc, "criteria", true))
                    if (text(r, "criterion") == c) cell = text(r, "verdict") == "not measurable" ? "n/a" : fmt(num(r, "score"), "%g");
                s << "," << cell;
            }
        }
        s << "," << fmt(num(st, "score"), "%g") << "," << fmt(num(st, "possible"), "%g") << "\n";
    }
    return s.str();
}

}  // namespace

json class_doc(const Assignment& a, const ClassGrade& c, int shard_index, int shard_count) {
    json doc;
    doc["format"] = kGradesFormat;
    doc["title"] = a.title;
    doc["assignment"] = a.path;
    doc["encoding"] = a.encoding == Encoding::srgb_png ? "srgb-png" : "linear-exr";
    doc["width"] = a.width;
    doc["height"] = a.height;
    doc["shard"] = {{"index", shard_index + 1}, {"count", shard_count}};
    doc["scenes"] = json::array();
    for (const AssignmentScene& s : a.scenes) doc["scenes"].push_back({{"name", s.name}, {"file", s.file}, {"image", s.image}});
    doc["rubric"] = json::array();
    for (const Criterion& r : a.rubric)
        doc["rubric"].push_back({{"criterion", criterion_name(r.kind)}, {"points", r.points}, {"tolerance", r.tolerance}});
    doc["ignored"] = c.ignored;
    doc["students"] = json::array();
    for (const StudentGrade& st : c.students) {
        json sj = {{"id", st.id}, {"slug", st.slug}, {"score", st.score}, {"possible", st.possible}};
        sj["scenes"] = json::array();
        for (const SceneGrade& g : st.scenes) sj["scenes"].push_back(scene_json(g));
        doc["students"].push_back(sj);
    }
    sanitize_strings(doc);
    return doc;
}

Expected<bool> write_class_outputs(const json& given, const std::string& out_dir) {
    json doc = given;  // a merged document comes from shards' files: sanitised here again
    sanitize_strings(doc);
    // Every slug is one safe component before anything is written: it becomes students/<slug>.*.
    for (const json& st : field(doc, "students", true))
        if (const std::string slug = text(st, "slug"); !is_safe_component(slug))
            return Error{out_dir + ": student " + quote_input(text(st, "id")) + ": slug " + unsafe_component_message(slug) +
                         "; nothing written"};
    std::error_code ec;
    fs::create_directories(fs::path(out_dir) / "students", ec);
    if (ec) return Error{out_dir + ": cannot create: " + ec.message()};
    for (const json& st : field(doc, "students", true)) {
        const fs::path base = fs::path(out_dir) / "students" / text(st, "slug");
        auto w1 = write_text_file_atomically(base.string() + ".json", st.dump(2) + "\n");
        if (!w1) return w1.error();
        auto w2 = write_text_file_atomically(base.string() + ".txt", student_text(st, text(doc, "title")));
        if (!w2) return w2.error();
    }
    for (const auto& [name, content] : std::vector<std::pair<std::string, std::string>>{
             {"gradebook.csv", gradebook_csv(doc)}, {"index.html", page_html(doc)}, {"grades.json", doc.dump(1) + "\n"}}) {
        auto w = write_text_file_atomically((fs::path(out_dir) / name).string(), content);
        if (!w) return w.error();
    }
    return true;
}

namespace {

// A student of a shard's grades.json: the types that the writers and the summary read, and a
// slug that is one safe component (it becomes students/<slug>.* and images/<slug>/).
std::string wrong_in_student(const json& st, const std::string& at) {
    if (std::string e = wrong_value(st, at, "object"); !e.empty()) return e;
    if (std::string e = wrong_value(st.value("id", json()), at + ".id", "string"); !e.empty()) return e;
    if (std::string e = wrong_value(st.value("slug", json()), at + ".slug", "string"); !e.empty()) return e;
    if (const std::string slug = text(st, "slug"); !is_safe_component(slug)) return at + ".slug: " + unsafe_component_message(slug);
    if (auto e = first_wrong(st, at + ".", {{"score", "number"}, {"possible", "number"}, {"scenes", "array"}}); !e.empty()) return e;
    const json& scenes = field(st, "scenes", true);
    for (size_t k = 0; k < scenes.size(); ++k) {
        const std::string sc = at + ".scenes[" + std::to_string(k) + "]";
        if (std::string e = wrong_value(scenes[k], sc, "object"); !e.empty()) return e;
        if (auto e = first_wrong(scenes[k], sc + ".", {{"scene", "string"}, {"graded", "boolean"}, {"diagnosis", "object"},
                                                       {"feedback", "array"}, {"criteria", "array"}, {"problems", "array"},
                                                       {"probes", "array"}});
            !e.empty())
            return e;
        if (auto e = wrong_element(scenes[k], sc + ".", "feedback", "string"); !e.empty()) return e;
        if (auto e = first_wrong(field(scenes[k], "diagnosis"), sc + ".diagnosis.",
                                 {{"diagnosed", "boolean"}, {"best", "string"}, {"mistakes", "array"}});
            !e.empty())
            return e;
        if (auto e = wrong_element(field(scenes[k], "diagnosis"), sc + ".diagnosis.", "mistakes", "string"); !e.empty()) return e;
    }
    return {};
}

// A shard's document, checked once before the merge reads it.
std::string wrong_in_class_doc(const json& d) {
    if (std::string e = wrong_value(d, "the document", "object"); !e.empty()) return e;
    if (auto e = first_wrong(d, "", {{"students", "array"}, {"ignored", "array"}, {"shard", "object"}}); !e.empty()) return e;
    if (auto e = wrong_element(d, "", "ignored", "string"); !e.empty()) return e;
    if (auto e = first_wrong(field(d, "shard"), "shard.", {{"index", "number"}, {"count", "number"}}); !e.empty()) return e;
    const json& students = field(d, "students", true);
    for (size_t i = 0; i < students.size(); ++i)
        if (std::string e = wrong_in_student(students[i], "students[" + std::to_string(i) + "]"); !e.empty()) return e;
    return {};
}

}  // namespace

Expected<json> merge_class_docs(const std::vector<json>& docs, const std::vector<std::string>& names) {
    if (docs.empty()) return Error{"grade merge: no shard folders given"};
    for (size_t i = 0; i < docs.size(); ++i)
        if (std::string e = wrong_in_class_doc(docs[i]); !e.empty()) return Error{"grade merge: " + names[i] + "/grades.json: " + e};
    std::set<int> seen;
    int count = 0;
    json merged = docs[0];
    merged["students"] = json::array();
    merged["ignored"] = json::array();
    std::set<std::string> ignored;
    for (size_t i = 0; i < docs.size(); ++i) {
        const json& d = docs[i];
        if (text(d, "format") != kGradesFormat) return Error{names[i] + ": not a " + std::string(kGradesFormat) + " document"};
        for (const char* key : {"assignment", "title", "encoding", "width", "height", "scenes", "rubric"})
            if (d.value(key, json()) != docs[0].value(key, json()))
                return Error{names[i] + ": graded another assignment than " + names[0] + " (" + key + " differs)"};
        const int index = field(d, "shard").value("index", 0), n = field(d, "shard").value("count", 0);
        if (i == 0) count = n;
        if (n != count) return Error{names[i] + ": shard of " + std::to_string(n) + ", the others of " + std::to_string(count)};
        if (!seen.insert(index).second) return Error{names[i] + ": shard " + std::to_string(index) + " given twice"};
        for (const json& st : field(d, "students", true)) merged["students"].push_back(st);
        for (const json& g : field(d, "ignored", true)) ignored.insert(g.get<std::string>());
    }
    for (int k = 1; k <= count; ++k)
        if (!seen.count(k)) return Error{"grade merge: shard " + std::to_string(k) + "/" + std::to_string(count) + " is missing"};
    std::vector<json> students(merged["students"].begin(), merged["students"].end());
    // Two shards' students of one slug would write one students/<slug>.json over the other.
    std::set<std::string> slugs;
    for (const json& st : students)
        if (!slugs.insert(text(st, "slug")).second)
            return Error{"grade merge: the slug " + quote_input(text(st, "slug")) + " is in more than one shard"};
    std::sort(students.begin(), students.end(), [](const json& x, const json& y) { return text(x, "id") < text(y, "id"); });
    merged["students"] = students;
    merged["ignored"] = std::vector<std::string>(ignored.begin(), ignored.end());
    merged["shard"] = {{"index", 1}, {"count", 1}};
    return merged;
}

}  // namespace phongref
