#include "scene/import_scene.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "scene/import_gltf.h"
#include "scene/import_obj.h"
#include "scene/load_scene.h"
#include "scene/text_sanitize.h"
#include "scene/write_scene.h"

namespace phongref {

namespace {

using nlohmann::json;

// The source place standing for a native pointer: the longest prefix in `places` that is the
// pointer or one of its ancestors, followed by the native pointer when it says more (it names
// the field in phongref's terms: "(phongref's /lights/0/Ld)"); "<file>: <pointer>" if none matches.
std::string place_of(const ImportedScene& imported, const std::string& file, const std::string& pointer) {
    const std::pair<std::string, std::string>* best = nullptr;
    for (const auto& entry : imported.places) {
        const std::string& prefix = entry.first;
        const bool ancestor = pointer.compare(0, prefix.size(), prefix) == 0 &&
                              (pointer.size() == prefix.size() || pointer[prefix.size()] == '/');
        if (ancestor && (!best || prefix.size() > best->first.size())) best = &entry;
    }
    if (!best) return file + ": " + pointer;
    return best->first == pointer ? best->second : best->second + " (phongref's " + pointer + ")";
}

// The scene as native JSON without mesh arrays: each mesh stands in as its first triangle, so
// that the loader checks its name, material and transform (mesh_problem and world_reach_problem
// check the rest) without the cost of writing and parsing every vertex.
json native_document(const Scene& s) {
    json doc = settings_json(s);
    doc["camera"] = camera_json(s.camera);
    doc["lights"] = json::array();
    for (const Light& l : s.lights) doc["lights"].push_back(light_json(l));
    doc["materials"] = json::object();
    for (const Material& m : s.materials) doc["materials"][m.name] = material_json(m);
    doc["objects"] = json::array();
    for (const Object& o : s.objects) {
        const std::string material = o.material >= 0 && size_t(o.material) < s.materials.size() ? s.materials[size_t(o.material)].name : "";
        json j = object_json(o, material, "", /*with_mesh_data=*/false);
        if (const auto* m = std::get_if<TriangleMesh>(&o.shape)) {
            json positions = json::array();
            for (uint32_t k : m->triangles.front()) {
                const Vec3d& p = m->positions[k];
                positions.push_back({p.x, p.y, p.z});
            }
            j["positions"] = positions;
            j["triangles"] = json::array({json::array({0, 1, 2})});
        }
        doc["objects"].push_back(std::move(j));
    }
    return doc;
}

// The first number of the document that JSON cannot hold (nlohmann would write it as null), as
// the loader's number check words it.
std::optional<std::pair<std::string, std::string>> non_finite(const json& doc) {
    const json flat = doc.flatten();
    for (const auto& [pointer, value] : flat.items())
        if (value.is_number_float() && !std::isfinite(value.get<double>())) {
            const std::string key = pointer.substr(pointer.rfind('/') + 1);
            return std::pair{pointer, key + " is not a finite number"};
        }
    return std::nullopt;
}

}  // namespace

std::optional<SceneFormat> scene_format_of(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".json") return SceneFormat::native;
    if (ext == ".gltf") return SceneFormat::gltf;
    if (ext == ".glb") return SceneFormat::glb;
    if (ext == ".obj") return SceneFormat::obj;
    return std::nullopt;
}

Expected<bool> check_imported_scene(const ImportedScene& imported, const std::string& file) {
    const Scene& s = imported.scene;
    // Objects first: a camera that frames them (docs/convert.md) is out of bounds only because
    // they are, and the error should name them.
    for (size_t i = 0; i < s.objects.size(); ++i) {
        const Object& o = s.objects[i];
        const std::string pointer = "/objects/" + std::to_string(i);
        if (const auto* m = std::get_if<TriangleMesh>(&o.shape))
            if (const std::string problem = mesh_problem(*m); !problem.empty()) return Error{place_of(imported, file, pointer) + ": " + problem};
        if (const std::string problem = world_reach_problem(o); !problem.empty())
            return Error{place_of(imported, file, pointer + "/transform") + ": " + problem};
    }
    const json doc = native_document(s);
    if (auto bad = non_finite(doc)) return Error{place_of(imported, file, bad->first) + ": " + bad->second};
    auto loaded = load_scene_text(doc.dump(), file, ".");
    if (loaded) return true;
    // "<file>: <pointer>: <cause>": the pointer is the longest known prefix, then field names.
    std::string rest = loaded.error().message.substr(std::min(loaded.error().message.size(), file.size() + 2));
    const size_t colon = rest.find(": ");
    if (rest.empty() || rest[0] != '/' || colon == std::string::npos) return Error{file + ": " + rest};
    return Error{place_of(imported, file, rest.substr(0, colon)) + rest.substr(colon)};
}

// OBJ and MTL files do not say their encoding, and older exporters write Latin-1 names: every
// text of an imported scene is made valid UTF-8 (bad bytes become U+FFFD), since JSON, glTF and
// the reports can hold nothing else. A material name that then equals an earlier one gets "~N"
// (the first free N from 2), so the names stay distinct as the native format requires.
static void make_text_utf8(Scene& s) {
    s.description = valid_utf8(s.description);
    for (Light& l : s.lights) l.name = valid_utf8(l.name);
    for (Object& o : s.objects) o.name = valid_utf8(o.name);
    std::set<std::string> taken;
    for (Material& m : s.materials) {
        const std::string base = valid_utf8(m.name);
        m.name = base;
        for (int k = 2; !taken.insert(m.name).second; ++k) m.name = base + "~" + std::to_string(k);
    }
}

Expected<ImportedScene> import_scene(const std::string& path, const ImportOptions& options) {
    const auto format = scene_format_of(path);
    if (format == SceneFormat::gltf || format == SceneFormat::glb || format == SceneFormat::obj) {
        auto imported = format == SceneFormat::obj ? import_obj_scene(path, options) : import_gltf_scene(path, options);
        if (!imported) return imported.error();
        make_text_utf8(imported->scene);
        if (auto ok = check_imported_scene(*imported, path); !ok) return ok.error();
        return imported;
    }
    // .json, and any other name: the native format (its loader's errors say what is wrong).
    auto scene = load_scene_file(path, {.allow_outside = options.allow_outside});
    if (!scene) return scene.error();
    return ImportedScene{std::move(*scene), {}, {}};
}

}  // namespace phongref
