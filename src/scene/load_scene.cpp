// JSON scene loader: parses, validates every field as it goes and builds the Scene model.
// Validation failures are thrown as a private LoadFailure inside this file and turned into one
// Error at the entry points, so a scene is either complete or not returned at all.
#include "scene/load_scene.h"
#include "base/format.h"
#include "base/read_file.h"
#include "base/huge_pages.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <unordered_map>
#include <string_view>

#include <nlohmann/json.hpp>
#include <tiny_obj_loader.h>

namespace phongref {
namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

struct LoadFailure {
    std::string message;
};

// Below this sine of the angle between up and the view direction the camera's right vector
// cross(f, up) loses more than 6 of double's ~16 significant digits; call it parallel.
constexpr double kParallelSine = 1e-6;
// Largest magnitude of any number in a scene (load_scene.h says why); no difference of two
// inputs (eye - target, say) can overflow a double either.
constexpr double kMaxMagnitude = kMaxSceneMagnitude;
// Singularity test for transforms, scale-invariant via Hadamard's inequality
// |det M| <= |row0| |row1| |row2|: a ratio below 1e-12 means the 3x3 block is singular to within
// the rounding of a few chained double operations (each ~1e-16 relative).
constexpr double kSingularRatio = 1e-12;

// RFC 6901 escaping of one reference token: '~' -> "~0", '/' -> "~1".
std::string escape_token(const std::string& key) {
    std::string r;
    for (char c : key) {
        if (c == '~') r += "~0";
        else if (c == '/') r += "~1";
        else r += c;
    }
    return r;
}
std::string child(const std::string& p, const std::string& key) { return p + "/" + escape_token(key); }
std::string child(const std::string& p, size_t i) { return p + "/" + std::to_string(i); }

// Levenshtein edit distance (insertions, deletions, substitutions), two-row dynamic programme.
size_t edit_distance(const std::string& a, const std::string& b) {
    std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
    for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
    for (size_t i = 1; i <= a.size(); ++i) {
        cur[0] = i;
        for (size_t j = 1; j <= b.size(); ++j)
            cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
        std::swap(prev, cur);
    }
    return prev[b.size()];
}

// Names longer than this are not compared letter by letter: the edit distance costs
// length x length, and no typo of a name this long is worth a quadratic search (a 100k-character
// unknown name took 18.7 s).
constexpr size_t kMaxComparedName = 64;
// At most this many candidates are listed when none is close: one readable line, not every one
// of 20k material names, yet every key of the schema's largest object (a spot light's 11).
constexpr size_t kMaxListedCandidates = 12;

// ", did you mean 'x'?" when some candidate is close (distance <= max(2, length/3), so that
// typos are caught but unrelated words get the list instead) or starts with the word (an
// abbreviation such as "ortho"), else " (expected one of: ...)". Only candidates whose length
// differs from the word's by at most that distance can be that close, so only those are
// compared, and only names of at most kMaxComparedName characters: linear in the candidates.
std::string suggestion(const std::string& word, const std::vector<std::string>& candidates) {
    const size_t limit = std::max<size_t>(2, word.size() / 3);
    const std::string* best = nullptr;
    size_t best_d = std::numeric_limits<size_t>::max();
    if (word.size() <= kMaxComparedName)
        for (const auto& c : candidates) {
            const size_t gap = c.size() > word.size() ? c.size() - word.size() : word.size() - c.size();
            if (gap > limit || gap >= best_d || c.size() > kMaxComparedName) continue;
            size_t d = edit_distance(word, c);
            if (d < best_d) best_d = d, best = &c;
        }
    if (best && best_d <= limit) return ", did you mean " + quote_input(*best) + "?";
    if (word.size() >= 2)
        for (const auto& c : candidates)
            if (c.size() >= word.size() && c.compare(0, word.size(), word) == 0) return ", did you mean " + quote_input(c) + "?";
    std::string list;
    for (size_t i = 0; i < candidates.size() && i < kMaxListedCandidates; ++i)
        list += (list.empty() ? "" : ", ") + escape_input(candidates[i], kMaxQuotedBytes);
    if (candidates.size() > kMaxListedCandidates)
        list += " and " + std::to_string(candidates.size() - kMaxListedCandidates) + " more";
    return " (expected one of: " + list + ")";
}

// The largest |coordinate| any point of the object's surface has in world space (NaN or inf if
// the transform overflows). Exact for the convex shapes' corners and for mesh vertices; for a
// sphere the exact extent of the ellipsoid, |M c + t|_i + r |row_i of M|.
double world_reach_of(const Object& o) {
    const Mat4& m = o.transform;
    double reach = 0;
    auto point = [&](Vec3d q) {
        const Vec3d w = transform_point(m, q);
        for (int i = 0; i < 3; ++i) reach = std::isnan(w[i]) ? w[i] : std::max(reach, std::abs(w[i]));
    };
    std::visit([&](const auto& shape) {
        using S = std::decay_t<decltype(shape)>;
        if constexpr (std::is_same_v<S, Sphere>) {
            const Vec3d c = transform_point(m, shape.center);
            for (int i = 0; i < 3; ++i) {
                const double row = std::sqrt(m(i, 0) * m(i, 0) + m(i, 1) * m(i, 1) + m(i, 2) * m(i, 2));
                const double r = std::abs(c[i]) + shape.radius * row;
                reach = std::isnan(r) ? r : std::max(reach, r);
            }
        } else if constexpr (std::is_same_v<S, Quad>) {
            const Vec3d v = cross(shape.normal, shape.u);
            for (double a : {-0.5, 0.5})
                for (double b : {-0.5, 0.5}) point(shape.center + a * shape.size[0] * shape.u + b * shape.size[1] * v);
        } else if constexpr (std::is_same_v<S, Box>) {
            for (int k = 0; k < 8; ++k)
                point({(k & 1) ? shape.max.x : shape.min.x, (k & 2) ? shape.max.y : shape.min.y,
                       (k & 4) ? shape.max.z : shape.min.z});
        } else {
            for (const Vec3d& q : shape.positions) point(q);
        }
    }, o.shape);
    return reach;
}

std::string reach_problem(const Object& o) {
    const double reach = world_reach_of(o);
    if (reach <= kMaxMagnitude) return "";
    return "object " + quote_input(o.name) + " reaches " + format_shortest(reach) +
           " in world space after its transform, beyond the supported magnitude 1e12";
}

struct ReadMaterial {
    Material material;
    std::string error;  // non-empty: this material is invalid (material is then only its name)
    size_t order = 0;   // its name's position among the document's keys
};
struct ReadMaterials {
    std::vector<Material> list;
    std::string error;
};

// The top-level materials as the parser delivers them, in document order. 10^6 of them are
// 144 MB: the vector grows into memory advised to huge pages (4 KiB page faults on fresh memory
// and its TLB misses were over a third of the time to load them; bench/README.md, "Loading a
// large scene"), and is put in name order in place rather than copied. Errors are few: they are
// kept apart, by document index.
struct MaterialsRead {
    std::vector<Material> list;
    std::vector<size_t> order;  // each one's position among the document's keys
    std::vector<std::pair<size_t, std::string>> errors;

    void add(Material&& m, size_t key_order) {
        if (list.size() == list.capacity()) {
            std::vector<Material> grown;
            grown.reserve(std::max<size_t>(64, 2 * list.size()));
            advise_huge_pages(grown.data(), grown.capacity() * sizeof(Material));
            for (Material& old : list) grown.push_back(std::move(old));
            list.swap(grown);
        }
        list.push_back(std::move(m));
        order.push_back(key_order);
    }
    void add(ReadMaterial&& r) {
        if (!r.error.empty()) errors.emplace_back(list.size(), std::move(r.error));
        add(std::move(r.material), r.order);
    }
};

class Reader {
public:
    Reader(std::string file, std::string base_dir, bool allow_outside)
        : file_(std::move(file)), base_dir_(std::move(base_dir)), allow_outside_(allow_outside) {}

    [[noreturn]] void fail(const std::string& place, const std::string& cause) const {
        throw LoadFailure{file_ + ": " + (place.empty() ? std::string("/") : place) + ": " + cause};
    }

    // The top-level materials when the caller read them one by one while parsing (then root's
    // "materials" is an empty object standing for them): their list in name order, and the first
    // error among them in that order (empty if none), reported where the materials are read.
    Scene scene(const json& root, ReadMaterials* materials = nullptr) const;
    // One material, its error kept instead of thrown (the document may still hold a syntax error,
    // which is reported first).
    ReadMaterial read_material(const json& j, const std::string& name, size_t order) const {
        try {
            return {material(j, child("/materials", name), name), {}, order};
        } catch (const LoadFailure& f) {
            Material m;
            m.name = name;
            return {std::move(m), f.message, order};
        }
    }

private:
    std::string file_, base_dir_;
    bool allow_outside_ = false;

    // ---- generic field readers; p is always the JSON pointer of the value being read ----

    void expect_object(const json& j, const std::string& p, const std::string& what) const {
        if (!j.is_object()) fail(p, what + " must be an object, got " + j.type_name());
    }
    void check_keys(const json& j, const std::string& p, std::initializer_list<const char*> allowed) const {
        check_keys(j, p, std::vector<const char*>(allowed));
    }
    void check_keys(const json& j, const std::string& p, const std::vector<const char*>& allowed) const {
        for (const auto& [key, value] : j.get_ref<const json::object_t&>())
            if (std::none_of(allowed.begin(), allowed.end(), [&k = key](const char* a) { return k == a; })) {
                const std::vector<std::string> names(allowed.begin(), allowed.end());
                fail(child(p, key), "unknown key " + quote_input(key) + suggestion(key, names));
            }
    }
    const json* find(const json& j, const char* key) const {
        auto it = j.find(key);
        return it == j.end() ? nullptr : &*it;
    }
    const json& require(const json& j, const std::string& p, const char* key) const {
        const json* v = find(j, key);
        if (!v) fail(p, std::string("missing required field '") + key + "'");
        return *v;
    }

    double number(const json& j, const std::string& p, const std::string& name) const {
        if (!j.is_number()) fail(p, name + " must be a number, got " + j.type_name());
        double d = j.get<double>();
        if (!std::isfinite(d)) fail(p, name + " is not a finite number");
        if (std::abs(d) > kMaxMagnitude)
            fail(p, name + " is " + format_shortest(d) + ", beyond the supported magnitude 1e12");
        return d;
    }
    double non_negative(const json& j, const std::string& p, const std::string& name) const {
        double d = number(j, p, name);
        if (d < 0) fail(p, name + " is " + format_shortest(d) + ", must be >= 0");
        return d;
    }
    double positive(const json& j, const std::string& p, const std::string& name) const {
        double d = number(j, p, name);
        if (!(d > 0)) fail(p, name + " is " + format_shortest(d) + ", must be > 0");
        return d;
    }
    long long integer(const json& j, const std::string& p, const std::string& name) const {
        double d = number(j, p, name);
        // 2^53: the largest range in which every double is an integer exactly representable.
        if (d != std::floor(d) || std::abs(d) > 9007199254740992.0)
            fail(p, name + " must be an integer, got " + format_shortest(d));
        return static_cast<long long>(d);
    }
    std::string string(const json& j, const std::string& p, const std::string& name) const {
        if (!j.is_string()) fail(p, name + " must be a string, got " + j.type_name());
        return j.get<std::string>();
    }
    std::string choice(const json& j, const std::string& p, const std::string& name,
                       const std::vector<std::string>& allowed) const {
        std::string s = string(j, p, name);
        if (std::find(allowed.begin(), allowed.end(), s) == allowed.end())
            fail(p, "unknown " + name + " " + quote_input(s) + suggestion(s, allowed));
        return s;
    }
    const json& array(const json& j, const std::string& p, const std::string& name) const {
        if (!j.is_array()) fail(p, name + " must be an array, got " + j.type_name());
        return j;
    }
    std::vector<double> numbers(const json& j, const std::string& p, const std::string& name, size_t n) const {
        if (!j.is_array()) fail(p, name + " must be an array of " + std::to_string(n) + " numbers, got " + j.type_name());
        if (j.size() != n)
            fail(p, name + " has " + std::to_string(j.size()) + " components, expected " + std::to_string(n));
        std::vector<double> r(n);
        for (size_t i = 0; i < n; ++i) r[i] = element(j[i], p, name, i);
        return r;
    }
    // j[i] of an array at p, as number() reads it; the element's pointer and name are only built
    // when it fails (a scene of 10^6 materials reads ~10^7 numbers).
    double element(const json& e, const std::string& p, const std::string& name, size_t i) const {
        if (e.is_number()) {
            const double d = e.get<double>();
            if (std::isfinite(d) && std::abs(d) <= kMaxMagnitude) return d;
        }
        return number(e, child(p, i), name + "[" + std::to_string(i) + "]");  // fails, saying why
    }
    Vec3d vec3(const json& j, const std::string& p, const std::string& name) const {
        if (!j.is_array()) fail(p, name + " must be an array of 3 numbers, got " + j.type_name());
        if (j.size() != 3) fail(p, name + " has " + std::to_string(j.size()) + " components, expected 3");
        return {element(j[0], p, name, 0), element(j[1], p, name, 1), element(j[2], p, name, 2)};
    }
    // A unit direction; anything that normalises to a finite unit vector is accepted.
    Vec3d direction(const json& j, const std::string& p, const std::string& name) const {
        Vec3d v = vec3(j, p, name);
        double len = length(v);
        if (!(len > 0) || !std::isfinite(len)) fail(p, name + " is zero-length (or too long to normalise)");
        return loaded_direction(v);
    }
    // Colour: [r, g, b] or one number meaning grey; every channel >= 0.
    Rgbd colour(const json& j, const std::string& p, const std::string& name) const {
        Rgbd c;
        if (j.is_number()) {
            double g = number(j, p, name);
            c = {g, g, g};
        } else {
            if (!j.is_array()) fail(p, name + " must be a number or an array of 3 numbers, got " + j.type_name());
            Vec3d v = vec3(j, p, name);
            c = {v.x, v.y, v.z};
        }
        for (int i = 0; i < 3; ++i)
            if (c[i] < 0) fail(p, name + " has a negative component (" + format_shortest(c[i]) + "); colours must be >= 0");
        return c;
    }
    Attenuation attenuation(const json& j, const std::string& p) const {
        auto v = numbers(j, p, "attenuation", 3);
        for (int i = 0; i < 3; ++i)
            if (v[i] < 0)
                fail(p, "attenuation[" + std::to_string(i) + "] is " + format_shortest(v[i]) + ", must be >= 0");
        if (v[0] == 0 && v[1] == 0 && v[2] == 0)
            fail(p, "attenuation is [0, 0, 0]; a + b d + c d^2 must not be zero");
        return {v[0], v[1], v[2]};
    }

    // ---- sections ----
    void image(const json& j, const std::string& p, Camera& cam) const;
    void camera(const json& j, const std::string& p, Camera& cam) const;
    Light light(const json& j, const std::string& p, size_t index) const;
    Material material(const json& j, const std::string& p, const std::string& name) const;
    Object object(const json& j, const std::string& p, size_t index, const std::vector<Material>& materials) const;
    Mat4 transform(const json& j, const std::string& p) const;
    TriangleMesh inline_mesh(const json& j, const std::string& p) const;
    TriangleMesh obj_mesh(const json& j, const std::string& p) const;
    void check_triangles(const TriangleMesh& m, const std::string& p) const;
};

Scene Reader::scene(const json& root, ReadMaterials* read) const {
    if (!root.is_object()) fail("", std::string("the scene must be a JSON object, got ") + root.type_name());
    check_keys(root, "", {"description", "image", "camera", "ambient", "shading", "sides", "lights", "materials",
                          "objects", "crossval"});
    Scene s;
    if (const json* d = find(root, "description")) s.description = string(*d, "/description", "description");
    image(require(root, "", "image"), "/image", s.camera);
    camera(require(root, "", "camera"), "/camera", s.camera);
    if (const json* a = find(root, "ambient")) s.ambient = colour(*a, "/ambient", "ambient");
    if (const json* m = find(root, "shading")) {
        std::string v = choice(*m, "/shading", "shading", {"phong", "gouraud", "flat"});
        s.shading = v == "flat" ? ShadingMode::flat : v == "gouraud" ? ShadingMode::gouraud : ShadingMode::phong;
    }
    if (const json* m = find(root, "sides")) s.two_sided = choice(*m, "/sides", "sides", {"two", "one"}) == "two";
    if (const json* l = find(root, "lights")) {
        array(*l, "/lights", "lights");
        for (size_t i = 0; i < l->size(); ++i) s.lights.push_back(light((*l)[i], child("/lights", i), i));
    }
    if (const json* m = find(root, "materials")) {
        expect_object(*m, "/materials", "materials");
        if (read && !read->error.empty()) throw LoadFailure{read->error};
        if (read) s.materials = std::move(read->list);
        // In sorted name order (as nlohmann's std::map holds them, and as load_scene_text sorts
        // the ones it read while parsing), so an object's material is found by binary search,
        // with no second index of every name.
        s.materials.reserve(m->size());
        for (const auto& [name, value] : m->get_ref<const json::object_t&>())
            s.materials.push_back(material(value, child("/materials", name), name));
    }
    const json& objs = array(require(root, "", "objects"), "/objects", "objects");
    for (size_t i = 0; i < objs.size(); ++i) s.objects.push_back(object(objs[i], child("/objects", i), i, s.materials));
    if (const json* c = find(root, "crossval")) {
        expect_object(*c, "/crossval", "crossval");
        std::vector<const char*> keys;
        for (const CrossvalThresholdField& f : kCrossvalThresholdFields) keys.push_back(f.key);
        check_keys(*c, "/crossval", keys);
        for (const CrossvalThresholdField& f : kCrossvalThresholdFields)
            if (const json* v = find(*c, f.key)) s.crossval.*f.member = non_negative(*v, child("/crossval", f.key), f.key);
    }
    return s;
}

void Reader::image(const json& j, const std::string& p, Camera& cam) const {
    expect_object(j, p, "image");
    check_keys(j, p, {"width", "height"});
    auto side = [&](const char* key) {
        std::string q = child(p, key);
        long long v = integer(require(j, p, key), q, key);
        if (v < 1) fail(q, std::string(key) + " is " + std::to_string(v) + ", must be at least 1");
        if (v > kMaxImageSide)
            fail(q, std::string(key) + " is " + std::to_string(v) + ", exceeds the maximum of " + std::to_string(kMaxImageSide));
        return int(v);
    };
    cam.width = side("width");
    cam.height = side("height");
    int64_t pixels = int64_t(cam.width) * cam.height;
    if (pixels > kMaxImagePixels)
        fail(p, "width*height is " + std::to_string(pixels) + " pixels, exceeds the maximum of " +
                    std::to_string(kMaxImagePixels));
}

void Reader::camera(const json& j, const std::string& p, Camera& cam) const {
    expect_object(j, p, "camera");
    std::string type = "perspective";
    if (const json* t = find(j, "type")) type = choice(*t, child(p, "type"), "camera type", {"perspective", "orthographic"});
    if (type == "perspective")
        check_keys(j, p, {"type", "eye", "target", "up", "fov_y", "near", "far"});
    else
        check_keys(j, p, {"type", "eye", "target", "up", "height", "near", "far"});
    cam.eye = vec3(require(j, p, "eye"), child(p, "eye"), "eye");
    cam.target = vec3(require(j, p, "target"), child(p, "target"), "target");
    if (const json* u = find(j, "up")) cam.up = direction(*u, child(p, "up"), "up");
    else cam.up = {0, 1, 0};
    Vec3d f = cam.target - cam.eye;
    if (f == Vec3d{0, 0, 0}) fail(child(p, "target"), "target equals eye, so the view direction is undefined");
    if (length(cross(normalize(f), cam.up)) < kParallelSine)
        fail(child(p, "up"), "up is parallel to the view direction (target - eye)");
    if (type == "perspective") {
        std::string q = child(p, "fov_y");
        double fov = number(require(j, p, "fov_y"), q, "fov_y");
        if (!(fov > 0 && fov < 180)) fail(q, "fov_y is " + format_shortest(fov) + ", must be in (0, 180) degrees");
        cam.projection = PerspectiveCamera{fov};
    } else {
        cam.projection = OrthographicCamera{positive(require(j, p, "height"), child(p, "height"), "height")};
    }
    cam.near = 0.1;
    cam.far = 1000;
    if (const json* n = find(j, "near")) cam.near = positive(*n, child(p, "near"), "near");
    if (const json* fr = find(j, "far")) cam.far = number(*fr, child(p, "far"), "far");
    if (!(cam.far > cam.near))
        fail(child(p, "far"), "far (" + format_shortest(cam.far) + ") must be greater than near (" + format_shortest(cam.near) + ")");
}

Light Reader::light(const json& j, const std::string& p, size_t index) const {
    expect_object(j, p, "a light");
    std::string type = choice(require(j, p, "type"), child(p, "type"), "light type", {"point", "directional", "spot"});
    if (type == "point")
        check_keys(j, p, {"type", "name", "La", "Ld", "Ls", "colour", "position", "attenuation"});
    else if (type == "directional")
        check_keys(j, p, {"type", "name", "La", "Ld", "Ls", "colour", "direction"});
    else
        check_keys(j, p, {"type", "name", "La", "Ld", "Ls", "colour", "position", "direction", "cutoff", "exponent",
                          "attenuation"});
    Light l;
    l.name = "light" + std::to_string(index);
    if (const json* n = find(j, "name")) l.name = string(*n, child(p, "name"), "name");
    if (const json* c = find(j, "La")) l.colours.La = colour(*c, child(p, "La"), "La");
    if (const json* c = find(j, "colour")) {
        if (find(j, "Ld") || find(j, "Ls"))
            fail(child(p, "colour"), "colour sets both Ld and Ls, so it cannot be given together with Ld or Ls");
        l.colours.Ld = l.colours.Ls = colour(*c, child(p, "colour"), "colour");
    }
    if (const json* c = find(j, "Ld")) l.colours.Ld = colour(*c, child(p, "Ld"), "Ld");
    if (const json* c = find(j, "Ls")) l.colours.Ls = colour(*c, child(p, "Ls"), "Ls");
    Attenuation att;
    if (const json* a = find(j, "attenuation")) att = attenuation(*a, child(p, "attenuation"));
    if (type == "point") {
        l.kind = PointLight{vec3(require(j, p, "position"), child(p, "position"), "position"), att};
    } else if (type == "directional") {
        l.kind = DirectionalLight{direction(require(j, p, "direction"), child(p, "direction"), "direction")};
    } else {
        SpotLight s;
        s.position = vec3(require(j, p, "position"), child(p, "position"), "position");
        s.direction = direction(require(j, p, "direction"), child(p, "direction"), "direction");
        std::string q = child(p, "cutoff");
        s.cutoff = number(require(j, p, "cutoff"), q, "cutoff");
        if (!(s.cutoff > 0 && s.cutoff <= 90)) fail(q, "cutoff is " + format_shortest(s.cutoff) + ", must be in (0, 90] degrees");
        if (const json* e = find(j, "exponent")) s.exponent = non_negative(*e, child(p, "exponent"), "exponent");
        s.attenuation = att;
        l.kind = s;
    }
    return l;
}

Material Reader::material(const json& j, const std::string& p, const std::string& name) const {
    expect_object(j, p, "a material");
    check_keys(j, p, {"ka", "kd", "ks", "ke", "shininess", "model"});
    Material m;
    m.name = name;
    if (const json* c = find(j, "ka")) m.ka = colour(*c, child(p, "ka"), "ka");
    if (const json* c = find(j, "kd")) m.kd = colour(*c, child(p, "kd"), "kd");
    if (const json* c = find(j, "ks")) m.ks = colour(*c, child(p, "ks"), "ks");
    if (const json* c = find(j, "ke")) m.ke = colour(*c, child(p, "ke"), "ke");
    if (const json* s = find(j, "shininess")) m.shininess = non_negative(*s, child(p, "shininess"), "shininess");
    if (const json* s = find(j, "model"))
        m.model = choice(*s, child(p, "model"), "model", {"blinn-phong", "phong"}) == "phong" ? SpecularModel::phong
                                                                                            : SpecularModel::blinn_phong;
    return m;
}

Object Reader::object(const json& j, const std::string& p, size_t index, const std::vector<Material>& materials) const {
    expect_object(j, p, "an object");
    std::string type = choice(require(j, p, "type"), child(p, "type"), "object type", {"sphere", "plane", "box", "mesh", "obj"});
    Object o;
    o.name = "object" + std::to_string(index);
    if (type == "sphere") {
        check_keys(j, p, {"type", "name", "material", "transform", "center", "radius", "segments", "rings"});
        Sphere s;
        if (const json* c = find(j, "center")) s.center = vec3(*c, child(p, "center"), "center");
        if (const json* r = find(j, "radius")) s.radius = positive(*r, child(p, "radius"), "radius");
        auto count = [&](const char* key, int lo, int hi, int& out) {
            const json* v = find(j, key);
            if (!v) return;
            std::string q = child(p, key);
            long long n = integer(*v, q, key);
            if (n < lo || n > hi)
                fail(q, std::string(key) + " is " + std::to_string(n) + ", must be in [" + std::to_string(lo) + ", " +
                            std::to_string(hi) + "]");
            out = int(n);
        };
        count("segments", kMinSphereSegments, kMaxSphereSegments, s.segments);
        count("rings", kMinSphereRings, kMaxSphereRings, s.rings);
        o.shape = s;
    } else if (type == "plane") {
        check_keys(j, p, {"type", "name", "material", "transform", "center", "normal", "u", "size"});
        Quad q;
        if (const json* c = find(j, "center")) q.center = vec3(*c, child(p, "center"), "center");
        q.normal = direction(require(j, p, "normal"), child(p, "normal"), "normal");
        if (const json* u = find(j, "u")) {
            Vec3d uu = direction(*u, child(p, "u"), "u");
            if (length(cross(q.normal, uu)) < kParallelSine) fail(child(p, "u"), "u is parallel to normal");
            // Gram-Schmidt: keep only the part of u perpendicular to the normal.
            q.u = normalize(uu - dot(uu, q.normal) * q.normal);
        } else {
            // Deterministic default: the world axis least aligned with the normal (first such axis
            // on ties, so normal +Y gives u = +X), made perpendicular by Gram-Schmidt.
            int k = 0;
            for (int i = 1; i < 3; ++i)
                if (std::abs(q.normal[i]) < std::abs(q.normal[k])) k = i;
            Vec3d axis{0, 0, 0};
            axis[k] = 1;
            q.u = normalize(axis - dot(axis, q.normal) * q.normal);
        }
        std::string sp = child(p, "size");
        auto sz = numbers(require(j, p, "size"), sp, "size", 2);
        for (int i = 0; i < 2; ++i)
            if (!(sz[i] > 0)) fail(sp, "size[" + std::to_string(i) + "] is " + format_shortest(sz[i]) + ", must be > 0");
        q.size[0] = sz[0];
        q.size[1] = sz[1];
        o.shape = q;
    } else if (type == "box") {
        check_keys(j, p, {"type", "name", "material", "transform", "min", "max"});
        Box b;
        b.min = vec3(require(j, p, "min"), child(p, "min"), "min");
        b.max = vec3(require(j, p, "max"), child(p, "max"), "max");
        for (int i = 0; i < 3; ++i)
            if (!(b.max[i] > b.min[i]))
                fail(child(p, "max"), "max[" + std::to_string(i) + "] (" + format_shortest(b.max[i]) +
                                          ") must be greater than min[" + std::to_string(i) + "] (" +
                                          format_shortest(b.min[i]) + ")");
        o.shape = b;
    } else if (type == "mesh") {
        check_keys(j, p, {"type", "name", "material", "transform", "positions", "normals", "triangles"});
        o.shape = inline_mesh(j, p);
    } else {
        check_keys(j, p, {"type", "name", "material", "transform", "file"});
        o.shape = obj_mesh(j, p);
    }
    if (const json* n = find(j, "name")) o.name = string(*n, child(p, "name"), "name");
    if (const json* m = find(j, "material")) {
        std::string q = child(p, "material");
        std::string name = string(*m, q, "material");
        const auto it = std::lower_bound(materials.begin(), materials.end(), name,
                                         [](const Material& a, const std::string& b) { return a.name < b; });
        if (it == materials.end() || it->name != name) {
            if (materials.empty()) fail(q, "unknown material " + quote_input(name) + " (the scene defines no materials)");
            std::vector<std::string> names;
            for (const auto& mat : materials) names.push_back(mat.name);
            fail(q, "unknown material " + quote_input(name) + suggestion(name, names));
        }
        o.material = int(it - materials.begin());
    } else if (materials.size() == 1) {
        o.material = 0;
    } else {
        fail(p, "missing required field 'material' (required because the scene defines " +
                    std::to_string(materials.size()) + " materials, not exactly one)");
    }
    if (const json* t = find(j, "transform")) o.transform = transform(*t, child(p, "transform"));
    // Each input number is within 1e12, but a product of steps is not (a scale of 1e12 three
    // times reaches 1e36, and exporters wrote inf): bound where the object ends up as well.
    if (const std::string problem = reach_problem(o); !problem.empty())
        fail(find(j, "transform") ? child(p, "transform") : p, problem);
    return o;
}

Mat4 Reader::transform(const json& j, const std::string& p) const {
    array(j, p, "transform");
    Mat4 m;
    for (size_t i = 0; i < j.size(); ++i) {
        const json& op = j[i];
        std::string q = child(p, i);
        expect_object(op, q, "a transform step");
        if (op.size() != 1)
            fail(q, "a transform step must have exactly one key (translate, rotate, scale or matrix), got " +
                        std::to_string(op.size()));
        check_keys(op, q, {"translate", "rotate", "scale", "matrix"});
        const std::string key = op.begin().key();
        const json& v = op.begin().value();
        std::string vq = child(q, key);
        Mat4 step;
        if (key == "translate") {
            step = translate(vec3(v, vq, "translate"));
        } else if (key == "rotate") {
            expect_object(v, vq, "rotate");
            check_keys(v, vq, {"axis", "degrees"});
            Vec3d axis = direction(require(v, vq, "axis"), child(vq, "axis"), "axis");
            step = rotate(axis, number(require(v, vq, "degrees"), child(vq, "degrees"), "degrees"));
        } else if (key == "scale") {
            Vec3d s;
            if (v.is_number()) {
                double k = number(v, vq, "scale");
                s = {k, k, k};
            } else {
                s = vec3(v, vq, "scale");
            }
            for (int c = 0; c < 3; ++c)
                if (s[c] == 0) fail(vq, "scale has a zero component, which makes the transform singular");
            step = scale(s);
        } else {
            auto e = numbers(v, vq, "matrix", 16);
            std::copy(e.begin(), e.end(), step.m.begin());
            if (e[12] != 0 || e[13] != 0 || e[14] != 0 || e[15] != 1)
                fail(vq, "matrix must be affine: its last row (row-major) must be [0, 0, 0, 1]");
        }
        // Steps apply in listed order to the object: M = step_n ... step_1.
        m = step * m;
    }
    double det = determinant3(m);
    double bound = 1;
    for (int r = 0; r < 3; ++r) bound *= std::sqrt(m(r, 0) * m(r, 0) + m(r, 1) * m(r, 1) + m(r, 2) * m(r, 2));
    if (!std::isfinite(det) || !(std::abs(det) > kSingularRatio * bound))
        fail(p, "transform is singular (determinant of its 3x3 part is " + format_shortest(det) + ")");
    for (double e : m.m)
        if (!std::isfinite(e)) fail(p, "transform has a non-finite entry");
    return m;
}

// The same rules every imported mesh is held to (mesh_problem, import_scene.cpp).
void Reader::check_triangles(const TriangleMesh& m, const std::string& p) const {
    if (const std::string problem = mesh_problem(m); !problem.empty()) fail(p, problem);
}

TriangleMesh Reader::inline_mesh(const json& j, const std::string& p) const {
    TriangleMesh m;
    std::string pp = child(p, "positions");
    const json& pos = array(require(j, p, "positions"), pp, "positions");
    for (size_t i = 0; i < pos.size(); ++i)
        m.positions.push_back(vec3(pos[i], child(pp, i), "positions[" + std::to_string(i) + "]"));
    if (const json* nrm = find(j, "normals")) {
        std::string np = child(p, "normals");
        array(*nrm, np, "normals");
        if (nrm->size() != pos.size())
            fail(np, "mesh has " + std::to_string(nrm->size()) + " normals but " + std::to_string(pos.size()) +
                         " positions; normals must be absent or one per position");
        for (size_t i = 0; i < nrm->size(); ++i)
            m.normals.push_back(direction((*nrm)[i], child(np, i), "normals[" + std::to_string(i) + "]"));
    }
    std::string tp = child(p, "triangles");
    const json& tris = array(require(j, p, "triangles"), tp, "triangles");
    for (size_t i = 0; i < tris.size(); ++i) {
        std::string q = child(tp, i);
        std::string name = "triangles[" + std::to_string(i) + "]";
        if (!tris[i].is_array()) fail(q, name + " must be an array of 3 indices, got " + tris[i].type_name());
        if (tris[i].size() != 3)
            fail(q, name + " has " + std::to_string(tris[i].size()) + " components, expected 3");
        std::array<uint32_t, 3> t{};
        for (size_t k = 0; k < 3; ++k) {
            long long idx = integer(tris[i][k], child(q, k), name + "[" + std::to_string(k) + "]");
            if (idx < 0 || idx >= (long long)m.positions.size())
                fail(child(q, k), "index " + std::to_string(idx) + " out of range (mesh has " +
                                      std::to_string(m.positions.size()) + " positions)");
            t[k] = uint32_t(idx);
        }
        m.triangles.push_back(t);
    }
    check_triangles(m, p);
    return m;
}


// What tinyobjloader would read silently wrong in an OBJ, as "<line>: <cause>": `v` lines with
// other than 3, 4 or 6 numbers or with a coordinate that is not a number, not finite or beyond
// 1e12 (tinyobjloader makes "nan", "inf" and "a" 0 and a missing z 0), `vn` lines likewise, and
// face indices that are not integers, are 0, or lie beyond the vertices the file has
// (tinyobjloader wraps 2^32 + 1 around to 1). nullopt if the file has none of these.
std::optional<std::string> obj_text_problem(const std::string& text) {
    auto read_number = [](std::string_view w, double& d) {
        if (w.size() > 1 && w[0] == '+') w.remove_prefix(1);
        auto r = std::from_chars(w.data(), w.data() + w.size(), d);
        if (r.ptr != w.data() + w.size() || w.empty()) return "is not a number";
        if (r.ec == std::errc::result_out_of_range || !std::isfinite(d) || std::abs(d) > kMaxMagnitude)
            return "is not finite or beyond the supported magnitude 1e12";
        return r.ec == std::errc() ? "" : "is not a number";
    };
    size_t counts[3] = {0, 0, 0};  // v, vt, vn so far
    size_t worst_line[3] = {0, 0, 0};
    long long worst[3] = {0, 0, 0};  // the largest positive index of each kind, and its line
    size_t line = 0;
    for (size_t at = 0; at <= text.size();) {
        size_t end = text.find('\n', at);
        if (end == std::string::npos) end = text.size();
        std::string_view l(text.data() + at, end - at);
        at = end + 1;
        ++line;
        if (const size_t hash = l.find('#'); hash != std::string_view::npos) l = l.substr(0, hash);
        std::vector<std::string_view> w;
        for (size_t i = 0; i < l.size();) {
            while (i < l.size() && std::isspace(static_cast<unsigned char>(l[i]))) ++i;
            size_t k = i;
            while (k < l.size() && !std::isspace(static_cast<unsigned char>(l[k]))) ++k;
            if (k > i) w.push_back(l.substr(i, k - i));
            i = k;
        }
        if (w.empty()) continue;
        const std::string where = std::to_string(line) + ": ";
        if (w[0] == "v" || w[0] == "vn") {
            const bool v = w[0] == "v";
            const size_t n = w.size() - 1;
            if (v ? (n != 3 && n != 4 && n != 6) : n != 3)
                return where + (v ? "vertex" : "normal") + " has " + std::to_string(n) + " numbers, expected " +
                       (v ? "3 (x y z), 4 (x y z w) or 6 (x y z r g b)" : "3");
            for (size_t k = 1; k < w.size(); ++k) {
                double d = 0;
                if (const std::string cause = read_number(w[k], d); !cause.empty())
                    return where + (v ? "vertex coordinate " : "normal component ") + quote_input(w[k]) + " " + cause;
            }
            ++counts[v ? 0 : 2];
        } else if (w[0] == "vt") {
            ++counts[1];
        } else if (w[0] == "f") {
            static const char* names[3] = {"vertex", "texture coordinate", "normal"};
            for (size_t k = 1; k < w.size(); ++k) {
                std::string_view corner = w[k];
                for (int part = 0; part < 3 && !corner.empty(); ++part) {
                    const size_t slash = corner.find('/');
                    std::string_view s = corner.substr(0, slash);
                    corner = slash == std::string_view::npos ? std::string_view() : corner.substr(slash + 1);
                    if (s.empty()) continue;  // v//vn
                    if (s.size() > 1 && s[0] == '+') s.remove_prefix(1);
                    long long idx = 0;
                    auto r = std::from_chars(s.data(), s.data() + s.size(), idx);
                    if (r.ec != std::errc() || r.ptr != s.data() + s.size())
                        return where + names[part] + " index " + quote_input(s) + " is not an integer (or too large)";
                    if (idx == 0) return where + names[part] + " index 0 is invalid (OBJ indices start at 1)";
                    if (idx < 0 && -idx > (long long)counts[part])
                        return where + names[part] + " index " + std::to_string(idx) + " out of range (" +
                               std::to_string(counts[part]) + " before this line)";
                    if (idx > worst[part]) worst[part] = idx, worst_line[part] = line;
                }
            }
        }
    }
    static const char* plural[3] = {"vertices", "texture coordinates", "normals"};
    static const char* names[3] = {"vertex", "texture coordinate", "normal"};
    for (int k = 0; k < 3; ++k)
        if (worst[k] > (long long)counts[k])
            return std::to_string(worst_line[k]) + ": " + names[k] + " index " + std::to_string(worst[k]) +
                   " out of range (file has " + std::to_string(counts[k]) + " " + plural[k] + ")";
    return std::nullopt;
}

TriangleMesh Reader::obj_mesh(const json& j, const std::string& p) const {
    std::string fp = child(p, "file");
    std::string file = string(require(j, p, "file"), fp, "file");
    if (file.empty()) fail(fp, "file is empty");
    // A path is a C string to the system: a NUL would cut it short and open another file.
    if (file.find('\0') != std::string::npos) fail(fp, "file name " + quote_input(file) + " contains a NUL byte");
    fs::path path = fs::path(file).is_absolute() ? fs::path(file) : fs::path(base_dir_) / file;
    path = path.lexically_normal();
    std::error_code ec;
    if (!fs::exists(path, ec)) fail(fp, "mesh file '" + path.string() + "' does not exist");
    if (!allow_outside_) {
        // Only files inside the scene's folder (after resolving "..", and symlinks): a scene
        // from elsewhere must not make phongref read whatever it names.
        const fs::path folder = fs::canonical(base_dir_, ec), real = fs::canonical(path, ec);
        auto f = folder.begin(), q = real.begin();
        for (; f != folder.end() && q != real.end() && *f == *q; ++f, ++q) {
        }
        if (f != folder.end())
            fail(fp, "mesh file '" + path.string() + "' lies outside the scene's folder " + folder.string() +
                         " (give --allow-outside to read it)");
    }
    if (!fs::is_regular_file(path, ec)) fail(fp, "mesh file '" + path.string() + "' is not a regular file");
    // Bounded like the scene file itself (read_file.h), and checked before tinyobjloader reads it.
    auto text = read_regular_file(path.string());
    if (!text) fail(fp, text.error().message);
    if (auto problem = obj_text_problem(*text)) fail(fp, path.string() + ":" + *problem);

    // The file through a stream and no material reader: materials are ignored here
    // (docs/scene-format.md), so an `mtllib` line must not make tinyobjloader open anything,
    // least of all a file outside the scene's folder (found by tests/fuzz: /dev/zero).
    std::istringstream obj_file(std::move(*text));
    tinyobj::attrib_t attrib;
    std::vector<tinyobj::shape_t> shapes;
    std::vector<tinyobj::material_t> materials;
    std::string obj_warn, obj_err;
    if (!tinyobj::LoadObj(&attrib, &shapes, &materials, &obj_warn, &obj_err, &obj_file, nullptr, /*triangulate=*/true,
                          /*default_vcols_fallback=*/false))
        fail(fp, "cannot parse OBJ '" + path.string() + "': " + one_line(obj_err));
    const size_t n_pos = attrib.vertices.size() / 3, n_nrm = attrib.normals.size() / 3;

    // Normals are used only if every corner of every face names one; otherwise all are computed.
    bool use_normals = true;
    size_t corners = 0;
    for (const auto& shape : shapes) {
        for (size_t f = 0, off = 0; f < shape.mesh.num_face_vertices.size(); off += shape.mesh.num_face_vertices[f], ++f) {
            size_t fv = shape.mesh.num_face_vertices[f];
            if (fv != 3)
                fail(fp, "OBJ '" + path.string() + "': shape '" + shape.name + "' face " + std::to_string(f) + " has " +
                             std::to_string(fv) + " vertices after triangulation");
            for (size_t k = 0; k < 3; ++k) {
                const tinyobj::index_t& idx = shape.mesh.indices[off + k];
                if (idx.vertex_index < 0 || size_t(idx.vertex_index) >= n_pos)
                    fail(fp, "OBJ '" + path.string() + "': shape '" + shape.name + "' face " + std::to_string(f) +
                                 ": vertex index " + std::to_string(idx.vertex_index + 1) + " out of range (file has " +
                                 std::to_string(n_pos) + " vertices)");
                if (idx.normal_index < 0) use_normals = false;
                else if (size_t(idx.normal_index) >= n_nrm)
                    fail(fp, "OBJ '" + path.string() + "': shape '" + shape.name + "' face " + std::to_string(f) +
                                 ": normal index " + std::to_string(idx.normal_index + 1) + " out of range (file has " +
                                 std::to_string(n_nrm) + " normals)");
                ++corners;
            }
        }
    }
    if (corners == 0) fail(fp, "OBJ '" + path.string() + "' has no faces");

    // Merge corners into vertices keyed by (position index, normal index or -1).
    TriangleMesh m;
    m.source = path.string();
    std::unordered_map<uint64_t, uint32_t> vertex_of;
    auto vertex = [&](const tinyobj::index_t& idx) {
        uint64_t ni = use_normals ? uint64_t(uint32_t(idx.normal_index)) : 0xffffffffu;
        uint64_t key = (uint64_t(uint32_t(idx.vertex_index)) << 32) | ni;
        auto [it, inserted] = vertex_of.emplace(key, uint32_t(m.positions.size()));
        if (inserted) {
            const float* v = &attrib.vertices[3 * size_t(idx.vertex_index)];
            Vec3d pos{v[0], v[1], v[2]};
            if (!is_finite(pos) || std::abs(pos.x) > kMaxMagnitude || std::abs(pos.y) > kMaxMagnitude ||
                std::abs(pos.z) > kMaxMagnitude)
                fail(fp, "OBJ '" + path.string() + "': vertex " + std::to_string(idx.vertex_index + 1) +
                             " is not finite or beyond the supported magnitude 1e12");
            m.positions.push_back(pos);
            if (use_normals) {
                const float* n = &attrib.normals[3 * size_t(idx.normal_index)];
                Vec3d nn{n[0], n[1], n[2]};
                double len = length(nn);
                if (!(len > 0) || !std::isfinite(len))
                    fail(fp, "OBJ '" + path.string() + "': normal " + std::to_string(idx.normal_index + 1) + " is zero-length");
                m.normals.push_back(nn / len);
            }
        }
        return it->second;
    };
    for (const auto& shape : shapes)
        for (size_t t = 0; t + 2 < shape.mesh.indices.size(); t += 3)
            m.triangles.push_back({vertex(shape.mesh.indices[t]), vertex(shape.mesh.indices[t + 1]),
                                   vertex(shape.mesh.indices[t + 2])});
    return m;
}

// nlohmann reports the byte index of the last character it read (1-based); turn it into
// 1-based line and column, counting bytes like nlohmann's own message does.
std::pair<size_t, size_t> line_column(const std::string& text, size_t byte) {
    size_t idx = byte == 0 ? 0 : std::min(byte - 1, text.empty() ? 0 : text.size() - 1);
    size_t line = 1, last_nl = std::string::npos;
    for (size_t i = 0; i < idx && i < text.size(); ++i)
        if (text[i] == '\n') ++line, last_nl = i;
    size_t column = last_nl == std::string::npos ? idx + 1 : idx - last_nl;
    return {line, column};
}

// nlohmann's message without its "[json.exception...] parse error at line L, column C: " prefix.
std::string parse_cause(const std::string& what) {
    size_t at = what.find("parse error");
    if (at != std::string::npos) {
        size_t colon = what.find(": ", at);
        if (colon != std::string::npos) return one_line(what.substr(colon + 2));
    }
    size_t bracket = what.find("] ");
    return one_line(bracket == std::string::npos ? what : what.substr(bracket + 2));
}

// Builds the tree and finds the first key repeated within one object (nlohmann keeps the last
// of two equal keys without a word, so a scene with "kd" twice would silently lose the first).
// A SAX handler that builds the tree itself, with a stack of the open containers (no recursion,
// so 10^6 levels of nesting are fine): a key is inserted into its object's map at once, and an
// insertion that finds the key already there is the repeat. Linear in the document; the parser
// callback used before re-ran nlohmann's end_object bookkeeping per sibling and was quadratic
// (80k materials took 55 s).
//
// The members of the top-level "materials" object are not kept in the tree: each is built on its
// own, handed to `on_material` as soon as it is complete, and freed. nlohmann's tree costs ~3 us
// per material to build and free (a std::map node, an inner map, an array, their strings), which
// made 10^6 materials take 4.4 s; read one by one they fit the goal (bench/README.md, "Loading a
// large scene"). Their names' repeats are found by the caller, which sees every name.
struct RepeatedKey {
    std::string pointer, key;  // the first key that appears twice in one object, if any
    size_t order = 0;          // that key's position among all keys of the document (1-based)
};
class TreeSax {
public:
    // A material as the sink receives it: either read already (`material` set: it was valid) or
    // as its JSON value, for the Reader to read and to word the error.
    using MaterialSink =
        std::function<void(const std::string& name, const json* value, Material* material, size_t order)>;
    TreeSax(json& root, RepeatedKey& duplicate, MaterialSink on_material)
        : root_(root), duplicate_(duplicate), on_material_(std::move(on_material)) {}

    bool null() { return fast_ && fast_scalar(nullptr) ? true : (put(nullptr), true); }
    bool boolean(bool v) { return fast_ && fast_scalar(v) ? true : (put(v), true); }
    bool number_integer(json::number_integer_t v) { return fast_ && fast_scalar(v) ? true : (put(v), true); }
    bool number_unsigned(json::number_unsigned_t v) { return fast_ && fast_scalar(v) ? true : (put(v), true); }
    bool number_float(json::number_float_t v, const std::string&) {
        return fast_ && fast_scalar(v) ? true : (put(v), true);
    }
    bool string(std::string& v) {
        if (fast_ && fast_string(v)) return true;
        return put(std::move(v)), true;
    }
    bool binary(json::binary_t& v) {
        if (fast_) fall_back();
        return put(json::binary(std::move(v))), true;
    }
    bool start_object(std::size_t) {
        if (fast_) fall_back();
        if (!open_.empty() && open_.back().materials && on_material_) {  // a material begins
            materials_next_ = false;
            fast_ = true;
            fast_fields_ = 0;
            return true;
        }
        const bool materials = materials_next_;
        open(put(json::value_t::object), false, materials);
        return true;
    }
    bool key(std::string& k) {
        if (fast_ && fast_key(k)) return true;
        ++keys_;
        Level& l = open_.back();
        if (l.materials) {
            material_name_ = k;
            material_order_ = keys_;
            return true;
        }
        auto [it, inserted] = l.value->get_ref<json::object_t&>().try_emplace(k);
        l.member = it;
        // The later value then replaces the earlier (put), as json::parse does.
        if (!inserted && duplicate_.pointer.empty()) duplicate_ = {pointer(), k, keys_};
        materials_next_ = on_material_ && open_.size() == 1 && inserted && k == "materials";
        return true;
    }
    bool end_object() {
        if (fast_) return fast_end(), true;
        return close(), true;
    }
    bool start_array(std::size_t) {
        if (fast_ && fast_array()) return true;
        open(put(json::value_t::array), true, false);
        return true;
    }
    bool end_array() {
        if (fast_) return fast_in_array_ = false, true;
        return close(), true;
    }
    template <class Exception>
    bool parse_error(std::size_t, const std::string&, const Exception& ex) {
        throw ex;  // as json::parse does
    }

private:
    struct Level {
        json* value = nullptr;            // the open object or array
        bool array = false;
        bool materials = false;           // the top-level "materials" object: members go to on_material
        json::object_t::iterator member;  // other objects: the member of the latest key
    };
    json& root_;
    RepeatedKey& duplicate_;
    MaterialSink on_material_;
    std::vector<Level> open_;
    size_t keys_ = 0;
    bool materials_next_ = false;  // the value about to start is the top-level "materials"
    json material_;                // the material being read
    std::string material_name_;
    size_t material_order_ = 0;

    // Places a value where the parser is: the root, the end of the open array, the member of the
    // open object's latest key, or the material being read. An open container's address stays
    // valid while it is open: its parent array grows only after it closes, map members never move.
    template <class V>
    json* put(V&& v) {
        materials_next_ = false;
        if (open_.empty()) {
            root_ = json(std::forward<V>(v));
            return &root_;
        }
        Level& l = open_.back();
        if (l.array) {
            auto& a = l.value->get_ref<json::array_t&>();
            a.emplace_back(std::forward<V>(v));
            return &a.back();
        }
        if (l.materials) {
            material_ = json(std::forward<V>(v));
            if (!material_.is_structured()) deliver();
            return &material_;
        }
        l.member->second = json(std::forward<V>(v));
        return &l.member->second;
    }
    void open(json* value, bool array, bool materials) { open_.push_back({value, array, materials, {}}); }
    void close() {
        open_.pop_back();
        if (!open_.empty() && open_.back().materials) deliver();
    }
    void deliver() {
        on_material_(material_name_, &material_, nullptr, material_order_);
        material_ = nullptr;
    }

    // ---- a material read straight from the events (bench/README.md, "Loading a large scene") ----
    // A material object is first read without building its tree: each of its fields (one of the
    // six keys, each at most once) holds a scalar or an array of at most three scalars, kept
    // here. When it closes and every field is valid, it becomes the Material at once. Anything
    // else — another key, a repeat, a deeper value, a fourth element, an invalid value — rebuilds
    // the tree from what was kept (fall_back, or the tree in fast_end) so that the Reader reads
    // it and words the error exactly as for any other value.
    struct FastField {
        int key = 0;           // index in kFastKeys
        bool array = false;    // the value is an array of `count` elements
        int count = 0;
        json values[3];        // scalars other than strings (no allocation)
        std::string text;      // the one string value (count 1), kept apart from json (which would allocate)
        bool text_value = false;
    };
    static constexpr const char* kFastKeys[6] = {"ka", "kd", "ks", "ke", "shininess", "model"};
    bool fast_ = false;           // inside a material object read without a tree
    bool fast_in_array_ = false;  // inside the latest field's array
    int fast_fields_ = 0;
    FastField fast_field_[6];

    bool fast_key(const std::string& k) {
        int key = -1;
        for (int i = 0; i < 6; ++i)
            if (k == kFastKeys[i]) key = i;
        for (int i = 0; i < fast_fields_ && key >= 0; ++i)
            if (fast_field_[i].key == key) key = -1;  // a repeat: the tree finds and reports it
        if (key < 0) return fall_back(), false;
        FastField& f = fast_field_[fast_fields_++];
        f.key = key;
        f.array = f.text_value = false;
        f.count = 0;
        return true;
    }
    template <class V>
    bool fast_scalar(V v) {
        FastField& f = fast_field_[fast_fields_ - 1];
        if (f.array ? (!fast_in_array_ || f.count == 3) : f.count != 0) return fall_back(), false;
        f.values[f.count++] = json(v);
        return true;
    }
    bool fast_string(std::string& v) {
        FastField& f = fast_field_[fast_fields_ - 1];
        if (f.array || f.count != 0) return fall_back(), false;
        f.text = std::move(v);
        f.text_value = true;
        f.count = 1;
        return true;
    }
    bool fast_array() {
        FastField& f = fast_field_[fast_fields_ - 1];
        if (f.array || f.count != 0) return fall_back(), false;
        f.array = fast_in_array_ = true;
        return true;
    }
    // The value a field holds, as the tree would hold it.
    json fast_value(const FastField& f) const {
        if (f.text_value) return json(f.text);
        if (!f.array) return f.values[0];
        json a = json::array();
        for (int i = 0; i < f.count; ++i) a.push_back(f.values[i]);
        return a;
    }
    // Leaves the fast read: the tree the normal path would have built so far, its keys counted
    // as the normal path counts them, and the parser's position inside it restored.
    void fall_back() {
        fast_ = false;
        open(put(json::value_t::object), false, false);
        for (int i = 0; i < fast_fields_; ++i) {
            const FastField& f = fast_field_[i];
            std::string k = kFastKeys[f.key];
            key(k);
            const bool open_array = f.array && fast_in_array_ && i == fast_fields_ - 1;
            if (open_array) {
                open(put(json::value_t::array), true, false);
                for (int e = 0; e < f.count; ++e) put(f.values[e]);
            } else if (f.count > 0 || f.array) {
                put(fast_value(f));
            }
        }
        fast_in_array_ = false;
    }
    // Reads a value as Reader::number does, without its messages: finite and within 1e12, and
    // here also >= 0 (every material field that is a number must be).
    static bool fast_number(const json& v, double& out) {
        if (!v.is_number()) return false;
        out = v.get<double>();
        return std::isfinite(out) && std::abs(out) <= kMaxMagnitude && out >= 0;
    }
    void fast_end() {
        fast_ = false;
        keys_ += size_t(fast_fields_);
        Material m;
        m.name = material_name_;
        bool valid = true;
        for (int i = 0; i < fast_fields_ && valid; ++i) {
            const FastField& f = fast_field_[i];
            if (f.key == 5) {
                valid = f.text_value && (f.text == "phong" || f.text == "blinn-phong");
                if (valid) m.model = f.text == "phong" ? SpecularModel::phong : SpecularModel::blinn_phong;
                continue;
            }
            if (f.text_value || f.count != (f.array ? 3 : 1) || (f.key == 4 && f.array)) {
                valid = false;
                continue;
            }
            double c[3];
            for (int e = 0; e < f.count && valid; ++e) valid = fast_number(f.values[e], c[e]);
            if (!valid) continue;
            if (f.key == 4) {
                m.shininess = c[0];
                continue;
            }
            const Rgbd rgb = f.array ? Rgbd{c[0], c[1], c[2]} : Rgbd{c[0], c[0], c[0]};
            (f.key == 0 ? m.ka : f.key == 1 ? m.kd : f.key == 2 ? m.ks : m.ke) = rgb;
        }
        if (valid) return on_material_(material_name_, nullptr, &m, material_order_);
        json tree = json::object();
        for (int i = 0; i < fast_fields_; ++i) tree[kFastKeys[fast_field_[i].key]] = fast_value(fast_field_[i]);
        on_material_(material_name_, &tree, nullptr, material_order_);
    }
    // The JSON pointer of the latest key (only built for the one repeat reported).
    std::string pointer() const {
        std::string p;
        for (const Level& l : open_)
            p += "/" + (l.array       ? std::to_string(l.value->size() - 1)
                        : l.materials ? escape_token(material_name_)
                                      : escape_token(l.member->first));
        return p;
    }
};

}  // namespace

Vec3d loaded_direction(Vec3d v) {
    // A direction already unit to rounding is kept as written: dividing it by its computed
    // length (1 +- an ulp for a third of unit doubles) would move its last bit, so a scene
    // phongref wrote would not read back the same.
    const double len = length(v);
    if (std::abs(len - 1) <= 4e-16) return v;
    return v / len;
}

std::string pointer_token(const std::string& key) { return escape_token(key); }

double world_reach(const Object& object) { return world_reach_of(object); }
std::string world_reach_problem(const Object& object) { return reach_problem(object); }

// What Reader::inline_mesh and check_triangles refuse, on a mesh another reader built.
std::string mesh_problem(const TriangleMesh& m) {
    if (m.triangles.empty()) return "mesh has no triangles";
    if (!m.normals.empty() && m.normals.size() != m.positions.size())
        return "mesh has " + std::to_string(m.normals.size()) + " normals but " + std::to_string(m.positions.size()) +
               " positions; normals must be absent or one per position";
    for (size_t i = 0; i < m.positions.size(); ++i)
        for (int c = 0; c < 3; ++c)
            if (!(std::abs(m.positions[i][c]) <= kMaxMagnitude))
                return "positions[" + std::to_string(i) + "][" + std::to_string(c) + "] is " + format_shortest(m.positions[i][c]) +
                       ", not finite or beyond the supported magnitude 1e12";
    for (size_t i = 0; i < m.normals.size(); ++i) {
        const double len = length(m.normals[i]);
        if (!(len > 0) || !std::isfinite(len)) return "normals[" + std::to_string(i) + "] is zero-length (or too long to normalise)";
    }
    for (size_t i = 0; i < m.triangles.size(); ++i)
        for (int k = 0; k < 3; ++k)
            if (m.triangles[i][size_t(k)] >= m.positions.size())
                return "triangles[" + std::to_string(i) + "][" + std::to_string(k) + "]: index " + std::to_string(m.triangles[i][size_t(k)]) +
                       " out of range (mesh has " + std::to_string(m.positions.size()) + " positions)";
    return "";
}

Expected<Scene> load_scene_text(const std::string& json_text, const std::string& file_label, const std::string& base_dir,
                                const LoadOptions& options) {
    json root;
    RepeatedKey duplicate;
    Reader reader(file_label, base_dir, options.allow_outside);
    MaterialsRead read;  // the top-level materials, in document order
    try {
        // A raw NUL byte is never valid JSON (inside strings it must be written \u0000), and
        // nlohmann takes one for the end of the input, which would hide whatever follows it.
        if (const size_t nul = json_text.find('\0'); nul != std::string::npos) {
            auto [line, column] = line_column(json_text, nul + 1);
            return Error{file_label + ":" + std::to_string(line) + ":" + std::to_string(column) +
                         ": a raw NUL byte (JSON text cannot contain one; inside a string write \\u0000)"};
        }
        TreeSax sax(root, duplicate, [&](const std::string& name, const json* value, Material* material, size_t order) {
            if (material)
                read.add(std::move(*material), order);
            else
                read.add(reader.read_material(*value, name, order));
        });
        json::sax_parse(json_text, &sax, json::input_format_t::json, /*strict=*/true);
    } catch (const json::parse_error& e) {
        auto [line, column] = line_column(json_text, e.byte);
        return Error{file_label + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " + parse_cause(e.what())};
    } catch (const json::exception& e) {
        // Number overflow (e.g. 1e999) is reported without a position; find the literal in the
        // text to give one (its first occurrence, which is the one the parser stopped at unless
        // the same characters also appear earlier inside a string).
        std::string cause = parse_cause(e.what());
        size_t q1 = cause.find('\''), q2 = cause.rfind('\'');
        if (q1 != std::string::npos && q2 > q1) {
            size_t at = json_text.find(cause.substr(q1 + 1, q2 - q1 - 1));
            if (at != std::string::npos) {
                auto [line, column] = line_column(json_text, at + 1);
                return Error{file_label + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " + cause +
                             " (numbers must be finite)"};
            }
        }
        return Error{file_label + ": " + cause};
    }
    // The materials in name order (the order a JSON object's std::map gives, which the scene's
    // material indices have always followed); a name that appears twice is a repeated key too,
    // and the first repeat in the document is the one reported.
    // Sorted by a key holding each name's first 8 bytes (big-endian, so integer order is byte
    // order): most names differ there, and comparing them then reads no string (a sort by the
    // strings themselves cost a third of loading 10^6 materials, in cache misses).
    struct NameKey {
        uint64_t prefix;
        uint32_t index;
    };
    const size_t count = read.list.size();
    std::vector<NameKey> by_name(count);
    for (size_t i = 0; i < count; ++i) {
        const std::string& n = read.list[i].name;
        uint64_t prefix = 0;
        for (size_t b = 0; b < 8; ++b) prefix = prefix << 8 | (b < n.size() ? static_cast<unsigned char>(n[b]) : 0u);
        by_name[i] = {prefix, uint32_t(i)};
    }
    auto name_of = [&](const NameKey& k) -> const std::string& { return read.list[k.index].name; };
    std::sort(by_name.begin(), by_name.end(), [&](const NameKey& a, const NameKey& b) {
        if (a.prefix != b.prefix) return a.prefix < b.prefix;
        const int c = name_of(a).compare(name_of(b));
        return c != 0 ? c < 0 : a.index < b.index;
    });
    for (size_t i = 1; i < count; ++i)
        if (name_of(by_name[i]) == name_of(by_name[i - 1])) {
            const Material& again = read.list[by_name[i].index];
            const size_t order = read.order[by_name[i].index];
            if (duplicate.pointer.empty() || order < duplicate.order)
                duplicate = {"/materials/" + escape_token(again.name), again.name, order};
        }
    if (!duplicate.pointer.empty())
        return Error{file_label + ": " + duplicate.pointer + ": key " + quote_input(duplicate.key) +
                     " appears twice in this object (a JSON parser keeps only one of them)"};
    ReadMaterials materials;
    if (!read.errors.empty()) {  // the first invalid material in name order is the one reported
        std::vector<uint32_t> rank(count);  // a document index's place in name order
        for (size_t i = 0; i < count; ++i) rank[by_name[i].index] = uint32_t(i);
        const auto first = std::min_element(read.errors.begin(), read.errors.end(),
                                             [&](const auto& a, const auto& b) { return rank[a.first] < rank[b.first]; });
        materials.error = first->second;
    }
    // Into name order in place: list[j] becomes the material at by_name[j].index, following each
    // cycle of the permutation once (a NameKey whose index is its own place is done).
    for (size_t j = 0; j < count; ++j) {
        if (by_name[j].index == j) continue;
        Material held = std::move(read.list[j]);
        size_t k = j;
        while (by_name[k].index != j) {
            const size_t from = by_name[k].index;
            read.list[k] = std::move(read.list[from]);
            by_name[k].index = uint32_t(k);
            k = from;
        }
        read.list[k] = std::move(held);
        by_name[k].index = uint32_t(k);
    }
    materials.list = std::move(read.list);
    read = {};
    try {
        return reader.scene(root, &materials);
    } catch (const LoadFailure& f) {
        return Error{f.message};
    }
}

Expected<Scene> load_scene_file(const std::string& path, const LoadOptions& options) {
    auto text = read_regular_file(path);
    if (!text) return text.error();
    fs::path dir = fs::path(path).parent_path();
    return load_scene_text(*text, path, dir.empty() ? std::string(".") : dir.string(), options);
}

const char* default_scene_json() {
    return R"json({
  "description": "Default scene: a red Blinn-Phong sphere over a grey ground quad, lit by two point lights and a little ambient light.",
  "image": {"width": 640, "height": 480},
  "camera": {"type": "perspective", "eye": [0, 1.2, 4.5], "target": [0, 0.2, 0], "up": [0, 1, 0], "fov_y": 40, "near": 0.1, "far": 100},
  "ambient": [0.1, 0.1, 0.1],
  "lights": [
    {"type": "point", "name": "key", "position": [3, 4, 5], "Ld": [0.9, 0.9, 0.9], "Ls": [1, 1, 1]},
    {"type": "point", "name": "fill", "position": [-4, 2, 3], "Ld": [0.35, 0.35, 0.4], "Ls": [0.3, 0.3, 0.3]}
  ],
  "materials": {
    "red": {"ka": [0.8, 0.1, 0.1], "kd": [0.8, 0.1, 0.1], "ks": [0.6, 0.6, 0.6], "shininess": 64, "model": "blinn-phong"},
    "grey": {"ka": [0.5, 0.5, 0.5], "kd": [0.5, 0.5, 0.5], "ks": [0, 0, 0], "shininess": 1}
  },
  "objects": [
    {"type": "sphere", "name": "ball", "material": "red", "center": [0, 0, 0], "radius": 1, "segments": 64, "rings": 32},
    {"type": "plane", "name": "ground", "material": "grey", "center": [0, -1, 0], "normal": [0, 1, 0], "size": [10, 10]}
  ]
}
)json";
}

}  // namespace phongref
