#include "scene/import_gltf.h"
#include "scene/import_gltf_stages.h"

#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <string_view>
#include <variant>

#include "scene/load_scene.h"
#include "scene/tessellate.h"
#include "base/format.h"

namespace phongref {

namespace fs = std::filesystem;
using nlohmann::json;

double gltf_intensity_to_colour_scale() { return 1 / (kLumensPerWatt * M_PI); }

namespace {

// The same bound the native loader puts on every number (docs/scene-format.md).
constexpr double kMaxMagnitude = kMaxSceneMagnitude;
constexpr int kMaxNodeDepth = 1024;

struct Failure {
    std::string message;
};
[[noreturn]] void fail(const std::string& m) { throw Failure{m}; }


// ---- Files: what tinygltf may read --------------------------------------------------------

struct FileAccess {
    std::string base;  // the folder tinygltf joins relative URIs to
    fs::path folder;  // the scene file's folder, canonical
    bool allow_outside = false;
    std::string refused;  // the first file refused, and why
};

bool inside(const fs::path& folder, const fs::path& p) {
    auto f = folder.begin(), q = p.begin();
    for (; f != folder.end(); ++f, ++q)
        if (q == p.end() || *f != *q) return false;
    return true;
}

bool file_exists(const std::string& path, void*) {
    std::error_code ec;
    return fs::is_regular_file(path, ec);
}
// tinygltf joins every URI to the base folder, absolute ones too ("base//abs/x.bin"): undo that,
// so that an absolute URI names its own file (and is then refused unless allowed).
std::string expand_path(const std::string& path, void* user) {
    const auto* access = static_cast<const FileAccess*>(user);
    const std::string prefix = access->base + "/";
    if (path.size() > prefix.size() && path.compare(0, prefix.size(), prefix) == 0 && path[prefix.size()] == '/')
        return path.substr(prefix.size());
    return path;
}
bool read_whole_file(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
    auto* access = static_cast<FileAccess*>(user);
    std::error_code ec;
    const fs::path real = fs::canonical(path, ec);
    if (ec) {
        if (err) *err = "cannot open '" + path + "': " + ec.message();
        return false;
    }
    if (!access->allow_outside && !inside(access->folder, real)) {
        access->refused = "'" + path + "' lies outside the scene's folder " + access->folder.string() +
                          " (give --allow-outside to read it)";
        if (err) *err = access->refused;
        return false;
    }
    const auto size = fs::file_size(real, ec);
    if (ec || int64_t(size) > kMaxGltfFileBytes) {
        if (err) *err = "'" + path + "' is larger than the limit of " + std::to_string(kMaxGltfFileBytes) + " bytes";
        return false;
    }
    std::ifstream f(real, std::ios::binary);
    out->resize(size_t(size));
    if (size > 0) f.read(reinterpret_cast<char*>(out->data()), std::streamsize(size));
    if (!f) {
        if (err) *err = "cannot read '" + path + "'";
        return false;
    }
    return true;
}
bool write_whole_file(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
    if (err) *err = "phongref's glTF reader writes no files";
    return false;
}
// Images are not decoded: textures are reported and left out.
bool skip_image(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int, void*) { return true; }

// ---- The GLB container: checked before tinygltf sees it ----------------------------------

// glTF 2.0, 4.4 ("GLB File Format Specification"): a 12-byte header (magic "glTF", version 2,
// the file's length), then chunks of an 8-byte header (length, type) and `length` bytes, each
// length a multiple of 4; the first chunk JSON, an optional second one BIN, and chunks of other
// types after them skipped (4.4.3.1: "Client implementations MUST ignore chunks with unknown
// types"). tinygltf 2.7 checks a BIN chunk's length without its 8-byte header, so a length 8
// bytes too long read 8 bytes past the file: every length is checked here against
// the bytes actually read.
constexpr uint32_t kGlbJson = 0x4E4F534Au, kGlbBin = 0x004E4942u;  // "JSON", "BIN\0" little-endian

struct GlbLayout {
    size_t json_offset = 0, json_length = 0;
    size_t kept_length = 0;  // header, JSON chunk and BIN chunk: what tinygltf reads
};

// The layout, or "offset N: cause".
std::variant<GlbLayout, std::string> read_glb_container(const std::string& bytes) {
    auto u32 = [&](size_t at) {
        uint32_t v = 0;
        for (int k = 0; k < 4; ++k) v |= uint32_t(static_cast<unsigned char>(bytes[at + size_t(k)])) << (8 * k);
        return v;
    };
    auto at = [](size_t offset, const std::string& cause) { return "offset " + std::to_string(offset) + ": " + cause; };
    const size_t size = bytes.size();
    if (size < 12) return at(0, "truncated: " + std::to_string(size) + " bytes, a GLB header needs 12");
    if (bytes.compare(0, 4, "glTF") != 0) return at(0, "wrong magic (not a binary glTF file)");
    if (u32(4) != 2) return at(4, "GLB version " + std::to_string(u32(4)) + ", only 2 is supported");
    if (u32(8) != size)
        return at(8, "the header says " + std::to_string(u32(8)) + " bytes, the file has " + std::to_string(size) +
                         (u32(8) > size ? " (truncated)" : ""));
    GlbLayout layout;
    size_t index = 0;
    for (size_t offset = 12; offset < size; ++index) {
        if (size - offset < 8)
            return at(offset, "chunk " + std::to_string(index) + ": its 8-byte header has only " + std::to_string(size - offset) +
                                  " bytes before the end of the file (truncated)");
        const uint32_t length = u32(offset), type = u32(offset + 4);
        if (length % 4 != 0) return at(offset, "chunk " + std::to_string(index) + ": length " + std::to_string(length) + " is not a multiple of 4");
        if (length > size - offset - 8)
            return at(offset, "chunk " + std::to_string(index) + ": " + std::to_string(length) + " bytes from offset " +
                                  std::to_string(offset + 8) + " run past the end of the file (" + std::to_string(size) + " bytes)");
        if (index == 0 && type != kGlbJson) return at(offset + 4, "the first chunk is not JSON");
        if (index > 0 && type == kGlbJson) return at(offset + 4, "chunk " + std::to_string(index) + " is a second JSON chunk");
        if (index > 1 && type == kGlbBin) return at(offset + 4, "chunk " + std::to_string(index) + " is BIN: a BIN chunk must be the second chunk");
        if (index == 0) layout.json_offset = offset + 8, layout.json_length = length;
        if (index == 0 || (index == 1 && type == kGlbBin)) layout.kept_length = offset + 8 + length;
        offset += 8 + size_t(length);
    }
    if (index == 0) return at(12, "no JSON chunk (the file ends after its header)");
    return layout;
}

// ---- Indices and offsets, checked in the JSON itself ----------------------------------------

// Calls visit(pointer, value) for each value at `path` below j: a '/'-separated list of keys,
// "*" standing for every element of an array or every member of an object. Values of another
// type on the way are left to tinygltf.
void each_at(const json& j, std::string_view path, const std::string& pointer,
             const std::function<void(const std::string&, const json&)>& visit) {
    if (path.empty()) return visit(pointer, j);
    const size_t slash = path.find('/');
    const std::string_view key = path.substr(0, slash), rest = slash == std::string_view::npos ? std::string_view() : path.substr(slash + 1);
    if (key == "*") {
        if (j.is_array())
            for (size_t i = 0; i < j.size(); ++i) each_at(j[i], rest, pointer + "/" + std::to_string(i), visit);
        else if (j.is_object())
            for (const auto& [k, v] : j.items()) each_at(v, rest, pointer + "/" + pointer_token(k), visit);
        return;
    }
    if (!j.is_object()) return;
    const auto it = j.find(std::string(key));
    if (it != j.end()) each_at(*it, rest, pointer + "/" + std::string(key), visit);
}

// tinygltf 2.7 reads these into an int or size_t: a negative value or one of another type is
// silently dropped (a light index "0", a byteOffset of -4), and 3e9 became -2147483648. Each
// must be a non-negative integer, and each index one of its array's (glTF 2.0, 5: "glTFid",
// an integer >= 0). "pointer: cause" quoting the value as written, or empty.
std::string raw_index_problem(const json& doc) {
    struct Rule {
        const char* path;
        const char* array;  // the array it indexes, or nullptr for a count or offset
    };
    static const Rule rules[] = {
        {"scene", "scenes"},
        {"scenes/*/nodes/*", "nodes"},
        {"nodes/*/children/*", "nodes"},
        {"nodes/*/mesh", "meshes"},
        {"nodes/*/camera", "cameras"},
        {"nodes/*/skin", "skins"},
        {"nodes/*/extensions/KHR_lights_punctual/light", "extensions/KHR_lights_punctual/lights"},
        {"meshes/*/primitives/*/indices", "accessors"},
        {"meshes/*/primitives/*/material", "materials"},
        {"meshes/*/primitives/*/attributes/*", "accessors"},
        {"meshes/*/primitives/*/targets/*/*", "accessors"},
        {"meshes/*/primitives/*/mode", nullptr},
        {"accessors/*/bufferView", "bufferViews"},
        {"accessors/*/byteOffset", nullptr},
        {"accessors/*/count", nullptr},
        {"accessors/*/componentType", nullptr},
        {"accessors/*/sparse/count", nullptr},
        {"accessors/*/sparse/indices/bufferView", "bufferViews"},
        {"accessors/*/sparse/indices/byteOffset", nullptr},
        {"accessors/*/sparse/values/bufferView", "bufferViews"},
        {"accessors/*/sparse/values/byteOffset", nullptr},
        {"bufferViews/*/buffer", "buffers"},
        {"bufferViews/*/byteOffset", nullptr},
        {"bufferViews/*/byteLength", nullptr},
        {"bufferViews/*/byteStride", nullptr},
        {"buffers/*/byteLength", nullptr},
    };
    if (!doc.is_object()) return "";
    std::string problem;
    for (const Rule& rule : rules) {
        size_t count = 0;
        if (rule.array) each_at(doc, rule.array, "", [&](const std::string&, const json& a) { count = a.is_array() ? a.size() : 0; });
        each_at(doc, rule.path, "", [&](const std::string& pointer, const json& v) {
            if (!problem.empty()) return;
            const std::string given = escape_input(v.dump(), kMaxQuotedBytes);
            // 2^53: beyond it a JSON number is not an exact integer in most readers.
            const bool integer = v.is_number() && v.get<double>() == std::floor(v.get<double>()) && std::abs(v.get<double>()) <= 9007199254740992.0;
            if (!integer || v.get<double>() < 0) {
                problem = pointer + ": " + given + " is not " + (rule.array ? "an index (an integer >= 0)" : "an integer >= 0");
            } else if (rule.array && v.get<double>() >= double(count)) {
                problem = pointer + ": index " + given + " does not exist (/" + rule.array + " has " + std::to_string(count) + ")";
            }
        });
        if (!problem.empty()) return problem;
    }
    return "";
}

// glTF 2.0, 3.5.3 ("Nodes and Hierarchy"): the nodes form disjoint strict trees, so no node is
// the child of two nodes or its own ancestor. Checked for every node, whether a scene lists it
// or not (without `scenes`, a cycle has no root and was silently left out).
std::string node_forest_problem(const tinygltf::Model& model) {
    const size_t n = model.nodes.size();
    std::vector<int> parent(n, -1);
    for (size_t i = 0; i < n; ++i)
        for (int c : model.nodes[i].children) {
            if (c < 0 || size_t(c) >= n) continue;  // refused by raw_index_problem
            const std::string place = "/nodes/" + std::to_string(c);
            if (parent[size_t(c)] >= 0)
                return place + ": the node hierarchy is not a tree (a child of both /nodes/" + std::to_string(parent[size_t(c)]) +
                       " and /nodes/" + std::to_string(i) + ")";
            parent[size_t(c)] = int(i);
        }
    // Every node reached from a root (a node without a parent) lies in a tree; any other has
    // ancestors without end: a cycle.
    std::vector<char> reached(n, 0);
    std::vector<size_t> stack;
    for (size_t i = 0; i < n; ++i)
        if (parent[i] < 0) stack.push_back(i);
    while (!stack.empty()) {
        const size_t i = stack.back();
        stack.pop_back();
        reached[i] = 1;
        for (int c : model.nodes[i].children)
            if (c >= 0 && size_t(c) < n && !reached[size_t(c)]) stack.push_back(size_t(c));
    }
    for (size_t i = 0; i < n; ++i)
        if (!reached[i]) return "/nodes/" + std::to_string(i) + ": the node hierarchy is not a tree (the node is its own ancestor)";
    return "";
}

// ---- Accessors ----------------------------------------------------------------------------

std::string accessor_place(int index) { return "/accessors/" + std::to_string(index); }

// Calls visit(i, const unsigned char* element) for each element of accessor `index`, after
// checking everything that could make the read go out of bounds.
void for_each_element(const tinygltf::Model& model, int index, int type, const std::vector<int>& component_types,
                      const std::function<void(size_t, const unsigned char*, int component_type)>& visit) {
    const std::string where = accessor_place(index);
    if (index < 0 || size_t(index) >= model.accessors.size())
        fail(where + ": no such accessor (the file has " + std::to_string(model.accessors.size()) + ")");
    const tinygltf::Accessor& a = model.accessors[size_t(index)];
    if (a.sparse.isSparse) fail(where + ": sparse accessors are not supported");
    if (a.type != type) fail(where + ": type " + std::to_string(a.type) + " where " + std::to_string(type) + " is needed");
    if (std::find(component_types.begin(), component_types.end(), a.componentType) == component_types.end())
        fail(where + ": componentType " + std::to_string(a.componentType) + " is not one this attribute may have");
    if (a.normalized) fail(where + ": normalized integer data is not supported here");
    if (a.bufferView < 0 || size_t(a.bufferView) >= model.bufferViews.size())
        fail(where + ": bufferView " + std::to_string(a.bufferView) + " does not exist");
    const tinygltf::BufferView& v = model.bufferViews[size_t(a.bufferView)];
    const std::string view_place = "/bufferViews/" + std::to_string(a.bufferView);
    if (v.buffer < 0 || size_t(v.buffer) >= model.buffers.size()) fail(view_place + ": buffer " + std::to_string(v.buffer) + " does not exist");
    const tinygltf::Buffer& b = model.buffers[size_t(v.buffer)];
    if (v.byteOffset > b.data.size() || v.byteLength > b.data.size() - v.byteOffset)
        fail(view_place + ": bytes " + std::to_string(v.byteOffset) + " to " + std::to_string(v.byteOffset + v.byteLength) +
             " lie beyond its buffer's " + std::to_string(b.data.size()) + " bytes");
    const int components = tinygltf::GetNumComponentsInType(uint32_t(a.type));
    const int component_size = tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType));
    if (components <= 0 || component_size <= 0) fail(where + ": unknown type or componentType");
    const size_t element = size_t(components) * size_t(component_size);
    const size_t stride = v.byteStride ? v.byteStride : element;
    if (stride < element) fail(view_place + ": byteStride " + std::to_string(stride) + " is shorter than one element");
    if (a.count == 0) return;
    // count elements need (count - 1) * stride + element bytes after the offset: compare without
    // overflow, so that an absurd count fails here rather than in an allocation.
    if (a.byteOffset > v.byteLength || (a.count - 1) > (v.byteLength - a.byteOffset) / stride ||
        (a.count - 1) * stride + element > v.byteLength - a.byteOffset)
        fail(where + ": count " + std::to_string(a.count) + " does not fit in bufferView " + std::to_string(a.bufferView) +
             " (" + std::to_string(v.byteLength) + " bytes)");
    const unsigned char* base = b.data.data() + v.byteOffset + a.byteOffset;
    for (size_t i = 0; i < a.count; ++i) visit(i, base + i * stride, a.componentType);
}

std::vector<Vec3d> read_vec3(const tinygltf::Model& model, int index, const std::string& what) {
    std::vector<Vec3d> out;  // not reserved from `count`: that is validated only inside for_each_element
    for_each_element(model, index, TINYGLTF_TYPE_VEC3, {TINYGLTF_COMPONENT_TYPE_FLOAT}, [&](size_t i, const unsigned char* p, int) {
        float f[3];
        std::memcpy(f, p, sizeof f);
        for (float v : f)
            if (!std::isfinite(v) || std::abs(v) > kMaxMagnitude)
                fail(accessor_place(index) + ": " + what + " " + std::to_string(i) + " is not finite or beyond the supported magnitude 1e12");
        out.push_back({f[0], f[1], f[2]});
    });
    return out;
}

std::vector<uint32_t> read_indices(const tinygltf::Model& model, int index) {
    std::vector<uint32_t> out;
    for_each_element(model, index, TINYGLTF_TYPE_SCALAR,
                     {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT},
                     [&](size_t, const unsigned char* p, int type) {
                         if (type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE) out.push_back(*p);
                         else if (type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
                             uint16_t v;
                             std::memcpy(&v, p, 2);
                             out.push_back(v);
                         } else {
                             uint32_t v;
                             std::memcpy(&v, p, 4);
                             out.push_back(v);
                         }
                     });
    return out;
}

// ---- Transforms ---------------------------------------------------------------------------

// The native loader's bound on every number it reads (docs/scene-format.md, "Limits"), on a
// node's own numbers: the culprit is named here, where its pointer is known (nested scales of
// 1e200 made a camera eye of (inf, inf, nan)). What they make together is bounded after
// import (check_imported_scene: world positions within 1e12).
void check_numbers(const std::vector<double>& values, const std::string& place, const std::string& name) {
    for (size_t i = 0; i < values.size(); ++i)
        if (!(std::abs(values[i]) <= kMaxMagnitude))
            fail(place + ": " + name + "[" + std::to_string(i) + "] is " + format_shortest(values[i]) +
                 (std::isfinite(values[i]) ? ", beyond the supported magnitude 1e12" : ", not a finite number"));
}

Mat4 node_matrix(const tinygltf::Node& n, const std::string& place) {
    Mat4 m;
    if (n.matrix.size() == 16) {
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c) m(r, c) = n.matrix[size_t(c * 4 + r)];  // glTF is column-major
        check_numbers(n.matrix, place + "/matrix", "matrix");
        // glTF 2.0, 5.25 (node.matrix): a matrix must be decomposable to TRS, so its last row
        // is (0, 0, 0, 1). Any other makes points projective: a last row of zeros sent every
        // vertex to infinity and the framing camera with it (found by tests/fuzz).
        if (m(3, 0) != 0 || m(3, 1) != 0 || m(3, 2) != 0 || m(3, 3) != 1)
            fail(place + "/matrix: its last row is not (0, 0, 0, 1); a glTF node matrix must be an affine (TRS) transform");
        return m;
    }
    check_numbers(n.translation, place + "/translation", "translation");
    check_numbers(n.rotation, place + "/rotation", "rotation");
    check_numbers(n.scale, place + "/scale", "scale");
    Mat4 t, r, s;
    if (n.translation.size() == 3) t = translate({n.translation[0], n.translation[1], n.translation[2]});
    if (n.rotation.size() == 4) {
        double x = n.rotation[0], y = n.rotation[1], z = n.rotation[2], w = n.rotation[3];
        const double len = std::sqrt(x * x + y * y + z * z + w * w);
        if (!(len > 0) || !std::isfinite(len)) fail(place + "/rotation: not a rotation quaternion");
        x /= len, y /= len, z /= len, w /= len;
        // The rotation matrix of a unit quaternion (x, y, z, w).
        r(0, 0) = 1 - 2 * (y * y + z * z), r(0, 1) = 2 * (x * y - z * w), r(0, 2) = 2 * (x * z + y * w);
        r(1, 0) = 2 * (x * y + z * w), r(1, 1) = 1 - 2 * (x * x + z * z), r(1, 2) = 2 * (y * z - x * w);
        r(2, 0) = 2 * (x * z - y * w), r(2, 1) = 2 * (y * z + x * w), r(2, 2) = 1 - 2 * (x * x + y * y);
    }
    if (n.scale.size() == 3) s = scale({n.scale[0], n.scale[1], n.scale[2]});
    return t * r * s;
}

// ---- Normals that survive round trips -----------------------------------------------------

// d rounded to float32 and back. Out of line and through a volatile: GCC 12 at -O2 folds
// double(float(x)) away for vector pairs (SLP), which here would skip the very rounding a glTF
// buffer applies.
[[gnu::noinline]] double float32_rounded(double d) {
    volatile float f = float(d);
    return f;
}
Vec3d float32_rounded(Vec3d v) { return {float32_rounded(v.x), float32_rounded(v.y), float32_rounded(v.z)}; }

// g survives both formats: JSON holds g and the loader reads it as loaded_direction(g); glTF
// holds that rounded to float32, which must be g again.
bool survives_round_trips(Vec3d g) { return float32_rounded(loaded_direction(g)) == g; }

// A near-unit normal n as the float32 vector closest to it that survives round trips
// (docs/convert.md, "Normals"): float32(n) itself for about 99.2% of unit vectors, else one of
// its 26 neighbours one float32 step away per component (every one of 10^6 random directions
// had one). A Blender normal otherwise came back from .json -> .glb -> .json one bit off.
Vec3d stable_normal(Vec3d n) {
    const Vec3d g = float32_rounded(n);
    if (survives_round_trips(g)) return g;
    Vec3d best = g;
    double best_distance = INFINITY;
    for (int k = 0; k < 27; ++k) {
        const int step[3] = {k % 3 - 1, k / 3 % 3 - 1, k / 9 - 1};
        Vec3d c = g;
        for (int i = 0; i < 3; ++i)
            if (step[i] != 0) c[i] = std::nextafter(float(g[i]), step[i] > 0 ? INFINITY : -INFINITY);
        const double distance = length(normalize(c) - normalize(n));
        if (distance < best_distance && survives_round_trips(c)) best = c, best_distance = distance;
    }
    return best;
}

// ---- phongref's own extras ----------------------------------------------------------------

// extras.phongref of a glTF object, or null.
json phongref_extras(const std::string& extras_json, const std::string& place) {
    if (extras_json.empty()) return nullptr;
    json j;
    try {
        j = json::parse(extras_json);
    } catch (const json::exception& e) {
        fail(place + "/extras: " + one_line(e.what()));
    }
    if (!j.is_object() || !j.contains("phongref")) return nullptr;
    return j["phongref"];
}

// A piece of a native scene, validated by the native loader inside a minimal scene around it.
Scene native_piece(json doc, const std::string& label) {
    if (!doc.contains("image")) doc["image"] = {{"width", 1}, {"height", 1}};
    if (!doc.contains("camera")) doc["camera"] = {{"eye", {0, 0, 1}}, {"target", {0, 0, 0}}, {"fov_y", 45}};
    if (!doc.contains("objects")) doc["objects"] = json::array();
    auto s = load_scene_text(doc.dump(), label, ".");
    if (!s) fail(s.error().message);
    return std::move(*s);
}

// Exact values of directions the loader would normalise a second time (normalising a unit
// vector again may move its last bit): a file phongref wrote holds them normalised already.
Vec3d raw_vec(const json& j, const char* key, Vec3d fallback) {
    if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3) return fallback;
    for (const auto& v : j[key])
        if (!v.is_number()) return fallback;
    return {j[key][0].get<double>(), j[key][1].get<double>(), j[key][2].get<double>()};
}

// ---- Warnings: one line per kind, naming what is affected ----------------------------------

struct Warnings {
    std::map<std::string, std::vector<std::string>> by_kind;
    std::vector<std::string> lines;  // free-standing lines, in order
    void add(const std::string& kind, const std::string& who) {
        auto& v = by_kind[kind];
        if (std::find(v.begin(), v.end(), who) == v.end()) v.push_back(who);
    }
    std::vector<std::string> all() const {
        std::vector<std::string> out = lines;
        for (const auto& [kind, who] : by_kind) {
            std::string names;
            for (size_t i = 0; i < who.size() && i < 8; ++i) names += (i ? ", '" : "'") + who[i] + "'";
            if (who.size() > 8) names += " and " + std::to_string(who.size() - 8) + " more";
            out.push_back(kind + ": " + names);
        }
        return out;
    }
};

std::string unique_name(std::string name, const std::string& fallback, std::set<std::string>& taken) {
    if (name.empty()) name = fallback;
    std::string n = name;
    for (int k = 2; taken.count(n); ++k) n = name + "." + std::to_string(k);
    taken.insert(n);
    return n;
}

struct Bounds {
    Vec3d lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
    void add(Vec3d p) {
        for (int i = 0; i < 3; ++i) lo[i] = std::min(lo[i], p[i]), hi[i] = std::max(hi[i], p[i]);
    }
    bool empty() const { return !(lo.x <= hi.x); }
};

// ---- The reader ---------------------------------------------------------------------------

struct Reader {
    Reader(const tinygltf::Model& m, const std::string& f) : model(m), file(f), material_of(m.materials.size(), -1) {}
    const tinygltf::Model& model;
    const std::string& file;
    Warnings warnings;
    Scene scene;
    std::vector<int> material_of;  // glTF material -> phongref material (-1 not yet made)
    int default_material = -1;
    std::set<std::string> material_names, object_names, light_names;
    std::vector<std::pair<std::string, std::string>> places;  // ImportedScene::places
    void source_of(const std::string& native, const std::string& source) { places.emplace_back(native, file + ": " + source); }
    int64_t triangles = 0;
    bool have_camera = false;
    // The world bounds of every object: only a scene without a camera or far plane needs them.
    // Analytic shapes by their corners (a sphere's bounding cube), never by tessellating them: a
    // 4096 x 4096 sphere is 33M triangles (found by tests/fuzz).
    Bounds bounds() const {
        Bounds b;
        for (const Object& o : scene.objects) {
            std::vector<Vec3d> points;
            auto cube = [&](Vec3d lo, Vec3d hi) {
                for (int k = 0; k < 8; ++k) points.push_back({k & 1 ? hi.x : lo.x, k & 2 ? hi.y : lo.y, k & 4 ? hi.z : lo.z});
            };
            if (const auto* sp = std::get_if<Sphere>(&o.shape)) {
                const Vec3d r{sp->radius, sp->radius, sp->radius};
                cube(sp->center - r, sp->center + r);
            } else if (const auto* q = std::get_if<Quad>(&o.shape)) {
                const Vec3d v = cross(q->normal, q->u);
                for (int k = 0; k < 4; ++k)
                    points.push_back(q->center + q->u * (q->size[0] * ((k & 1) ? 0.5 : -0.5)) + v * (q->size[1] * ((k & 2) ? 0.5 : -0.5)));
            } else if (const auto* bx = std::get_if<Box>(&o.shape)) {
                cube(bx->min, bx->max);
            } else {
                points = std::get<TriangleMesh>(o.shape).positions;
            }
            for (const Vec3d& v : points) b.add(transform_point(o.transform, v));
        }
        return b;
    }

    int material(int index) {
        if (index < 0) {
            if (default_material < 0) {
                // glTF's default material: white, metallic 1, roughness 1 (glTF 2.0, 3.9.6).
                Material m;
                m.name = unique_name("default", "default", material_names);
                m.kd = {0, 0, 0};
                m.ks = {1, 1, 1};
                m.shininess = shininess_from_roughness(1);
                default_material = int(scene.materials.size());
                source_of("/materials/" + pointer_token(m.name), "glTF's default material (glTF 2.0, 3.9.6)");
                scene.materials.push_back(m);
                warnings.add("glTF primitives without a material get glTF's default (metallic 1, roughness 1)", "default");
            }
            return default_material;
        }
        if (size_t(index) >= model.materials.size()) fail("/materials/" + std::to_string(index) + ": no such material");
        if (material_of[size_t(index)] >= 0) return material_of[size_t(index)];
        const tinygltf::Material& g = model.materials[size_t(index)];
        const std::string place = "/materials/" + std::to_string(index);
        Material m;
        const json extras = phongref_extras(g.extras_json_string, place);
        const std::string name = unique_name(g.name, "material" + std::to_string(index), material_names);
        if (!extras.is_null()) {
            json doc = {{"materials", {{"m", extras}}}};
            m = native_piece(doc, place + "/extras/phongref").materials.at(0);
        } else {
            // docs/convert.md, "Metallic-roughness to Blinn-Phong".
            const auto& pbr = g.pbrMetallicRoughness;
            Rgbd base{1, 1, 1};
            if (pbr.baseColorFactor.size() >= 3) base = {pbr.baseColorFactor[0], pbr.baseColorFactor[1], pbr.baseColorFactor[2]};
            const double metallic = std::clamp(pbr.metallicFactor, 0.0, 1.0), roughness = std::clamp(pbr.roughnessFactor, 0.0, 1.0);
            Rgbd f0_dielectric{0.04, 0.04, 0.04};
            if (auto it = g.extensions.find("KHR_materials_specular"); it != g.extensions.end()) {
                double factor = 1;
                Rgbd colour{1, 1, 1};
                if (it->second.Has("specularFactor")) factor = it->second.Get("specularFactor").GetNumberAsDouble();
                if (it->second.Has("specularColorFactor")) {
                    const auto& c = it->second.Get("specularColorFactor");
                    if (c.IsArray() && c.ArrayLen() == 3) colour = {c.Get(0).GetNumberAsDouble(), c.Get(1).GetNumberAsDouble(), c.Get(2).GetNumberAsDouble()};
                }
                for (int c = 0; c < 3; ++c) f0_dielectric[c] = std::min(0.04 * colour[c], 1.0) * factor;
            }
            for (int c = 0; c < 3; ++c) {
                m.kd[c] = base[c] * (1 - metallic);
                m.ks[c] = f0_dielectric[c] * (1 - metallic) + base[c] * metallic;
            }
            m.ka = m.kd;
            m.shininess = shininess_from_roughness(roughness);
            m.model = SpecularModel::blinn_phong;
            if (g.emissiveFactor.size() == 3) m.ke = {g.emissiveFactor[0], g.emissiveFactor[1], g.emissiveFactor[2]};
            for (int c = 0; c < 3; ++c)
                if (!std::isfinite(m.kd[c]) || !std::isfinite(m.ks[c]) || !std::isfinite(m.ke[c]) || m.kd[c] < 0 || m.ks[c] < 0 || m.ke[c] < 0)
                    fail(place + ": a colour factor is negative or not finite");
            char line[200];
            std::snprintf(line, sizeof line, "metallic %.3g, roughness %.3g -> kd %.3g %.3g %.3g, ks %.3g %.3g %.3g, shininess %.4g",
                          metallic, roughness, m.kd.r, m.kd.g, m.kd.b, m.ks.r, m.ks.g, m.ks.b, m.shininess);
            warnings.lines.push_back("glTF material '" + name + "': metallic-roughness mapped to Blinn-Phong (docs/convert.md): " + line);
            if (pbr.baseColorTexture.index >= 0 || pbr.metallicRoughnessTexture.index >= 0 || g.normalTexture.index >= 0 ||
                g.occlusionTexture.index >= 0 || g.emissiveTexture.index >= 0)
                warnings.add("textures left out (phongref has none)", name);
            if (g.alphaMode != "OPAQUE" && !g.alphaMode.empty()) warnings.add("transparency left out (alphaMode)", name);
        }
        m.name = name;
        source_of("/materials/" + pointer_token(name), extras.is_null() ? place : place + "/extras/phongref");
        material_of[size_t(index)] = int(scene.materials.size());
        scene.materials.push_back(m);
        return material_of[size_t(index)];
    }

    TriangleMesh read_mesh(const tinygltf::Primitive& p, const std::string& place) {
        auto pos = p.attributes.find("POSITION");
        if (pos == p.attributes.end()) fail(place + "/attributes: no POSITION");
        TriangleMesh mesh;
        mesh.positions = read_vec3(model, pos->second, "position");
        if (auto nrm = p.attributes.find("NORMAL"); nrm != p.attributes.end()) {
            mesh.normals = read_vec3(model, nrm->second, "normal");
            if (mesh.normals.size() != mesh.positions.size())
                fail(place + "/attributes/NORMAL: " + std::to_string(mesh.normals.size()) + " normals for " +
                     std::to_string(mesh.positions.size()) + " positions");
            for (size_t i = 0; i < mesh.normals.size(); ++i) {
                const double len = length(mesh.normals[i]);
                if (!(len > 0)) fail(accessor_place(nrm->second) + ": normal " + std::to_string(i) + " is zero-length");
                // Unit normals as written stay (to the last bit, unless that bit would not survive
                // a round trip: stable_normal); others are normalised.
                if (std::abs(len - 1) > 1e-6) mesh.normals[i] = mesh.normals[i] / len;
                mesh.normals[i] = stable_normal(mesh.normals[i]);
            }
        }
        std::vector<uint32_t> idx;
        if (p.indices >= 0) idx = read_indices(model, p.indices);
        else
            for (uint32_t i = 0; i < mesh.positions.size(); ++i) idx.push_back(i);
        if (idx.size() % 3 != 0) fail(place + ": " + std::to_string(idx.size()) + " indices is not a whole number of triangles");
        triangles += int64_t(idx.size() / 3);
        if (triangles > kMaxGltfTriangles)
            fail(place + ": more than " + std::to_string(kMaxGltfTriangles) + " triangles in the file (the documented limit)");
        for (size_t t = 0; t < idx.size(); t += 3) {
            for (int c = 0; c < 3; ++c)
                if (idx[t + size_t(c)] >= mesh.positions.size())
                    fail(accessor_place(p.indices) + ": index " + std::to_string(idx[t + size_t(c)]) + " at " + std::to_string(t + size_t(c)) +
                         " is out of range (" + std::to_string(mesh.positions.size()) + " vertices)");
            mesh.triangles.push_back({idx[t], idx[t + 1], idx[t + 2]});
        }
        if (mesh.triangles.empty()) fail(place + ": no triangles");
        return mesh;
    }

    void primitive_object(const tinygltf::Node& node, int node_index, const tinygltf::Primitive& p, int k, size_t count,
                          const Mat4& world, const json& extras) {
        const std::string place = "/meshes/" + std::to_string(node.mesh) + "/primitives/" + std::to_string(k);
        if (p.mode != -1 && p.mode != TINYGLTF_MODE_TRIANGLES)
            fail(place + ": mode " + std::to_string(p.mode) + " (points, lines, strips or fans): only triangles (mode 4) are supported");
        if (!p.targets.empty()) warnings.add("morph targets left out", node.name);
        for (const auto& [attr, acc] : p.attributes)
            if (attr.rfind("TEXCOORD_", 0) == 0 && attr != "TEXCOORD_0") warnings.add("more than one UV set (left out)", node.name);
        // phongref's own sphere, plane or box: its shape is in the extras, the buffers hold only
        // its tessellation for other viewers.
        const bool analytic = !extras.is_null() && count == 1 && extras.value("type", "") != "mesh";
        TriangleMesh mesh;
        if (!analytic) mesh = read_mesh(p, place);
        Object o;
        o.transform = world;
        o.material = material(p.material);
        if (!analytic) o.shape = std::move(mesh);
        std::string name = node.name.empty() ? "node" + std::to_string(node_index) : node.name;
        if (count > 1) name += "." + std::to_string(k);
        if (!extras.is_null() && count == 1) {
            // phongref's own object: its shape as the model had it (a sphere stays a sphere).
            json doc = {{"materials", {{"m", json::object()}}}, {"objects", json::array({extras})}};
            doc["objects"][0]["material"] = "m";
            doc["objects"][0].erase("transform");
            const std::string label = "/nodes/" + std::to_string(node_index) + "/extras/phongref";
            if (extras.value("type", "") == "mesh") {
                // The geometry is the buffers'; the extras say whether the normals were computed
                // and which file the mesh came from.
                auto& m = std::get<TriangleMesh>(o.shape);
                if (extras.value("normals", "") == "computed") m.normals.clear();
                if (extras.contains("source") && extras["source"].is_string()) m.source = extras["source"].get<std::string>();
            } else {
                json piece = doc;
                Object restored = native_piece(piece, label).objects.at(0);
                if (auto* q = std::get_if<Quad>(&restored.shape)) q->normal = raw_vec(extras, "normal", q->normal), q->u = raw_vec(extras, "u", q->u);
                o.shape = restored.shape;
            }
            if (extras.contains("name") && extras["name"].is_string()) name = extras["name"].get<std::string>();
        }
        o.name = unique_name(name, "object" + std::to_string(scene.objects.size()), object_names);
        const std::string native = "/objects/" + std::to_string(scene.objects.size());
        source_of(native, analytic ? "/nodes/" + std::to_string(node_index) + "/extras/phongref" : place);
        source_of(native + "/transform", "/nodes/" + std::to_string(node_index));
        scene.objects.push_back(std::move(o));
    }

    void light(int node_index, int index, const Mat4& world) {
        const std::string place = "/extensions/KHR_lights_punctual/lights/" + std::to_string(index);
        if (index < 0 || size_t(index) >= model.lights.size()) fail("/nodes/" + std::to_string(node_index) + ": light " + std::to_string(index) + " does not exist");
        const tinygltf::Light& g = model.lights[size_t(index)];
        const json extras = phongref_extras(g.extras_json_string, place);
        Light l;
        if (!extras.is_null()) {
            l = native_piece({{"lights", json::array({extras})}}, place + "/extras/phongref").lights.at(0);
            if (auto* d = std::get_if<DirectionalLight>(&l.kind)) d->direction = raw_vec(extras, "direction", d->direction);
            if (auto* s = std::get_if<SpotLight>(&l.kind)) s->direction = raw_vec(extras, "direction", s->direction);
        } else {
            Rgbd colour{1, 1, 1};
            if (g.color.size() == 3) colour = {g.color[0], g.color[1], g.color[2]};
            const double k = g.intensity * gltf_intensity_to_colour_scale();
            for (int c = 0; c < 3; ++c) {
                colour[c] *= k;
                if (!std::isfinite(colour[c]) || colour[c] < 0) fail(place + ": colour or intensity negative or not finite");
            }
            l.colours = {{0, 0, 0}, colour, colour};
            const Vec3d position = transform_point(world, {0, 0, 0});
            Vec3d axis = transform_vector(world, {0, 0, -1});
            if (!(length(axis) > 0)) fail("/nodes/" + std::to_string(node_index) + ": the light's node transform is singular");
            axis = normalize(axis);
            const Attenuation inverse_square{0, 0, 1};
            if (g.type == "point") {
                l.kind = PointLight{position, inverse_square};
            } else if (g.type == "directional") {
                l.kind = DirectionalLight{axis};
            } else if (g.type == "spot") {
                const double outer = g.spot.outerConeAngle * 180 / M_PI, inner = g.spot.innerConeAngle * 180 / M_PI;
                if (!(outer > 0 && outer <= 90)) fail(place + "/spot/outerConeAngle: must be in (0, pi/2]");
                SpotLight s;
                s.position = position;
                s.direction = axis;
                s.cutoff = outer;
                s.exponent = 0;
                s.attenuation = inverse_square;
                l.kind = s;
                if (inner < outer) warnings.add("spot lights' smooth edge from the inner to the outer cone made a hard edge at the outer cone", g.name);
            } else {
                fail(place + "/type: unknown light type '" + g.type + "'");
            }
            if (g.range > 0) warnings.add("light range left out (phongref's attenuation has no cut-off)", g.name);
        }
        l.name = unique_name(g.name.empty() ? l.name : g.name, "light" + std::to_string(scene.lights.size()), light_names);
        const std::string native = "/lights/" + std::to_string(scene.lights.size());
        source_of(native, extras.is_null() ? place : place + "/extras/phongref");
        if (extras.is_null())
            for (const char* field : {"/position", "/direction"}) source_of(native + field, "/nodes/" + std::to_string(node_index));
        scene.lights.push_back(std::move(l));
    }

    void camera(const tinygltf::Node& node, int node_index, const Mat4& world) {
        if (have_camera) {
            warnings.add("cameras after the first left out", node.name);
            return;
        }
        have_camera = true;
        const std::string place = "/cameras/" + std::to_string(node.camera);
        if (size_t(node.camera) >= model.cameras.size()) fail("/nodes/" + std::to_string(node_index) + ": camera does not exist");
        const tinygltf::Camera& c = model.cameras[size_t(node.camera)];
        const json extras = phongref_extras(c.extras_json_string, place);
        if (!extras.is_null()) {
            source_of("/camera", place + "/extras/phongref");
            Camera cam = native_piece({{"camera", extras}}, place + "/extras/phongref").camera;
            cam.up = raw_vec(extras, "up", cam.up);
            const int w = scene.camera.width, h = scene.camera.height;
            scene.camera = cam;
            scene.camera.width = w, scene.camera.height = h;
            return;
        }
        source_of("/camera", "/nodes/" + std::to_string(node_index));
        Camera& cam = scene.camera;
        cam.eye = transform_point(world, {0, 0, 0});
        const Vec3d forward = transform_vector(world, {0, 0, -1}), up = transform_vector(world, {0, 1, 0});
        if (!(length(forward) > 0) || !(length(up) > 0)) fail("/nodes/" + std::to_string(node_index) + ": the camera's node transform is singular");
        cam.target = cam.eye + normalize(forward);
        cam.up = normalize(up);
        double aspect = 0;
        if (c.type == "perspective") {
            if (!(c.perspective.yfov > 0 && c.perspective.yfov < M_PI)) fail(place + "/perspective/yfov: must be in (0, pi)");
            cam.projection = PerspectiveCamera{c.perspective.yfov * 180 / M_PI};
            cam.near = c.perspective.znear > 0 ? c.perspective.znear : 0.1;
            cam.far = c.perspective.zfar > cam.near ? c.perspective.zfar : 0;  // 0: set from the bounds below
            aspect = c.perspective.aspectRatio;
            source_of("/camera/fov_y", place + "/perspective/yfov");
        } else if (c.type == "orthographic") {
            if (!(c.orthographic.ymag > 0)) fail(place + "/orthographic/ymag: must be > 0");
            cam.projection = OrthographicCamera{2 * c.orthographic.ymag};
            cam.near = c.orthographic.znear > 0 ? c.orthographic.znear : 0.1;
            cam.far = c.orthographic.zfar > cam.near ? c.orthographic.zfar : 0;
            aspect = c.orthographic.xmag / c.orthographic.ymag;
            source_of("/camera/height", place + "/orthographic/ymag");
        } else {
            fail(place + "/type: unknown camera type '" + c.type + "'");
        }
        const std::string projection = place + "/" + c.type;
        source_of("/camera/near", projection + "/znear");
        source_of("/camera/far", cam.far > 0 ? projection + "/zfar" : projection + " (no zfar: far set from the scene's bounds, docs/convert.md)");
        if (aspect > 0 && std::isfinite(aspect) && !settings_image) {
            cam.height = 512;
            cam.width = std::clamp(int(std::lround(512 * aspect)), 1, kMaxImageSide);
        }
    }
    bool settings_image = false;

    void node(int index, const Mat4& parent, int depth, std::vector<char>& visited) {
        const std::string place = "/nodes/" + std::to_string(index);
        if (index < 0 || size_t(index) >= model.nodes.size()) fail(place + ": no such node");
        if (visited[size_t(index)]) fail(place + ": the node hierarchy is not a tree (a node is reached twice)");
        if (depth > kMaxNodeDepth) fail(place + ": nodes nested deeper than " + std::to_string(kMaxNodeDepth));
        visited[size_t(index)] = 1;
        const tinygltf::Node& n = model.nodes[size_t(index)];
        const Mat4 world = parent * node_matrix(n, place);
        if (n.skin >= 0) warnings.add("skins left out (the mesh is drawn in its bind pose)", n.name);
        if (!n.weights.empty()) warnings.add("morph target weights left out", n.name);
        if (n.mesh >= 0) {
            if (size_t(n.mesh) >= model.meshes.size()) fail(place + "/mesh: mesh " + std::to_string(n.mesh) + " does not exist");
            const json extras = phongref_extras(n.extras_json_string, place);
            const auto& prims = model.meshes[size_t(n.mesh)].primitives;
            for (size_t k = 0; k < prims.size(); ++k) primitive_object(n, index, prims[k], int(k), prims.size(), world, extras);
        }
        if (n.camera >= 0) camera(n, index, world);
        if (auto it = n.extensions.find("KHR_lights_punctual"); it != n.extensions.end() && it->second.Has("light"))
            light(index, it->second.Get("light").GetNumberAsInt(), world);
        for (int c : n.children) node(c, world, depth + 1, visited);
    }
};

// A camera in front of the bounds (from +Z, looking at their centre, framing the bounding
// sphere for fov_y 45) and its headlight: what a scene without them gets (docs/convert.md).
void frame_bounds(Camera& cam, const Bounds& b) {
    const Vec3d centre = b.empty() ? Vec3d{0, 0, 0} : (b.lo + b.hi) * 0.5;
    const double radius = b.empty() ? 1 : std::max(length(b.hi - b.lo) * 0.5, 1e-6);
    const double fov = 45;
    const double distance = radius / std::sin(fov * M_PI / 360) * 1.1;
    cam.eye = centre + Vec3d{0, 0, distance};
    cam.target = centre;
    cam.up = {0, 1, 0};
    cam.projection = PerspectiveCamera{fov};
    cam.near = std::max(distance - 2 * radius, distance * 1e-3);
    cam.far = distance + 2 * radius;
}

}  // namespace

Expected<GltfBytes> read_gltf_bytes(const std::string& path) {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) return Error{path + ": no such file"};
    const auto size = fs::file_size(path, ec);
    if (ec || int64_t(size) > kMaxGltfFileBytes) return Error{path + ": larger than the limit of " + std::to_string(kMaxGltfFileBytes) + " bytes"};
    GltfBytes in;
    in.bytes.assign(size_t(size), '\0');
    {
        std::ifstream f(path, std::ios::binary);
        f.read(in.bytes.data(), std::streamsize(size));
        if (!f) return Error{path + ": cannot read"};
    }
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    in.binary = ext == ".glb";
    in.json_text = in.bytes;
    in.handed_over = in.bytes.size();
    if (in.binary) {
        auto glb = read_glb_container(in.bytes);
        if (const auto* problem = std::get_if<std::string>(&glb)) return Error{path + ": " + *problem};
        const GlbLayout& layout = std::get<GlbLayout>(glb);
        in.json_text = in.bytes.substr(layout.json_offset, layout.json_length);
        // tinygltf reads the header, the JSON chunk and a BIN chunk second, and refuses any
        // other second chunk: it is given just those, the length field saying so.
        in.handed_over = layout.kept_length;
        for (int k = 0; k < 4; ++k) in.bytes[8 + size_t(k)] = char((uint32_t(in.handed_over) >> (8 * k)) & 0xff);
    }
    return in;
}

Expected<bool> check_gltf_json(const std::string& json_text) {
    // Data URIs are decoded by tinygltf: bound them first (docs/convert.md).
    try {
        const json doc = json::parse(json_text);
        // What tinygltf 2.7 would read into an int silently wrong (docs/convert.md, "Indices").
        if (const std::string problem = raw_index_problem(doc); !problem.empty()) return Error{problem};
        if (doc.is_object() && doc.contains("buffers") && doc["buffers"].is_array())
            for (size_t i = 0; i < doc["buffers"].size(); ++i) {
                const json& b = doc["buffers"][i];
                if (b.is_object() && b.contains("uri") && b["uri"].is_string()) {
                    const std::string& uri = b["uri"].get_ref<const std::string&>();
                    if (uri.rfind("data:", 0) == 0 && int64_t(uri.size()) / 4 * 3 > kMaxGltfDataUriBytes)
                        return Error{"/buffers/" + std::to_string(i) + "/uri: a data URI larger than the limit of " +
                                     std::to_string(kMaxGltfDataUriBytes) + " bytes (use an external .bin or a .glb)"};
                }
            }
    } catch (const json::exception& e) {
        return Error{one_line(e.what())};
    }
    return true;
}

namespace {

// tinygltf's model of the file, its buffers read only from where the options allow.
Expected<tinygltf::Model> load_gltf_model(const std::string& path, const GltfBytes& in, const ImportOptions& options) {
    std::error_code ec;
    FileAccess access;
    access.folder = fs::canonical(fs::absolute(path).parent_path(), ec);
    access.allow_outside = options.allow_outside;
    access.base = fs::absolute(path).parent_path().string();
    tinygltf::TinyGLTF loader;
    loader.SetStoreOriginalJSONForExtrasAndExtensions(true);
    loader.SetImageLoader(skip_image, nullptr);
    tinygltf::FsCallbacks fs_callbacks{file_exists, expand_path, read_whole_file, write_whole_file, &access};
    loader.SetFsCallbacks(fs_callbacks);
    tinygltf::Model model;
    std::string err, warn;
    const std::string base = fs::absolute(path).parent_path().string();
    const bool ok = in.binary ? loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(in.bytes.data()),
                                                            unsigned(in.handed_over), base)
                              : loader.LoadASCIIFromString(&model, &err, &warn, in.bytes.data(), unsigned(in.bytes.size()), base);
    if (!access.refused.empty()) return Error{path + ": " + access.refused};
    if (!ok) return Error{path + ": " + one_line(err.empty() ? "tinygltf could not load the file" : err)};
    return model;
}

// The scene's own settings, if phongref wrote the file (null otherwise), put into the reader.
json read_settings(const tinygltf::Model& model, int which, Reader& r) {
    json settings = nullptr;
    if (!model.scenes.empty()) {
        if (size_t(which) >= model.scenes.size()) fail("/scene: scene " + std::to_string(which) + " does not exist");
        settings = phongref_extras(model.scenes[size_t(which)].extras_json_string, "/scenes/" + std::to_string(which));
    }
    r.scene.camera.width = 512, r.scene.camera.height = 512;
    if (!settings.is_null()) {
        json doc = settings;
        Scene s = native_piece(doc, "/scenes/" + std::to_string(which) + "/extras/phongref");
        r.scene.description = s.description;
        r.scene.ambient = s.ambient;
        r.scene.shading = s.shading;
        r.scene.two_sided = s.two_sided;
        r.scene.crossval = s.crossval;
        r.scene.camera.width = s.camera.width, r.scene.camera.height = s.camera.height;
        r.settings_image = true;
        for (const char* key : {"/image", "/ambient", "/description", "/crossval"})
            r.source_of(key, "/scenes/" + std::to_string(which) + "/extras/phongref" + key);
    }
    return settings;
}

// The default scene's nodes, or with no scene every root node (one no other node names as a child).
void read_nodes(const tinygltf::Model& model, int which, Reader& r) {
    std::vector<char> visited(model.nodes.size(), 0);
    if (!model.scenes.empty()) {
        for (int n : model.scenes[size_t(which)].nodes) r.node(n, Mat4{}, 0, visited);
        return;
    }
    std::vector<char> child(model.nodes.size(), 0);
    for (const auto& n : model.nodes)
        for (int c : n.children)
            if (c >= 0 && size_t(c) < child.size()) child[size_t(c)] = 1;
    for (size_t i = 0; i < model.nodes.size(); ++i)
        if (!child[i]) r.node(int(i), Mat4{}, 0, visited);
}

// Materials in the file's order (they were made in the order objects use them).
void order_materials(Reader& r) {
    std::vector<int> order;  // phongref index, sorted by glTF index (glTF's default last)
    for (size_t g = 0; g < r.material_of.size(); ++g)
        if (r.material_of[g] >= 0) order.push_back(r.material_of[g]);
    if (r.default_material >= 0) order.push_back(r.default_material);
    std::vector<int> renumbered(r.scene.materials.size(), -1);
    std::vector<Material> sorted;
    for (int i : order) renumbered[size_t(i)] = int(sorted.size()), sorted.push_back(r.scene.materials[size_t(i)]);
    r.scene.materials = std::move(sorted);
    for (Object& o : r.scene.objects) o.material = renumbered[size_t(o.material)];
}

// What a file without them gets (docs/convert.md): a camera framing the bounds, a far plane
// for an infinite zfar, a headlight; `ours`: a file phongref wrote says what it has.
void complete_scene(Reader& r, bool ours) {
    if (r.scene.objects.empty() && !ours) r.warnings.lines.push_back("glTF scene has no triangle meshes: the scene is empty");
    if (!r.have_camera) {
        r.source_of("/camera", "the camera framing the scene's bounds (the file has none; docs/convert.md)");
        frame_bounds(r.scene.camera, r.bounds());
        r.warnings.lines.push_back("glTF scene has no camera: one frames the bounding box from +Z (docs/convert.md)");
    } else if (r.scene.camera.far == 0) {
        // zfar absent (infinite): far enough for every vertex.
        double d = 1;
        const Bounds b = r.bounds();
        if (!b.empty())
            for (int k = 0; k < 8; ++k) {
                const Vec3d corner{k & 1 ? b.hi.x : b.lo.x, k & 2 ? b.hi.y : b.lo.y, k & 4 ? b.hi.z : b.lo.z};
                d = std::max(d, length(corner - r.scene.camera.eye));
            }
        r.scene.camera.far = std::max(2 * d, 10 * r.scene.camera.near);
    }
    if (r.scene.lights.empty() && !ours) {
        Light head;
        head.name = "headlight";
        head.kind = PointLight{r.scene.camera.eye, {}};
        r.source_of("/lights/" + std::to_string(r.scene.lights.size()), "the headlight at the camera's eye (the file has no lights; docs/convert.md)");
        r.scene.lights.push_back(head);
        r.warnings.lines.push_back("glTF scene has no lights: one headlight at the eye (docs/convert.md)");
    }
}

// Warnings for what is left out; with --strict each one (but the documented mappings) fails.
void left_out(const tinygltf::Model& model, const ImportOptions& options, Reader& r) {
    if (!model.animations.empty()) r.warnings.add("animations left out", model.animations[0].name.empty() ? "animation0" : model.animations[0].name);
    for (const std::string& e : model.extensionsUsed)
        if (e != "KHR_lights_punctual" && e != "KHR_materials_specular") r.warnings.add("glTF extensions not read", e);
    if (options.strict) {
        for (const std::string& w : r.warnings.all())
            if (w.find("mapped to Blinn-Phong") == std::string::npos && w.find("no camera") == std::string::npos &&
                w.find("no lights") == std::string::npos)
                fail("--strict: " + w);
    }
}

}  // namespace

Expected<ImportedScene> import_gltf_scene(const std::string& path, const ImportOptions& options) {
    auto in = read_gltf_bytes(path);
    if (!in) return in.error();
    if (auto ok = check_gltf_json(in->json_text); !ok) return Error{path + ": " + ok.error().message};
    auto model = load_gltf_model(path, *in, options);
    if (!model) return model.error();
    if (const std::string problem = node_forest_problem(*model); !problem.empty()) return Error{path + ": " + problem};
    Reader r(*model, path);
    try {
        const int which = model->defaultScene >= 0 ? model->defaultScene : 0;
        const json settings = read_settings(*model, which, r);
        read_nodes(*model, which, r);
        order_materials(r);
        complete_scene(r, !settings.is_null());
        left_out(*model, options, r);
    } catch (const Failure& f) {
        return Error{path + ": " + f.message};
    }
    // The model the rest of phongref relies on: what the native loader would accept.
    if (r.scene.materials.empty() && !r.scene.objects.empty()) return Error{path + ": internal error: objects without materials"};
    ImportedScene out{std::move(r.scene), r.warnings.all(), std::move(r.places)};
    return out;
}

}  // namespace phongref
