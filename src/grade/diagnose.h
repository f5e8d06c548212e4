// Mistake diagnosis: phongref renders a scene again with each common student mistake injected
// (raster/mistakes.h), alone and in pairs, and finds the variant that explains a student's
// image best. A variant is named only when it explains the image clearly better than the
// correct render does, and the margin is reported. docs/grading.md, "Diagnosis".
// Not for: scoring (measure.h).
#pragma once
#include <string>
#include <vector>

#include "grade/measure.h"

namespace phongref {

struct Variant {
    Mistakes mistakes;
    std::vector<Mistake> list;  // one or two
    std::string label;          // "swapped-model", "no-attenuation + gamma-twice", "shininess-scaled x0.5"
};

// The single mistakes that can change this scene's image (mistake_changes_scene), the shininess
// mistake once per factor.
std::vector<Variant> single_variants(const Scene& scene, const std::vector<double>& shininess_factors);
// Every pair of them, except pairs that contradict each other (two shininess factors, gamma
// left out and applied twice).
std::vector<Variant> pair_variants(const std::vector<Variant>& singles);
// The variant's tolerance band, as the correct render's (measure.h).
Band variant_band(const Scene& scene, const Variant& v, Encoding encoding);

// How far the image lies outside a band: the root mean square of band_excess over the compared
// pixels. 0 for an image inside the band everywhere.
double band_error(const Image& student, const Band& band, const Image& compared);

// A variant explains an image "clearly better" when its band error, plus kErrorFloor, is at most
// half the correct render's: the image is twice as far from the correct render as from the
// variant. The bands already hold quantisation and float slack, so what lies outside them is
// signal; kErrorFloor (float rounding of the squares' mean) only keeps 0 / 0 out of the ratio.
// The diagnosis runs only for an image that failed a criterion, so a ratio of two tiny errors
// is never the only evidence that something is wrong.
inline constexpr double kClearMargin = 2.0;
inline constexpr double kErrorFloor = 1e-6;

struct Diagnosis {
    double error_correct = 0;         // band error against the correct render
    std::string best_label;           // the best-fitting variant (single or pair)
    std::vector<Mistake> best;        // its mistakes
    double error_best = 0;
    double margin = 0;                // (error_correct + floor) / (error_best + floor)
    bool diagnosed = false;           // margin >= kClearMargin
    bool pair = false;                // a pair explains the image clearly better than any single
    double pair_margin = 0;           // (best single's error + floor) / (best pair's + floor)
    std::vector<std::pair<std::string, double>> ranking;  // the five best variants and errors
    // Other variants of the same size (single or pair) that explain the image as well as the
    // best (error within 1% + floor): the scene cannot tell them apart (a light that lights
    // nothing either way, say). Their mistakes, each variant's list.
    std::vector<std::vector<Mistake>> equally;
    std::vector<std::string> equally_labels;
};

// errors: band error of each variant, singles then pairs (pairs may be empty).
Diagnosis diagnose(double error_correct, const std::vector<Variant>& singles, const std::vector<double>& single_errors,
                   const std::vector<Variant>& pairs, const std::vector<double>& pair_errors);

}  // namespace phongref
