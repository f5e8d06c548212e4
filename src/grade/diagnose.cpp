#include "grade/diagnose.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "raster/render.h"

namespace phongref {

bool mistake_only_scales_a_term(const Scene& scene, Mistake m) {
    if (m != Mistake::ambient_per_light) return false;
    for (const Light& light : scene.lights)
        if (light.colours.La != Rgbd{0, 0, 0}) return false;
    return true;
}

std::vector<Variant> single_variants(const Scene& scene, const std::vector<double>& shininess_factors) {
    std::vector<Variant> out;
    for (Mistake m : kAllMistakes) {
        if (m == Mistake::shininess_scaled) {
            for (double f : shininess_factors) {
                RenderOptions o;
                o.mistakes.shininess_factor = f;
                if (!mistake_changes_scene(scene, m, o)) continue;
                Variant v;
                v.mistakes.add(m);
                v.mistakes.shininess_factor = f;
                v.list = {m};
                char b[32];
                std::snprintf(b, sizeof b, " x%g", f);
                v.label = std::string(mistake_name(m)) + b;
                out.push_back(v);
            }
            continue;
        }
        if (!mistake_changes_scene(scene, m) || mistake_only_scales_a_term(scene, m)) continue;
        Variant v;
        v.mistakes.add(m);
        v.list = {m};
        v.label = std::string(mistake_name(m));
        out.push_back(v);
    }
    return out;
}

// Pairs a student cannot make, or that render as one of the two alone: the two gammas cancel;
// lights moved into eye space and out of it are the two opposite mismatches; v from the origin
// replaces the fixed v; lighting per vertex uses unit vertex normals, so an unnormalised
// interpolated normal cannot happen with it (docs/mistakes.md).
static bool redundant_pair(Mistake a, Mistake b) {
    constexpr std::pair<Mistake, Mistake> kPairs[] = {
        {Mistake::gamma_missing, Mistake::gamma_twice},
        {Mistake::light_in_view_space, Mistake::eye_space_world_lights},
        {Mistake::fixed_view_vector, Mistake::view_from_origin},
        {Mistake::per_vertex_lighting, Mistake::unnormalised_normal},
    };
    for (const auto& [x, y] : kPairs)
        if ((a == x && b == y) || (a == y && b == x)) return true;
    return false;
}

std::vector<Variant> pair_variants(const std::vector<Variant>& singles) {
    std::vector<Variant> out;
    for (size_t i = 0; i < singles.size(); ++i)
        for (size_t j = i + 1; j < singles.size(); ++j) {
            const Mistake a = singles[i].list[0], b = singles[j].list[0];
            if (a == b) continue;  // two shininess factors
            if (redundant_pair(a, b)) continue;
            Variant v;
            v.mistakes.set = singles[i].mistakes.set | singles[j].mistakes.set;
            v.mistakes.shininess_factor = a == Mistake::shininess_scaled ? singles[i].mistakes.shininess_factor
                                                                         : singles[j].mistakes.shininess_factor;
            v.list = {a, b};
            v.label = singles[i].label + " + " + singles[j].label;
            out.push_back(v);
        }
    return out;
}

Band variant_band(const Scene& scene, const Variant& v, Encoding encoding) {
    RenderContext context;
    return variant_band(scene, v, encoding, context);
}

Band variant_band(const Scene& scene, const Variant& v, Encoding encoding, RenderContext& context) {
    RenderOptions o;
    o.threads = 1;
    Band band;
    // A variant the scene draws in two forms (mistake_forms) ranks by the union of their bands:
    // the student wrote one of them; the absolute test then takes each form on its own.
    for (const Mistakes& form : mistake_forms(scene, v.mistakes)) {
        o.mistakes = form;
        Band b = make_band(render(scene, o, context).color, encoding);
        if (band.lo.size() == 0) band = std::move(b);
        else widen_band(band, b);
    }
    return band;
}

double band_error(const Image& student, const Band& band, const Image& compared, int64_t* outside) {
    double sum = 0;
    int64_t n = 0, out = 0;
    for (size_t i = 0; i < compared.size(); ++i) {
        if (compared.data()[i] == 0) continue;
        const float e = pixel_band_excess(student, band, i);
        out += e > 0;
        const double v = std::min(double(e), 1.0);  // a NaN pixel counts as fully wrong, not as infinity
        sum += v * v;
        ++n;
    }
    if (outside) *outside = out;
    return n ? std::sqrt(sum / double(n)) : 0;
}

Diagnosis diagnose(double error_correct, const std::vector<Variant>& singles, const std::vector<double>& single_errors,
                   const std::vector<Variant>& pairs, const std::vector<double>& pair_errors,
                   const std::vector<double>& single_shares, double tolerance) {
    Diagnosis d;
    d.error_correct = error_correct;
    std::vector<std::pair<double, const Variant*>> all;
    for (size_t i = 0; i < singles.size(); ++i) all.push_back({single_errors[i], &singles[i]});
    for (size_t i = 0; i < pairs.size() && i < pair_errors.size(); ++i) all.push_back({pair_errors[i], &pairs[i]});
    // Ties go to the earlier variant: singles before pairs, in kAllMistakes order.
    std::stable_sort(all.begin(), all.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (size_t i = 0; i < all.size() && i < 5; ++i) d.ranking.push_back({all[i].second->label, all[i].first});
    if (all.empty()) return d;
    size_t best_single = 0;
    for (size_t i = 1; i < singles.size(); ++i)
        if (single_errors[i] < single_errors[best_single]) best_single = i;
    const Variant* best = singles.empty() ? all[0].second : &singles[best_single];
    double best_error = singles.empty() ? all[0].first : single_errors[best_single];
    if (!pairs.empty() && all[0].second->list.size() == 2) {
        d.pair_margin = (best_error + kErrorFloor) / (all[0].first + kErrorFloor);
        const bool single_explains = best_single < single_shares.size() && within_overall(single_shares[best_single], tolerance);
        if (d.pair_margin >= kClearMargin && !single_explains) {
            d.pair = true;
            best = all[0].second;
            best_error = all[0].first;
        }
    }
    const auto& pool_v = d.pair ? pairs : singles;
    const auto& pool_e = d.pair ? pair_errors : single_errors;
    for (size_t i = 0; i < pool_v.size() && i < pool_e.size(); ++i)
        if (&pool_v[i] != best && pool_e[i] <= best_error * 1.01 + kErrorFloor) {
            d.equally.push_back(pool_v[i].list);
            d.equally_labels.push_back(pool_v[i].label);
            d.equally_mistakes.push_back(pool_v[i].mistakes);
        }
    d.best_label = best->label;
    d.best = best->list;
    d.best_mistakes = best->mistakes;
    d.error_best = best_error;
    d.margin = (error_correct + kErrorFloor) / (best_error + kErrorFloor);
    d.diagnosed = false;  // explain() decides
    return d;
}

double naming_share(double sampling_share, int64_t compared_pixels, double overall_tolerance) {
    const double one_pixel = compared_pixels > 0 ? 1.0 / double(compared_pixels) : 0.0;
    return std::min(std::max(sampling_share, one_pixel), overall_tolerance);
}

bool is_shininess_factor(const Diagnosis& d) { return d.best.size() == 1 && d.best[0] == Mistake::shininess_scaled; }

void explain(Diagnosis& d, double share, double tolerance, const GrossCount& gross, double gross_tolerance) {
    d.share_outside = share;
    d.share_tolerance = tolerance;
    d.gross_pixels = gross.pixels;
    d.gross_farthest = gross.farthest;
    d.gross_tolerance = gross_tolerance;
    d.explains = within_overall(share, tolerance) && gross.pixels == 0;
    d.diagnosed = d.explains && d.margin >= kClearMargin && !d.best.empty() && !is_shininess_factor(d);
}

}  // namespace phongref
