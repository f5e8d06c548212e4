// The checkability rule (checkable.h) and the scene's terms it shares with the checks (crossval/adapter.h).
#include "masks/checkable.h"

#include <algorithm>
#include <cstdio>

#include "compare/compare.h"
#include "compare/falloff.h"
#include "masks/masks.h"
#include "raster/render.h"
#include "shading/phong.h"

namespace phongref {

bool SceneTerms::any_diffuse() const { return std::find(diffuse.begin(), diffuse.end(), true) != diffuse.end(); }
bool SceneTerms::any_specular() const { return std::find(specular.begin(), specular.end(), true) != specular.end(); }

SceneTerms scene_terms(const Scene& s) {
    SceneTerms t;
    t.diffuse.assign(s.lights.size(), false);
    t.specular.assign(s.lights.size(), false);
    t.ambient = has_ambient_term(s);
    for (const Object& o : s.objects) {
        const Material& m = s.materials[size_t(o.material)];
        for (size_t i = 0; i < s.lights.size(); ++i) {
            t.diffuse[i] = t.diffuse[i] || !is_black(kd_Ld(m, s.lights[i]));
            t.specular[i] = t.specular[i] || !is_black(ks_Ls(m, s.lights[i]));
        }
    }
    return t;
}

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
