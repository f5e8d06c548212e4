// The stages grade_class (grade.h) chains, over plain structs: one image's grade, a scene's
// possible points, the choice of the mistake pairs worth rendering, the diagnoses, each callable
// alone so that a test holds it to its contract without grading a class.
// Not for: grading a class (grade_class) or reading submissions (submission.h).
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "grade/grade.h"

namespace phongref {

// One student's image of one scene against the scene's reference.
struct ImageGrade {
    SceneGrade grade;              // its criteria, score and metrics; no diagnosis, fit or feedback yet
    std::optional<Image> pending;  // the image, when a criterion failed: it goes on to the diagnosis
    std::string write_error;       // non-empty: its preview or heat map could not be written
};

// The points a scene's criteria can give, the same for every student: those measurable on the
// reference render (a criterion that is not is out of everyone's total).
double possible_points(const SceneReference& ref);

// Grades `sub` (read_submission) when the rules let it be graded (gradable): the rubric's
// criteria, its score and metrics. image_folder non-empty: the preview (an 8-bit RGB PNG
// copied as handed in) and the heat map are written there as <scene>.png and <scene>_diff.png.
ImageGrade grade_image(const SceneReference& ref, const Assignment& a, Submission sub, double possible,
                       const std::string& image_folder);

// What the diagnosis of a scene works on: the images that failed a criterion.
struct DiagnosisInputs {
    const AssignmentScene* scene = nullptr;
    const SceneReference* ref = nullptr;
    Encoding encoding = Encoding::srgb_png;
    std::vector<Criterion> rubric;       // for its overall tolerance (overall_tolerance)
    int threads = 1;                     // workers for the renders (resolved, >= 1)
    std::vector<const Image*> images;    // the failed images, in the order of the class
};

// Band errors of variants against the images (band_error and its count of pixels outside):
// error[v][w] and outside[v][w] for variant v and image w, or indexed [w][p] for pairs.
struct VariantErrors {
    std::vector<std::vector<double>> error;
    std::vector<std::vector<int64_t>> outside;
};

// Per pair, the images (indices into the errors' second index) the pair is rendered for. Pairs
// only for an image its best single mistake leaves more than float slack of error in
// (kBandSlack: an exact render of one mistake has none), and among those only the pairs holding
// one of that image's two best single mistakes (the shininess mistake with the same factor): a
// pair that explains twice as well as every single one contains a good single one in practice,
// and a class of single mistakes then costs no pair renders at all. single: error[v][w].
std::vector<std::vector<size_t>> wanted_pairs(const std::vector<Variant>& singles, const std::vector<Variant>& pairs,
                                              const VariantErrors& single);

// The full band of each form `mistakes` takes on this scene (mistake_forms): one for most
// variants, two where a spot light's NaN reaches outside its cone in one form and not the other.
std::vector<FullBand> full_bands(const AssignmentScene& scene, const Mistakes& mistakes, Encoding encoding, const Image& compared);

// explain() against each form's full band (forms[i] the band of form_mistakes[i]): a student
// writes one of the forms, so the image is explained when one form explains it on its own, not
// by a mix of them; d then reports that form's figures and mistakes, and otherwise the nearest
// form's (the fewest pixels outside). tolerance: the rubric's overall tolerance (naming_share
// takes the share allowed from it).
void explain_by_forms(Diagnosis& d, const Image& image, const std::vector<const FullBand*>& forms,
                      const std::vector<Mistakes>& form_mistakes, const SceneReference& ref, double tolerance, double gross_tolerance);

// What a student reads first about a scene: each problem with the image, each failed
// criterion's measurement, then the diagnosis and the fits.
std::vector<std::string> feedback_lines(const SceneGrade& g, const Scene& scene);

// Each image's diagnosis from the ranked variants (single: [v][w]; pair: [w][p], INFINITY where
// not rendered), with the absolute test (explain): settled by the 1-sample band where that
// already passes, otherwise against the best variant's full tolerance band (rendered once per
// variant). One per image, in the order of in.images.
std::vector<Diagnosis> decide_diagnoses(const DiagnosisInputs& in, const std::vector<Variant>& singles, const VariantErrors& single,
                                        const std::vector<Variant>& pairs, const VariantErrors& pair);

}  // namespace phongref
