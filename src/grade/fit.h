// Fits of what is continuous: for an image that failed a criterion, a least-squares fit
// (Levenberg-Marquardt with finite differences) of a few scene numbers, with phongref rendering
// each trial: the output curve (a power law c^(1/gamma) where sRGB is asked), the shininess
// factor, per-term per-channel colour scales, a light's attenuation (a, b, c) and its position.
// A fitted value is reported only when the fitted render explains the image by the diagnosis's
// absolute test (diagnose.h, explain()). docs/grading.md, "Fits".
// Not for: discrete mistakes (diagnose.h) or scoring (measure.h).
#pragma once
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "grade/diagnose.h"

namespace phongref {

enum class FitGroup { transfer, shininess, colours, attenuation, light_position };
const char* fit_group_name(FitGroup g);  // "transfer", "shininess", "colours", "attenuation", "light-position"

struct FitParameter {
    std::string name;        // "gamma", "shininess factor", "diffuse red", "a", "x", ...
    double value = NAN;      // fitted
    double sigma = NAN;      // one standard deviation, from s^2 (J^T J)^-1 at the solution
    double asked = NAN;      // what the scene asks for (gamma: NaN, the sRGB curve is not a power law)
    bool determined = false;  // false: the pixels do not constrain it (its column of J is zero)
};

struct FitResult {
    FitGroup group = FitGroup::transfer;
    int light = -1;              // attenuation and light-position: the light's index
    std::string start;           // "correct" or the discrete variant's label the fit started from
    Mistakes start_mistakes;
    std::vector<FitParameter> parameters;
    bool converged = false;      // the step or the decrease fell below its bound, or no step can decrease
    bool determined = false;     // the normalised J^T J is well conditioned (kMinEigenvalue)
    int iterations = 0;
    int trials = 0;              // evaluations of the model (renders or re-shades)
    int renders = 0;             // whole renders among them and for the absolute test
    double rms_start = NAN, rms = NAN;  // residual root mean square on the samples, encoded units
    // The absolute test, when it ran: the share of the compared pixels outside the fitted
    // render's tolerance band and the overall tolerance.
    double share_outside = NAN, share_tolerance = NAN;
    int64_t gross_pixels = -1;  // pixels beyond the outliers tolerance (diagnose.h, explain()): none allowed
    bool explains = false;
    std::string note;            // why the fit did not converge or determine its values
};

struct FitReport {
    std::vector<FitResult> tried;
    std::optional<size_t> named;  // the fit the feedback reports (index into tried)
    int renders = 0;
    double tolerance = 0;  // the overall tolerance the absolute test used
    double gross_tolerance = 0;  // and its outliers tolerance (band widths)
    double seconds = 0;  // the fit's thread CPU time (not in the reports: it differs run to run)
    // Why no fit was made (the image is infinite at some of the samples: a least-squares fit needs
    // finite values), or empty; and why the nearest mistake's fits were not made (its render is
    // infinite there: the unnormalised half vector's power past float's range), or empty.
    std::string not_fitted, start_not_fitted;
};

// Levenberg-Marquardt's limits (Nocedal and Wright, Numerical Optimization, 2nd ed., ch. 10.3;
// Marquardt 1963). A fit takes at most kMaxIterations Jacobians of k renders each.
inline constexpr int kMaxIterations = 12;
// The finite differences of renders in float are accurate to ~1e-4 relative (a step of 1e-3
// relative against float rounding of 1e-7), so the normalised J^T J (unit diagonal) is known to
// ~1e-3: a smallest eigenvalue below that cannot be told from 0, and the values are reported as
// not determined.
inline constexpr double kMinEigenvalue = 1e-3;
// Most compared pixels a fit iterates on (3 residuals each); the absolute test takes all of them.
inline constexpr int kFitSamples = 8192;

// What all fits of one scene share (the samples, the tessellation, their surface for the
// re-shade, the correct render's terms there), formed once per scene. Holds pointers to
// `scene` and `ref`, which must outlive it.
struct FitScene;
std::shared_ptr<const FitScene> prepare_fit_scene(const AssignmentScene& scene, const SceneReference& ref);

// Fits the groups the scene can show, from the correct scene and from the diagnosis's best
// variant (when it has one), and names the best fit that explains the image. tolerance: the
// rubric's overall tolerance (overall_tolerance), gross_tolerance its outliers tolerance
// (outliers_tolerance): the fitted render's 1-sample band must hold the image as explain()
// asks of a variant's, with the correct render's unresolved detail. Single-threaded; FitScene
// is only read.
FitReport fit_image(const FitScene& scene, const Image& student, const Diagnosis* diagnosis, double tolerance,
                    double gross_tolerance = default_tolerance(CriterionKind::outliers));
// The same rendering into the caller's context (render.h), whose buffers a grader's worker
// keeps from one image's fit to the next.
FitReport fit_image(const FitScene& scene, const Image& student, const Diagnosis* diagnosis, double tolerance,
                    double gross_tolerance, RenderContext& context);
// The same with the scene prepared for this image alone.
FitReport fit_image(const AssignmentScene& scene, const SceneReference& ref, const Image& student, const Diagnosis* diagnosis,
                    double tolerance, double gross_tolerance = default_tolerance(CriterionKind::outliers));

// GLSL's allowed error in pow(x, y) for the shininess fit's floor (docs/grading.md, "Fits": "A
// floor from GLSL's pow"). GLSL 4.60, 4.7.1 "Range and Precision": pow is inherited from
// exp2(y * log2(x)); log2 to an absolute 2^-21 inside [0.5, 2] and 3 ULP outside, the product
// correctly rounded, exp2 to (3 + 2|t|) ULP. So |ln S' - ln S| <= uniform + exponent |ln S|, S
// = x^alpha: `uniform` a scale of S (the log's absolute error times alpha, and exp2's 3 ULP),
// `exponent` a relative change of alpha (the log's 3 ULP, the product's rounding, exp2's 2|t|).
struct PowLogError {
    double uniform = 0, exponent = 0;
};
PowLogError glsl_pow_log_error(double alpha);
// The floor under the shininess factor's sigma that pow's allowed error puts there, for a fit of
// `factor` whose Jacobian column (d image / d factor, one value per residual) is J: the exponent
// part is a factor change of factor x exponent (ln S = factor alpha0 ln c); the uniform part, a
// change dI of the image (each material's specular scaled by 1 + uniform at its fitted alpha),
// is what least squares makes of it, |J.dI| / |J|^2. The two bounds add (the worst case).
double shininess_pow_floor(double factor, double exponent, const std::vector<double>& J, const std::vector<double>& dI);

// One sentence per fitted value of the named fit that differs from what the scene asks for by
// more than 3 sigma, with its figure and uncertainty; empty when no fit is named.
std::vector<std::string> fit_sentences(const FitReport& report, const Scene& scene);

}  // namespace phongref
