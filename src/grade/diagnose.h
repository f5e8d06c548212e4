// Mistake diagnosis: phongref renders a scene again with each common student mistake injected
// (render_api/mistakes.h), alone and in pairs, and finds the variant nearest a student's image. A
// variant is named only when it explains the image: the image lies inside that variant's
// tolerance band as a correct image lies inside the correct render's (the variant would pass
// the overall criterion), and it is clearly nearer than the correct render. Otherwise nothing
// is named: an image far from every variant is still nearer one of them than the others.
// docs/grading.md, "Diagnosis".
// Not for: scoring (measure.h).
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "grade/measure.h"
#include "raster/render.h"

namespace phongref {

struct Variant {
    Mistakes mistakes;
    std::vector<Mistake> list;  // one or two
    std::string label;          // "swapped-model", "no-attenuation + gamma-twice", "shininess-scaled x0.5"
};

// A mistake that this scene renders as a plain scale of one term is a number, not a formula, and
// naming it would name a cause the image cannot establish: with no light's own La,
// ambient-per-light is the ambient times the number of lights, which any other way of scaling
// the ambient gives as well (a doubled ambient, say). The fits (fit.h) report such a number.
bool mistake_only_scales_a_term(const Scene& scene, Mistake m);

// The single mistakes that can change this scene's image (mistake_changes_scene) and do more
// than scale a term (mistake_only_scales_a_term), the shininess mistake once per factor.
std::vector<Variant> single_variants(const Scene& scene, const std::vector<double>& shininess_factors);
// Every pair of them, except pairs that contradict each other (two shininess factors, gamma
// left out and applied twice).
std::vector<Variant> pair_variants(const std::vector<Variant>& singles);
// The variant's band for ranking: make_band of its 1-sample render (measure.h), one render per
// variant, or for a variant this scene draws in two forms (mistake_forms, render.h: a spot
// light's NaN outside its cone or not) the union of both forms' bands. The absolute test takes
// the variant's full band instead, built as the correct render's (tolerance_band), for the one
// variant that would be named, for each form on its own.
// With a context, its buffers are reused from the caller's last render (render.h).
Band variant_band(const Scene& scene, const Variant& v, Encoding encoding);
Band variant_band(const Scene& scene, const Variant& v, Encoding encoding, RenderContext& context);

// How far the image lies outside a band: the root mean square of band_excess over the compared
// pixels. 0 for an image inside the band everywhere. outside: when given, set to how many of
// those pixels lie outside the band at all (count_outside_band's figure, from the same pass).
double band_error(const Image& student, const Band& band, const Image& compared, int64_t* outside = nullptr);

// The relative margin: a variant is "clearly nearer" than the correct render when its band
// error, plus kErrorFloor, is at most half the correct render's: the image is twice as far
// from the correct render as from the variant. Necessary for a name, not sufficient: an image
// far from every variant is still nearer one of them (explain() adds the absolute test). The bands already hold quantisation and float slack, so what lies outside them is
// signal; kErrorFloor (float rounding of the squares' mean) only keeps 0 / 0 out of the ratio.
// The diagnosis runs only for an image that failed a criterion, so a ratio of two tiny errors
// is never the only evidence that something is wrong.
inline constexpr double kClearMargin = 2.0;
inline constexpr double kErrorFloor = 1e-6;

struct Diagnosis {
    double error_correct = 0;         // band error against the correct render
    Mistakes best_mistakes;           // the best variant's, to render its full band
    std::string best_label;           // the best-fitting variant (single or pair)
    std::vector<Mistake> best;        // its mistakes
    double error_best = 0;
    double margin = 0;                // (error_correct + floor) / (error_best + floor)
    // The absolute test (explain): the share of the compared pixels outside the best variant's
    // full tolerance band and the overall tolerance it is held to; the pixels lying more than the
    // outliers tolerance (band widths) outside that band beyond its unresolved detail, which must
    // be none, the farthest pixel's widths and that tolerance; and whether it passes.
    double share_outside = NAN;
    double share_tolerance = NAN;
    int64_t gross_pixels = -1;
    double gross_farthest = NAN;
    double gross_tolerance = NAN;
    bool explains = false;
    // The best variant is named: margin >= kClearMargin and it explains the image. false until
    // explain() has run, so that a diagnosis never names without the absolute test.
    bool diagnosed = false;
    bool pair = false;                // a pair explains the image clearly better than any single
    double pair_margin = 0;           // (best single's error + floor) / (best pair's + floor)
    std::vector<std::pair<std::string, double>> ranking;  // the five best variants and errors
    // Other variants of the same size (single or pair) that explain the image as well as the
    // best (error within 1% + floor): the scene cannot tell them apart (a light that lights
    // nothing either way, say). Their mistakes, each variant's list.
    std::vector<std::vector<Mistake>> equally;
    std::vector<std::string> equally_labels;
    std::vector<Mistakes> equally_mistakes;
    // A render the image fits as well as the best variant's that is not that variant: the data
    // cannot determine the mistake, and nothing is named (undetermined_by, grade.cpp). Its
    // description ("kd in place of ks"); empty when none was found.
    std::string undetermined_by;
    // Where every scene was drawn by one program (a shader submission): the variants of this
    // scene (the best and those equally near) that another scene of the same student rules out,
    // its image lying outside that variant's render of it (check_names_across_scenes,
    // grade/consistency.h). With the best among them, diagnosed is false unless one equally near
    // explains this image on its own, which then is the best.
    struct Contradiction {
        std::string label;  // the variant ruled out
        std::string scene;  // by the student's image of this scene
        double share_outside = NAN, share_tolerance = NAN;  // of its compared pixels, outside the variant's full band
        int64_t gross_pixels = -1;                          // more than gross_tolerance band widths outside it
        double gross_tolerance = NAN;
    };
    std::vector<Contradiction> ruled_out;
};

// The ranking and the relative margin. errors: band error of each variant, singles then pairs
// (pairs may be empty). Names nothing yet (diagnosed false): explain() decides.
// A pair is chosen over the best single mistake only when that single one does not already
// explain the image: single_shares[i] is the share of the compared pixels outside single i's
// 1-sample band (contained in its full band), tolerance the overall tolerance. The smallest
// explanation that holds the image is what the measurement supports; a second mistake that only
// moves the few pixels the tolerance allows is not established by them (the independent class
// had specular-unclamped named with a ks-ignored it did not make, docs/grading.md). Without
// shares (empty), the margin alone decides.
Diagnosis diagnose(double error_correct, const std::vector<Variant>& singles, const std::vector<double>& single_errors,
                   const std::vector<Variant>& pairs, const std::vector<double>& pair_errors,
                   const std::vector<double>& single_shares = {}, double tolerance = 0);
// The share of the compared pixels a named variant may leave outside its full band: what
// phongref's own renders of it at other sample positions leave (FullBand::sampling_share), at
// least one pixel (float evaluation order differs between renderers), at most the rubric's
// overall tolerance. A correct image lies outside the correct band on nothing but sampling
// differences (the independent class's correct renders: 0 to 0.07% of the surface), so an image
// of the mistake lies outside the variant's on no more; the overall tolerance, a grading
// allowance of 1%, admitted images 0.2-0.5% outside whose bug was another one.
double naming_share(double sampling_share, int64_t compared_pixels, double overall_tolerance);
// The absolute test: the variant explains the image when the image would pass the overall and
// outliers criteria against the variant's full band (full_band, measure.h) as a correct image
// passes them against the correct render's. share is outside_share of the image against that
// band, tolerance the share it may leave (naming_share); gross is count_gross
// against the band and its unresolved detail at the rubric's outliers tolerance
// (outliers_tolerance), which allows no pixel, as the criterion does. The overall share alone
// was not enough: an image 0.2-0.5% outside a variant's band on a region where the student's
// bug differs from that variant (a 1/d^2 attenuation named as reversed-light) was within it,
// while correct renders of the same scenes lie nowhere more than 0.9 band widths outside
// (docs/grading.md, "outliers"). The best variant is named when it explains the image and the
// relative margin holds.
void explain(Diagnosis& d, double share, double tolerance, const GrossCount& gross, double gross_tolerance);
// The best variant is the shininess scaled by one of the discrete factors, alone. A shininess is
// a number, not a formula: explain() does not name such a variant, and the shininess fit, which
// starts from it (fit.h), measures the number instead; where that fit cannot run or names
// nothing, the grader names the variant after all (grade.cpp). The independent class had a shininess
// truncated to an integer named as "shininess-scaled x0.5" (docs/grading.md, "Rates").
bool is_shininess_factor(const Diagnosis& d);

}  // namespace phongref
