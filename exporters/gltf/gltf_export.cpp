#include "gltf/gltf_export.h"
#include "gltf/gltf_stages.h"

#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "scene/import_gltf.h"
#include "scene/tessellate.h"
#include "base/text_file.h"
#include "scene/write_scene.h"

namespace phongref {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// nlohmann JSON to tinygltf's Value (what its extras hold). Numbers keep their double value.
tinygltf::Value to_value(const json& j) {
    if (j.is_object()) {
        tinygltf::Value::Object o;
        for (const auto& [k, v] : j.items()) o[k] = to_value(v);
        return tinygltf::Value(std::move(o));
    }
    if (j.is_array()) {
        tinygltf::Value::Array a;
        for (const auto& v : j) a.push_back(to_value(v));
        return tinygltf::Value(std::move(a));
    }
    if (j.is_string()) return tinygltf::Value(j.get<std::string>());
    if (j.is_boolean()) return tinygltf::Value(j.get<bool>());
    if (j.is_number_integer()) return tinygltf::Value(j.get<int>());
    if (j.is_number()) return tinygltf::Value(j.get<double>());
    return tinygltf::Value();
}
tinygltf::Value phongref_extras(const json& j) { return to_value(json{{"phongref", j}}); }

// One buffer, a view per accessor, each starting on a 4-byte boundary (glTF 2.0, 3.6.2.4) with
// the padding between views covered by none.
struct BufferBuilder {
    tinygltf::Model& model;
    std::vector<unsigned char>& data() { return model.buffers[0].data; }
    int view(const void* bytes, size_t size, int target) {
        while (data().size() % 4) data().push_back(0);
        tinygltf::BufferView v;
        v.buffer = 0;
        v.byteOffset = data().size();
        v.byteLength = size;
        v.target = target;
        const auto* b = static_cast<const unsigned char*>(bytes);
        data().insert(data().end(), b, b + size);
        model.bufferViews.push_back(v);
        return int(model.bufferViews.size()) - 1;
    }
    int vec3(const std::vector<Vec3>& values, bool with_bounds) {
        tinygltf::Accessor a;
        a.bufferView = view(values.data(), values.size() * sizeof(Vec3), TINYGLTF_TARGET_ARRAY_BUFFER);
        a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
        a.type = TINYGLTF_TYPE_VEC3;
        a.count = values.size();
        if (with_bounds) {  // required for POSITION (glTF 2.0, 3.7.2.1)
            a.minValues.assign(3, INFINITY);
            a.maxValues.assign(3, -INFINITY);
            for (const Vec3& v : values)
                for (int i = 0; i < 3; ++i)
                    a.minValues[size_t(i)] = std::min<double>(a.minValues[size_t(i)], v[i]),
                    a.maxValues[size_t(i)] = std::max<double>(a.maxValues[size_t(i)], v[i]);
        }
        model.accessors.push_back(a);
        return int(model.accessors.size()) - 1;
    }
    int indices(const std::vector<std::array<uint32_t, 3>>& triangles, size_t vertices) {
        tinygltf::Accessor a;
        a.type = TINYGLTF_TYPE_SCALAR;
        a.count = triangles.size() * 3;
        if (vertices <= 65536) {
            std::vector<uint16_t> v;
            for (const auto& t : triangles) v.insert(v.end(), {uint16_t(t[0]), uint16_t(t[1]), uint16_t(t[2])});
            a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
            a.bufferView = view(v.data(), v.size() * 2, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
        } else {
            a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
            a.bufferView = view(triangles.data(), triangles.size() * 12, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
        }
        model.accessors.push_back(a);
        return int(model.accessors.size()) - 1;
    }
};

std::vector<double> column_major(const Mat4& m) {
    std::vector<double> out(16);
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) out[size_t(c * 4 + r)] = m(r, c);
    return out;
}

// The node matrix that puts -Z along `forward` and +Y as close to `up` as it can, at `origin`.
Mat4 frame(Vec3d origin, Vec3d forward, Vec3d up) {
    const Vec3d z = normalize(-forward);
    Vec3d x = cross(up, z);
    if (!(length(x) > 1e-12)) x = cross(std::abs(z.y) < 0.9 ? Vec3d{0, 1, 0} : Vec3d{1, 0, 0}, z);
    x = normalize(x);
    const Vec3d y = cross(z, x);
    Mat4 m;
    for (int r = 0; r < 3; ++r) m(r, 0) = x[r], m(r, 1) = y[r], m(r, 2) = z[r], m(r, 3) = origin[r];
    return m;
}

double clamp01(double v) { return std::clamp(v, 0.0, 1.0); }

}  // namespace

Expected<std::vector<int>> add_gltf_materials(const Scene& scene, tinygltf::Model& model) {
    // Materials some object uses, in scene order.
    std::vector<int> gltf_material(scene.materials.size(), -1);
    for (const Object& o : scene.objects) {
        if (o.material < 0 || size_t(o.material) >= scene.materials.size()) return Error{"glTF export: object '" + o.name + "' has no material"};
        gltf_material[size_t(o.material)] = 0;
    }
    for (size_t i = 0; i < scene.materials.size(); ++i) {
        if (gltf_material[i] < 0) continue;
        const Material& m = scene.materials[i];
        tinygltf::Material g;
        g.name = m.name;
        g.pbrMetallicRoughness.baseColorFactor = {clamp01(m.kd.r), clamp01(m.kd.g), clamp01(m.kd.b), 1};
        g.pbrMetallicRoughness.metallicFactor = 0;
        g.pbrMetallicRoughness.roughnessFactor = is_black(m.ks) ? 1 : roughness_from_shininess(m.shininess);
        if (!is_black(m.ke)) g.emissiveFactor = {clamp01(m.ke.r), clamp01(m.ke.g), clamp01(m.ke.b)};
        g.extras = phongref_extras(material_json(m));
        gltf_material[i] = int(model.materials.size());
        model.materials.push_back(std::move(g));
    }
    return gltf_material;
}

namespace {

// An object's triangles in object space (normals computed where absent) and its extras: the
// analytic shape's fields, or where a mesh came from.
TriangleMesh object_mesh(const Scene& scene, const Object& o, json& extras, std::vector<std::string>& warnings) {
    const std::string& mat_name = scene.materials[size_t(o.material)].name;
    TriangleMesh mesh = tessellate(o.shape);
    if (const auto* m = std::get_if<TriangleMesh>(&o.shape)) {
        mesh = *m;
        if (mesh.normals.empty()) {
            mesh.normals = smooth_normals(mesh.positions, mesh.triangles);
            extras["type"] = "mesh", extras["normals"] = "computed";
        }
        if (!m->source.empty()) extras["type"] = "mesh", extras["source"] = m->source;
        for (const Vec3d& p : m->positions)
            for (int c = 0; c < 3; ++c)
                if (double(float(p[c])) != p[c]) {
                    warnings.push_back("glTF: mesh positions rounded to 32-bit floats (object '" + o.name + "')");
                    c = 3;
                    break;
                }
    } else {
        extras = object_json(o, mat_name, "", false);
        extras.erase("material");
        extras.erase("transform");
        extras.erase("name");
    }
    return mesh;
}

}  // namespace

void add_gltf_objects(const Scene& scene, const std::vector<int>& gltf_material, tinygltf::Model& model, tinygltf::Scene& gs,
                      std::vector<std::string>& warnings) {
    BufferBuilder buffers{model};
    for (const Object& o : scene.objects) {
        json extras;
        const TriangleMesh mesh = object_mesh(scene, o, extras, warnings);
        std::vector<Vec3> positions, normals;
        for (const Vec3d& p : mesh.positions) positions.push_back(cast<float>(p));
        for (const Vec3d& n : mesh.normals) normals.push_back(cast<float>(n));
        tinygltf::Primitive prim;
        prim.mode = TINYGLTF_MODE_TRIANGLES;
        prim.material = gltf_material[size_t(o.material)];
        prim.attributes["POSITION"] = buffers.vec3(positions, true);
        prim.attributes["NORMAL"] = buffers.vec3(normals, false);
        prim.indices = buffers.indices(mesh.triangles, mesh.positions.size());
        tinygltf::Mesh gm;
        gm.name = o.name;
        gm.primitives.push_back(std::move(prim));
        model.meshes.push_back(std::move(gm));
        tinygltf::Node node;
        node.name = o.name;
        node.mesh = int(model.meshes.size()) - 1;
        if (!(o.transform == Mat4{})) node.matrix = column_major(o.transform);
        if (!extras.is_null()) node.extras = phongref_extras(extras);
        gs.nodes.push_back(int(model.nodes.size()));
        model.nodes.push_back(std::move(node));
    }
}

void add_gltf_camera(const Camera& c, tinygltf::Model& model, tinygltf::Scene& gs) {
    tinygltf::Camera g;
    const double aspect = double(c.width) / double(c.height);
    if (const auto* p = std::get_if<PerspectiveCamera>(&c.projection)) {
        g.type = "perspective";
        g.perspective.yfov = p->fov_y * M_PI / 180;
        g.perspective.aspectRatio = aspect;
        g.perspective.znear = c.near;
        g.perspective.zfar = c.far;
    } else {
        g.type = "orthographic";
        g.orthographic.ymag = std::get<OrthographicCamera>(c.projection).height / 2;
        g.orthographic.xmag = g.orthographic.ymag * aspect;
        g.orthographic.znear = c.near;
        g.orthographic.zfar = c.far;
    }
    g.extras = phongref_extras(camera_json(c));
    model.cameras.push_back(std::move(g));
    tinygltf::Node node;
    node.name = "camera";
    node.camera = 0;
    node.matrix = column_major(frame(c.eye, c.target - c.eye, c.up));
    gs.nodes.push_back(int(model.nodes.size()));
    model.nodes.push_back(std::move(node));
}

void add_gltf_lights(const std::vector<Light>& lights, tinygltf::Model& model, tinygltf::Scene& gs) {
    for (const Light& l : lights) {
        tinygltf::Light g;
        g.name = l.name;
        // glTF has one colour per light: Ld's (Ls's for a light with no diffuse part).
        const Rgbd c = is_black(l.colours.Ld) ? l.colours.Ls : l.colours.Ld;
        const double peak = max_channel(c);
        g.intensity = peak / gltf_intensity_to_colour_scale();
        g.color = peak > 0 ? std::vector<double>{c.r / peak, c.g / peak, c.b / peak} : std::vector<double>{1, 1, 1};
        Mat4 placement;
        if (const auto* p = std::get_if<PointLight>(&l.kind)) {
            g.type = "point";
            placement = translate(p->position);
        } else if (const auto* d = std::get_if<DirectionalLight>(&l.kind)) {
            g.type = "directional";
            placement = frame({0, 0, 0}, d->direction, {0, 1, 0});
        } else {
            const auto& s = std::get<SpotLight>(l.kind);
            g.type = "spot";
            g.spot.outerConeAngle = s.cutoff * M_PI / 180;
            g.spot.innerConeAngle = g.spot.outerConeAngle * (1 - 1e-6);  // a hard edge: inner must stay below outer
            placement = frame(s.position, s.direction, {0, 1, 0});
        }
        g.extras = phongref_extras(light_json(l));
        tinygltf::Node node;
        node.name = l.name;
        node.matrix = column_major(placement);
        tinygltf::Value::Object ext;
        ext["light"] = tinygltf::Value(int(model.lights.size()));
        node.extensions["KHR_lights_punctual"] = tinygltf::Value(std::move(ext));
        model.lights.push_back(std::move(g));
        gs.nodes.push_back(int(model.nodes.size()));
        model.nodes.push_back(std::move(node));
    }
    if (!model.lights.empty()) model.extensionsUsed.push_back("KHR_lights_punctual");
}

Expected<bool> serialise_gltf(tinygltf::Model& model, bool binary, const std::string& bin_name, GltfFile& out) {
    tinygltf::TinyGLTF writer;
    std::ostringstream stream;
    if (!writer.WriteGltfSceneToStream(&model, stream, !binary, binary)) return Error{"glTF export: tinygltf could not serialise the scene"};
    if (binary) {
        const std::string s = stream.str();
        out.bytes.assign(s.begin(), s.end());
        return true;
    }
    // tinygltf writes a stream's buffers as data URIs: name the .bin instead.
    json doc = json::parse(stream.str());
    if (!model.buffers.empty()) {
        doc["buffers"][0]["uri"] = bin_name;
        out.bytes = std::move(model.buffers[0].data);
    }
    out.json = doc.dump(2) + "\n";
    return true;
}

Expected<GltfFile> export_gltf(const Scene& whole, bool binary, const std::string& bin_name) {
    const Scene scene = needed_parts(whole);
    tinygltf::Model model;
    model.asset.version = "2.0";
    model.asset.generator = "phongref";
    model.buffers.emplace_back();
    GltfFile out;
    tinygltf::Scene gs;
    gs.extras = phongref_extras(settings_json(scene));
    auto gltf_material = add_gltf_materials(scene, model);
    if (!gltf_material) return gltf_material.error();
    add_gltf_objects(scene, *gltf_material, model, gs, out.warnings);
    add_gltf_camera(scene.camera, model, gs);
    add_gltf_lights(scene.lights, model, gs);
    model.scenes.push_back(std::move(gs));
    model.defaultScene = 0;
    if (model.buffers[0].data.empty()) model.buffers.clear();
    if (auto ok = serialise_gltf(model, binary, bin_name, out); !ok) return ok.error();
    return out;
}

Expected<GltfWritten> export_gltf_file(const Scene& scene, const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (ext != ".gltf" && ext != ".glb") return Error{path + ": a glTF file must end in .gltf or .glb"};
    const bool binary = ext == ".glb";
    const std::string bin = fs::path(path).stem().string() + ".bin";
    auto file = export_gltf(scene, binary, bin);
    if (!file) return file.error();
    GltfWritten w;
    w.warnings = file->warnings;
    auto write_bytes = [](const std::string& p, const std::vector<unsigned char>& b) {
        return write_text_file_atomically(p, std::string(b.begin(), b.end()));
    };
    if (binary) {
        if (auto ok = write_bytes(path, file->bytes); !ok) return ok.error();
        w.files.push_back(path);
        return w;
    }
    const std::string bin_path = (fs::path(path).parent_path() / bin).string();
    // The .bin and the .gltf together or neither, also under a signal (text_file.h's OutputBatch):
    // the .bin alone is no scene, and a .gltf without it names a missing file.
    OutputBatch batch;
    if (!file->bytes.empty()) {
        if (auto ok = write_bytes(bin_path, file->bytes); !ok) return ok.error();
        w.files.push_back(bin_path);
    }
    if (auto ok = write_text_file_atomically(path, file->json); !ok) return ok.error();
    if (auto ok = batch.commit(); !ok) return ok.error();
    w.files.push_back(path);
    return w;
}

}  // namespace phongref
