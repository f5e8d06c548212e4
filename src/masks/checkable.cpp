// The checkability rule (checkable.h).
#include "masks/checkable.h"

#include <algorithm>
#include <cstdio>

#include "compare/compare.h"
#include "compare/falloff.h"
#include "masks/masks.h"
#include "raster/render.h"
#include "shading/phong.h"

namespace phongref {

namespace {

// The compared pixels light i reaches, as checkable.h defines them.
int64_t count_lit_pixels(const Image& base, const LightContinuity& continuity, const Image& diffuse, const Image& cosine,
                     bool has_diffuse) {
    Image region = base;
    multiply_into(region, continuity.cone);
    if (!has_diffuse) multiply_into(region, continuity.terminator);
    double peak = 0;
    for (int y = 0; y < region.height(); ++y)
        for (int x = 0; x < region.width(); ++x)
            if (region.at(x, y) != 0) peak = std::max(peak, channel_value(diffuse, x, y, -1));
    int64_t n = 0;
    for (int y = 0; y < region.height(); ++y)
        for (int x = 0; x < region.width(); ++x) {
            if (region.at(x, y) == 0 || !(cosine.at(x, y) > kFalloffCosFloor)) continue;
            const double r = channel_value(diffuse, x, y, -1);
            if (!has_diffuse || (r > 0 && r >= kFalloffFloorShare * peak)) ++n;
        }
    return n;
}

}  // namespace

Checkability checkability(const Scene& scene) {
    RenderOptions ro;
    ro.threads = 1;
    ro.passes = true;
    ro.per_light = true;
    const RenderResult r = render(scene, ro);
    const RenderPasses& p = r.passes;
    const Image positions = world_positions(scene.camera, p.depth);
    const Image ids = object_id_image(scene, 1);
    const Image base = base_mask(scene, p, positions, ids, shown_coverage(p), ids);
    Checkability c;
    c.object_pixels.assign(scene.objects.size(), 0);
    for (int y = 0; y < base.height(); ++y)
        for (int x = 0; x < base.width(); ++x) {
            const size_t id = size_t(ids.at(x, y));
            if (base.at(x, y) != 0 && id >= 1 && id <= c.object_pixels.size()) ++c.object_pixels[id - 1];
        }
    const SceneTerms terms = scene_terms(scene);
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        if (!terms.diffuse[i] && !terms.specular[i]) {
            c.light_pixels.push_back(-1);
            continue;
        }
        const LightContinuity lc = light_continuity(scene.lights[i], positions, p.normal);
        c.light_pixels.push_back(count_lit_pixels(base, lc, p.diffuse_light[i], p.lambert_light[i], terms.diffuse[i]));
    }
    const std::string need = " (" + std::to_string(kMinCheckablePixels) + " needed)";
    char cos_floor[32];
    std::snprintf(cos_floor, sizeof cos_floor, "%g", kFalloffCosFloor);
    for (size_t i = 0; i < c.object_pixels.size() && c.reason.empty(); ++i)
        if (c.object_pixels[i] < kMinCheckablePixels)
            c.reason = "object \"" + scene.objects[i].name + "\" shows " + std::to_string(c.object_pixels[i]) +
                       " compared pixel(s)" + need;
    for (size_t i = 0; i < c.light_pixels.size() && c.reason.empty(); ++i)
        if (c.light_pixels[i] >= 0 && c.light_pixels[i] < kMinCheckablePixels)
            c.reason = "light \"" + scene.lights[i].name + "\" lights " + std::to_string(c.light_pixels[i]) +
                       " compared pixel(s) at n.l > " + cos_floor + need;
    return c;
}

}  // namespace phongref
