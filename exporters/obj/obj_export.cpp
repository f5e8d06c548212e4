// OBJ + MTL + sidecar writer (docs/convert.md). Geometry comes from tessellate(scene), the
// world-space triangles the rasteriser draws, written with float's shortest digits so that a
// reader gets the very same floats back; colours, exponents and the sidecar's numbers with
// double's. Everything is formatted in memory first: only a file system failure can stop the
// export half-way, and then the files this call already wrote are removed again.
#include "obj/obj_export.h"

#include <filesystem>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "scene/import_obj.h"
#include "scene/tessellate.h"
#include "base/format.h"
#include "base/text_file.h"
#include "scene/write_scene.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

// OBJ and MTL end a name at the line's end, drop blanks around it, read '#' as a comment and
// (many readers) split it at blanks: each such byte becomes '_'. Other bytes, UTF-8 included, stay.
std::string line_safe(const std::string& name) {
    std::string r = name;
    for (char& c : r)
        if (static_cast<unsigned char>(c) <= 0x20 || c == 0x7f || c == '#') c = '_';
    return r;
}

// Safe and distinct names, in order; `fallback` + index for empty ones. A reader keys objects
// and materials by name, so two alike would merge on the way back.
std::vector<std::string> safe_names(const std::vector<std::string>& names, const std::string& fallback) {
    std::vector<std::string> out;
    std::set<std::string> taken;
    for (size_t i = 0; i < names.size(); ++i) {
        const std::string base = names[i].empty() ? fallback + std::to_string(i) : line_safe(names[i]);
        std::string name = base;
        for (int k = 2; taken.count(name); ++k) name = base + "." + std::to_string(k);
        taken.insert(name);
        out.push_back(name);
    }
    return out;
}

std::string in_quotes(const std::string& s) { return "'" + s + "'"; }
std::string name_list(const std::vector<std::string>& names) {
    constexpr size_t kShown = 8;
    std::string r;
    for (size_t i = 0; i < names.size() && i < kShown; ++i) r += (i ? ", " : "") + names[i];
    if (names.size() > kShown) r += " and " + std::to_string(names.size() - kShown) + " more";
    return r;
}

std::string num(double v) { return format_shortest(v); }
std::string xyz(Vec3 v) { return format_shortest(v.x) + " " + format_shortest(v.y) + " " + format_shortest(v.z); }
std::string rgb(Rgbd c) { return num(c.r) + " " + num(c.g) + " " + num(c.b); }

// ---- the sidecar, a native scene (docs/scene-format.md) ----

// The sidecar through write_scene.h: every material with all its fields (MTL has no specular
// model, and a material without ks keeps its shininess and model), no objects (the OBJ has them).
std::string sidecar_text(const Scene& s, const std::vector<std::string>& material_names) {
    using nlohmann::json;
    json j = settings_json(s);
    j["camera"] = camera_json(s.camera);
    j["lights"] = json::array();
    for (const Light& l : s.lights) j["lights"].push_back(light_json(l));
    j["materials"] = json::object();
    for (size_t i = 0; i < s.materials.size(); ++i) j["materials"][material_names[i]] = material_json(s.materials[i], true);
    j["objects"] = json::array();
    // Names read from an OBJ may hold any bytes; invalid UTF-8 becomes U+FFFD rather than a throw.
    return j.dump(2, ' ', false, json::error_handler_t::replace) + "\n";
}

const char* shape_name(const Shape& shape) {
    switch (shape.index()) {
        case 0: return "sphere";
        case 1: return "plane";
        case 2: return "box";
        default: return "mesh";
    }
}

}  // namespace

Expected<std::vector<std::string>> export_obj_scene(const Scene& scene, const std::string& obj_path,
                                                    const ObjExportOptions& options) {
    const fs::path obj_file(obj_path);
    const std::string mtl_name = obj_file.stem().string() + ".mtl";
    const fs::path mtl_file = obj_file.parent_path() / mtl_name;
    const std::string sidecar_file = obj_sidecar_path(obj_path);
    if (scene.objects.empty()) return Error{obj_path + ": the scene has no objects, and an OBJ without faces is no scene"};
    if (mtl_file == obj_file || fs::path(sidecar_file) == obj_file)
        return Error{obj_path + ": would be overwritten by its own MTL or sidecar; give the OBJ the extension .obj"};
    for (const Object& o : scene.objects)
        if (o.material < 0 || size_t(o.material) >= scene.materials.size())
            return Error{obj_path + ": object '" + o.name + "' names material " + std::to_string(o.material) +
                         ", but the scene has " + std::to_string(scene.materials.size())};

    std::vector<std::string> object_names, material_names;
    for (const Object& o : scene.objects) object_names.push_back(o.name);
    for (const Material& m : scene.materials) material_names.push_back(m.name);
    object_names = safe_names(object_names, "object");
    material_names = safe_names(material_names, "material");

    const std::vector<WorldMesh> meshes = tessellate(scene);
    std::string obj = "# Written by phongref: each object's triangles in world space, as the rasteriser draws them.\n";
    if (options.sidecar)
        obj += "# Image, camera, lights, shading and specular models: " + fs::path(sidecar_file).filename().string() +
               " (docs/convert.md).\n";
    obj += "mtllib " + mtl_name + "\n";
    size_t base = 0;  // vertices written so far: OBJ numbers them across the whole file from 1
    std::vector<bool> used_material(scene.materials.size(), false);
    for (const WorldMesh& m : meshes) {
        used_material[size_t(m.material)] = true;
        // Only the vertices some triangle uses, in their order: a vertex outside every face
        // belongs to no object when read back.
        std::vector<uint32_t> number(m.positions.size(), 0);
        for (const auto& t : m.triangles)
            for (uint32_t i : t) number[i] = 1;
        uint32_t count = 0;
        for (uint32_t& n : number) n = n ? ++count : 0;
        obj += "o " + object_names[size_t(m.object)] + "\nusemtl " + material_names[size_t(m.material)] + "\n";
        for (size_t i = 0; i < m.positions.size(); ++i)
            if (number[i]) {
                if (!is_finite(m.positions[i]) || !is_finite(m.normals[i]))
                    return Error{obj_path + ": object '" + scene.objects[size_t(m.object)].name +
                                 "' has a non-finite vertex or normal after tessellation"};
                obj += "v " + xyz(m.positions[i]) + "\n";
            }
        for (size_t i = 0; i < m.normals.size(); ++i)
            if (number[i]) obj += "vn " + xyz(m.normals[i]) + "\n";
        for (const auto& t : m.triangles) {
            obj += "f";
            for (uint32_t i : t) {
                const std::string k = std::to_string(base + number[i]);
                obj += " " + k + "//" + k;
            }
            obj += "\n";
        }
        base += count;
    }

    // Only the materials some object uses; fields at their default (0) are left out, and Ks
    // and Ns only appear with a highlight (illum 2).
    std::string mtl = "# Written by phongref for " + obj_file.filename().string() +
                      (options.sidecar ? "; specular models in the sidecar" : "") + ".\n";
    for (size_t i = 0; i < scene.materials.size(); ++i) {
        if (!used_material[i]) continue;
        const Material& m = scene.materials[i];
        mtl += "\nnewmtl " + material_names[i] + "\n";
        if (!is_black(m.ka)) mtl += "Ka " + rgb(m.ka) + "\n";
        mtl += "Kd " + rgb(m.kd) + "\n";
        if (!is_black(m.ks)) mtl += "Ks " + rgb(m.ks) + "\nNs " + num(m.shininess) + "\n";
        if (!is_black(m.ke)) mtl += "Ke " + rgb(m.ke) + "\n";
        mtl += std::string("illum ") + (is_black(m.ks) ? "1" : "2") + "\n";
    }

    std::vector<std::string> warnings;
    {
        std::vector<std::string> shapes, transformed, renamed;
        for (size_t i = 0; i < scene.objects.size(); ++i) {
            const Object& o = scene.objects[i];
            if (!std::holds_alternative<TriangleMesh>(o.shape))
                shapes.push_back(in_quotes(object_names[i]) + " (" + shape_name(o.shape) + ")");
            if (!(o.transform == Mat4{})) transformed.push_back(in_quotes(object_names[i]));
            if (object_names[i] != o.name) renamed.push_back("object " + in_quotes(o.name) + " -> " + in_quotes(object_names[i]));
        }
        for (size_t i = 0; i < scene.materials.size(); ++i)
            if (material_names[i] != scene.materials[i].name)
                renamed.push_back("material " + in_quotes(scene.materials[i].name) + " -> " + in_quotes(material_names[i]));
        if (!shapes.empty())
            warnings.push_back(obj_path + ": objects " + name_list(shapes) +
                               " written as their triangles: OBJ holds polygons, not spheres, planes or boxes "
                               "(they read back as meshes)");
        if (!transformed.empty())
            warnings.push_back(obj_path + ": transforms of objects " + name_list(transformed) +
                               " applied to their vertices: OBJ has no transforms");
        if (!renamed.empty())
            warnings.push_back(obj_path + ": names changed to fit OBJ/MTL lines (blanks, control characters and '#' "
                               "become '_', repeats get .2, .3, ...): " + name_list(renamed));
        if (!options.sidecar) {
            std::error_code ec;
            warnings.push_back(obj_path + ": no sidecar: the image size, camera, lights, ambient, shading, sides, "
                               "specular models and unused materials are not written (OBJ and MTL cannot hold them)" +
                               (fs::exists(sidecar_file, ec) ? "; the existing '" + sidecar_file +
                                                                   "' is left as it was, and readers of the OBJ will use it"
                                                             : std::string()));
        }
    }

    // The OBJ last, so that whoever waits for it finds its MTL and sidecar complete.
    std::vector<std::pair<std::string, const std::string*>> files;
    const std::string sidecar = options.sidecar ? sidecar_text(scene, material_names) : "";
    files.push_back({mtl_file.string(), &mtl});
    if (options.sidecar) files.push_back({sidecar_file, &sidecar});
    files.push_back({obj_path, &obj});
    // All of them or none, also under a signal: renamed together once every one is written
    // (text_file.h's OutputBatch); a failure removes the temporaries and leaves the folder as it was.
    OutputBatch batch;
    for (const auto& [path, text] : files)
        if (auto ok = write_text_file_atomically(path, *text); !ok) return ok.error();
    if (auto ok = batch.commit(); !ok) return ok.error();
    return warnings;
}

}  // namespace phongref
