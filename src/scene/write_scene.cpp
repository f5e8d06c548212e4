#include "scene/write_scene.h"

#include <filesystem>

namespace phongref {

namespace {

using nlohmann::json;
namespace fs = std::filesystem;

json vec(Vec3d v) { return json::array({v.x, v.y, v.z}); }
json rgb(Rgbd c) { return json::array({c.r, c.g, c.b}); }

json attenuation_json(const Attenuation& a) { return json::array({a.a, a.b, a.c}); }

}  // namespace

Scene needed_parts(const Scene& scene) {
    Scene s = scene;
    std::vector<int> renumbered(scene.materials.size(), -1);
    std::vector<char> used(scene.materials.size(), 0);
    for (const Object& o : scene.objects)
        if (o.material >= 0 && size_t(o.material) < used.size()) used[size_t(o.material)] = 1;
    s.materials.clear();
    bool specular = false;
    for (size_t i = 0; i < scene.materials.size(); ++i)
        if (used[i]) {
            renumbered[i] = int(s.materials.size());
            s.materials.push_back(scene.materials[i]);
            specular = specular || !is_black(scene.materials[i].ks);
        }
    for (Object& o : s.objects)
        if (o.material >= 0 && size_t(o.material) < renumbered.size()) o.material = renumbered[size_t(o.material)];
    if (!specular)
        for (Light& l : s.lights) l.colours.Ls = LightColours{}.Ls;
    return s;
}

json camera_json(const Camera& c) {
    json j = {{"eye", vec(c.eye)}, {"target", vec(c.target)}, {"up", vec(c.up)}, {"near", c.near}, {"far", c.far}};
    if (const auto* p = std::get_if<PerspectiveCamera>(&c.projection)) {
        j["type"] = "perspective";
        j["fov_y"] = p->fov_y;
    } else {
        j["type"] = "orthographic";
        j["height"] = std::get<OrthographicCamera>(c.projection).height;
    }
    return j;
}

json light_json(const Light& l) {
    // Only what differs from the defaults (La 0, Ld = Ls = 1): a diffuse-only scene's lights
    // then say nothing of specular light unless it was set.
    json j = {{"name", l.name}};
    const LightColours defaults;
    if (l.colours.La != defaults.La) j["La"] = rgb(l.colours.La);
    if (l.colours.Ld != defaults.Ld) j["Ld"] = rgb(l.colours.Ld);
    if (l.colours.Ls != defaults.Ls) j["Ls"] = rgb(l.colours.Ls);
    if (const auto* p = std::get_if<PointLight>(&l.kind)) {
        j["type"] = "point";
        j["position"] = vec(p->position);
        if (!p->attenuation.is_none()) j["attenuation"] = attenuation_json(p->attenuation);
    } else if (const auto* d = std::get_if<DirectionalLight>(&l.kind)) {
        j["type"] = "directional";
        j["direction"] = vec(d->direction);
    } else {
        const auto& s = std::get<SpotLight>(l.kind);
        j["type"] = "spot";
        j["position"] = vec(s.position);
        j["direction"] = vec(s.direction);
        j["cutoff"] = s.cutoff;
        if (s.exponent != 0) j["exponent"] = s.exponent;
        if (!s.attenuation.is_none()) j["attenuation"] = attenuation_json(s.attenuation);
    }
    return j;
}

json material_json(const Material& m, bool every_field) {
    if (every_field)
        return {{"ka", rgb(m.ka)}, {"kd", rgb(m.kd)}, {"ks", rgb(m.ks)}, {"ke", rgb(m.ke)}, {"shininess", m.shininess},
                {"model", m.model == SpecularModel::phong ? "phong" : "blinn-phong"}};
    json j = json::object();
    // Only what differs from the defaults: a diffuse-only material carries no specular fields.
    if (!is_black(m.ka)) j["ka"] = rgb(m.ka);
    if (!is_black(m.kd)) j["kd"] = rgb(m.kd);
    if (!is_black(m.ks)) {
        j["ks"] = rgb(m.ks);
        j["shininess"] = m.shininess;
        j["model"] = m.model == SpecularModel::phong ? "phong" : "blinn-phong";
    }
    if (!is_black(m.ke)) j["ke"] = rgb(m.ke);
    return j;
}

json object_json(const Object& o, const std::string& material_name, const std::string& mesh_file, bool with_mesh_data) {
    json j = {{"name", o.name}, {"material", material_name}};
    if (const auto* s = std::get_if<Sphere>(&o.shape)) {
        j["type"] = "sphere";
        j["center"] = vec(s->center);
        j["radius"] = s->radius;
        j["segments"] = s->segments;
        j["rings"] = s->rings;
    } else if (const auto* q = std::get_if<Quad>(&o.shape)) {
        j["type"] = "plane";
        j["center"] = vec(q->center);
        j["normal"] = vec(q->normal);
        j["u"] = vec(q->u);
        j["size"] = json::array({q->size[0], q->size[1]});
    } else if (const auto* b = std::get_if<Box>(&o.shape)) {
        j["type"] = "box";
        j["min"] = vec(b->min);
        j["max"] = vec(b->max);
    } else {
        const auto& m = std::get<TriangleMesh>(o.shape);
        if (!mesh_file.empty()) {
            j["type"] = "obj";
            j["file"] = mesh_file;
        } else {
            j["type"] = "mesh";
            if (with_mesh_data) {
                json p = json::array(), n = json::array(), t = json::array();
                for (Vec3d v : m.positions) p.push_back(vec(v));
                for (Vec3d v : m.normals) n.push_back(vec(v));
                for (const auto& tri : m.triangles) t.push_back(json::array({tri[0], tri[1], tri[2]}));
                j["positions"] = p;
                if (!m.normals.empty()) j["normals"] = n;
                j["triangles"] = t;
            }
        }
    }
    if (!(o.transform == Mat4{})) {
        json m = json::array();
        for (double v : o.transform.m) m.push_back(v);
        j["transform"] = json::array({json{{"matrix", m}}});
    }
    return j;
}

json settings_json(const Scene& s) {
    json j = {{"image", {{"width", s.camera.width}, {"height", s.camera.height}}}};
    if (!s.description.empty()) j["description"] = s.description;
    if (!is_black(s.ambient)) j["ambient"] = rgb(s.ambient);
    if (s.shading != ShadingMode::phong) j["shading"] = s.shading == ShadingMode::flat ? "flat" : "gouraud";
    if (!s.two_sided) j["sides"] = "one";
    json c = json::object();
    for (const CrossvalThresholdField& f : kCrossvalThresholdFields)
        if (const std::optional<double>& v = s.crossval.*f.member) c[f.key] = *v;
    if (!c.empty()) j["crossval"] = c;
    return j;
}

json scene_to_json(const Scene& s, const std::string& out_dir) {
    json j = settings_json(s);
    j["camera"] = camera_json(s.camera);
    j["lights"] = json::array();
    for (const Light& l : s.lights) j["lights"].push_back(light_json(l));
    j["materials"] = json::object();
    for (const Material& m : s.materials) j["materials"][m.name] = material_json(m);
    j["objects"] = json::array();
    for (const Object& o : s.objects) {
        std::string file;
        if (const auto* m = std::get_if<TriangleMesh>(&o.shape); m && !m->source.empty()) {
            std::error_code ec;
            const fs::path rel = fs::relative(fs::absolute(m->source), fs::absolute(out_dir.empty() ? "." : out_dir), ec);
            file = ec || rel.empty() ? fs::absolute(m->source).string() : rel.string();
        }
        const std::string mat = o.material >= 0 && size_t(o.material) < s.materials.size() ? s.materials[size_t(o.material)].name : "";
        j["objects"].push_back(object_json(o, mat, file));
    }
    return j;
}

}  // namespace phongref
