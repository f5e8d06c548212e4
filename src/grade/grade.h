// Grading a class: every student's folder against every scene of an assignment, with the
// references and mistake variants rendered once per scene, not once per student. The same
// inputs give the same grades, byte for byte, on any thread count. Not for: the command line
// (cli/grade_cmd.cpp) or the report files (grade_report.h).
#pragma once
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "grade/diagnose.h"
#include "grade/submission.h"

namespace phongref {

struct SceneGrade {
    std::string scene;                 // AssignmentScene::name
    std::string image_path;            // where the image was looked for
    std::vector<SubmissionProblem> problems;
    bool graded = false;               // false: the rules give the scene no points
    std::vector<CriterionResult> criteria;
    ImageMetrics metrics;              // over the compared pixels (graded only)
    std::optional<Diagnosis> diagnosis;  // when a criterion failed
    double score = 0, possible = 0;
    std::vector<std::string> feedback;   // lines a student can act on
};

struct StudentGrade {
    std::string id;        // the folder's name, as it is (spaces, any UTF-8)
    std::string slug;      // a file-name-safe form of it, unique in the class
    std::vector<SceneGrade> scenes;  // in the assignment's order
    double score = 0, possible = 0;
};

struct GradeOptions {
    int threads = 0;                 // 0: one per hardware thread
    int shard_index = 0, shard_count = 1;  // grade students i with i % count == index
    // Called once, from the calling thread, when the students of this shard are known and
    // before any is graded: how many there are (to size a progress bar).
    std::function<void(size_t students)> on_listed;
    // Called once per graded (student, scene) from the calling thread, for progress.
    std::function<void(const StudentGrade& student, size_t scene)> on_graded;
    // Non-empty: write the images the report page shows into <images_dir> as each scene is
    // graded (reference/<scene>.png; <slug>/<scene>.png and <scene>_diff.png per graded image),
    // so that a class's images are never all in memory at once.
    std::string images_dir;
};

struct ClassGrade {
    std::vector<StudentGrade> students;  // sorted by id (byte order)
    std::vector<std::string> ignored;    // entries of the submissions folder that are not student folders
    double seconds = 0;
};

// Errors: the submissions folder cannot be listed, a shard is out of range, or an image cannot
// be written.
Expected<ClassGrade> grade_class(const Assignment& a, const std::string& submissions, const GradeOptions& options = {});

// The student with this id, or nullptr.
const StudentGrade* find_student(const ClassGrade& c, const std::string& id);

// A file-name-safe, unique form of each id (letters, digits, - _ . kept; others as _xx hex).
std::string slug_of(const std::string& id);

}  // namespace phongref
