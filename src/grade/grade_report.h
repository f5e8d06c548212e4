// The grader's outputs, all written from one JSON document (format "phongref-grades-1",
// docs/grading.md): per student a JSON file and a feedback text, the class's CSV gradebook and
// an offline index.html; and the images the page shows. Shards of a class are documents of the
// same assignment that merge_class_docs joins. Not for: grading (grade.h).
#pragma once
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "grade/grade.h"

namespace phongref {

inline constexpr const char* kGradesFormat = "phongref-grades-1";

nlohmann::json class_doc(const Assignment& a, const ClassGrade& c, int shard_index, int shard_count);

// DIR/grades.json, DIR/gradebook.csv, DIR/index.html, DIR/students/<slug>.json and .txt; refused
// with nothing written when a slug is not one safe path component (safe_copy.h). The page links
// only to relative URLs built from percent-encoded names (html_page.h, relative_url).
Expected<bool> write_class_outputs(const nlohmann::json& doc, const std::string& out_dir);

// Joins shard documents (each from `grade --shard I/N` of the same assignment): refuses
// documents of other assignments, other shard counts, duplicate or missing shards, a field of
// another type than grade writes (named, as "students[0].score: expected a number, not a
// string"), a slug that is not one safe path component, and a slug in two shards.
Expected<nlohmann::json> merge_class_docs(const std::vector<nlohmann::json>& docs, const std::vector<std::string>& names);

}  // namespace phongref
