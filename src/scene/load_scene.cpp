// JSON scene loader: parses, validates every field as it goes and builds the Scene model.
// Validation failures are thrown as a private LoadFailure inside this file and turned into one
// Error at the entry points, so a scene is either complete or not returned at all.
#include "scene/load_scene.h"
#include "scene/read_file.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <unordered_map>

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
// Largest magnitude of any number in a scene. The renderer works in float: with coordinates
// below 1e12, squared distances (1e24) and their products with colours stay far from float's
// 3.4e38, and no difference of two inputs (eye - target, say) can overflow a double either.
constexpr double kMaxMagnitude = 1e12;
// Singularity test for transforms, scale-invariant via Hadamard's inequality
// |det M| <= |row0| |row1| |row2|: a ratio below 1e-12 means the 3x3 block is singular to within
// the rounding of a few chained double operations (each ~1e-16 relative).
constexpr double kSingularRatio = 1e-12;

// Shortest round-trip form ("0.5", "180", "1e+300"), so that a number quoted in a message reads back to the same value.
std::string format_number(double d) {
    char buf[32];
    auto r = std::to_chars(buf, buf + sizeof buf, d);
    return std::string(buf, r.ptr);
}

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

// ", did you mean 'x'?" when some candidate is close (distance <= max(2, length/3), so that
// typos are caught but unrelated words get the full list instead) or starts with the word (an
// abbreviation such as "ortho"), else " (expected one of: ...)".
std::string suggestion(const std::string& word, const std::vector<std::string>& candidates) {
    const std::string* best = nullptr;
    size_t best_d = std::numeric_limits<size_t>::max();
    for (const auto& c : candidates) {
        size_t d = edit_distance(word, c);
        if (d < best_d) best_d = d, best = &c;
    }
    if (best && best_d <= std::max<size_t>(2, word.size() / 3)) return ", did you mean '" + *best + "'?";
    if (word.size() >= 2)
        for (const auto& c : candidates)
            if (c.rfind(word, 0) == 0) return ", did you mean '" + c + "'?";
    std::string list;
    for (const auto& c : candidates) list += (list.empty() ? "" : ", ") + c;
    return " (expected one of: " + list + ")";
}

class Reader {
public:
    Reader(std::string file, std::string base_dir, bool allow_outside)
        : file_(std::move(file)), base_dir_(std::move(base_dir)), allow_outside_(allow_outside) {}

    [[noreturn]] void fail(const std::string& place, const std::string& cause) const {
        throw LoadFailure{file_ + ": " + (place.empty() ? std::string("/") : place) + ": " + cause};
    }

    Scene scene(const json& root) const;

private:
    std::string file_, base_dir_;
    bool allow_outside_ = false;

    // ---- generic field readers; p is always the JSON pointer of the value being read ----

    void expect_object(const json& j, const std::string& p, const std::string& what) const {
        if (!j.is_object()) fail(p, what + " must be an object, got " + j.type_name());
    }
    void check_keys(const json& j, const std::string& p, std::initializer_list<const char*> allowed) const {
        std::vector<std::string> names(allowed.begin(), allowed.end());
        for (const auto& item : j.items())
            if (std::find(names.begin(), names.end(), item.key()) == names.end())
                fail(child(p, item.key()), "unknown key '" + item.key() + "'" + suggestion(item.key(), names));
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
            fail(p, name + " is " + format_number(d) + ", beyond the supported magnitude 1e12");
        return d;
    }
    double non_negative(const json& j, const std::string& p, const std::string& name) const {
        double d = number(j, p, name);
        if (d < 0) fail(p, name + " is " + format_number(d) + ", must be >= 0");
        return d;
    }
    double positive(const json& j, const std::string& p, const std::string& name) const {
        double d = number(j, p, name);
        if (!(d > 0)) fail(p, name + " is " + format_number(d) + ", must be > 0");
        return d;
    }
    long long integer(const json& j, const std::string& p, const std::string& name) const {
        double d = number(j, p, name);
        // 2^53: the largest range in which every double is an integer exactly representable.
        if (d != std::floor(d) || std::abs(d) > 9007199254740992.0)
            fail(p, name + " must be an integer, got " + format_number(d));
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
            fail(p, "unknown " + name + " '" + s + "'" + suggestion(s, allowed));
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
        std::vector<double> r;
        for (size_t i = 0; i < n; ++i) r.push_back(number(j[i], child(p, i), name + "[" + std::to_string(i) + "]"));
        return r;
    }
    Vec3d vec3(const json& j, const std::string& p, const std::string& name) const {
        auto v = numbers(j, p, name, 3);
        return {v[0], v[1], v[2]};
    }
    // A unit direction; anything that normalises to a finite unit vector is accepted.
    Vec3d direction(const json& j, const std::string& p, const std::string& name) const {
        Vec3d v = vec3(j, p, name);
        double len = length(v);
        if (!(len > 0) || !std::isfinite(len)) fail(p, name + " is zero-length (or too long to normalise)");
        // A direction already unit to rounding is kept as written: dividing it by its computed
        // length (1 +- an ulp for a third of unit doubles) would move its last bit, so a scene
        // phongref wrote would not read back the same.
        if (std::abs(len - 1) <= 4e-16) return v;
        return v / len;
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
            if (c[i] < 0) fail(p, name + " has a negative component (" + format_number(c[i]) + "); colours must be >= 0");
        return c;
    }
    Attenuation attenuation(const json& j, const std::string& p) const {
        auto v = numbers(j, p, "attenuation", 3);
        for (int i = 0; i < 3; ++i)
            if (v[i] < 0)
                fail(p, "attenuation[" + std::to_string(i) + "] is " + format_number(v[i]) + ", must be >= 0");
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

Scene Reader::scene(const json& root) const {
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
        // nlohmann's object is a std::map, so materials are indexed in sorted name order.
        for (const auto& item : m->items())
            s.materials.push_back(material(item.value(), child("/materials", item.key()), item.key()));
    }
    const json& objs = array(require(root, "", "objects"), "/objects", "objects");
    for (size_t i = 0; i < objs.size(); ++i) s.objects.push_back(object(objs[i], child("/objects", i), i, s.materials));
    if (const json* c = find(root, "crossval")) {
        expect_object(*c, "/crossval", "crossval");
        check_keys(*c, "/crossval", {"rmse", "max_abs", "falloff_rel", "highlight_px", "highlight_width_rel", "pixel_share"});
        auto opt = [&](const char* key, std::optional<double>& out) {
            if (const json* v = find(*c, key)) out = non_negative(*v, child("/crossval", key), key);
        };
        opt("rmse", s.crossval.rmse);
        opt("max_abs", s.crossval.max_abs);
        opt("falloff_rel", s.crossval.falloff_rel);
        opt("highlight_px", s.crossval.highlight_px);
        opt("highlight_width_rel", s.crossval.highlight_width_rel);
        opt("pixel_share", s.crossval.pixel_share);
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
        if (!(fov > 0 && fov < 180)) fail(q, "fov_y is " + format_number(fov) + ", must be in (0, 180) degrees");
        cam.projection = PerspectiveCamera{fov};
    } else {
        cam.projection = OrthographicCamera{positive(require(j, p, "height"), child(p, "height"), "height")};
    }
    cam.near = 0.1;
    cam.far = 1000;
    if (const json* n = find(j, "near")) cam.near = positive(*n, child(p, "near"), "near");
    if (const json* fr = find(j, "far")) cam.far = number(*fr, child(p, "far"), "far");
    if (!(cam.far > cam.near))
        fail(child(p, "far"), "far (" + format_number(cam.far) + ") must be greater than near (" + format_number(cam.near) + ")");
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
        if (!(s.cutoff > 0 && s.cutoff <= 90)) fail(q, "cutoff is " + format_number(s.cutoff) + ", must be in (0, 90] degrees");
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
            if (!(sz[i] > 0)) fail(sp, "size[" + std::to_string(i) + "] is " + format_number(sz[i]) + ", must be > 0");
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
                fail(child(p, "max"), "max[" + std::to_string(i) + "] (" + format_number(b.max[i]) +
                                          ") must be greater than min[" + std::to_string(i) + "] (" +
                                          format_number(b.min[i]) + ")");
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
        std::vector<std::string> names;
        for (const auto& mat : materials) names.push_back(mat.name);
        auto it = std::find(names.begin(), names.end(), name);
        if (it == names.end()) {
            if (names.empty()) fail(q, "unknown material '" + name + "' (the scene defines no materials)");
            fail(q, "unknown material '" + name + "'" + suggestion(name, names));
        }
        o.material = int(it - names.begin());
    } else if (materials.size() == 1) {
        o.material = 0;
    } else {
        fail(p, "missing required field 'material' (required because the scene defines " +
                    std::to_string(materials.size()) + " materials, not exactly one)");
    }
    if (const json* t = find(j, "transform")) o.transform = transform(*t, child(p, "transform"));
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
        fail(p, "transform is singular (determinant of its 3x3 part is " + format_number(det) + ")");
    for (double e : m.m)
        if (!std::isfinite(e)) fail(p, "transform has a non-finite entry");
    return m;
}

void Reader::check_triangles(const TriangleMesh& m, const std::string& p) const {
    if (m.triangles.empty()) fail(p, "mesh has no triangles");
    if (!m.normals.empty() && m.normals.size() != m.positions.size())
        fail(p, "mesh has " + std::to_string(m.normals.size()) + " normals but " + std::to_string(m.positions.size()) +
                    " positions; normals must be absent or one per position");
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


TriangleMesh Reader::obj_mesh(const json& j, const std::string& p) const {
    std::string fp = child(p, "file");
    std::string file = string(require(j, p, "file"), fp, "file");
    if (file.empty()) fail(fp, "file is empty");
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
    if (!std::ifstream(path, std::ios::binary)) fail(fp, "cannot read mesh file '" + path.string() + "'");

    // The file through a stream and no material reader: materials are ignored here
    // (docs/scene-format.md), so an `mtllib` line must not make tinyobjloader open anything,
    // least of all a file outside the scene's folder (found by tests/fuzz: /dev/zero).
    std::ifstream obj_file(path, std::ios::binary);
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

// A parser callback that notes the JSON pointer of the first key repeated within one object:
// nlohmann keeps the last of two equal keys without a word, so a scene with "kd" twice would
// silently lose the first. It tracks the path as the parser reports its events.
struct RepeatedKey {
    std::string pointer, key;  // the first key that appears twice in one object, if any
};
json::parser_callback_t duplicate_key_finder(RepeatedKey& duplicate) {
    struct Level {
        bool object;
        std::set<std::string> keys;
        std::string key;   // objects: the current key
        long elements = 0; // arrays: elements begun so far
    };
    auto levels = std::make_shared<std::vector<Level>>();
    return [levels, &duplicate](int, json::parse_event_t event, json& parsed) {
        auto& L = *levels;
        auto pointer = [&] {
            std::string p;
            for (const Level& l : L) p += "/" + (l.object ? escape_token(l.key) : std::to_string(l.elements - 1));
            return p;
        };
        auto begin_element = [&] {
            if (!L.empty() && !L.back().object) ++L.back().elements;
        };
        switch (event) {
            case json::parse_event_t::object_start:
            case json::parse_event_t::array_start:
                begin_element();
                L.push_back({event == json::parse_event_t::object_start, {}, {}, 0});
                break;
            case json::parse_event_t::object_end:
            case json::parse_event_t::array_end:
                if (!L.empty()) L.pop_back();
                break;
            case json::parse_event_t::key:
                if (!L.empty()) {
                    L.back().key = parsed.get<std::string>();
                    if (!L.back().keys.insert(L.back().key).second && duplicate.pointer.empty())
                        duplicate = {pointer(), L.back().key};
                }
                break;
            case json::parse_event_t::value:
                begin_element();
                break;
        }
        return true;
    };
}

}  // namespace

Expected<Scene> load_scene_text(const std::string& json_text, const std::string& file_label, const std::string& base_dir,
                                const LoadOptions& options) {
    json root;
    RepeatedKey duplicate;
    try {
        root = json::parse(json_text, duplicate_key_finder(duplicate));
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
    if (!duplicate.pointer.empty())
        return Error{file_label + ": " + duplicate.pointer + ": key '" + duplicate.key +
                     "' appears twice in this object (a JSON parser keeps only one of them)"};
    try {
        return Reader(file_label, base_dir, options.allow_outside).scene(root);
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
