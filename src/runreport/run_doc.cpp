#include "runreport/run_doc.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include "runreport/json_fields.h"
#include "scene/safe_copy.h"

namespace phongref {

namespace {

using nlohmann::json;

std::string verdict(const json& r) {
    if (!text(r, "error").empty()) return "ERROR";
    return r.value("passed", false) ? "PASS" : "FAIL";
}

std::string fixed(double v, int digits) {
    if (!std::isfinite(v)) return "inf";
    char b[32];
    std::snprintf(b, sizeof b, "%.*f", digits, v);
    return b;
}

// The table's cell for one kind of check (kind_status); *deciding becomes its deciding check
// when that has the larger share.
std::string cell(const json& r, const std::string& kind, const json** deciding) {
    const KindStatus k = kind_status(r, kind);
    if (k.deciding && (!*deciding || k.share > threshold_share(**deciding))) *deciding = k.deciding;
    if (!k.any) return "-";
    if (!k.pass && !k.fail) return "n/a";
    return std::string(k.fail ? "FAIL " : "PASS ") + fixed(k.share, 2);
}

std::string clip(std::string s, size_t n) {
    if (const size_t nl = s.find('\n'); nl != std::string::npos) s.resize(nl);
    if (s.size() > n) s = s.substr(0, n - 3) + "...";
    return s;
}

// The first field of one report (shown as AT, "reports[3]") of another type than report_json
// writes, among those the table, the page and the merge read with a type; "" when none.
std::string wrong_in_report(const json& r, const std::string& at) {
    if (std::string e = wrong_value(r, at, "object"); !e.empty()) return e;
    const std::string w = at + ".";
    if (auto e = first_wrong(r, w, {{"name", "string"}, {"renderer", "string"}, {"scene", "string"}, {"index", "number"},
                                    {"passed", "boolean"}, {"width", "number"}, {"height", "number"}, {"thresholds", "object"},
                                    {"failures", "array"}, {"checks", "array"}, {"images", "array"}, {"notes", "array"},
                                    {"approximations", "array"}, {"seconds", "object"}, {"mutation_verdict", "object"}});
        !e.empty())
        return e;
    if (auto e = wrong_element(r, w, "failures", "string"); !e.empty()) return e;
    if (auto e = wrong_type(field(r, "thresholds"), w + "thresholds.", "falloff_rel", "number"); !e.empty()) return e;
    if (auto e = first_wrong(field(r, "mutation_verdict"), w + "mutation_verdict.",
                             {{"detectable", "boolean"}, {"clearly_detectable", "boolean"}, {"false_pass", "boolean"}});
        !e.empty())
        return e;
    const json& checks = field(r, "checks", true);
    for (size_t i = 0; i < checks.size(); ++i) {
        const std::string c = w + "checks[" + std::to_string(i) + "]";
        if (std::string e = wrong_value(checks[i], c, "object"); !e.empty()) return e;
        if (auto e = first_wrong(checks[i], c + ".", {{"failures", "array"}, {"figures", "object"}}); !e.empty()) return e;
        if (auto e = wrong_element(checks[i], c + ".", "failures", "string"); !e.empty()) return e;
        if (auto e = first_wrong(field(checks[i], "figures"), c + ".figures.", {{"plot", "array"}, {"pairs", "array"}}); !e.empty()) return e;
    }
    return {};
}

}  // namespace

Expected<bool> check_run_doc(const json& doc) {
    if (std::string e = wrong_value(doc, "the document", "object"); !e.empty()) return Error{e};
    if (!doc.contains("run")) return Error{"run: missing"};
    if (!doc.contains("reports")) return Error{"reports: missing"};
    if (auto e = first_wrong(doc, "", {{"format", "string"}, {"run", "object"}, {"reports", "array"}, {"summary", "object"},
                                       {"wall_seconds", "number"}});
        !e.empty())
        return Error{e};
    const json& run = doc["run"];
    if (auto e = first_wrong(run, "run.", {{"renderers", "array"}, {"scenes", "array"}, {"options", "object"}, {"shard", "object"}});
        !e.empty())
        return Error{e};
    if (auto e = wrong_element(run, "run.", "renderers", "string"); !e.empty()) return Error{e};
    if (auto e = first_wrong(field(run, "shard"), "run.shard.", {{"index", "number"}, {"count", "number"}}); !e.empty()) return Error{e};
    const json& sum = field(doc, "summary");
    if (auto e = first_wrong(sum, "summary.", {{"passed", "number"}, {"failed", "number"}, {"errors", "number"}, {"scenes", "number"},
                                               {"renderers", "number"}, {"mutations", "object"}});
        !e.empty())
        return Error{e};
    for (const auto& [k, t] : field(sum, "mutations").items()) {
        if (std::string e = wrong_value(t, "summary.mutations." + k, "object"); !e.empty()) return Error{e};
        if (auto e = wrong_type(t, "summary.mutations." + k + ".", "false_passes", "number"); !e.empty()) return Error{e};
    }
    const json& reports = doc["reports"];
    for (size_t i = 0; i < reports.size(); ++i)
        if (auto e = wrong_in_report(reports[i], "reports[" + std::to_string(i) + "]"); !e.empty()) return Error{e};
    return true;
}

json run_summary(const json& reports) {
    int passed = 0, failed = 0, errors = 0;
    std::set<std::string> scenes, renderers, kept;
    struct Tally {
        int scenes = 0, detectable = 0, caught = 0, passed_beyond = 0, clear = 0, false_passes = 0;
        std::vector<std::string> labels;
    };
    std::map<std::string, Tally> tally;
    for (const json& r : reports) {
        scenes.insert(text(r, "scene"));
        renderers.insert(text(r, "renderer"));
        if (!text(r, "error").empty()) ++errors;
        else if (r.value("passed", false)) ++passed;
        else ++failed;
        if (!text(r, "kept").empty()) kept.insert(text(r, "kept"));
        if (auto v = r.find("mutation_verdict"); v != r.end()) {
            Tally& t = tally[text(r, "renderer") + " " + text(*v, "class")];
            const bool detectable = v->value("detectable", false), ok = r.value("passed", false);
            ++t.scenes;
            t.detectable += detectable;
            t.clear += v->value("clearly_detectable", false);
            t.caught += detectable && !ok;
            t.passed_beyond += detectable && ok;
            if (v->value("false_pass", false)) ++t.false_passes, t.labels.push_back(text(r, "scene"));
        }
    }
    json s = {{"passed", passed}, {"failed", failed}, {"errors", errors},
              {"scenes", scenes.size()}, {"renderers", renderers.size()}};
    if (!tally.empty()) {
        json m = json::object();
        for (const auto& [k, t] : tally)
            m[k] = {{"scenes", t.scenes},
                    {"beyond_thresholds", t.detectable},
                    {"caught_beyond_thresholds", t.caught},
                    {"passed_beyond_thresholds", t.passed_beyond},
                    {"beyond_twice_thresholds", t.clear},
                    {"false_passes", t.false_passes},
                    {"false_pass_scenes", t.labels}};
        s["mutations"] = m;
    }
    if (!kept.empty()) s["kept_failures"] = std::vector<std::string>(kept.begin(), kept.end());
    return s;
}

void sort_reports(json& doc) {
    std::map<std::string, size_t> rank;
    for (const json& name : field(doc["run"], "renderers", true)) rank[name.get<std::string>()] = rank.size();
    std::stable_sort(doc["reports"].begin(), doc["reports"].end(), [&](const json& a, const json& b) {
        const long ia = a.value("index", 0L), ib = b.value("index", 0L);
        if (ia != ib) return ia < ib;
        return rank[text(a, "renderer")] < rank[text(b, "renderer")];
    });
}

std::string summary_table(const json& doc) {
    struct Row {
        std::string scene, renderer, result, image, falloff, highlights, worst;
    };
    std::vector<Row> rows;
    for (const json& r : field(doc, "reports", true)) {
        Row row{text(r, "scene"), text(r, "renderer"), verdict(r), "-", "-", "-", ""};
        const json* deciding = nullptr;
        const json* d_image = nullptr;
        const json* d_falloff = nullptr;
        const json* d_highlights = nullptr;
        if (row.result != "ERROR") {
            row.image = cell(r, "image", &d_image);
            row.falloff = cell(r, "falloff", &d_falloff);
            row.highlights = cell(r, "highlights", &d_highlights);
            for (const json* d : {d_image, d_falloff, d_highlights})
                if (d && (!deciding || threshold_share(*d) > threshold_share(*deciding))) deciding = d;
            if (!field(r, "failures", true).empty()) row.worst = r["failures"][0].get<std::string>();
            else if (deciding) row.worst = text(*deciding, "name") + ": " + text(*deciding, "worst");
        } else {
            row.worst = text(r, "error");
        }
        row.worst = clip(row.worst, 90);
        rows.push_back(row);
    }
    // Failures and errors first, then the run's order.
    std::stable_sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return (a.result != "PASS") > (b.result != "PASS"); });
    const Row head{"scene", "renderer", "result", "image", "falloff", "highlights", "worst (share of threshold; figure)"};
    size_t w[6] = {};
    auto widen = [&](const Row& r) {
        const std::string* f[6] = {&r.scene, &r.renderer, &r.result, &r.image, &r.falloff, &r.highlights};
        for (int i = 0; i < 6; ++i) w[i] = std::max(w[i], f[i]->size());
    };
    widen(head);
    for (const Row& r : rows) widen(r);
    std::ostringstream s;
    auto line = [&](const Row& r) {
        const std::string* f[7] = {&r.scene, &r.renderer, &r.result, &r.image, &r.falloff, &r.highlights, &r.worst};
        std::string out;
        for (int i = 0; i < 7; ++i) {
            out += *f[i];
            if (i < 6) out += std::string(w[i] + 2 - f[i]->size(), ' ');
        }
        while (!out.empty() && out.back() == ' ') out.pop_back();
        s << out << "\n";
    };
    line(head);
    for (const Row& r : rows) line(r);
    const json& sum = field(doc, "summary");
    s << "total: " << sum.value("passed", 0) << " passed, " << sum.value("failed", 0) << " failed, " << sum.value("errors", 0)
      << " errors of " << rows.size() << " (" << sum.value("scenes", 0) << " scenes x " << sum.value("renderers", 0)
      << " renderers); wall " << fixed(doc.value("wall_seconds", 0.0), 1) << " s\n";
    return s.str();
}

int run_exit_code(const json& doc) {
    const json& s = field(doc, "summary");
    if (s.value("errors", 0) > 0) return 4;
    if (auto m = s.find("mutations"); m != s.end()) {
        for (const auto& [k, t] : m->items())
            if (t.value("false_passes", 0) > 0) return 1;
        return 0;
    }
    return s.value("failed", 0) > 0 ? 1 : 0;
}

Expected<json> merge_runs(const std::vector<json>& shards, const std::vector<std::string>& names) {
    if (shards.empty()) return Error{"merge: no run folders given"};
    const json& first = shards[0];
    for (size_t i = 0; i < shards.size(); ++i) {
        const json& d = shards[i];
        if (auto ok = check_run_doc(d); !ok) return Error{"merge: " + names[i] + "/crossval.json: " + ok.error().message};
        if (text(d, "format") != kRunFormat)
            return Error{names[i] + ": not a " + std::string(kRunFormat) + " run (format '" + text(d, "format") + "')"};
        const json& a = first["run"];
        const json& b = d["run"];
        for (const char* key : {"phongref_version", "scenes", "renderers", "options"})
            if (a.value(key, json()) != b.value(key, json()))
                return Error{"merge: " + names[i] + " and " + names[0] + " differ in their " +
                             (std::string(key) == "scenes" ? "scene sets" : std::string(key) == "phongref_version" ? "phongref versions" : key)};
        if (field(a, "shard").value("count", 1) != field(b, "shard").value("count", 1))
            return Error{"merge: " + names[i] + " and " + names[0] + " are shards of different splits"};
    }
    // Checked before anything is copied: the merge makes NAME/ and the page links NAME/RENDERER/.
    for (size_t i = 0; i < shards.size(); ++i) {
        const json& reports = shards[i]["reports"];
        for (size_t k = 0; k < reports.size(); ++k)
            for (const char* key : {"name", "renderer"})
                if (const std::string v = text(reports[k], key); !is_safe_component(v))
                    return Error{"merge: " + names[i] + "/crossval.json: reports[" + std::to_string(k) + "]." + key + ": " +
                                 unsafe_component_message(v)};
    }
    const int count = field(first["run"], "shard").value("count", 1);
    std::map<int, size_t> seen;
    for (size_t i = 0; i < shards.size(); ++i) {
        const int index = field(field(shards[i], "run"), "shard").value("index", 1);
        if (auto it = seen.find(index); it != seen.end())
            return Error{"merge: " + names[i] + " and " + names[it->second] + " are the same shard " + std::to_string(index) + "/" +
                         std::to_string(count)};
        seen[index] = i;
    }
    for (int k = 1; k <= count; ++k)
        if (!seen.count(k)) return Error{"merge: shard " + std::to_string(k) + "/" + std::to_string(count) + " is missing"};
    json doc = {{"format", kRunFormat}, {"run", first["run"]}, {"reports", json::array()}};
    doc["run"].erase("shard");
    double wall = 0;
    for (const json& d : shards) {
        for (const json& r : d["reports"]) doc["reports"].push_back(r);
        wall = std::max(wall, d.value("wall_seconds", 0.0));  // the shards ran side by side
    }
    sort_reports(doc);
    doc["summary"] = run_summary(doc["reports"]);
    doc["wall_seconds"] = wall;
    return doc;
}

}  // namespace phongref
