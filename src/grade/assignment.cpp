#include "grade/assignment.h"

#include "scene/tessellate.h"

#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "scene/import_scene.h"
#include "base/read_file.h"

namespace phongref {

namespace fs = std::filesystem;
using json = nlohmann::json;

const char* criterion_name(CriterionKind kind) {
    switch (kind) {
        case CriterionKind::overall: return "overall";
        case CriterionKind::falloff: return "falloff";
        case CriterionKind::highlight_position: return "highlight-position";
        case CriterionKind::highlight_size: return "highlight-size";
        case CriterionKind::ambient: return "ambient";
        case CriterionKind::attenuation: return "attenuation";
        case CriterionKind::specular_model: return "specular-model";
        case CriterionKind::term_colours: return "term-colours";
        case CriterionKind::outliers: return "outliers";
    }
    return "?";
}

std::optional<CriterionKind> parse_criterion(const std::string& name) {
    for (CriterionKind k : kAllCriteria)
        if (name == criterion_name(k)) return k;
    return std::nullopt;
}

// docs/grading.md, "Tolerances", says where each value comes from.
double default_tolerance(CriterionKind kind) {
    switch (kind) {
        case CriterionKind::overall: return 0.01;             // share of compared pixels outside the band
        case CriterionKind::falloff: return 0.1;              // |exponent - 1|
        case CriterionKind::highlight_position: return 1.5;   // px
        case CriterionKind::highlight_size: return 0.15;      // |FWHM / FWHM_ref - 1|
        case CriterionKind::ambient: return 0.1;              // relative, plus one quantisation step
        case CriterionKind::attenuation: return 0.3;          // share of the slope a missing attenuation gives
        case CriterionKind::specular_model: return 0.5;       // share of the way to the other model
        case CriterionKind::term_colours: return 0.1;         // relative, per channel
        case CriterionKind::outliers: return 4;               // band widths outside the band a pixel must lie to count as gross
    }
    return 0;
}

const char* problem_name(ImageProblem problem) {
    switch (problem) {
        case ImageProblem::missing: return "missing";
        case ImageProblem::unreadable: return "unreadable";
        case ImageProblem::too_large: return "too-large";
        case ImageProblem::wrong_size: return "wrong-size";
        case ImageProblem::channels: return "channels";
        case ImageProblem::alpha: return "alpha";
        case ImageProblem::depth: return "depth";
        case ImageProblem::nonfinite: return "nonfinite";
        case ImageProblem::outside: return "outside";
    }
    return "?";
}

double Assignment::total_points() const {
    double t = 0;
    for (const Criterion& c : rubric) t += c.points;
    return t * double(scenes.size());
}

namespace {

// TOML's tables, arrays, strings, numbers and booleans as JSON, so one reader checks both.
Expected<json> toml_to_json(const toml::node& node, const std::string& where) {
    if (const auto* t = node.as_table()) {
        json j = json::object();
        for (const auto& [key, value] : *t) {
            auto v = toml_to_json(value, where + "." + std::string(key.str()));
            if (!v) return v;
            j[std::string(key.str())] = std::move(*v);
        }
        return j;
    }
    if (const auto* a = node.as_array()) {
        json j = json::array();
        for (size_t i = 0; i < a->size(); ++i) {
            auto v = toml_to_json(*a->get(i), where + "[" + std::to_string(i) + "]");
            if (!v) return v;
            j.push_back(std::move(*v));
        }
        return j;
    }
    if (auto s = node.value_exact<std::string>()) return json(*s);
    if (auto i = node.value_exact<int64_t>()) return json(*i);
    if (auto d = node.value_exact<double>()) return json(*d);
    if (auto b = node.value_exact<bool>()) return json(*b);
    return Error{where + ": dates and times are not part of an assignment"};
}

// nlohmann's own tree builder, and the first key repeated within one object: json::parse keeps
// the last of two equal keys without a word, so `points` given twice would silently grade with
// the second. As the scene loader does (load_scene.cpp, TreeSax), the repeat is found while
// parsing; TOML (toml++) refuses a repeated key itself. An assignment is small (at most
// kMaxAssignmentBytes), so a set of keys per open object is cheap.
class RepeatFindingSax {
public:
    explicit RepeatFindingSax(json& root) : dom_(root) {}
    std::string repeated_pointer, repeated_key;  // empty: no key repeated

    bool null() { return member(), dom_.null(); }
    bool boolean(bool v) { return member(), dom_.boolean(v); }
    bool number_integer(json::number_integer_t v) { return member(), dom_.number_integer(v); }
    bool number_unsigned(json::number_unsigned_t v) { return member(), dom_.number_unsigned(v); }
    bool number_float(json::number_float_t v, const std::string& s) { return member(), dom_.number_float(v, s); }
    bool string(std::string& v) { return member(), dom_.string(v); }
    bool binary(json::binary_t& v) { return member(), dom_.binary(v); }
    bool start_object(std::size_t n) {
        member();
        open_.push_back({});
        return dom_.start_object(n);
    }
    bool key(std::string& k) {
        Level& l = open_.back();
        l.token = k;
        if (!l.keys.insert(k).second && repeated_pointer.empty()) {
            repeated_pointer = pointer();
            repeated_key = k;
        }
        return dom_.key(k);
    }
    bool end_object() { return open_.pop_back(), dom_.end_object(); }
    bool start_array(std::size_t n) {
        member();
        Level array;
        array.array = true;
        open_.push_back(std::move(array));
        return dom_.start_array(n);
    }
    bool end_array() { return open_.pop_back(), dom_.end_array(); }
    template <class Exception>
    bool parse_error(std::size_t at, const std::string& token, const Exception& ex) {
        return dom_.parse_error(at, token, ex);  // throws, as json::parse does
    }

private:
    struct Level {
        bool array = false;
        long index = -1;              // arrays: the element being read
        std::string token;            // objects: the latest key
        std::set<std::string> keys;   // objects: every key so far
    };
    // A value begins: in an array, it is the next element.
    void member() {
        if (!open_.empty() && open_.back().array) open_.back().token = std::to_string(++open_.back().index);
    }
    // RFC 6901: the path of the member being read, with ~ and / escaped as ~0 and ~1.
    std::string pointer() const {
        std::string p;
        for (const Level& l : open_) {
            p += '/';
            for (char c : l.token) p += c == '~' ? std::string("~0") : c == '/' ? std::string("~1") : std::string(1, c);
        }
        return p;
    }
    nlohmann::detail::json_sax_dom_parser<json> dom_;
    std::vector<Level> open_;
};

struct Reader {
    std::string file;
    Error error(const std::string& place, const std::string& cause) const {
        return Error{file + ": " + place + ": " + cause};
    }
};

// Every key of `j` is one of `allowed`: a misspelt key would otherwise be ignored silently.
std::optional<Error> only_keys(const Reader& r, const json& j, const std::string& place,
                               std::initializer_list<const char*> allowed) {
    for (const auto& [key, value] : j.items()) {
        bool known = false;
        for (const char* a : allowed) known = known || key == a;
        if (!known) return r.error(place.empty() ? key : place + "." + key, "unknown key");
    }
    return std::nullopt;
}

Expected<double> positive_number(const Reader& r, const json& j, const std::string& place, bool zero_ok) {
    if (!j.is_number()) return r.error(place, "expected a number");
    const double v = j.get<double>();
    if (!std::isfinite(v) || v < 0 || (!zero_ok && v == 0) || v > 1e9)
        return r.error(place, zero_ok ? "expected a number in [0, 1e9]" : "expected a number in (0, 1e9]");
    return v;
}

Expected<std::string> string_at(const Reader& r, const json& j, const std::string& place) {
    if (!j.is_string()) return r.error(place, "expected a string");
    return j.get<std::string>();
}

// A name that is safe as a file name, a CSV column and an HTML id: letters, digits, - _ .
bool is_plain_name(const std::string& s) {
    if (s.empty() || s.size() > 64 || s[0] == '.') return false;
    for (unsigned char c : s)
        if (!(std::isalnum(c) || c == '-' || c == '_' || c == '.')) return false;
    return true;
}

// The scene with every sphere drawn as the icosphere of the nearest triangle count; none when the
// scene has no sphere.
std::optional<Scene> with_icospheres(const Scene& scene) {
    Scene out = scene;
    bool any = false;
    for (Object& o : out.objects)
        if (const auto* sphere = std::get_if<Sphere>(&o.shape)) {
            const Sphere s = *sphere;
            o.shape = icosphere(s, icosphere_level_matching(s));
            any = true;
        }
    if (!any) return std::nullopt;
    return out;
}

// Title, encoding and image size; the size is checked against the limits before any scene loads.
std::optional<Error> read_settings(const Reader& r, const json& j, Assignment& a) {
    if (j.contains("title")) {
        auto t = string_at(r, j["title"], "title");
        if (!t) return t.error();
        a.title = *t;
    }
    if (j.contains("encoding")) {
        auto e = string_at(r, j["encoding"], "encoding");
        if (!e) return e.error();
        if (*e == "srgb-png") a.encoding = Encoding::srgb_png;
        else if (*e == "linear-exr") a.encoding = Encoding::linear_exr;
        else return r.error("encoding", "expected \"srgb-png\" or \"linear-exr\", not \"" + *e + "\"");
    }
    for (const char* key : {"width", "height"}) {
        if (!j.contains(key)) continue;
        const json& v = j[key];
        if (!v.is_number_integer() || v.get<int64_t>() < 1 || v.get<int64_t>() > kMaxImageSide)
            return r.error(key, "expected a whole number from 1 to " + std::to_string(kMaxImageSide));
        (std::string(key) == "width" ? a.width : a.height) = int(v.get<int64_t>());
    }
    if (int64_t(a.width) * a.height > kMaxImagePixels) return r.error("width", "the image is too large");
    return std::nullopt;
}

// submit = "images" | "shaders", and [shaders] with the two file names (only with "shaders").
std::optional<Error> read_submit(const Reader& r, const json& j, Assignment& a) {
    if (j.contains("submit")) {
        auto s = string_at(r, j["submit"], "submit");
        if (!s) return s.error();
        if (*s == "images") a.submit = Submit::images;
        else if (*s == "shaders") a.submit = Submit::shaders;
        else return r.error("submit", "expected \"images\" or \"shaders\", not " + quote_input(*s));
    }
    if (!j.contains("shaders")) {
        if (a.submit == Submit::shaders) return r.error("shaders", "missing: submit = \"shaders\" needs [shaders] with vertex and fragment");
        return std::nullopt;
    }
    if (a.submit != Submit::shaders) return r.error("shaders", "only with submit = \"shaders\"");
    const json& s = j["shaders"];
    if (!s.is_object()) return r.error("shaders", "expected a table with vertex and fragment");
    if (auto e = only_keys(r, s, "shaders", {"vertex", "fragment"})) return *e;
    for (const char* key : {"vertex", "fragment"}) {
        const std::string place = std::string("shaders.") + key;
        if (!s.contains(key)) return r.error(place, "missing");
        auto name = string_at(r, s[key], place);
        if (!name) return name.error();
        if (!is_plain_name(*name))
            return r.error(place, "expected a plain file name (letters, digits, - _ .), not " + quote_input(*name));
        (std::string(key) == "vertex" ? a.shaders.vertex : a.shaders.fragment) = *name;
    }
    if (a.shaders.vertex == a.shaders.fragment) return r.error("shaders.fragment", "the same file as shaders.vertex");
    return std::nullopt;
}

// The meshes a student may draw each sphere with: its UV tessellation as the scene states it,
// and optionally the icosphere of the nearest triangle count (docs/grading.md). true: icospheres too.
Expected<bool> read_sphere_meshes(const Reader& r, const json& j) {
    bool icospheres = false;
    if (j.contains("sphere-meshes")) {
        const json& m = j["sphere-meshes"];
        if (!m.is_array() || m.empty() || m.size() > 2)
            return r.error("sphere-meshes", "expected [\"uv\"] or [\"uv\", \"icosphere\"]");
        bool uv = false;
        for (size_t i = 0; i < m.size(); ++i) {
            auto v = string_at(r, m[i], "sphere-meshes[" + std::to_string(i) + "]");
            if (!v) return v.error();
            if (*v == "uv") uv = true;
            else if (*v == "icosphere") icospheres = true;
            else return r.error("sphere-meshes[" + std::to_string(i) + "]", "expected \"uv\" or \"icosphere\", not \"" + *v + "\"");
        }
        // The reference is phongref's render of the scene as stated, which draws UV spheres.
        if (!uv) return r.error("sphere-meshes", "the list must hold \"uv\", the tessellation the scene states");
    }
    return icospheres;
}

// One entry of `scenes`: its names checked (plain, unique in NAMES and IMAGES), its scene loaded
// and set to the assignment's size, with the icosphere alternative when asked for.
Expected<AssignmentScene> read_scene(const Reader& r, const json& s, const std::string& place, const Assignment& a,
                                     bool icospheres, const fs::path& folder, const ImportOptions& options,
                                     std::set<std::string>& names, std::set<std::string>& images) {
    if (!s.is_object()) return r.error(place, "expected a table with file and image");
    if (auto e = only_keys(r, s, place, {"name", "file", "image"})) return *e;
    if (!s.contains("file")) return r.error(place + ".file", "missing");
    if (!s.contains("image")) return r.error(place + ".image", "missing");
    AssignmentScene scene;
    auto file = string_at(r, s["file"], place + ".file");
    if (!file) return file.error();
    auto image = string_at(r, s["image"], place + ".image");
    if (!image) return image.error();
    scene.image = *image;
    if (!is_plain_name(scene.image))
        return r.error(place + ".image", "expected a plain file name (letters, digits, - _ .), not \"" + scene.image + "\"");
    const std::string ext = fs::path(scene.image).extension().string();
    if (ext != ".png" && ext != ".exr") return r.error(place + ".image", "expected a .png or .exr file name");
    scene.name = fs::path(scene.image).stem().string();
    if (s.contains("name")) {
        auto n = string_at(r, s["name"], place + ".name");
        if (!n) return n.error();
        scene.name = *n;
    }
    if (!is_plain_name(scene.name))
        return r.error(place + ".name", "expected a plain name (letters, digits, - _ .), not \"" + scene.name + "\"");
    if (!names.insert(scene.name).second) return r.error(place + ".name", "scene name \"" + scene.name + "\" used twice");
    if (!images.insert(scene.image).second) return r.error(place + ".image", "image \"" + scene.image + "\" used twice");
    fs::path p = *file;
    if (p.is_relative()) p = folder / p;
    scene.file = p.lexically_normal().string();
    auto loaded = import_scene(scene.file, options);
    if (!loaded) return Error{loaded.error().message};
    scene.scene = std::move(loaded->scene);
    // Students render at the assignment's size; the scene's own is replaced (docs/grading.md).
    scene.scene.camera.width = a.width;
    scene.scene.camera.height = a.height;
    if (icospheres)
        if (auto alt = with_icospheres(scene.scene)) scene.alternatives.push_back(std::move(*alt));
    return scene;
}

std::optional<Error> read_scenes(const Reader& r, const json& j, bool icospheres, const fs::path& folder,
                                 const ImportOptions& options, Assignment& a) {
    if (!j.contains("scenes") || !j["scenes"].is_array() || j["scenes"].empty())
        return r.error("scenes", "expected a non-empty list of scenes");
    // Before any scene is loaded: 10^6 entries naming one scene file ran for minutes at 11 GB.
    if (j["scenes"].size() > kMaxAssignmentScenes)
        return r.error("scenes", std::to_string(j["scenes"].size()) + " scenes, more than the " +
                                     std::to_string(kMaxAssignmentScenes) + " an assignment may list (docs/grading.md, \"Limits\")");
    std::set<std::string> names, images;
    for (size_t i = 0; i < j["scenes"].size(); ++i) {
        auto scene = read_scene(r, j["scenes"][i], "scenes[" + std::to_string(i) + "]", a, icospheres, folder, options, names, images);
        if (!scene) return scene.error();
        a.scenes.push_back(std::move(*scene));
    }
    return std::nullopt;
}

std::optional<Error> read_rubric(const Reader& r, const json& j, Assignment& a) {
    if (!j.contains("rubric") || !j["rubric"].is_object() || j["rubric"].empty())
        return r.error("rubric", "expected a table of criteria with points");
    for (const auto& [key, value] : j["rubric"].items()) {
        const std::string place = "rubric." + key;
        auto kind = parse_criterion(key);
        if (!kind) return r.error(place, "unknown criterion (docs/grading.md lists them)");
        Criterion c{*kind, 0, default_tolerance(*kind)};
        if (value.is_number()) {
            auto p = positive_number(r, value, place, true);
            if (!p) return p.error();
            c.points = *p;
        } else if (value.is_object()) {
            if (auto e = only_keys(r, value, place, {"points", "tolerance"})) return *e;
            if (!value.contains("points")) return r.error(place + ".points", "missing");
            auto p = positive_number(r, value["points"], place + ".points", true);
            if (!p) return p.error();
            c.points = *p;
            if (value.contains("tolerance")) {
                auto t = positive_number(r, value["tolerance"], place + ".tolerance", false);
                if (!t) return t.error();
                c.tolerance = *t;
            }
        } else {
            return r.error(place, "expected points, or a table with points and tolerance");
        }
        a.rubric.push_back(c);
    }
    // Criteria in the documented order, whatever order the file lists them in.
    std::sort(a.rubric.begin(), a.rubric.end(), [](const Criterion& x, const Criterion& y) { return x.kind < y.kind; });
    return std::nullopt;
}

std::optional<Error> read_rules(const Reader& r, const json& j, Assignment& a) {
    // By default what can be read is graded and what cannot scores zero.
    for (ImageProblem p : kAllImageProblems)
        a.rules[size_t(p)] = (p == ImageProblem::alpha || p == ImageProblem::depth || p == ImageProblem::channels)
                                 ? ProblemRule::grade
                                 : ProblemRule::zero;
    if (j.contains("rules")) {
        if (!j["rules"].is_object()) return r.error("rules", "expected a table");
        for (const auto& [key, value] : j["rules"].items()) {
            const std::string place = "rules." + key;
            std::optional<ImageProblem> problem;
            for (ImageProblem p : kAllImageProblems)
                if (key == problem_name(p)) problem = p;
            if (!problem) return r.error(place, "unknown problem (docs/grading.md lists them)");
            auto v = string_at(r, value, place);
            if (!v) return v.error();
            if (*v == "zero") a.rules[size_t(*problem)] = ProblemRule::zero;
            else if (*v == "grade") a.rules[size_t(*problem)] = ProblemRule::grade;
            else return r.error(place, "expected \"zero\" or \"grade\"");
            const bool ungradable = *problem == ImageProblem::missing || *problem == ImageProblem::unreadable ||
                                    *problem == ImageProblem::too_large || *problem == ImageProblem::wrong_size ||
                                    *problem == ImageProblem::outside;
            if (ungradable && *v == "grade") return r.error(place, "such an image cannot be graded; the rule must be \"zero\"");
        }
    }
    return std::nullopt;
}

std::optional<Error> read_diagnosis(const Reader& r, const json& j, Assignment& a) {
    if (j.contains("diagnosis")) {
        const json& d = j["diagnosis"];
        if (!d.is_object()) return r.error("diagnosis", "expected a table");
        if (auto e = only_keys(r, d, "diagnosis", {"shininess_factors"})) return *e;
        if (d.contains("shininess_factors")) {
            const json& f = d["shininess_factors"];
            if (!f.is_array() || f.size() > 8) return r.error("diagnosis.shininess_factors", "expected a list of at most 8 factors");
            a.shininess_factors.clear();
            for (size_t i = 0; i < f.size(); ++i) {
                const std::string place = "diagnosis.shininess_factors[" + std::to_string(i) + "]";
                auto v = positive_number(r, f[i], place, false);
                if (!v) return v.error();
                if (*v == 1 || *v < 1e-3 || *v > 1e3) return r.error(place, "expected a factor in [1e-3, 1e3] other than 1");
                a.shininess_factors.push_back(*v);
            }
        }
    }
    return std::nullopt;
}

// One of hidden-lights, hidden-objects, hidden-models: a non-empty list of distinct names of `known`.
template <size_t N>
std::optional<Error> read_kind_list(const Reader& r, const json& j, const char* key, const char* const (&known)[N],
                                    std::vector<std::string>& out) {
    if (!j.contains(key)) return std::nullopt;
    const json& v = j[key];
    std::string names;
    for (const char* k : known) names += std::string(names.empty() ? "" : ", ") + "\"" + k + "\"";
    if (!v.is_array() || v.empty()) return r.error(key, "expected a non-empty list of " + names);
    for (size_t i = 0; i < v.size(); ++i) {
        const std::string place = std::string(key) + "[" + std::to_string(i) + "]";
        auto name = string_at(r, v[i], place);
        if (!name) return name.error();
        if (std::find(std::begin(known), std::end(known), *name) == std::end(known))
            return r.error(place, "unknown kind; expected one of " + names);
        if (std::find(out.begin(), out.end(), *name) != out.end()) return r.error(place, "listed twice");
        out.push_back(*name);
    }
    return std::nullopt;
}

// hidden-shading, hidden-sides: one name of `known` (a string, not a list: one pair computes one
// shading mode and one facing rule, and nothing in its uniforms says which a scene asks for).
template <size_t N>
std::optional<Error> read_kind_one(const Reader& r, const json& j, const char* key, const char* const (&known)[N], std::string& out) {
    if (!j.contains(key)) return std::nullopt;
    std::string names;
    for (const char* k : known) names += std::string(names.empty() ? "" : ", ") + "\"" + k + "\"";
    const json& v = j[key];
    if (!v.is_string()) return r.error(key, "expected one of " + names + " (one name: the hand-out's shaders compute one)");
    const std::string name = v.get<std::string>();
    if (std::find(std::begin(known), std::end(known), name) == std::end(known)) return r.error(key, "unknown kind; expected one of " + names);
    out = name;
    return std::nullopt;
}

// hidden-scenes = N and hidden-seed = S (shader assignments only): N generated scenes of the
// stream S (docs/shader-assignments.md, "Hidden scenes"); the seed is required with N > 0.
std::optional<Error> read_hidden(const Reader& r, const json& j, Assignment& a) {
    for (const char* key : {"hidden-scenes", "hidden-seed", "hidden-lights", "hidden-objects", "hidden-models", "hidden-shading", "hidden-sides"})
        if (j.contains(key) && a.submit != Submit::shaders) return r.error(key, "only with submit = \"shaders\"");
    if (j.contains("hidden-scenes")) {
        const json& v = j["hidden-scenes"];
        if (!v.is_number_integer() || v.get<int64_t>() < 0 || v.get<int64_t>() > int64_t(kMaxAssignmentScenes))
            return r.error("hidden-scenes", "expected a whole number from 0 to " + std::to_string(kMaxAssignmentScenes));
        a.hidden_scenes = int(v.get<int64_t>());
    }
    if (j.contains("hidden-seed")) {
        const json& v = j["hidden-seed"];
        if (!v.is_number_integer() || (!v.is_number_unsigned() && v.get<int64_t>() < 0))
            return r.error("hidden-seed", "expected a whole number of at least 0");
        a.hidden_seed = v.get<uint64_t>();
    } else if (a.hidden_scenes > 0) {
        return r.error("hidden-seed", "missing: hidden-scenes > 0 needs the staff's seed");
    }
    if (auto e = read_kind_list(r, j, "hidden-lights", kHiddenLightKinds, a.hidden_kinds.lights)) return *e;
    if (auto e = read_kind_list(r, j, "hidden-objects", kHiddenObjectKinds, a.hidden_kinds.objects)) return *e;
    if (auto e = read_kind_list(r, j, "hidden-models", kHiddenModelKinds, a.hidden_kinds.models)) return *e;
    if (auto e = read_kind_one(r, j, "hidden-shading", kHiddenShadingModes, a.hidden_kinds.shading)) return *e;
    if (auto e = read_kind_one(r, j, "hidden-sides", kHiddenSides, a.hidden_kinds.sides)) return *e;
    return std::nullopt;
}

// The stages in the file's order of concerns: settings, what is handed in, sphere meshes, scenes (which need the
// size and the meshes), rubric, rules, diagnosis. The first error ends the read.
Expected<Assignment> read_assignment(const Reader& r, const json& j, const fs::path& folder, const ImportOptions& options) {
    if (!j.is_object()) return r.error("(top)", "expected a table of settings");
    if (auto e = only_keys(r, j, "", {"title", "submit", "shaders", "hidden-scenes", "hidden-seed", "hidden-lights",
                                     "hidden-objects", "hidden-models", "hidden-shading", "hidden-sides", "encoding", "width", "height", "sphere-meshes", "scenes",
                                     "rubric", "rules", "diagnosis"}))
        return *e;
    Assignment a;
    a.path = r.file;
    if (auto e = read_settings(r, j, a)) return *e;
    if (auto e = read_submit(r, j, a)) return *e;
    if (auto e = read_hidden(r, j, a)) return *e;
    auto icospheres = read_sphere_meshes(r, j);
    if (!icospheres) return icospheres.error();
    if (auto e = read_scenes(r, j, *icospheres, folder, options, a)) return *e;
    if (auto e = read_rubric(r, j, a)) return *e;
    if (auto e = read_rules(r, j, a)) return *e;
    if (auto e = read_diagnosis(r, j, a)) return *e;
    return a;
}

}  // namespace

Assignment every_criterion_assignment(const std::string& path, int width, int height) {
    Assignment a;
    a.path = path;
    a.width = width;
    a.height = height;
    for (CriterionKind k : kAllCriteria) a.rubric.push_back({k, 1, default_tolerance(k)});
    for (ImageProblem p : kAllImageProblems) a.rules[size_t(p)] = ProblemRule::zero;
    return a;
}

Expected<Assignment> load_assignment(const std::string& path, const ImportOptions& options) {
    auto text = read_regular_file(path, kMaxAssignmentBytes);
    if (!text) return text.error();
    const Reader r{path};
    const fs::path folder = fs::path(path).parent_path();
    const std::string ext = fs::path(path).extension().string();
    json j;
    if (ext == ".toml") {
        toml::table parsed;
        try {
            parsed = toml::parse(*text, path);
        } catch (const toml::parse_error& e) {
            return Error{path + ":" + std::to_string(e.source().begin.line) + ":" +
                         std::to_string(e.source().begin.column) + ": " + one_line(std::string(e.description()))};
        }
        auto converted = toml_to_json(parsed, "(top)");
        if (!converted) return Error{path + ": " + converted.error().message};
        j = std::move(*converted);
    } else if (ext == ".json") {
        try {
            RepeatFindingSax sax(j);
            json::sax_parse(*text, &sax, json::input_format_t::json, /*strict=*/true);
            if (!sax.repeated_pointer.empty())
                return Error{path + ": " + sax.repeated_pointer + ": key " + quote_input(sax.repeated_key) +
                             " appears twice in this object (a JSON parser keeps only one of them)"};
        } catch (const json::exception& e) {
            return Error{path + ": " + one_line(e.what())};
        }
    } else {
        return Error{path + ": an assignment is a .toml or .json file"};
    }
    return read_assignment(r, j, folder, options);
}

}  // namespace phongref
