// Reading the run document (run_doc.h) without exceptions or copies: what the table, the page
// and the merge need from a report whose fields may be missing (an error report has no checks).
#pragma once
#include <nlohmann/json.hpp>

#include <cmath>
#include <initializer_list>
#include <string>
#include <utility>

namespace phongref {

// A member that is an object or an array, by reference (never a copy, so pointers into it stay
// valid); an empty one when it is missing or of another type.
inline const nlohmann::json& field(const nlohmann::json& j, const char* key, bool array = false) {
    static const nlohmann::json empty_object = nlohmann::json::object(), empty_array = nlohmann::json::array();
    if (j.is_object())
        if (auto it = j.find(key); it != j.end() && (array ? it->is_array() : it->is_object())) return *it;
    return array ? empty_array : empty_object;
}

// A member as text: a string as it is, a number or other value as JSON, "" when missing or null.
inline std::string text(const nlohmann::json& j, const char* key) {
    if (!j.is_object()) return {};
    auto it = j.find(key);
    if (it == j.end() || it->is_null()) return {};
    if (it->is_string()) return it->get<std::string>();
    return it->dump();
}

// ---- Checking a document read from a file once, so that the readers above meet no field of
// another type than phongref writes (check_run_doc, check_study_doc). Each answers "" or the
// error naming the field, as "reports[3].passed: expected a boolean, not a string".

// "an object", "a string", "null": a JSON type (json::type_name()) with its article.
inline std::string a_kind(const std::string& kind) {
    if (kind == "null") return kind;
    return (kind == "array" || kind == "object" ? "an " : "a ") + kind;
}
// VALUE (shown as WHERE) must be of KIND: "" or the error.
inline std::string wrong_value(const nlohmann::json& value, const std::string& where, const char* kind) {
    if (value.type_name() == std::string(kind)) return {};
    return where + ": expected " + a_kind(kind) + ", not " + a_kind(value.type_name());
}
// KEY of J, when it is there, must be of KIND.
inline std::string wrong_type(const nlohmann::json& j, const std::string& where, const char* key, const char* kind) {
    if (!j.is_object()) return {};
    auto it = j.find(key);
    return it == j.end() ? std::string() : wrong_value(*it, where + key, kind);
}
// The first of KEYS (with their kinds) of J of another type, else "".
inline std::string first_wrong(const nlohmann::json& j, const std::string& where,
                               std::initializer_list<std::pair<const char*, const char*>> keys) {
    for (const auto& [key, kind] : keys)
        if (std::string w = wrong_type(j, where, key, kind); !w.empty()) return w;
    return {};
}
// Every element of the array J[KEY], when it is one, must be of KIND.
inline std::string wrong_element(const nlohmann::json& j, const std::string& where, const char* key, const char* kind) {
    const nlohmann::json& a = field(j, key, true);
    for (size_t i = 0; i < a.size(); ++i)
        if (std::string w = wrong_value(a[i], where + key + "[" + std::to_string(i) + "]", kind); !w.empty()) return w;
    return {};
}

// A check's share of its threshold: a number, or "inf" (JSON has no infinity); 0 when missing.
inline double threshold_share(const nlohmann::json& check) {
    auto it = check.find("threshold_share");
    if (it == check.end()) return 0;
    if (it->is_number()) return it->get<double>();
    return it->is_string() && it->get<std::string>() == "inf" ? INFINITY : 0;
}

// One kind of check ("image", "falloff", "highlights") over a report's checks, as the summary
// table and the page show it: FAIL if any failed, else PASS if any passed, else n/a if all were
// not measurable, else "-" (the renderer has no such check for the scene). `share` is the largest
// share of a threshold among the measured checks, `deciding` the check that has it.
struct KindStatus {
    bool any = false, pass = false, fail = false;
    double share = 0;
    const nlohmann::json* deciding = nullptr;
};
inline KindStatus kind_status(const nlohmann::json& report, const std::string& kind) {
    KindStatus k;
    for (const nlohmann::json& c : field(report, "checks", true)) {
        if (text(c, "check") != kind) continue;
        k.any = true;
        const std::string s = text(c, "status");
        if (s == "not measurable") continue;
        k.pass = k.pass || s == "pass";
        k.fail = k.fail || s == "fail";
        const double v = threshold_share(c);
        if (!k.deciding || v > k.share) k.deciding = &c, k.share = v;
    }
    return k;
}

}  // namespace phongref
