#include "gl_host/gl_folder.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <set>

#include "base/read_file.h"
#include "scene/safe_copy.h"

namespace phongref::gl_host {

namespace {

using json = nlohmann::json;

// A refusal while reading the JSON: the place ("passes[2].name") and the cause; caught once in
// parse_gl_json, so that each check below is one line.
struct Refusal {
    std::string place, cause;
};

[[noreturn]] void refuse(const std::string& place, const std::string& cause) { throw Refusal{place, cause}; }

const json& member(const json& object, const std::string& place, const char* key) {
    auto it = object.find(key);
    if (it == object.end()) refuse(place, std::string("missing \"") + key + "\"");
    return *it;
}

std::string at(const std::string& place, const char* key) { return place.empty() ? key : place + "." + key; }
std::string at(const std::string& place, size_t index) { return place + "[" + std::to_string(index) + "]"; }

int64_t integer(const json& v, const std::string& place, int64_t lo, int64_t hi) {
    if (!v.is_number_integer()) refuse(place, "expected an integer");
    // An unsigned beyond int64's range is refused as too large, not wrapped.
    if (v.is_number_unsigned() && v.get<uint64_t>() > uint64_t(std::numeric_limits<int64_t>::max()))
        refuse(place, "out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    const int64_t n = v.get<int64_t>();
    if (n < lo || n > hi) refuse(place, std::to_string(n) + " out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return n;
}

const json& list(const json& v, const std::string& place, size_t max_items) {
    if (!v.is_array()) refuse(place, "expected an array");
    if (v.size() > max_items) refuse(place, std::to_string(v.size()) + " entries, more than the limit of " + std::to_string(max_items));
    return v;
}

// A number as float32, converted once; a value float32 cannot hold finitely is refused, since a
// NaN or infinity in a uniform would make every pixel it reaches meaningless.
float finite_float(const json& v, const std::string& place) {
    if (!v.is_number()) refuse(place, "expected a number");
    const double d = v.get<double>();
    const float f = float(d);
    if (!std::isfinite(d) || !std::isfinite(f)) refuse(place, "not a finite float32 number");
    return f;
}

UniformType parse_type(const json& v, const std::string& place) {
    static const std::pair<const char*, UniformType> kTypes[] = {
        {"int", UniformType::int_}, {"float", UniformType::float_}, {"vec2", UniformType::vec2}, {"vec3", UniformType::vec3},
        {"vec4", UniformType::vec4}, {"mat3", UniformType::mat3},   {"mat4", UniformType::mat4}};
    if (v.is_string())
        for (const auto& [name, type] : kTypes)
            if (v.get<std::string>() == name) return type;
    refuse(place, (v.is_string() ? quote_input(v.get<std::string>()) : std::string("a non-string")) +
                      " is not a uniform type (int, float, vec2, vec3, vec4, mat3, mat4)");
}

std::string parse_name(const json& v, const std::string& place) {
    if (!v.is_string()) refuse(place, "expected a string");
    const std::string name = v.get<std::string>();
    if (!is_printable_name(name))
        refuse(place, quote_input(name) + " is not a name of 1 to " + std::to_string(kMaxNameBytes) + " printable ASCII bytes");
    return name;
}

UniformValue parse_uniform(const json& u, const std::string& place) {
    if (!u.is_object()) refuse(place, "expected an object");
    UniformValue r;
    r.name = parse_name(member(u, place, "name"), at(place, "name"));
    r.type = parse_type(member(u, place, "type"), at(place, "type"));
    const json& v = member(u, place, "value");
    const std::string vplace = at(place, "value");
    if (r.type == UniformType::int_) {
        r.i = int32_t(integer(v, vplace, std::numeric_limits<int32_t>::min(), std::numeric_limits<int32_t>::max()));
    } else if (r.type == UniformType::float_) {
        r.f[0] = finite_float(v, vplace);
    } else {
        const size_t n = size_t(components(r.type));
        if (!v.is_array() || v.size() != n)
            refuse(vplace, std::string("a ") + type_name(r.type) + " takes an array of exactly " + std::to_string(n) + " numbers");
        for (size_t k = 0; k < n; ++k) r.f[k] = finite_float(v[k], at(vplace, k));
    }
    return r;
}

// A list of uniforms (absent: none); a name twice in one list is refused, since which of the two
// values the shader would see is then a question of order nobody meant to ask.
std::vector<UniformValue> parse_uniforms(const json& object, const std::string& place) {
    std::vector<UniformValue> out;
    auto it = object.find("uniforms");
    if (it == object.end()) return out;
    const std::string lplace = at(place, "uniforms");
    std::set<std::string> seen;
    for (size_t k = 0; k < list(*it, lplace, kMaxUniformsPerList).size(); ++k) {
        out.push_back(parse_uniform((*it)[k], at(lplace, k)));
        if (!seen.insert(out.back().name).second) refuse(at(at(lplace, k), "name"), quote_input(out.back().name) + " is named twice in this list");
    }
    return out;
}

void parse_layout(const json& root, GlFolder& f) {
    f.width = int(integer(member(root, "", "width"), "width", 1, kMaxImageSide));
    f.height = int(integer(member(root, "", "height"), "height", 1, kMaxImageSide));
    if (int64_t(f.width) * f.height > kMaxImagePixels)
        refuse("width", std::to_string(f.width) + "x" + std::to_string(f.height) + " is more than the limit of " +
                            std::to_string(kMaxImagePixels) + " pixels");
    // A stride of at most 1024 bytes: 256 floats a vertex is far beyond any use, and bounds GL's arithmetic.
    f.stride_bytes = integer(member(root, "", "vertex_stride_bytes"), "vertex_stride_bytes", 4, 1024);
    if (f.stride_bytes % 4 != 0) refuse("vertex_stride_bytes", "not a multiple of 4 (the vertices are float32)");
    f.vertex_count = integer(member(root, "", "vertex_count"), "vertex_count", 0, kMaxGeometryBytes / f.stride_bytes);
    const json& attributes = list(member(root, "", "attributes"), "attributes", 64);
    std::set<std::string> names;
    for (size_t k = 0; k < attributes.size(); ++k) {
        const std::string place = at("attributes", k);
        if (!attributes[k].is_object()) refuse(place, "expected an object");
        Attribute a;
        a.name = parse_name(member(attributes[k], place, "name"), at(place, "name"));
        if (!names.insert(a.name).second) refuse(at(place, "name"), quote_input(a.name) + " is named twice");
        a.components = int(integer(member(attributes[k], place, "components"), at(place, "components"), 1, 4));
        a.offset_bytes = integer(member(attributes[k], place, "offset_bytes"), at(place, "offset_bytes"), 0, f.stride_bytes);
        if (a.offset_bytes % 4 != 0) refuse(at(place, "offset_bytes"), "not a multiple of 4 (the vertices are float32)");
        if (a.offset_bytes + 4 * a.components > f.stride_bytes)
            refuse(place, std::to_string(a.components) + " floats at byte " + std::to_string(a.offset_bytes) +
                              " end beyond the vertex stride of " + std::to_string(f.stride_bytes) + " bytes");
        f.attributes.push_back(a);
    }
}

void parse_draws(const json& root, GlFolder& f, const std::set<std::string>& pass_uniforms) {
    const json& draws = member(root, "", "draws");
    if (!draws.is_array()) refuse("draws", "expected an array");
    for (size_t k = 0; k < draws.size(); ++k) {
        const std::string place = at("draws", k);
        if (!draws[k].is_object()) refuse(place, "expected an object");
        Draw d;
        d.first = integer(member(draws[k], place, "first"), at(place, "first"), 0, f.vertex_count);
        d.count = integer(member(draws[k], place, "count"), at(place, "count"), 0, f.vertex_count);
        if (d.first % 3 != 0 || d.count % 3 != 0) refuse(place, "first and count must be multiples of 3 (whole triangles)");
        if (d.first + d.count > f.vertex_count)
            refuse(place, "vertices " + std::to_string(d.first) + " to " + std::to_string(d.first + d.count) +
                              " reach beyond vertex_count " + std::to_string(f.vertex_count));
        d.uniforms = parse_uniforms(draws[k], place);
        for (size_t u = 0; u < d.uniforms.size(); ++u)
            if (pass_uniforms.count(d.uniforms[u].name))
                refuse(at(at(at(place, "uniforms"), u), "name"), quote_input(d.uniforms[u].name) + " is also a pass uniform");
        f.draws.push_back(std::move(d));
    }
}

std::set<std::string> parse_passes(const json& root, GlFolder& f) {
    const json& passes = list(member(root, "", "passes"), "passes", kMaxPasses);
    std::set<std::string> names, uniform_names;
    for (size_t k = 0; k < passes.size(); ++k) {
        const std::string place = at("passes", k);
        if (!passes[k].is_object()) refuse(place, "expected an object");
        Pass p;
        const json& name = member(passes[k], place, "name");
        if (!name.is_string()) refuse(at(place, "name"), "expected a string");
        p.name = name.get<std::string>();
        if (!is_safe_component(p.name)) refuse(at(place, "name"), unsafe_component_message(p.name));
        if (!names.insert(p.name).second) refuse(at(place, "name"), quote_input(p.name) + " is named twice");
        p.channels = int(integer(member(passes[k], place, "channels"), at(place, "channels"), 1, 3));
        if (p.channels == 2) refuse(at(place, "channels"), "expected 1 or 3");
        p.uniforms = parse_uniforms(passes[k], place);
        for (const UniformValue& u : p.uniforms) uniform_names.insert(u.name);
        f.passes.push_back(std::move(p));
    }
    return uniform_names;
}

void parse_root(const json& root, GlFolder& f) {
    if (!root.is_object()) refuse("", "expected a JSON object");
    const json& format = member(root, "", "format");
    if (!format.is_string() || format.get<std::string>() != "phongref-gl 1")
        refuse("format", "expected \"phongref-gl 1\"");
    parse_layout(root, f);
    if (auto it = root.find("cull_back_faces"); it != root.end()) {
        if (!it->is_boolean()) refuse("cull_back_faces", "expected true or false");
        f.cull_back_faces = it->get<bool>();
    }
    if (auto it = root.find("clear_color"); it != root.end()) {
        if (!it->is_array() || it->size() != 4) refuse("clear_color", "expected an array of 4 numbers");
        for (size_t k = 0; k < 4; ++k) f.clear_color[k] = finite_float((*it)[k], at("clear_color", k));
    }
    f.uniforms = parse_uniforms(root, "");
    const std::set<std::string> pass_uniforms = parse_passes(root, f);
    parse_draws(root, f, pass_uniforms);
}

// A file of the folder, its errors naming it within the folder (the job's line names the folder).
Expected<std::string> read_member(const std::string& dir, const char* file, int64_t max_bytes) {
    auto text = read_regular_file(dir + "/" + file, max_bytes);
    if (!text) {
        // read_regular_file's "<dir>/<file>: cause" without the folder.
        const std::string& m = text.error().message;
        return Error{file + m.substr(std::min(m.size(), dir.size() + 1 + std::strlen(file)))};
    }
    return text;
}

Expected<std::string> read_shader(const std::string& dir, const char* file) {
    auto text = read_member(dir, file, kMaxShaderBytes);
    if (!text) return text.error();
    // The driver takes the source as a C string: a NUL would cut it short unseen.
    if (const size_t nul = text->find('\0'); nul != std::string::npos)
        return Error{std::string(file) + ": a NUL byte at byte " + std::to_string(nul)};
    return text;
}

}  // namespace

int components(UniformType t) {
    switch (t) {
        case UniformType::int_: case UniformType::float_: return 1;
        case UniformType::vec2: return 2;
        case UniformType::vec3: return 3;
        case UniformType::vec4: return 4;
        case UniformType::mat3: return 9;
        case UniformType::mat4: return 16;
    }
    return 1;
}

const char* type_name(UniformType t) {
    switch (t) {
        case UniformType::int_: return "int";
        case UniformType::float_: return "float";
        case UniformType::vec2: return "vec2";
        case UniformType::vec3: return "vec3";
        case UniformType::vec4: return "vec4";
        case UniformType::mat3: return "mat3";
        case UniformType::mat4: return "mat4";
    }
    return "?";
}

bool is_printable_name(const std::string& name) {
    if (name.empty() || name.size() > kMaxNameBytes) return false;
    for (char c : name)
        if (c < 0x20 || c > 0x7e) return false;
    return true;
}

std::string printable_excerpt(const std::string& text, int max_lines) {
    std::string out, line;
    int lines = 0;
    auto flush = [&] {
        if (line.empty()) return;
        if (lines < max_lines) out += (out.empty() ? "" : "; ") + line;
        ++lines;
        line.clear();
    };
    for (char c : text) {
        if (c == '\n' || c == '\r') flush();
        else if (line.size() < 200) line += (c >= 0x20 && c <= 0x7e) ? c : '?';
    }
    flush();
    if (lines > max_lines) out += "; ... (" + std::to_string(lines - max_lines) + " more lines)";
    return out;
}

Expected<GlFolder> parse_gl_json(const std::string& text) {
    GlFolder f;
    try {
        parse_root(json::parse(text), f);
    } catch (const Refusal& r) {
        return Error{"scene.gl.json: " + (r.place.empty() ? "" : r.place + ": ") + r.cause};
    } catch (const json::exception& e) {
        return Error{"scene.gl.json: " + printable_excerpt(e.what(), 1)};
    }
    return f;
}

Expected<GlFolder> read_gl_folder(const std::string& dir, const std::string& shaders_dir) {
    auto text = read_member(dir, "scene.gl.json", kMaxJsonBytes);
    if (!text) return text.error();
    auto folder = parse_gl_json(*text);
    if (!folder) return folder.error();
    GlFolder& f = *folder;
    const std::string& shaders = shaders_dir.empty() ? dir : shaders_dir;
    auto vert = read_shader(shaders, "scene.vert");
    if (!vert) return vert.error();
    auto frag = read_shader(shaders, "scene.frag");
    if (!frag) return frag.error();
    f.vertex_source = std::move(*vert);
    f.fragment_source = std::move(*frag);
    auto geometry = read_member(dir, "geometry.bin", kMaxGeometryBytes);
    if (!geometry) return geometry.error();
    if (int64_t(geometry->size()) != f.vertex_count * f.stride_bytes)
        return Error{"geometry.bin: " + std::to_string(geometry->size()) + " bytes, but scene.gl.json says " +
                     std::to_string(f.vertex_count) + " vertices of " + std::to_string(f.stride_bytes) + " bytes"};
    f.geometry = std::move(*geometry);
    return folder;
}

}  // namespace phongref::gl_host
