// Scene mutations: find the lights or materials a mutation applies to, pick one from the seed,
// change exactly the documented field. Not for: deciding whether a render caught the change.
#include "scenegen/mutate.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <utility>
#include <vector>

#include "scene/tessellate.h"
#include "scenegen/random_scene.h"
#include "shading/phong.h"

namespace phongref {
namespace {

constexpr double kMoveFraction = 0.02;   // light_moved: share of the distance to the centre
constexpr double kTurnRadians = 0.02;    // light_moved: directional lights
constexpr double kShininessFactor = 0.8;
constexpr double kColourFactor = 1.01;   // kd, ks
constexpr double kDistanceFactor = 1.05; // attenuation_distance
constexpr double kExponentFactor = 1.2;  // spot_exponent

// splitmix64: a small stream for picking targets and directions from the seed.
struct Picker {
    uint64_t state;
    uint64_t next() {
        uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
        return z ^ (z >> 31);
    }
    size_t index(size_t n) { return size_t(next() % n); }
    double u01() { return double(next() >> 11) * 0x1.0p-53; }
    // A unit vector perpendicular to unit r, uniform on that circle.
    Vec3d perpendicular(Vec3d r) {
        for (;;) {
            Vec3d v{2 * u01() - 1, 2 * u01() - 1, 2 * u01() - 1};
            if (dot(v, v) > 1 || dot(v, v) < 0.01) continue;
            Vec3d p = v - dot(v, r) * r;
            if (length(p) > 0.1) return normalize(p);
        }
    }
};

std::string light_ref(const Scene& s, size_t i) { return "light " + std::to_string(i) + " \"" + s.lights[i].name + "\""; }
std::string material_ref(const Scene& s, size_t i) {
    return "material " + std::to_string(i) + " \"" + s.materials[i].name + "\"";
}
std::string rgb_text(Rgbd c) {
    // Appended piece by piece: "[" + std::string temporaries trips GCC 12's -Wrestrict false positive.
    std::string r = "[";
    for (int i = 0; i < 3; ++i) {
        if (i) r += ", ";
        r += short_number(c[i]);
    }
    return r + "]";
}
const char* model_name(SpecularModel m) { return m == SpecularModel::phong ? "phong" : "blinn-phong"; }

// Materials some object uses: changing any other one changes no pixel.
std::vector<size_t> used_materials(const Scene& s) {
    std::set<size_t> used;
    for (const Object& o : s.objects)
        if (o.material >= 0 && size_t(o.material) < s.materials.size()) used.insert(size_t(o.material));
    return {used.begin(), used.end()};
}

// Centre of the world bounding box of every object's triangles, or nullopt without any.
std::optional<Vec3d> scene_centre(const Scene& s) {
    if (s.objects.empty()) return std::nullopt;
    constexpr double inf = std::numeric_limits<double>::infinity();
    Vec3d lo{inf, inf, inf}, hi{-inf, -inf, -inf};
    bool any = false;
    for (const WorldMesh& m : tessellate(s))
        for (const Vec3& p : m.positions) {
            any = true;
            for (int i = 0; i < 3; ++i) lo[i] = std::min(lo[i], double(p[i])), hi[i] = std::max(hi[i], double(p[i]));
        }
    if (!any) return std::nullopt;
    return (lo + hi) * 0.5;
}

bool differs(Rgbd c, int i, int j) { return c[i] != c[j]; }

}  // namespace

const char* to_string(Mutation m) {
    switch (m) {
        case Mutation::light_moved: return "light_moved";
        case Mutation::shininess: return "shininess";
        case Mutation::kd: return "kd";
        case Mutation::ks: return "ks";
        case Mutation::attenuation_distance: return "attenuation_distance";
        case Mutation::specular_model: return "specular_model";
        case Mutation::spot_exponent: return "spot_exponent";
        case Mutation::light_channel_swap: return "light_channel_swap";
    }
    return "?";
}

std::optional<Mutation> mutation_from_string(const std::string& name) {
    for (Mutation m : kAllMutations)
        if (name == to_string(m)) return m;
    return std::nullopt;
}

namespace {

// Each mutation on its own: the target drawn from what the mutation applies to (none: nullopt),
// the change made in r.scene, r.what saying it.

// A directional light turned, or a point or spot light moved across its line to the scene centre.
std::optional<MutatedScene> move_light(const Scene& scene, Picker& pick, MutatedScene r) {
    Scene& s = r.scene;
    // Directional lights always apply; point and spot lights need a centre they are not at.
    std::optional<Vec3d> centre;
    bool centre_known = false;
    std::vector<size_t> targets;
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        const Vec3d* p = position_of(scene.lights[i]);
        if (!p) {
            targets.push_back(i);
            continue;
        }
        if (!centre_known) centre = scene_centre(scene), centre_known = true;
        if (centre && length(*p - *centre) > 0) targets.push_back(i);
    }
    if (targets.empty()) return std::nullopt;
    size_t i = targets[pick.index(targets.size())];
    Light& l = s.lights[i];
    if (auto* dl = std::get_if<DirectionalLight>(&l.kind)) {
        // Rotation by the angle t about an axis k perpendicular to d: d cos t + (k x d) sin t.
        Vec3d d = dl->direction, k = pick.perpendicular(d);
        dl->direction = normalize(d * std::cos(kTurnRadians) + cross(k, d) * std::sin(kTurnRadians));
        r.what = light_ref(scene, i) + " direction turned by " + short_number(kTurnRadians) + " rad";
    } else {
        Vec3d& p = std::holds_alternative<PointLight>(l.kind) ? std::get<PointLight>(l.kind).position
                                                              : std::get<SpotLight>(l.kind).position;
        Vec3d to = p - *centre;
        double dist = length(to);
        double step = kMoveFraction * dist;
        p = p + pick.perpendicular(to / dist) * step;
        r.what = light_ref(scene, i) + " moved by " + short_number(step) + " (2% of its distance " +
                 short_number(dist) + " to the scene centre)";
    }
    return r;
}

// A used material's shininess, kd, ks or specular model changed.
std::optional<MutatedScene> change_material(const Scene& scene, Mutation m, Picker& pick, MutatedScene r) {
    Scene& s = r.scene;
    const std::vector<size_t> used = used_materials(scene);
    std::vector<size_t> targets;
    for (size_t i : used) {
        const Material& mat = scene.materials[i];
        bool applies = m == Mutation::kd ? !is_black(mat.kd) : !is_black(mat.ks);
        // x0.8 of shininess 0 is 0 again: no change to find.
        if (m == Mutation::shininess) applies = applies && mat.shininess > 0;
        if (applies) targets.push_back(i);
    }
    if (targets.empty()) return std::nullopt;
    size_t i = targets[pick.index(targets.size())];
    Material& mat = s.materials[i];
    const Material& old = scene.materials[i];
    if (m == Mutation::shininess) {
        mat.shininess = old.shininess * kShininessFactor;
        r.what = material_ref(scene, i) + " shininess " + short_number(old.shininess) + " -> " +
                 short_number(mat.shininess) + " (x0.8)";
    } else if (m == Mutation::kd) {
        mat.kd = old.kd * kColourFactor;
        r.what = material_ref(scene, i) + " kd " + rgb_text(old.kd) + " -> " + rgb_text(mat.kd) + " (x1.01)";
    } else if (m == Mutation::ks) {
        mat.ks = old.ks * kColourFactor;
        r.what = material_ref(scene, i) + " ks " + rgb_text(old.ks) + " -> " + rgb_text(mat.ks) + " (x1.01)";
    } else {
        mat.model = old.model == SpecularModel::phong ? SpecularModel::blinn_phong : SpecularModel::phong;
        r.what = material_ref(scene, i) + " model " + model_name(old.model) + " -> " + model_name(mat.model);
    }
    return r;
}

// A light's attenuation read at 1.05 times the distance.
std::optional<MutatedScene> stretch_attenuation(const Scene& scene, Picker& pick, MutatedScene r) {
    Scene& s = r.scene;
    std::vector<size_t> targets;
    for (size_t i = 0; i < scene.lights.size(); ++i)
        if (const Attenuation* a = attenuation_of(scene.lights[i]); a && (a->b != 0 || a->c != 0))
            targets.push_back(i);
    if (targets.empty()) return std::nullopt;
    size_t i = targets[pick.index(targets.size())];
    Attenuation& a = *attenuation_of(s.lights[i]);
    const Attenuation old = a;
    // a + b (k d) + c (k d)^2: the light's falloff read at 1.05 times the distance.
    a.b = old.b * kDistanceFactor;
    a.c = old.c * (kDistanceFactor * kDistanceFactor);
    r.what = light_ref(scene, i) + " attenuation [" + short_number(old.a) + ", " + short_number(old.b) + ", " +
             short_number(old.c) + "] -> [" + short_number(a.a) + ", " + short_number(a.b) + ", " +
             short_number(a.c) + "] (att(d) -> att(1.05 d))";
    return r;
}

std::optional<MutatedScene> raise_spot_exponent(const Scene& scene, Picker& pick, MutatedScene r) {
    Scene& s = r.scene;
    std::vector<size_t> targets;
    for (size_t i = 0; i < scene.lights.size(); ++i)
        if (auto* sl = std::get_if<SpotLight>(&scene.lights[i].kind); sl && sl->exponent > 0) targets.push_back(i);
    if (targets.empty()) return std::nullopt;
    size_t i = targets[pick.index(targets.size())];
    SpotLight& sl = std::get<SpotLight>(s.lights[i].kind);
    const double old = sl.exponent;
    sl.exponent = old * kExponentFactor;
    r.what = light_ref(scene, i) + " spot exponent " + short_number(old) + " -> " + short_number(sl.exponent) +
             " (x1.2)";
    return r;
}

// Two different channels of a light's Ld or Ls swapped.
std::optional<MutatedScene> swap_light_channels(const Scene& scene, Picker& pick, MutatedScene r) {
    Scene& s = r.scene;
    struct Row {
        size_t light;
        bool specular;  // Ls, else Ld
    };
    std::vector<Row> targets;
    auto any_pair = [](Rgbd c) { return differs(c, 0, 1) || differs(c, 0, 2) || differs(c, 1, 2); };
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        if (any_pair(scene.lights[i].colours.Ld)) targets.push_back({i, false});
        if (any_pair(scene.lights[i].colours.Ls)) targets.push_back({i, true});
    }
    if (targets.empty()) return std::nullopt;
    Row row = targets[pick.index(targets.size())];
    Rgbd& c = row.specular ? s.lights[row.light].colours.Ls : s.lights[row.light].colours.Ld;
    const Rgbd old = c;
    static const int kPairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
    std::vector<int> pairs;
    for (int p = 0; p < 3; ++p)
        if (differs(c, kPairs[p][0], kPairs[p][1])) pairs.push_back(p);
    const int* pr = kPairs[pairs[pick.index(pairs.size())]];
    std::swap(c[pr[0]], c[pr[1]]);
    static const char* const kChannel = "rgb";
    r.what = light_ref(scene, row.light) + (row.specular ? " Ls " : " Ld ") + rgb_text(old) + " -> " +
             rgb_text(c) + " (" + kChannel[pr[0]] + " and " + kChannel[pr[1]] + " swapped)";
    return r;
}

}  // namespace

std::optional<MutatedScene> mutate(const Scene& scene, Mutation m, uint64_t seed) {
    Picker pick{seed};
    MutatedScene r{scene, ""};
    switch (m) {
        case Mutation::light_moved: return move_light(scene, pick, std::move(r));
        case Mutation::shininess:
        case Mutation::kd:
        case Mutation::ks:
        case Mutation::specular_model: return change_material(scene, m, pick, std::move(r));
        case Mutation::attenuation_distance: return stretch_attenuation(scene, pick, std::move(r));
        case Mutation::spot_exponent: return raise_spot_exponent(scene, pick, std::move(r));
        case Mutation::light_channel_swap: return swap_light_channels(scene, pick, std::move(r));
    }
    return std::nullopt;
}

}  // namespace phongref
