// The document of a cross-validation run, DIR/crossval.json (docs/crossval-report.md): what ran
// (the phongref version, every scene of the run, the renderers and the options that change
// results), one report per scene x renderer, and the summary recomputed from the reports. The
// summary table, the HTML page and the merge of shards all read this document, so a merged run
// and an unsharded one say the same. Not for: running anything (crossval/) or the command line.
#pragma once
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "base/error.h"

namespace phongref {

inline constexpr const char* kRunFormat = "phongref-crossval-3";

// Counts over the reports (passed, failed, errors, scenes, renderers) and, when any report has a
// mutation verdict, the tally per "renderer class" with the false passes.
nlohmann::json run_summary(const nlohmann::json& reports);

// Reports in run order: by scene index, then by the order of run.renderers.
void sort_reports(nlohmann::json& doc);

// The end-of-run table: a row per scene x renderer, a column per check kind (PASS, FAIL or n/a
// with the largest share of a threshold among that kind's checks), the deciding figure, then
// the totals and the wall time.
std::string summary_table(const nlohmann::json& doc);

// 0 every report passed, 1 a check failed, 4 a render or a scene failed (docs/cli.md).
int run_exit_code(const nlohmann::json& doc);

// A document read from a file (a shard's or a hand-edited crossval.json) checked once against the
// types that phongref writes and that the table, the page and the merge read, so that none of
// them meets a field of another type: the first wrong one as "reports[3].passed: expected a
// boolean, not a string" (the caller puts the file in front).
Expected<bool> check_run_doc(const nlohmann::json& doc);

// One run from the documents of its shards (each DIR/crossval.json, in any order): refused, in one
// line naming what differs, when they come from different scene sets, renderers, options or
// phongref versions, when a shard appears twice or one is missing, and when a report's name or
// renderer is not one safe path component (safe_copy.h: the merge copies the folder NAME/ and
// the page links NAME/RENDERER/). Each document is checked with check_run_doc first.
Expected<nlohmann::json> merge_runs(const std::vector<nlohmann::json>& shards, const std::vector<std::string>& names);

}  // namespace phongref
