// DIR/index.html: one self-contained page for a cross-validation run (run_doc.h), readable
// offline from the folder. It opens with the summary table (failures first); then, per scene x
// renderer, the previews side by side (each linking its EXR), the checks with their figures,
// the notes, failures and times, a plot of I_external / I_phongref against n.l per falloff check
// and a crop around each highlight with both centres marked. No script or style is fetched; the
// one inline script only counts images that failed to load and says so on the page.
#pragma once
#include <nlohmann/json.hpp>

#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>

#include "base/error.h"

namespace phongref {

// With a study (study.json's document, `phongref study --out` into the same folder), the page
// also holds the work-precision study's section, after the reports.
std::string html_page(const nlohmann::json& run_doc, const nlohmann::json* study_doc = nullptr);

inline constexpr const char* kStudyFormat = "phongref-study-1";
// The study's section: its settings and renderers, then per scene the plot (DIR/<scene>.svg),
// the fitted orders and, folded, every point.
std::string study_section(const nlohmann::json& study_doc);
// A page of the study alone, for a folder that holds no cross-validation run.
std::string study_page(const nlohmann::json& study_doc);
// DIR/index.html from the folder's documents: the run's page with the study's section when both
// crossval.json and study.json are there, either one alone otherwise, nothing when neither is.
// A document given here is used instead of reading its file. Written whole or not at all.
Expected<bool> write_index_html(const std::string& dir, const nlohmann::json* crossval_doc, const nlohmann::json* study_doc);

// Every href and src the pages write is one of the writer's own constants, a fragment made by
// url_escape, or a relative_url: no name read from a document can become a scheme
// ("javascript:"), a query, an absolute path or a step out of the folder (RFC 3986, 4.2).
// TEXT percent-encoded but for RFC 3986's unreserved characters (2.3: A-Z a-z 0-9 - . _ ~), so it
// is one path segment or fragment that means only itself.
std::string url_escape(std::string_view text);
// A relative URL to a file under the page's folder from its path components, each percent-
// encoded; nullopt when one is not one path segment (empty, "." or "..", or holding '/', '\\'
// or NUL), and the page then shows that file without a link.
std::optional<std::string> relative_url(std::initializer_list<std::string_view> components);

// A study document read from a file checked as check_run_doc (run_doc.h) checks a run's: the
// first field of another type than phongref writes, as "scenes[0].width: expected a number, not
// a string".
Expected<bool> check_study_doc(const nlohmann::json& doc);

// Text as HTML character data or a quoted attribute value: & < > " ' escaped.
std::string html_escape(const std::string& text);
// The same for XML (an SVG): also no control character but tab, LF and CR is allowed there, and
// none belongs in a label, so each becomes a space.
std::string xml_escape(const std::string& text);
// A CSV field of a report (RFC 4180): quoted when it holds a comma, quote or line break, and
// with a leading ' where a spreadsheet would read it as a formula (= + - @ TAB CR, OWASP "CSV Injection").
std::string csv_field(const std::string& s);

}  // namespace phongref
