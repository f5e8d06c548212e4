// The diffuse falloff law as a measurement: how the ratio of an external renderer's diffuse term
// to phongref's varies with n.l, and whether the samples at hand can tell. Not for: choosing the
// pixels (crossval does that, with its masks) or rendering.
#pragma once
#include <string>
#include <vector>

namespace phongref {

// Below this cosine the relative error of the ratio grows without bound at the terminator
// (both values -> 0, absolute errors stay), and log(n.l) gives such samples a large lever arm
// in the exponent fit. At 0.05 a 16-bit step on a value at half scale is still < 1e-3 relative.
inline constexpr double kFalloffCosFloor = 0.05;

// One pixel of one light's diffuse term: n.l (phongref's, unattenuated) and
// ratio = I_external / I_phongref (attenuation, spot factor and colours cancel).
struct FalloffSample {
    double cos_theta = 0;
    double ratio = 0;
    int x = -1, y = -1;
};

struct FalloffMeasure {
    int samples = 0;
    // ratio = scale * (cos / cos_c)^(exponent - 1), cos_c the samples' geometric mean cosine:
    // Lambert's law in both renderers is scale 1, exponent 1. The scale is taken at the samples'
    // centre, not extrapolated to n.l = 1, so it is the ratios' geometric mean whether or not
    // the exponent is determined.
    double scale = 0;
    double max_rel_deviation = 0; // max |ratio - 1| (a pixel that is wrong whatever the law)
    int worst_x = -1, worst_y = -1;
    double ln_cos_spread = 0;     // standard deviation of ln(n.l) over the samples
    bool exponent_determined = false;
    double exponent = 0;          // 1 + the slope of ln ratio against ln n.l (when determined)
    double exponent_se = 0;       // its uncertainty (+inf when n.l does not vary), see measure_falloff
    std::string exponent_reason;  // why the exponent is not determined (empty when it is)
};

// Least squares on ln ratio = ln scale + (exponent - 1) ln cos. The exponent's uncertainty
// combines two parts:
//   noise       the slope's standard error sigma / sqrt(Sxx), the residual scatter sigma taken
//               as at least ratio_noise (the relative precision of the ratio), so that a fit
//               through a few nearly equal cosines is not taken as exact;
//   systematic  ratio_bias / sd(ln n.l): a smooth disagreement of the ratio by ratio_bias
//               (both renderers right, in float) tilts the fit by that much over the spread.
// The exponent counts as determined when the two, added in quadrature, are at most a quarter of
// exponent_tolerance: a correct renderer then lands outside the tolerance only beyond four
// times its uncertainty. Under a constant n.l (a directional light on a plane) the exponent is
// undetermined and the check is a ratio check: the scale and the largest deviation still say
// whether the renderers agree. Samples with a non-positive or non-finite ratio count in
// max_rel_deviation (as a deviation of 1 or more) but not in the fit.
FalloffMeasure measure_falloff(const std::vector<FalloffSample>& samples, double exponent_tolerance,
                               double ratio_noise, double ratio_bias);

}  // namespace phongref
