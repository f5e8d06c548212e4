#include "blender/blender_export.h"

#include <cstdint>
#include <cstring>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "scene/camera.h"
#include "scene/tessellate.h"
#include "base/format.h"
#include "base/text_file.h"
#include "shading/phong.h"
#include "scene/roughness.h"

namespace phongref {

namespace {

// Base64 (RFC 4648, with padding) of 32-bit values in little-endian byte order.
template <class T>
std::string base64_le32(const T* values, size_t count) {
    static_assert(sizeof(T) == 4);
    static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::vector<unsigned char> bytes(count * 4);
    for (size_t i = 0; i < count; ++i) {
        uint32_t u;
        std::memcpy(&u, &values[i], 4);
        for (int b = 0; b < 4; ++b) bytes[4 * i + size_t(b)] = (u >> (8 * b)) & 0xff;
    }
    std::string out;
    out.reserve((bytes.size() + 2) / 3 * 4);
    for (size_t i = 0; i < bytes.size(); i += 3) {
        const uint32_t v = uint32_t(bytes[i]) << 16 | (i + 1 < bytes.size() ? uint32_t(bytes[i + 1]) << 8 : 0) |
                           (i + 2 < bytes.size() ? uint32_t(bytes[i + 2]) : 0);
        out += kAlphabet[v >> 18 & 63];
        out += kAlphabet[v >> 12 & 63];
        out += i + 1 < bytes.size() ? kAlphabet[v >> 6 & 63] : '=';
        out += i + 2 < bytes.size() ? kAlphabet[v & 63] : '=';
    }
    return out;
}

// The fixed part of every script (Python), after the generated SCENE data.
constexpr const char* kScriptBody =
#include "blender/blender_script.inc"
    ;

template <class T>
std::string shortest(T v) {
    if (v == 0) return "0.0";  // also turns -0 into 0
    if (!std::isfinite(v)) return v > 0 ? "float('inf')" : v < 0 ? "float('-inf')" : "float('nan')";
    std::string s = format_shortest(v);
    // Python reads "1" as an int, which Blender's float properties accept; keep floats floats anyway.
    if (s.find_first_of(".e") == std::string::npos) s += ".0";
    return s;
}

struct Writer {
    std::string out;
    void num(double v) { out += py_number(v); }
    void vec(Vec3d v) {
        out += '(';
        num(v.x), out += ", ", num(v.y), out += ", ", num(v.z);
        out += ')';
    }
    void rgb(Rgbd c) { vec(Vec3d{c.r, c.g, c.b}); }
    void key(const char* k) {
        out += "    '";
        out += k;
        out += "': ";
    }
};

}  // namespace

// Ashikhmin-Shirley roughness for a lobe (n.h)^e: Cycles uses e = 2 / alpha^2 - 2 with
// alpha = roughness^2 (docs/blender.md, "Specular lobe"), so roughness = (2 / (e + 2))^(1/4). Phong's (r.v)^a is
// close to (n.h)^(4a) near its peak (the angle between r and v is twice that between n and h).
double blender_glossy_roughness(const Material& m) {
    const double e = m.model == SpecularModel::phong ? 4.0 * m.shininess : m.shininess;
    return roughness_from_shininess(e);
}

namespace {

void write_camera(Writer& w, const Camera& c) {
    const CameraFrame f = camera_frame(c);
    w.out += "    'camera': {\n";
    std::visit(
        [&](const auto& p) {
            using P = std::decay_t<decltype(p)>;
            if constexpr (std::is_same_v<P, PerspectiveCamera>) {
                w.out += "        'type': 'perspective', 'angle': ";
                w.num(radians(horizontal_fov(c, p)));
            } else {
                w.out += "        'type': 'orthographic', 'ortho_scale': ";
                w.num(p.height * aspect_ratio(c));
            }
        },
        c.projection);
    w.out += ",\n        'near': ";
    w.num(c.near);
    w.out += ", 'far': ";
    w.num(c.far);
    // Columns right, up, -forward, eye: Blender's camera looks down its local -Z with +Y up.
    const Vec3d cols[4] = {f.right, f.up, -f.forward, f.eye};
    w.out += ",\n        'matrix': (";
    for (int row = 0; row < 3; ++row) {
        w.out += '(';
        for (int col = 0; col < 4; ++col) {
            const Vec3d& v = cols[col];
            w.num(row == 0 ? v.x : row == 1 ? v.y : v.z);
            w.out += col < 3 ? ", " : "), ";
        }
    }
    w.out += "(0.0, 0.0, 0.0, 1.0)),\n    },\n";
}

void write_light(Writer& w, const Light& light, int index, std::vector<std::string>& notes) {
    w.out += "        {'index': " + std::to_string(index) + ", 'name': " + python_string(light.name.empty() ? "light" + std::to_string(index) : light.name);
    w.out += ", 'Ld': ";
    w.rgb(light.colours.Ld);
    w.out += ", 'Ls': ";
    w.rgb(light.colours.Ls);
    std::visit(
        [&](const auto& k) {
            using K = std::decay_t<decltype(k)>;
            if constexpr (std::is_same_v<K, DirectionalLight>) {
                w.out += ", 'type': 'directional', 'direction': ";
                w.vec(k.direction);
                w.out += ", 'l': ";
                w.vec(-k.direction);
            } else {
                w.out += std::is_same_v<K, SpotLight> ? ", 'type': 'spot'" : ", 'type': 'point'";
                w.out += ", 'position': ";
                w.vec(k.position);
                w.out += ", 'attenuation': (";
                w.num(k.attenuation.a), w.out += ", ", w.num(k.attenuation.b), w.out += ", ", w.num(k.attenuation.c);
                w.out += ")";
                if constexpr (std::is_same_v<K, SpotLight>) {
                    w.out += ", 'direction': ";
                    w.vec(k.direction);
                    w.out += ", 'cutoff': ";
                    w.num(radians(k.cutoff));
                    w.out += ", 'spot_chord2_max': ";
                    w.num(spot_chord2_max(k));
                    w.out += ", 'exponent': ";
                    w.num(k.exponent);
                    // Cycles' spot already applies one power of the cosine (docs/blender.md, "Spot light").
                    w.out += ", 'exponent_extra': ";
                    w.num(k.exponent - 1.0);
                    if (k.exponent < 1.0)
                        notes.push_back("light " + std::to_string(index) +
                                        ": physical mode: spot exponent < 1 needs a negative power of the cosine, which "
                                        "diverges at 90 degrees; exact mode is unaffected");
                }
            }
        },
        light.kind);
    w.out += "},\n";
}

}  // namespace

const char* to_string(BlenderMode mode) { return mode == BlenderMode::exact ? "exact" : "physical"; }

std::string py_number(double v) { return shortest(v); }
std::string py_number(float v) { return shortest(v); }

std::string python_string(const std::string& text) {
    std::string s = "b'";
    for (unsigned char c : text) {
        if (c >= 0x20 && c < 0x7f && c != '\'' && c != '\\') {
            s += char(c);
        } else {
            char hex[5];
            std::snprintf(hex, sizeof hex, "\\x%02x", c);
            s += hex;
        }
    }
    s += "'.decode('utf-8', 'replace')";
    return s;
}

std::vector<std::string> blender_arguments(const std::string& script, const std::vector<std::string>& script_args) {
    std::vector<std::string> a{"-b", "--factory-startup", "-noaudio", "--python-exit-code", "1", "--python", script, "--"};
    a.insert(a.end(), script_args.begin(), script_args.end());
    return a;
}

Expected<BlenderExport> export_blender(const Scene& scene, const BlenderOptions& options) {
    BlenderExport ex;
    ex.width = scene.camera.width;
    ex.height = scene.camera.height;
    if (scene.shading != ShadingMode::phong)
        ex.notes.push_back(std::string("shading ") + (scene.shading == ShadingMode::flat ? "flat" : "gouraud") +
                           ": Cycles shades every pixel, so the export uses Phong shading (per-pixel normals)");
    Writer w;
    w.out += "# phongref scene for Blender 3.4 / Cycles (generated by `phongref export --to blender`).\n";
    w.out += "# Run: blender -b --factory-startup -noaudio --python-exit-code 1 --python THIS.py --\n";
    w.out += "#      [--output IMG.exr] [--samples N] [--pass all|ambient|diffuse|specular|coverage] [--light I]\n";
    w.out += "# Mode: ";
    w.out += to_string(options.mode);
    w.out += ". The mapping of every term is derived in phongref's docs/blender.md.\n\n";
    // Mesh arrays travel as base64 of little-endian 32-bit values: Python compiles a literal
    // list of a hundred thousand floats in ~0.4 s, a string of them in microseconds, and the
    // float32 bits are the rasteriser's own (exact, no decimal round trip).
    w.out += "import array, base64, sys\n\n\n"
             "def decode32(text, code):\n"
             "    a = array.array(code)\n"
             "    a.frombytes(base64.b64decode(text))\n"
             "    if sys.byteorder != 'little':\n"
             "        a.byteswap()\n"
             "    return a\n\n\n"
             "def floats(text):\n"
             "    return decode32(text, 'f')\n\n\n"
             "def ints(text):\n"
             "    return decode32(text, 'I' if array.array('I').itemsize == 4 else 'L')\n\n\n";
    w.out += "SCENE = {\n";
    w.key("description");
    w.out += python_string(scene.description) + ",\n";
    w.key("mode");
    w.out += std::string("'") + to_string(options.mode) + "',\n";
    w.key("width");
    w.out += std::to_string(ex.width) + ",\n";
    w.key("height");
    w.out += std::to_string(ex.height) + ",\n";
    w.key("two_sided");
    w.out += scene.two_sided ? "True,\n" : "False,\n";
    write_camera(w, scene.camera);
    w.out += "    'lights': [\n";
    for (size_t i = 0; i < scene.lights.size(); ++i) write_light(w, scene.lights[i], int(i), ex.notes);
    w.out += "    ],\n";
    const Rgbd la = la_total(scene);
    // Only the materials some object uses, renumbered in scene order: each carries one entry
    // per light, so writing every material x every light made 316 MB of script for 5,000
    // materials and 1,000 lights.
    std::vector<int> script_index(scene.materials.size(), -1);
    for (const Object& o : scene.objects) script_index[size_t(o.material)] = 0;
    int used = 0;
    for (int& k : script_index)
        if (k == 0) k = used++;
    w.out += "    'materials': [\n";
    for (size_t i = 0; i < scene.materials.size(); ++i) {
        if (script_index[i] < 0) continue;
        const Material& m = scene.materials[i];
        w.out += "        {'name': " + python_string(m.name.empty() ? "material" + std::to_string(i) : m.name);
        w.out += ", 'model': '";
        w.out += m.model == SpecularModel::phong ? "phong" : "blinn_phong";
        w.out += "', 'shininess': ";
        w.num(m.shininess);
        w.out += ", 'roughness': ";
        w.num(blender_glossy_roughness(m));
        w.out += ",\n         'kd': ";
        w.rgb(m.kd);
        w.out += ", 'ks': ";
        w.rgb(m.ks);
        w.out += ", 'ambient': ";
        w.rgb(ambient_term(m, la));  // ke + ka (La_global + sum La_i), constant per material
        w.out += ",\n         'kd_Ld': [";
        for (const Light& l : scene.lights) w.rgb(kd_Ld(m, l)), w.out += ", ";
        w.out += "], 'ks_Ls': [";
        for (const Light& l : scene.lights) w.rgb(ks_Ls(m, l)), w.out += ", ";
        w.out += "]},\n";
    }
    w.out += "    ],\n";
    // The rasteriser's own triangles: positions and unit normals in world space, as floats.
    const std::vector<WorldMesh> world = tessellate(scene);
    {
        // The coverage pass's depth channel: (Position - eye).forward / range (tessellate.h).
        const CameraFrame f = camera_frame(scene.camera);
        w.out += "    'coverage_depth': {'eye': ";
        w.vec(f.eye);
        w.out += ", 'forward': ";
        w.vec(f.forward);
        w.out += ", 'range': ";
        w.num(coverage_depth_range(scene.camera, world));
        w.out += "},\n";
    }
    w.out += "    'meshes': [\n";
    int degenerate = 0;
    for (const WorldMesh& mesh : world) {
        const std::string& name = scene.objects[size_t(mesh.object)].name;
        w.out += "        {'name': " + python_string(name.empty() ? "object" + std::to_string(mesh.object) : name);
        w.out += ", 'material': " + std::to_string(script_index[size_t(mesh.material)]) + ",\n         'positions': floats('";
        std::vector<float> xyz;
        for (const Vec3& p : mesh.positions) xyz.insert(xyz.end(), {p.x, p.y, p.z});
        w.out += base64_le32(xyz.data(), xyz.size());
        w.out += "'),\n         'normals': floats('";
        xyz.clear();
        for (const Vec3& n : mesh.normals) xyz.insert(xyz.end(), {n.x, n.y, n.z});
        w.out += base64_le32(xyz.data(), xyz.size());
        w.out += "'),\n         'triangles': ints('";
        std::vector<uint32_t> indices;
        for (const auto& t : mesh.triangles) {
            // A triangle repeating a vertex covers no pixel and is not a valid Blender face.
            if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
                ++degenerate;
                continue;
            }
            indices.insert(indices.end(), {uint32_t(t[0]), uint32_t(t[1]), uint32_t(t[2])});
        }
        w.out += base64_le32(indices.data(), indices.size());
        w.out += "')},\n";
    }
    w.out += "    ],\n}\n";
    if (degenerate > 0)
        ex.notes.push_back(std::to_string(degenerate) + " triangle(s) repeating a vertex left out (they cover no pixel)");
    w.out += kScriptBody;
    ex.script = std::move(w.out);
    return ex;
}

Expected<bool> export_scene_blender(const Scene& scene, const std::string& out_path, const BlenderOptions& options) {
    auto exported = export_blender(scene, options);
    if (!exported) return exported.error();
    // Complete or absent: a temporary name in the same folder, then renamed.
    return write_text_file_atomically(out_path, exported->script);
}

}  // namespace phongref
