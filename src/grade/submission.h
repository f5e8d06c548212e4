// Reading what a student handed in, defensively: submissions are only ever read, never
// executed, and whatever a file holds (nothing, a symlink out of the folder, a header claiming
// 100000 x 100000 pixels, a truncated PNG, NaN in an EXR, alpha, grey, 16 bits) becomes a named
// problem of that student's image rather than an error of the run. Not for: grading (measure.h).
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "grade/assignment.h"
#include "image/image.h"

namespace phongref {

struct SubmissionProblem {
    ImageProblem problem = ImageProblem::missing;
    std::string message;  // one line, for the student
};

struct Submission {
    std::string path;            // where the image was looked for
    std::optional<Image> image;  // linear RGB at the assignment's size, when gradable
    std::vector<SubmissionProblem> problems;
    bool linear_file = false;    // the file held linear values (EXR), whatever the assignment asked
    int64_t infinite = 0;        // of the non-finite values read as 0, those that were +-inf, not NaN
    // When the file held infinite values: the image with them kept (NaN still read as 0), which
    // is what the diagnosis and fits measure. Read as 0, +inf (a window shows it white) made an
    // ambient-only variant hold a lit image (docs/grading.md, "An image barred by NaN or infinity").
    std::optional<Image> with_infinities;
};

// The largest image read from a submission: four times the assignment's pixels (a student who
// rendered at twice the size is told so; a header claiming more is refused before decoding).
int64_t submission_pixel_limit(const Assignment& a);

// Reads student_dir/<scene.image>. `root` is the submissions folder: nothing outside it is read.
Submission read_submission(const std::string& root, const std::string& student_dir, const AssignmentScene& scene,
                           const Assignment& assignment);

// Whether the rules let a submission with these problems be graded.
bool gradable(const Submission& s, const Assignment& a);

}  // namespace phongref
