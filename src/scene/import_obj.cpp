// OBJ + MTL scene importer (docs/convert.md). A line reader of its own rather than
// tinyobjloader, for four reasons: an error must name its line; statements phongref cannot honour
// must be noticed (a warning, or an error in strict mode) where tinyobjloader skips them silently;
// the MTL's path must be checked against the OBJ's folder before anything opens it; and numbers
// must be read correctly rounded (std::from_chars), so that an exported scene reads back bit for
// bit. Failures are thrown as a private ImportFailure and become one Error at the entry point.
#include "scene/import_obj.h"
#include "base/read_file.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>
#include <string_view>

#include <nlohmann/json.hpp>

#include "scene/load_scene.h"
#include "base/format.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

struct ImportFailure {
    std::string message;
};

// The native loader's bound on every number (load_scene.cpp): the renderer works in float, and
// below 1e12 squared distances and their products stay far from float's range.
constexpr double kMaxMagnitude = 1e12;
// A polygon counts as non-planar when a corner lies farther from its mean plane than this share
// of the polygon's radius (its largest corner distance from the centroid): far above float's
// ~6e-8 rounding, so only real bends count, where the diagonal chosen changes the surface.
// Suzanne's quads bend by a median 2% of their radius (up to 27%): 442 of her 468 exceed it.
constexpr double kNonPlanarShare = 1e-3;
// Ear clipping costs up to corners^3 steps for a concave polygon; beyond this many corners a
// polygon is cut as a fan from its first corner instead (with a warning), so that no file can
// stall the reader. Real polygons stay far below it.
constexpr size_t kMaxEarClipCorners = 256;
// A file normal whose length is this close to 1 is kept as written instead of divided by its
// length: a float unit normal widened to double is not unit in double, so the division changes
// its last bits, and an exported mesh would not read back as the normals it was written from
// (docs/convert.md, "Round trip"; tessellate() normalises once more before drawing, so the
// image does not depend on it). float's unit roundoff is 6e-8: a unit normal written with
// float's shortest digits is within ~2e-7 of length 1.
constexpr double kUnitLengthTolerance = 1e-6;
// The same for the sidecar's directions, which are doubles: a unit vector written with
// double's shortest digits has a computed length within ~2 ulps (2.2e-16 each) of 1.
constexpr double kUnitDirectionTolerance = 1e-15;

[[noreturn]] void fail(const std::string& place, const std::string& cause) { throw ImportFailure{place + ": " + cause}; }
std::string at(const std::string& file, size_t line) { return file + ":" + std::to_string(line); }

// ---- text ----

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }
std::string_view trim(std::string_view s) {
    while (!s.empty() && is_blank(s.front())) s.remove_prefix(1);
    while (!s.empty() && is_blank(s.back())) s.remove_suffix(1);
    return s;
}
std::vector<std::string_view> words(std::string_view s) {
    std::vector<std::string_view> r;
    size_t i = 0;
    while (i < s.size()) {
        while (i < s.size() && is_blank(s[i])) ++i;
        size_t j = i;
        while (j < s.size() && !is_blank(s[j])) ++j;
        if (j > i) r.push_back(s.substr(i, j - i));
        i = j;
    }
    return r;
}
// Escaped and capped (error.h), so that a name from the file cannot break the message line.
std::string in_quotes(std::string_view s) { return quote_input(s); }

// "'a', 'b', 'c'" and, past eight names, "and N more": a warning stays one readable line.
std::string name_list(const std::vector<std::string>& names) {
    constexpr size_t kShown = 8;
    std::string r;
    for (size_t i = 0; i < names.size() && i < kShown; ++i) r += (i ? ", " : "") + in_quotes(names[i]);
    if (names.size() > kShown) r += " and " + std::to_string(names.size() - kShown) + " more";
    return r;
}

std::string read_file(const fs::path& path, const std::string& label) {
    auto text = read_regular_file(path.string());
    if (!text) {
        // read_regular_file names the path; the label is what the reader knows the file as.
        const std::string& m = text.error().message;
        fail(label, m.substr(std::min(m.size(), path.string().size() + 2)));
    }
    return std::move(*text);
}

// Calls f(line, content) for each statement: the comment (from '#') removed, blanks trimmed, and
// a line ending in '\' joined with the next (the OBJ/MTL continuation). `line` is the 1-based
// number of the statement's first physical line.
template <class F>
void for_each_statement(const std::string& text, F&& f) {
    size_t pos = 0, line = 0, first_line = 0;
    std::string joined;
    bool continued = false;
    while (pos < text.size()) {
        size_t end = text.find('\n', pos);
        if (end == std::string::npos) end = text.size();
        std::string_view raw(text.data() + pos, end - pos);
        pos = end + 1;
        ++line;
        if (size_t hash = raw.find('#'); hash != std::string_view::npos) raw = raw.substr(0, hash);
        raw = trim(raw);
        const bool continues = !raw.empty() && raw.back() == '\\';
        if (continues) raw.remove_suffix(1);
        if (!continued) first_line = line;
        if (continues || continued) {
            joined.append(raw.data(), raw.size());
            joined += ' ';
        }
        continued = continues;
        if (continues) continue;
        if (!joined.empty()) {
            std::string_view s = trim(joined);
            if (!s.empty()) f(first_line, s);
            joined.clear();
        } else if (!raw.empty()) {
            f(first_line, raw);
        }
    }
    if (!joined.empty() && !trim(joined).empty()) f(first_line, trim(joined));
}

// ---- numbers ----

enum class NumberError { none, syntax, not_finite, too_large };

// Correctly rounded, so that the shortest digits of a double (or, below, a float) read back as
// that very value. A leading '+' is accepted, as C's strtod does.
NumberError read_double(std::string_view s, double& out) {
    if (s.size() > 1 && s[0] == '+' && s[1] != '-' && s[1] != '+') s.remove_prefix(1);
    if (s.empty()) return NumberError::syntax;
    auto r = std::from_chars(s.data(), s.data() + s.size(), out);
    if (r.ptr != s.data() + s.size()) return NumberError::syntax;
    if (r.ec == std::errc::result_out_of_range) {
        // Overflow or underflow: strtod tells which (HUGE_VAL, or a value near zero).
        out = std::strtod(std::string(s).c_str(), nullptr);
        if (std::isinf(out)) return NumberError::too_large;
        return NumberError::none;
    }
    if (r.ec != std::errc()) return NumberError::syntax;
    if (!std::isfinite(out)) return NumberError::not_finite;
    if (std::abs(out) > kMaxMagnitude) return NumberError::too_large;
    return NumberError::none;
}

double number(std::string_view s, const std::string& place, const std::string& what) {
    double d = 0;
    switch (read_double(s, d)) {
        case NumberError::none: return d;
        case NumberError::syntax: fail(place, what + " " + in_quotes(s) + " is not a number");
        case NumberError::not_finite: fail(place, what + " " + in_quotes(s) + " is not a finite number");
        case NumberError::too_large: break;
    }
    fail(place, what + " " + in_quotes(s) + " is beyond the supported magnitude 1e12");
}

// A coordinate: checked as a double, stored as the float the renderer draws (what
// tinyobjloader and the native loader's `obj` objects keep too), rounded once from the digits.
float coordinate(std::string_view s, const std::string& place, const std::string& what) {
    double d = number(s, place, what);
    if (s.size() > 1 && s[0] == '+') s.remove_prefix(1);
    float f = 0;
    auto r = std::from_chars(s.data(), s.data() + s.size(), f);
    if (r.ec != std::errc() || r.ptr != s.data() + s.size()) f = float(d);  // below float's range
    return f;
}

// ---- warnings ----

// Collects what is left out, one line per kind with every object or material it touches; in
// strict mode the first occurrence is the error instead. Warnings belong to the OBJ being read
// (the CLI prints them after its name), so a place in the OBJ is "line N: ", one in an MTL
// "<mtl>:N: "; errors always name their file.
class Notes {
public:
    Notes(std::string obj_label, bool strict) : obj_(std::move(obj_label)), strict_(strict) {}

    // `key` groups occurrences into one line; `who` (may be empty) is a group or material name
    // and `who_label` its plural ("groups", "materials").
    void add(const std::string& key, const std::string& file, size_t line, const std::string& cause,
             const std::string& who_label = "", const std::string& who = "") {
        if (strict_) fail(line ? at(file, line) : file, cause + " (not allowed in a strict import)");
        auto [it, inserted] = kinds_.try_emplace(key);
        Kind& k = it->second;
        if (inserted) {
            order_.push_back(key);
            k.file = file;
            k.line = line;
            k.cause = cause;
            k.who_label = who_label;
        }
        ++k.count;
        if (!who.empty() && std::find(k.who.begin(), k.who.end(), who) == k.who.end()) k.who.push_back(who);
    }
    void append_to(std::vector<std::string>& out) const {
        for (const std::string& key : order_) {
            const Kind& k = kinds_.at(key);
            std::string s = k.file == obj_ ? (k.line ? "line " + std::to_string(k.line) + ": " : "")
                                           : (k.line ? at(k.file, k.line) : k.file) + ": ";
            s += k.cause;
            if (k.count > 1 && k.line) s += " (" + std::to_string(k.count) + " times, the first here)";
            if (!k.who.empty()) s += "; " + k.who_label + " " + name_list(k.who);
            out.push_back(s);
        }
    }

private:
    struct Kind {
        std::string file, cause, who_label;
        size_t line = 0, count = 0;
        std::vector<std::string> who;
    };
    std::string obj_;
    bool strict_;
    std::vector<std::string> order_;
    std::map<std::string, Kind> kinds_;
};

// ---- files next to the OBJ ----

bool lies_within(const fs::path& path, const fs::path& folder) {
    auto [f, p] = std::mismatch(folder.begin(), folder.end(), path.begin(), path.end());
    return f == folder.end();
}

// A file the OBJ names (its MTL): relative to the OBJ's folder, and refused when it lies outside
// that folder, by an absolute path, by ".." or through a symlink, unless allow_outside.
fs::path inside_file(const fs::path& folder, std::string_view name, bool allow_outside, const std::string& place,
                     const std::string& what) {
    const fs::path given{std::string(name)};
    const fs::path full = (given.is_absolute() ? given : folder / given).lexically_normal();
    std::error_code ec;
    if (!fs::exists(full, ec)) fail(place, what + " " + in_quotes(name) + ": file '" + full.string() + "' does not exist");
    // The real location against the real folder: the folder may itself be reached through a
    // symlink (that is no escape), and a name inside it may be a symlink out (that is one).
    if (!allow_outside && !lies_within(fs::canonical(full, ec), fs::canonical(folder, ec))) {
        const fs::path root = fs::absolute(folder, ec).lexically_normal();
        const bool by_name = !lies_within(fs::absolute(full, ec).lexically_normal(), root);
        fail(place, what + " " + in_quotes(name) + " lies outside the OBJ's folder '" + root.string() + "'" +
                        (by_name ? "" : " through a symbolic link") + ": refused (ImportOptions::allow_outside permits it)");
    }
    return full;
}

// ---- MTL ----

struct MtlMaterial {
    std::string name, file;
    size_t line = 0;
    std::optional<Rgbd> ka, kd, ks, ke;
    std::optional<double> ns;
    std::optional<int> illum;
    size_t illum_line = 0, ks_line = 0, ke_line = 0;
};

bool is_texture_statement(std::string_view k) {
    return k.substr(0, 4) == "map_" || k == "bump" || k == "disp" || k == "decal" || k == "refl" || k == "norm";
}
bool is_pbr_statement(std::string_view k) {
    return k == "Pr" || k == "Pm" || k == "Ps" || k == "Pc" || k == "Pcr" || k == "aniso" || k == "anisor";
}

Rgbd mtl_colour(const std::vector<std::string_view>& w, const std::string& place) {
    const std::string key(w[0]);
    if (w.size() != 2 && w.size() != 4)
        fail(place, key + " has " + std::to_string(w.size() - 1) + " numbers, expected 3 (r g b) or 1 (grey)");
    Rgbd c;
    for (int i = 0; i < 3; ++i) c[i] = number(w[w.size() == 2 ? 1 : 1 + i], place, key + " component");
    for (int i = 0; i < 3; ++i)
        if (c[i] < 0) fail(place, key + " has a negative component (" + format_shortest(c[i]) + "); colours must be >= 0");
    return c;
}

void read_mtl(const fs::path& path, const std::string& label, Notes& notes, std::vector<MtlMaterial>& out,
              std::map<std::string, size_t>& index) {
    const std::string text = read_file(path, label);
    MtlMaterial* m = nullptr;
    for_each_statement(text, [&](size_t line, std::string_view s) {
        const std::string place = at(label, line);
        const auto w = words(s);
        const std::string_view key = w[0];
        if (key == "newmtl") {
            std::string name(trim(s.substr(6)));
            if (name.empty()) fail(place, "newmtl without a material name");
            if (auto it = index.find(name); it != index.end())
                fail(place, "material " + in_quotes(name) + " is defined twice (first at " + at(out[it->second].file, out[it->second].line) + ")");
            index[name] = out.size();
            out.emplace_back();
            m = &out.back();
            m->name = name;
            m->file = label;
            m->line = line;
            return;
        }
        if (!m) fail(place, "statement " + in_quotes(key) + " before the first newmtl");
        auto one_number = [&]() {
            if (w.size() != 2) fail(place, std::string(key) + " takes one number, got " + std::to_string(w.size() - 1));
            return number(w[1], place, std::string(key));
        };
        if (key == "Ka" || key == "Kd" || key == "Ks" || key == "Ke") {
            if (w.size() > 1 && (w[1] == "spectral" || w[1] == "xyz")) {
                notes.add("mtl colour " + std::string(w[1]), label, line,
                          std::string(w[1]) + " colours (" + std::string(key) + " " + std::string(w[1]) +
                              ") ignored: phongref reads RGB only",
                          "materials", m->name);
                return;
            }
            Rgbd c = mtl_colour(w, place);
            if (key == "Ka") m->ka = c;
            else if (key == "Kd") m->kd = c;
            else if (key == "Ks") m->ks = c, m->ks_line = line;
            else m->ke = c, m->ke_line = line;
        } else if (key == "Ns") {
            double ns = one_number();
            if (ns < 0) fail(place, "Ns is " + format_shortest(ns) + ", must be >= 0");
            m->ns = ns;
        } else if (key == "illum") {
            double v = one_number();
            if (v != std::floor(v) || v < 0 || v > 10) fail(place, "illum is " + format_shortest(v) + ", expected an integer 0 to 10");
            m->illum = int(v);
            m->illum_line = line;
        } else if (key == "d" || key == "Tr") {
            // Opaque (d 1, Tr 0) is what phongref draws; anything else is transparency.
            const bool opaque = w.size() == 2 && number(w[1], place, std::string(key)) == (key == "d" ? 1.0 : 0.0);
            if (!opaque)
                notes.add("mtl transparency", label, line,
                          "transparency (" + std::string(key) + ") ignored: phongref draws opaque surfaces", "materials",
                          m->name);
        } else if (key == "Ni" || key == "Tf" || key == "sharpness") {
            // Refraction index, transmission filter and reflection sharpness act only in the
            // ray-traced illumination models (illum 3 and up), which are reported on their own.
        } else if (is_texture_statement(key)) {
            notes.add("mtl texture " + std::string(key), label, line,
                      "texture map " + in_quotes(key) + " ignored: phongref has no textures", "materials", m->name);
        } else if (is_pbr_statement(key)) {
            notes.add("mtl pbr " + std::string(key), label, line,
                      "physically based statement " + in_quotes(key) + " ignored: phongref's model is Phong", "materials",
                      m->name);
        } else {
            notes.add("mtl unknown " + std::string(key), label, line, "unknown MTL statement " + in_quotes(key) + " ignored",
                      "materials", m->name);
        }
    });
}

// The MTL's fields over `base` (the sidecar's material of that name, or the defaults); what the
// MTL leaves out stays as `base` has it.
Material apply_mtl(Material base, const MtlMaterial& m, Notes& notes) {
    if (m.ka) base.ka = *m.ka;
    if (m.kd) base.kd = *m.kd;
    if (m.ks) base.ks = *m.ks;
    if (m.ke) base.ke = *m.ke;
    if (m.ns) base.shininess = *m.ns;
    const int illum = m.illum.value_or(2);
    if (illum == 0) {
        // "Color on and Ambient off": the constant colour Kd, whatever the lights; phongref's
        // emission term alone gives exactly that.
        if (m.ke && !is_black(*m.ke))
            notes.add("mtl illum0 Ke", m.file, m.ke_line, "Ke ignored with illum 0 (the colour is Kd alone)", "materials",
                      m.name);
        base.ke = base.kd;
        base.ka = base.kd = base.ks = Rgbd{0, 0, 0};
    } else if (illum == 1) {
        // "Color on and Ambient on": no highlight.
        if (m.ks && !is_black(*m.ks))
            notes.add("mtl illum1 Ks", m.file, m.ks_line, "Ks ignored with illum 1 (no specular term)", "materials",
                      m.name);
        base.ks = Rgbd{0, 0, 0};
    } else if (illum > 2) {
        notes.add("mtl illum " + std::to_string(illum), m.file, m.illum_line,
                  "illum " + std::to_string(illum) + " read as illum 2: its reflection, refraction or shadow terms need a ray tracer",
                  "materials", m.name);
    }
    return base;
}

// ---- OBJ ----

struct Corner {
    int64_t v = -1, t = -1, n = -1;  // 0-based; -1 absent
};
struct Face {
    size_t first = 0, count = 0;  // into Obj::corners
    size_t line = 0;
    size_t part = 0;
    int smoothing = -1;  // -1: no `s` seen yet, 0: off, else the group number
};
// The faces of one group with one material: one phongref object.
struct Part {
    std::string group;      // empty: faces before any named o/g
    std::string material;   // empty: no usemtl yet
    size_t usemtl_line = 0;
    std::vector<size_t> faces;
};
struct ObjFile {
    std::vector<float> positions, normals;  // 3 per vertex
    size_t texcoords = 0;
    std::vector<Corner> corners;
    std::vector<Face> faces;
    std::vector<Part> parts;
    std::vector<std::pair<fs::path, std::string>> mtl_files;  // path, label for messages
};

// "3", "3/1", "3//2", "3/1/2" -> indices, negative ones relative to the elements read so far.
Corner corner(std::string_view token, const ObjFile& obj, const std::string& place) {
    Corner c;
    std::array<std::string_view, 3> part{};
    size_t n = 0, start = 0;
    for (size_t i = 0; i <= token.size(); ++i)
        if (i == token.size() || token[i] == '/') {
            if (n == 3) fail(place, "face corner " + in_quotes(token) + " is not v, v/vt, v//vn or v/vt/vn");
            part[n++] = token.substr(start, i - start);
            start = i + 1;
        }
    const size_t counts[3] = {obj.positions.size() / 3, obj.texcoords, obj.normals.size() / 3};
    const char* names[3] = {"vertex", "texture coordinate", "normal"};
    const char* plurals[3] = {"vertices", "texture coordinates", "normals"};
    int64_t* out[3] = {&c.v, &c.t, &c.n};
    for (size_t k = 0; k < n; ++k) {
        if (part[k].empty()) {
            if (k != 1 || n != 3) fail(place, "face corner " + in_quotes(token) + " is not v, v/vt, v//vn or v/vt/vn");
            continue;  // v//vn
        }
        std::string_view s = part[k];
        if (s.size() > 1 && s[0] == '+') s.remove_prefix(1);
        long long idx = 0;
        auto r = std::from_chars(s.data(), s.data() + s.size(), idx);
        if (r.ec != std::errc() || r.ptr != s.data() + s.size())
            fail(place, std::string(names[k]) + " index " + in_quotes(part[k]) + " is not an integer");
        if (idx == 0) fail(place, std::string(names[k]) + " index 0 is invalid (OBJ indices start at 1)");
        if (idx < 0) {
            // Relative to what precedes this line, so it is resolved (and checked) now.
            if (idx < -int64_t(counts[k]))
                fail(place, std::string(names[k]) + " index " + std::to_string(idx) + " out of range (" +
                                std::to_string(counts[k]) + " " + plurals[k] + " before this line)");
            *out[k] = int64_t(counts[k]) + idx;
        } else {
            *out[k] = idx - 1;  // checked against the whole file's count at the end
        }
    }
    return c;
}

bool is_free_form_statement(std::string_view k) {
    static const std::set<std::string_view> s = {"vp", "cstype", "deg", "bmat", "step", "curv", "curv2", "surf",
                                                 "parm", "trim", "hole", "scrv", "sp", "end", "con"};
    return s.count(k) > 0;
}

ObjFile read_obj(const std::string& label, const std::string& text, const fs::path& folder,
                 const ImportOptions& options, Notes& notes, const std::string& stem) {
    ObjFile obj;
    std::string group, material;
    size_t usemtl_line = 0;
    int smoothing = -1;
    std::map<std::pair<std::string, std::string>, size_t> part_of;
    auto group_name = [&] { return group.empty() ? stem : group; };

    for_each_statement(text, [&](size_t line, std::string_view s) {
        const std::string place = at(label, line);
        const auto w = words(s);
        const std::string_view key = w[0];
        const std::string_view rest = trim(s.substr(key.size()));
        if (key == "v") {
            if (w.size() != 4 && w.size() != 5 && w.size() != 7)
                fail(place, "vertex has " + std::to_string(w.size() - 1) +
                                " numbers, expected 3 (x y z), 4 (x y z w) or 6 (x y z r g b)");
            for (size_t k = 1; k < w.size(); ++k) {
                float f = coordinate(w[k], place, "vertex coordinate");
                if (k <= 3) obj.positions.push_back(f);
            }
            if (w.size() == 7)
                notes.add("obj vertex colours", label, line, "vertex colours ignored: phongref's colours come from materials",
                          "groups", group_name());
        } else if (key == "vn") {
            if (w.size() != 4) fail(place, "normal has " + std::to_string(w.size() - 1) + " numbers, expected 3");
            Vec3d n;
            for (int k = 0; k < 3; ++k) n[k] = coordinate(w[size_t(k) + 1], place, "normal component");
            if (!(length(n) > 0)) fail(place, "normal is zero-length");
            for (int k = 0; k < 3; ++k) obj.normals.push_back(float(n[k]));
        } else if (key == "vt") {
            ++obj.texcoords;  // only counted, for index checks: without textures they carry nothing
        } else if (key == "f" || key == "fo") {
            if (w.size() < 4) fail(place, "face has " + std::to_string(w.size() - 1) + " corners, needs at least 3");
            auto [it, inserted] = part_of.try_emplace({group, material}, obj.parts.size());
            if (inserted) obj.parts.push_back({group, material, usemtl_line, {}});
            Face f{obj.corners.size(), w.size() - 1, line, it->second, smoothing};
            for (size_t k = 1; k < w.size(); ++k) obj.corners.push_back(corner(w[k], obj, place));
            obj.parts[f.part].faces.push_back(obj.faces.size());
            obj.faces.push_back(f);
        } else if (key == "o" || key == "g") {
            // The whole rest of the line is the name ("g a b" names one group "a b": a face
            // cannot belong to two objects).
            group = std::string(rest);
        } else if (key == "usemtl") {
            if (rest.empty()) fail(place, "usemtl without a material name");
            material = std::string(rest);
            usemtl_line = line;
        } else if (key == "mtllib") {
            if (rest.empty()) fail(place, "mtllib without a file name");
            // Several names separated by blanks, unless the whole rest names a file (a name with spaces).
            std::vector<std::string_view> names;
            std::error_code ec;
            if (w.size() > 2 && fs::exists(folder / std::string(rest), ec)) names = {rest};
            else names.assign(w.begin() + 1, w.end());
            for (std::string_view n : names) {
                fs::path p = inside_file(folder, n, options.allow_outside, place, "mtllib");
                obj.mtl_files.push_back({p, p.string()});
            }
        } else if (key == "s") {
            if (rest == "off" || rest == "0") smoothing = 0;
            else if (rest == "on") smoothing = 1;
            else {
                double g = number(rest, place, "smoothing group");
                if (g != std::floor(g) || g < 0) fail(place, "smoothing group " + in_quotes(rest) + " is not off or an integer >= 0");
                smoothing = int(std::min(g, 1e9));
            }
        } else if (key == "l" || key == "p") {
            notes.add("obj " + std::string(key), label, line,
                      std::string(key == "l" ? "line" : "point") + " elements ('" + std::string(key) +
                          "') left out: phongref draws only faces",
                      "groups", group_name());
        } else if (is_free_form_statement(key)) {
            notes.add("obj free-form " + std::string(key), label, line,
                      "free-form geometry statement " + in_quotes(key) + " ignored: phongref reads polygons only");
        } else {
            notes.add("obj unknown " + std::string(key), label, line, "unsupported OBJ statement " + in_quotes(key) + " ignored");
        }
    });

    // Positive indices may point forward, so they are checked once the whole file is read.
    const size_t nv = obj.positions.size() / 3, nn = obj.normals.size() / 3;
    for (const Face& f : obj.faces)
        for (size_t k = 0; k < f.count; ++k) {
            const Corner& c = obj.corners[f.first + k];
            auto check = [&](int64_t idx, size_t count, const char* what, const char* plural) {
                if (idx >= int64_t(count))
                    fail(at(label, f.line), std::string(what) + " index " + std::to_string(idx + 1) + " out of range (file has " +
                                                std::to_string(count) + " " + plural + ")");
            };
            check(c.v, nv, "vertex", "vertices");
            check(c.t, obj.texcoords, "texture coordinate", "texture coordinates");
            check(c.n, nn, "normal", "normals");
        }
    if (obj.faces.empty()) fail(label, "has no faces (phongref draws faces only)");
    return obj;
}

Vec3d position(const ObjFile& obj, int64_t v) {
    const float* p = &obj.positions[3 * size_t(v)];
    return {p[0], p[1], p[2]};
}

// One polygon's corners (positions p) as p.size() - 2 triangles of corner numbers, counter-
// clockwise as the polygon winds. A convex polygon becomes the fan from its first corner; quads
// are cut along the shorter diagonal, as tinyobjloader cuts them for `obj` objects in native
// scenes, unless only the other diagonal lies inside; larger polygons are ear-clipped in their
// mean plane, so concave ones are cut inside.
struct Cut {
    bool non_planar = false;
    bool fanned = false;  // too many corners for ear clipping
};
Cut triangulate(const std::vector<Vec3d>& p, std::vector<std::array<uint32_t, 3>>& out) {
    const size_t n = p.size();
    if (n == 3) {
        out.push_back({0, 1, 2});
        return {};
    }
    Vec3d c{0, 0, 0};
    for (const Vec3d& q : p) c += q;
    c = c / double(n);
    Vec3d normal{0, 0, 0};  // Newell's: twice the area vector, for any simple polygon
    for (size_t i = 0; i < n; ++i) normal += cross(p[i] - c, p[(i + 1) % n] - c);
    const double area2 = length(normal);
    auto fan = [&](const std::vector<uint32_t>& corners) {
        for (size_t j = 1; j + 1 < corners.size(); ++j) out.push_back({corners[0], corners[j], corners[j + 1]});
    };
    std::vector<uint32_t> all(n);
    for (size_t i = 0; i < n; ++i) all[i] = uint32_t(i);
    if (!(area2 > 0) || !std::isfinite(area2)) {
        fan(all);  // no plane to work in; every triangle is degenerate anyway
        return {};
    }
    const Vec3d axis = normal / area2;
    double off_plane = 0, radius = 0;
    for (const Vec3d& q : p) {
        off_plane = std::max(off_plane, std::abs(dot(q - c, axis)));
        radius = std::max(radius, length(q - c));
    }
    const bool non_planar = off_plane > kNonPlanarShare * radius;
    if (n > kMaxEarClipCorners) {
        fan(all);
        return {non_planar, true};
    }
    auto positive = [&](uint32_t a, uint32_t b, uint32_t d) { return dot(cross(p[b] - p[a], p[d] - p[a]), normal) > 0; };

    if (n == 4) {
        // The diagonal test in float, as tinyobjloader makes it, so both readers cut alike.
        auto sq = [&](int a, int b) {
            float dx = float(p[b].x) - float(p[a].x), dy = float(p[b].y) - float(p[a].y), dz = float(p[b].z) - float(p[a].z);
            return dx * dx + dy * dy + dz * dz;
        };
        const std::array<std::array<uint32_t, 3>, 2> cut02 = {{{0, 1, 2}, {0, 2, 3}}}, cut13 = {{{0, 1, 3}, {1, 2, 3}}};
        auto inside = [&](const auto& cut) { return positive(cut[0][0], cut[0][1], cut[0][2]) && positive(cut[1][0], cut[1][1], cut[1][2]); };
        const auto& first = sq(0, 2) < sq(1, 3) ? cut02 : cut13;
        const auto& second = &first == &cut02 ? cut13 : cut02;
        const auto& cut = !inside(first) && inside(second) ? second : first;
        out.push_back(cut[0]);
        out.push_back(cut[1]);
        return {non_planar, false};
    }

    // Ear clipping in the projection along the normal's largest component, oriented so that the
    // polygon winds counter-clockwise there.
    int k = 0;
    for (int i = 1; i < 3; ++i)
        if (std::abs(normal[i]) > std::abs(normal[k])) k = i;
    const int a = (k + 1) % 3, b = (k + 2) % 3;
    const double sign = normal[k] > 0 ? 1 : -1;
    auto orient = [&](uint32_t u, uint32_t v, uint32_t w) {
        return sign * ((p[v][a] - p[u][a]) * (p[w][b] - p[u][b]) - (p[v][b] - p[u][b]) * (p[w][a] - p[u][a]));
    };
    std::vector<uint32_t> rest = all;
    size_t start = 1;  // trying corner 1 first makes a convex polygon the fan from corner 0
    while (rest.size() > 3) {
        const size_t m = rest.size();
        bool clipped = false;
        for (size_t step = 0; step < m && !clipped; ++step) {
            const size_t i = (start + step) % m;
            const uint32_t u = rest[(i + m - 1) % m], v = rest[i], w = rest[(i + 1) % m];
            if (!(orient(u, v, w) > 0)) continue;
            bool ear = true;
            for (uint32_t r : rest) {
                if (r == u || r == v || r == w) continue;
                if (p[r][a] == p[u][a] && p[r][b] == p[u][b]) continue;  // a repeated corner is no obstacle
                if (p[r][a] == p[w][a] && p[r][b] == p[w][b]) continue;
                if (orient(u, v, r) >= 0 && orient(v, w, r) >= 0 && orient(w, u, r) >= 0) {
                    ear = false;
                    break;
                }
            }
            if (!ear) continue;
            out.push_back({u, v, w});
            rest.erase(rest.begin() + std::ptrdiff_t(i));
            start = i % rest.size();
            clipped = true;
        }
        if (!clipped) {
            fan(rest);  // self-intersecting: no ear left; keep the corners' count of triangles
            return {non_planar, false};
        }
    }
    out.push_back({rest[0], rest[1], rest[2]});
    return {non_planar, false};
}

// A file normal as the mesh keeps it: as written when it is unit to float precision (see
// kUnitLengthTolerance), else divided by its length.
Vec3d mesh_normal(const ObjFile& obj, int64_t n) {
    const float* q = &obj.normals[3 * size_t(n)];
    Vec3d v{q[0], q[1], q[2]};
    double len = length(v);
    return std::abs(len - 1) <= kUnitLengthTolerance ? v : v / len;
}

struct BuiltPart {
    std::string name;
    TriangleMesh mesh;
};

// Turns each part into a mesh: its polygons triangulated, its corners merged into vertices by
// (position, normal) and numbered in the file's order of those, so that a mesh the exporter wrote
// (one v and vn line per vertex) reads back with the very same numbering.
std::vector<BuiltPart> build_parts(const ObjFile& obj, const std::string& label, const std::string& stem, Notes& notes) {
    // Names: the group's, or "<group>/<material>" when a group uses several materials; faces
    // before any o/g take the file's stem; repeats get ".2", ".3", ...
    std::map<std::string, size_t> parts_of_group;
    for (const Part& p : obj.parts) ++parts_of_group[p.group];
    std::set<std::string> used;
    std::vector<BuiltPart> out;
    for (const Part& part : obj.parts) {
        const std::string group = part.group.empty() ? stem : part.group;
        std::string name = parts_of_group[part.group] > 1
                               ? group + "/" + (part.material.empty() ? std::string(kObjDefaultMaterial) : part.material)
                               : group;
        const std::string base = name;
        for (int i = 2; used.count(name); ++i) name = base + "." + std::to_string(i);
        used.insert(name);

        bool use_normals = true, mixed_smoothing = false;
        std::set<int> smoothing;
        for (size_t fi : part.faces) {
            const Face& f = obj.faces[fi];
            for (size_t k = 0; k < f.count; ++k)
                if (obj.corners[f.first + k].n < 0) use_normals = false;
            if (f.smoothing >= 0) smoothing.insert(f.smoothing);
        }
        // Without file normals every face is smoothed with its neighbours; smoothing groups that
        // ask for anything else (off, or several groups) are not honoured.
        if (!use_normals && !smoothing.empty() && (smoothing.count(0) || smoothing.size() > 1)) mixed_smoothing = true;
        if (mixed_smoothing)
            notes.add("obj smoothing", label, 0,
                      "smoothing groups ignored: faces without normals in the file get smooth normals over their whole object",
                      "objects", name);

        auto key_of = [&](const Corner& c) {
            return (uint64_t(c.v) << 32) | (use_normals ? uint64_t(uint32_t(c.n)) : uint64_t(0xffffffffu));
        };
        std::vector<uint64_t> keys;
        for (size_t fi : part.faces) {
            const Face& f = obj.faces[fi];
            for (size_t k = 0; k < f.count; ++k) keys.push_back(key_of(obj.corners[f.first + k]));
        }
        std::sort(keys.begin(), keys.end());
        keys.erase(std::unique(keys.begin(), keys.end()), keys.end());

        TriangleMesh mesh;
        mesh.positions.reserve(keys.size());
        for (uint64_t key : keys) {
            mesh.positions.push_back(position(obj, int64_t(key >> 32)));
            if (use_normals) mesh.normals.push_back(mesh_normal(obj, int64_t(key & 0xffffffffu)));
        }
        std::vector<Vec3d> polygon;
        std::vector<uint32_t> vertex;
        std::vector<std::array<uint32_t, 3>> local;
        for (size_t fi : part.faces) {
            const Face& f = obj.faces[fi];
            polygon.clear();
            vertex.clear();
            local.clear();
            for (size_t k = 0; k < f.count; ++k) {
                const Corner& c = obj.corners[f.first + k];
                polygon.push_back(position(obj, c.v));
                vertex.push_back(uint32_t(std::lower_bound(keys.begin(), keys.end(), key_of(c)) - keys.begin()));
            }
            const Cut cut = triangulate(polygon, local);
            if (cut.non_planar)
                notes.add("obj non-planar", label, f.line,
                          "non-planar polygon triangulated (its surface between the corners is not defined)", "objects",
                          name);
            if (cut.fanned)
                notes.add("obj fanned", label, f.line,
                          "polygon of more than " + std::to_string(kMaxEarClipCorners) +
                              " corners cut as a fan from its first corner (right only if it is convex)",
                          "objects", name);
            for (const auto& t : local) mesh.triangles.push_back({vertex[t[0]], vertex[t[1]], vertex[t[2]]});
        }
        out.push_back({name, std::move(mesh)});
    }
    return out;
}

// ---- the scene around the geometry ----

// Without a sidecar: 512x512, a perspective camera on the +Z side of the bounding box's centre
// that frames its bounding sphere, a white headlight at the eye, no ambient (docs/convert.md).
void default_settings(Scene& s, const std::vector<BuiltPart>& parts, const std::string& label) {
    Vec3d lo{HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi{-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (const BuiltPart& p : parts)
        for (const Vec3d& q : p.mesh.positions)
            for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], q[k]), hi[k] = std::max(hi[k], q[k]);
    const Vec3d centre = (lo + hi) * 0.5;
    double radius = length(hi - lo) * 0.5;
    if (!(radius > 0)) radius = 1;  // a single point: any distance frames it
    const double half_fov = kObjDefaultFovY / 2 * std::numbers::pi / 180;
    // The sphere's tangent cone from the eye has half-angle asin(r / d): d = r / sin(fov / 2)
    // puts the sphere's outline on the image's top and bottom edges (the image is square).
    const double distance = radius / std::sin(half_fov);
    Camera& cam = s.camera;
    cam.width = cam.height = kObjDefaultImageSide;
    cam.eye = centre + Vec3d{0, 0, distance};
    if (!(std::abs(cam.eye.z) <= kMaxMagnitude))
        fail(label, "the default camera framing this geometry would stand beyond the supported magnitude 1e12; "
                    "give a sidecar with a camera");
    cam.target = centre;
    cam.up = {0, 1, 0};
    cam.projection = PerspectiveCamera{kObjDefaultFovY};
    // Every vertex lies within [distance - radius, distance + radius] of the eye along the view
    // axis; halving and doubling that keeps clipping away from the geometry.
    cam.near = (distance - radius) / 2;
    cam.far = (distance + radius) * 2;
    s.ambient = {0, 0, 0};
    s.shading = ShadingMode::phong;
    s.two_sided = true;
    Light headlight;
    headlight.name = "headlight";
    headlight.kind = PointLight{cam.eye, {}};
    headlight.colours = LightColours{{0, 0, 0}, {1, 1, 1}, {1, 1, 1}};
    s.lights = {headlight};
}

// The sidecar through the native loader, with one change: a direction (camera up, a light's
// direction) that is unit to within a few ulps is kept as written. The loader divides every
// direction by its length, and for about a third of unit vectors the computed length is not
// exactly 1, so the division moves them by an ulp: an exported camera or light would not come
// back as it was. File normals are kept as written for the same reason (kUnitLengthTolerance).
Scene read_sidecar(const std::string& file, const ImportOptions& options) {
    const std::string text = read_file(file, file);
    const fs::path dir = fs::path(file).parent_path();
    auto loaded = load_scene_text(text, file, dir.empty() ? "." : dir.string(), {.allow_outside = options.allow_outside});
    if (!loaded) throw ImportFailure{loaded.error().message};
    Scene s = std::move(*loaded);
    nlohmann::json root;
    try {
        root = nlohmann::json::parse(text);  // valid: the loader has just read it
    } catch (const nlohmann::json::exception&) {
        return s;
    }
    auto as_written = [](const nlohmann::json* j, Vec3d& direction) {
        if (!j || !j->is_array() || j->size() != 3) return;
        const Vec3d v{(*j)[0].get<double>(), (*j)[1].get<double>(), (*j)[2].get<double>()};
        if (std::abs(length(v) - 1) <= kUnitDirectionTolerance) direction = v;
    };
    auto member = [](const nlohmann::json& j, const char* key) -> const nlohmann::json* {
        auto it = j.find(key);
        return it == j.end() ? nullptr : &*it;
    };
    as_written(member(root.at("camera"), "up"), s.camera.up);
    if (const nlohmann::json* lights = member(root, "lights"))
        for (size_t i = 0; i < s.lights.size(); ++i) {
            const nlohmann::json* d = member(lights->at(i), "direction");
            if (auto* l = std::get_if<DirectionalLight>(&s.lights[i].kind)) as_written(d, l->direction);
            else if (auto* l = std::get_if<SpotLight>(&s.lights[i].kind)) as_written(d, l->direction);
        }
    return s;
}

Material default_material() {
    Material m;
    m.name = kObjDefaultMaterial;
    m.ka = m.kd = Rgbd{0.8, 0.8, 0.8};
    return m;
}

ImportedScene import(const std::string& obj_path, const ImportOptions& options) {
    Notes notes(obj_path, options.strict);
    const fs::path path(obj_path);
    const fs::path folder = path.parent_path().empty() ? fs::path(".") : path.parent_path();
    const std::string stem = path.stem().string();
    const std::string text = read_file(path, obj_path);
    const ObjFile obj = read_obj(obj_path, text, folder, options, notes, stem);

    std::vector<MtlMaterial> mtl;
    std::map<std::string, size_t> mtl_index;
    for (const auto& [file, label] : obj.mtl_files) read_mtl(file, label, notes, mtl, mtl_index);

    // The sidecar: the one asked for, else <stem>.scene.json beside the OBJ if there is one.
    std::optional<Scene> sidecar;
    std::string sidecar_file = options.sidecar;
    if (sidecar_file.empty()) {
        std::error_code ec;
        const fs::path beside = obj_sidecar_path(obj_path);
        if (fs::exists(beside, ec))
            sidecar_file = inside_file(folder, beside.filename().string(), options.allow_outside, obj_path, "sidecar").string();
    }
    if (!sidecar_file.empty()) sidecar = read_sidecar(sidecar_file, options);

    // Every material of the MTL and of the sidecar, by name (phongref indexes them in name
    // order); the MTL's statements over the sidecar's fields.
    std::map<std::string, Material> materials;
    if (sidecar)
        for (const Material& m : sidecar->materials) materials[m.name] = m;
    for (const MtlMaterial& m : mtl) {
        Material base;
        base.name = m.name;
        if (auto it = materials.find(m.name); it != materials.end()) base = it->second;
        materials[m.name] = apply_mtl(base, m, notes);
    }
    for (const Part& p : obj.parts) {
        if (p.material.empty()) {
            materials.try_emplace(kObjDefaultMaterial, default_material());
        } else if (!materials.count(p.material)) {
            std::string where;
            for (const auto& file : obj.mtl_files) where += (where.empty() ? "not in '" : ", '") + file.second + "'";
            if (where.empty()) where = "the OBJ names no mtllib";
            if (sidecar) where += " nor in the sidecar '" + sidecar_file + "'";
            fail(at(obj_path, p.usemtl_line), "usemtl " + in_quotes(p.material) + ": no such material (" + where + ")");
        }
    }

    std::vector<BuiltPart> parts = build_parts(obj, obj_path, stem, notes);

    ImportedScene result;
    Scene& s = result.scene;
    if (sidecar) {
        s = *sidecar;
    } else {
        default_settings(s, parts, obj_path);
    }
    s.materials.clear();
    std::map<std::string, int> index;
    for (const auto& [name, m] : materials) {
        index[name] = int(s.materials.size());
        s.materials.push_back(m);
    }
    // Where each part came from, for the native loader's rules applied after import
    // (check_imported_scene in import_scene.cpp).
    auto source_of = [&](const std::string& native, const std::string& place) { result.places.emplace_back(native, place); };
    const std::string settings = sidecar ? sidecar_file : obj_path + " (the defaults without a sidecar, docs/convert.md)";
    for (const char* key : {"/image", "/camera", "/ambient", "/lights", "/description", "/crossval"})
        source_of(key, sidecar ? settings + ": " + key : settings);
    // An MTL's statements override the sidecar's: its place comes first, and the first of equal prefixes wins.
    for (const MtlMaterial& m : mtl) source_of("/materials/" + pointer_token(m.name), at(m.file, m.line));
    for (const auto& [name, m] : materials) source_of("/materials/" + pointer_token(name), sidecar_file.empty() ? obj_path : sidecar_file + ": /materials/" + pointer_token(name));
    s.objects.clear();
    for (size_t i = 0; i < parts.size(); ++i) {
        const Part& part = obj.parts[i];
        source_of("/objects/" + std::to_string(i), part.faces.empty() ? obj_path : at(obj_path, obj.faces[part.faces.front()].line));
        Object o;
        o.name = parts[i].name;
        const std::string& mat = obj.parts[i].material.empty() ? std::string(kObjDefaultMaterial) : obj.parts[i].material;
        o.material = index.at(mat);
        o.shape = std::move(parts[i].mesh);
        s.objects.push_back(std::move(o));
    }
    // The sidecar's own objects (a ground plane, say) come after the OBJ's.
    if (sidecar)
        for (size_t i = 0; i < sidecar->objects.size(); ++i) {
            Object o = sidecar->objects[i];
            source_of("/objects/" + std::to_string(s.objects.size()), sidecar_file + ": /objects/" + std::to_string(i));
            o.material = index.at(sidecar->materials[size_t(o.material)].name);
            s.objects.push_back(std::move(o));
        }

    notes.append_to(result.warnings);
    if (!sidecar)
        result.warnings.push_back("no sidecar ('" + obj_sidecar_path(obj_path) +
                                  "' does not exist): defaults used: 512x512, a perspective camera (fov_y 45) framing "
                                  "the bounding box from +Z, one white headlight, no ambient, Blinn-Phong "
                                  "(docs/convert.md)");
    return result;
}

}  // namespace

std::string obj_sidecar_path(const std::string& obj_path) {
    const fs::path p(obj_path);
    return (p.parent_path() / (p.stem().string() + ".scene.json")).string();
}

Expected<ImportedScene> import_obj_scene(const std::string& obj_path, const ImportOptions& options) {
    try {
        return import(obj_path, options);
    } catch (const ImportFailure& f) {
        return Error{f.message};
    }
}

}  // namespace phongref
