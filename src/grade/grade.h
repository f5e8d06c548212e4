// Grading a class: every student's folder against every scene of an assignment, with the
// references and mistake variants rendered once per scene, not once per student. The same
// inputs give the same grades, byte for byte, on any thread count. Not for: the command line
// (cli/grade_cmd.cpp) or the report files (grade_report.h).
#pragma once
#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "grade/diagnose.h"
#include "grade/fit.h"
#include "grade/submission.h"

namespace phongref {

// One probe of a shader submission (src/shader_grade/probes.h; docs/shader-assignments.md,
// "Probes"): the student's shaders and phongref drew the scene again with one term, light or
// uniform switched, and the student's change of image was measured against phongref's.
// Filled by the shader grader only; an image class has none.
struct ProbeTerm {
    std::string term;       // "light 2's specular term", "the ambient term"
    bool changed = false;   // true: what the switch changes of that term in phongref's render; false: the term itself
    int light = -1;         // its light's index, -1 for the ambient term
    std::array<double, 3> coefficient{};  // the least-squares weight of that term in the difference, per channel (RGB)
};
struct ProbeResult {
    std::string probe;     // "kd = 0", "ks = 0", "Ld = 0", "Ls = 0", "La = 0", "shininess x 2", "attenuation off", "light 2 off"
    std::string verdict;   // "agrees", "differs", "cannot-show", "not-drawn"
    int64_t surface = 0;   // the compared surface's pixels
    double shows = 0;      // share of it where a drawing that ignored the switch would differ from phongref's change
    double share = 0;      // share of it where the student's change differs from phongref's
    double largest = 0;    // the largest difference there (linear; displayable values)
    PixelRegion region;    // differs: the bounding box of those pixels, their count, `largest`
    double explained = 0;  // share of the difference's sum of squares the fitted terms explain
    std::vector<ProbeTerm> terms;  // the fit's terms that matter, largest contribution first
    double unswitched_share = 1;   // share where the switched drawing lies outside the band of phongref's unswitched render
    double switched_share = 1;     // share where the unswitched drawing lies outside the band of phongref's switched render
    std::string message;   // the feedback sentence, with its figures
};

struct SceneGrade {
    std::string scene;                 // AssignmentScene::name
    std::string image_path;            // where the image was looked for
    std::vector<SubmissionProblem> problems;
    bool graded = false;               // false: the rules give the scene no points
    std::vector<CriterionResult> criteria;
    ImageMetrics metrics;              // over the compared pixels (graded only)
    std::optional<Diagnosis> diagnosis;  // when a criterion failed
    // When a criterion failed and no discrete mistake explains the image: the continuous fits
    // (grade/fit.h), whose named one the feedback reports.
    std::optional<FitReport> fit;
    double score = 0, possible = 0;
    std::vector<std::string> feedback;   // lines a student can act on
    std::vector<ProbeResult> probes;     // shader submissions: this scene's probes (their messages are in feedback too)
};

struct StudentGrade {
    std::string id;        // the folder's name as reports show it: printable_text() of its bytes
    std::string slug;      // a file-name-safe form of it, unique in the class (slug_of)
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
    // so that a class's images are never all in memory at once. Created when missing; its
    // subfolders are made one level at a time, so that none is made again inside a folder a
    // signal handler has just moved away (StagedFolder, grade/staged_folder.h).
    std::string images_dir;
    // Non-empty: called from the calling thread with one line per phase of each scene as it ends
    // ("grade: <scene> <phase> <seconds> s", the phases reference, students, singles, pairs and
    // fits; for a shader class one "grade: (every scene) names-across-scenes" line at the end)
    // and one with the cost of its fits, for profiling (docs/grading.md, "Fits"). The CLI
    // prints them on stderr when PHONGREF_GRADE_TIMES is set (docs/cli.md).
    std::function<void(const std::string& line)> on_phase_time;
    // Every scene of a student was drawn by one program (a shader submission): a named mistake
    // must then hold on the student's other scenes too (check_names_across_scenes, consistency.h).
    bool one_program = false;
};

// Limits of a run (docs/grading.md, "Limits"), checked when the submissions folder is listed,
// before any image is read or rendered. The listing stops at the first entry past the limit,
// so a folder of 10^7 entries costs no more than one of 10^4.
inline constexpr size_t kMaxSubmissionEntries = 10000;  // student folders and other entries
// The images of a scene that failed a criterion are held together for the diagnosis: the
// students of one run x the assignment's pixels, at 12 bytes a pixel, stays within 3 GiB. A
// larger class is graded in shards (--shard I/N).
inline constexpr int64_t kMaxHeldPixels = int64_t(1) << 28;

struct ClassGrade {
    std::vector<StudentGrade> students;  // sorted by id (byte order)
    std::vector<std::string> ignored;    // entries of the submissions folder that are not student folders
    double seconds = 0;
};

// A submissions folder's entries, unsorted: the student folders (a link to a folder counts, as
// is_directory follows it) by the bytes of their names, and the other entries' names.
struct SubmissionEntries {
    std::vector<std::string> folders;  // raw names
    std::vector<std::string> others;   // raw names
};
// Errors: not a folder, cannot be listed, or more than kMaxSubmissionEntries entries (the listing
// stops at the first past it).
Expected<SubmissionEntries> list_submissions(const std::string& submissions);

// The student folders (raw names) of shard `shard_index` of `shard_count`, in the order grade_class
// reports students (by the printable id, then by the name's bytes): what `--shard I/N` grades,
// for a caller that prepares a shard's students before grading them (src/shader_grade).
std::vector<std::string> shard_folders(const SubmissionEntries& entries, int shard_index, int shard_count);

// Errors: the submissions folder cannot be listed, holds more than kMaxSubmissionEntries
// entries, the run's students would hold more than kMaxHeldPixels, a shard is out of range, or
// an image cannot be written.
Expected<ClassGrade> grade_class(const Assignment& a, const std::string& submissions, const GradeOptions& options = {});

// The student with this id, or nullptr.
const StudentGrade* find_student(const ClassGrade& c, const std::string& id);

// The longest slug: a path component well below the file system's 255 bytes once ".json" or
// "_diff.png" is added, and within the 100 bytes the merges accept.
inline constexpr size_t kMaxSlugBytes = 64;

// A file-name-safe form of a folder name (its raw bytes), "one safe component": letters,
// digits, '-' and '.' kept, every other byte (also '_', and a leading '.') written as _xx in
// lower-case hex, so that distinct names give distinct slugs. When that is longer than
// kMaxSlugBytes: its first whole escapes up to 46 bytes, "__" (which no escape contains) and
// 16 hex digits of the name's 64-bit FNV-1a hash, 64 bytes in all. `salt` > 0 (a hash
// collision within a class) is hashed in too.
std::string slug_of(const std::string& id, unsigned salt = 0);

}  // namespace phongref
