// The fuzz targets' shared helpers (fuzz_support.h).
#include "fuzz_support.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <system_error>
#include <variant>

#include "scene/load_scene.h"

namespace phongref::fuzz {

namespace fs = std::filesystem;

std::vector<std::string_view> split_parts(std::string_view input, size_t max_parts) {
    std::vector<std::string_view> parts;
    while (parts.size() + 1 < max_parts) {
        const size_t at = input.find(kPartMarker);
        if (at == std::string_view::npos) break;
        parts.push_back(input.substr(0, at));
        input.remove_prefix(at + kPartMarker.size());
    }
    parts.push_back(input);
    return parts;
}

namespace {

fs::path make_scratch_dir() {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/phongref-fuzz-XXXXXX";
    if (!mkdtemp(pattern.data())) {
        std::perror("phongref fuzz: mkdtemp");
        std::abort();
    }
    // Canonical, so that the loaders' inside-the-folder checks compare like with like even when
    // $TMPDIR is reached through a symbolic link.
    return fs::canonical(pattern);
}

// Static storage so that it outlives every input; removed by the atexit hook (a crash leaves
// it behind, which is what one wants when reproducing by hand).
fs::path* scratch = nullptr;

void remove_scratch() {
    std::error_code ec;
    if (scratch) fs::remove_all(*scratch, ec);
}

}  // namespace

const fs::path& scratch_dir() {
    if (!scratch) {
        scratch = new fs::path(make_scratch_dir());
        std::atexit(remove_scratch);
    }
    return *scratch;
}

std::string put_parts(const std::vector<std::string_view>& parts, const std::vector<std::string>& names) {
    for (size_t i = 0; i < names.size(); ++i) {
        const fs::path path = scratch_dir() / names[i];
        std::error_code ec;
        if (i >= parts.size()) {
            fs::remove(path, ec);
            continue;
        }
        std::ofstream out(path, std::ios::binary | std::ios::trunc);
        out.write(parts[i].data(), std::streamsize(parts[i].size()));
        if (!out) {
            std::fprintf(stderr, "phongref fuzz: cannot write %s\n", path.c_str());
            std::abort();
        }
    }
    return (scratch_dir() / names[0]).string();
}

namespace {

[[noreturn]] void broken(const char* loader, const std::string& what) {
    std::fprintf(stderr, "phongref fuzz: %s returned a scene that breaks its contract: %s\n", loader, what.c_str());
    std::abort();
}

// The bound every loader puts on numbers (load_scene.cpp, import_gltf.cpp, import_obj.cpp).
constexpr double kMaxMagnitude = kMaxSceneMagnitude;

bool bounded(const Vec3d& v) {
    return is_finite(v) && std::abs(v.x) <= kMaxMagnitude && std::abs(v.y) <= kMaxMagnitude && std::abs(v.z) <= kMaxMagnitude;
}

void check_mesh(const TriangleMesh& m, const char* loader, const std::string& who) {
    if (m.triangles.empty()) broken(loader, who + ": a mesh with no triangles");
    if (!m.normals.empty() && m.normals.size() != m.positions.size())
        broken(loader, who + ": " + std::to_string(m.normals.size()) + " normals for " + std::to_string(m.positions.size()) + " positions");
    for (const auto& t : m.triangles)
        for (uint32_t i : t)
            if (i >= m.positions.size()) broken(loader, who + ": triangle index " + std::to_string(i) + " out of range");
    for (const Vec3d& p : m.positions)
        if (!bounded(p)) broken(loader, who + ": a position that is not finite or beyond 1e12");
    for (const Vec3d& n : m.normals)
        if (!is_finite(n) || !(length(n) > 0)) broken(loader, who + ": a normal that is not finite or zero-length");
}

}  // namespace

void check_scene(const Scene& s, const char* loader) {
    const Camera& c = s.camera;
    if (c.width < 1 || c.height < 1 || c.width > kMaxImageSide || c.height > kMaxImageSide ||
        int64_t(c.width) * c.height > kMaxImagePixels)
        broken(loader, "image " + std::to_string(c.width) + "x" + std::to_string(c.height) + " beyond the limits");
    if (!bounded(c.eye) || !bounded(c.target) || !is_finite(c.up)) broken(loader, "a camera vector that is not finite");
    if (c.eye == c.target) broken(loader, "camera target equals eye");
    if (!std::isfinite(c.near) || !std::isfinite(c.far) || !(c.near > 0) || !(c.far > c.near))
        broken(loader, "camera near/far not 0 < near < far, both finite");
    if (!is_finite(Vec3d{s.ambient.r, s.ambient.g, s.ambient.b})) broken(loader, "ambient not finite");
    for (const Light& l : s.lights) {
        const std::string who = "light '" + l.name + "'";
        for (const Rgbd& c : {l.colours.La, l.colours.Ld, l.colours.Ls})
            if (!bounded(Vec3d{c.r, c.g, c.b}) || c.r < 0 || c.g < 0 || c.b < 0) broken(loader, who + ": a colour not within [0, 1e12]");
        auto attenuation_ok = [](const Attenuation& a) {
            return std::isfinite(a.a) && std::isfinite(a.b) && std::isfinite(a.c) && a.a >= 0 && a.b >= 0 && a.c >= 0 &&
                   (a.a > 0 || a.b > 0 || a.c > 0);
        };
        if (const auto* p = std::get_if<PointLight>(&l.kind)) {
            if (!bounded(p->position) || !attenuation_ok(p->attenuation)) broken(loader, who + ": position or attenuation");
        } else if (const auto* d = std::get_if<DirectionalLight>(&l.kind)) {
            if (!is_finite(d->direction) || !(length(d->direction) > 0)) broken(loader, who + ": direction");
        } else if (const auto* sp = std::get_if<SpotLight>(&l.kind)) {
            if (!bounded(sp->position) || !is_finite(sp->direction) || !(length(sp->direction) > 0) ||
                !(sp->cutoff > 0 && sp->cutoff <= 90) || !std::isfinite(sp->exponent) || !(sp->exponent >= 0) ||
                !attenuation_ok(sp->attenuation))
                broken(loader, who + ": spot light fields");
        }
    }
    for (const Material& m : s.materials)
        for (const Rgbd& c : {m.ka, m.kd, m.ks, m.ke})
            if (!bounded(Vec3d{c.r, c.g, c.b}) || c.r < 0 || c.g < 0 || c.b < 0 || !(m.shininess >= 0) ||
                !(m.shininess <= kMaxSceneMagnitude))
                broken(loader, "material '" + m.name + "': a colour or shininess not within [0, 1e12]");
    for (size_t i = 0; i < s.objects.size(); ++i) {
        const Object& o = s.objects[i];
        const std::string who = "object " + std::to_string(i) + " '" + o.name + "'";
        if (o.material < 0 || size_t(o.material) >= s.materials.size())
            broken(loader, who + ": material index " + std::to_string(o.material) + " with " +
                               std::to_string(s.materials.size()) + " materials");
        for (double v : o.transform.m)
            if (!std::isfinite(v)) broken(loader, who + ": a transform that is not finite");
        // The native loader's bound on where an object ends up (nested glTF scales overflowed).
        if (!(world_reach(o) <= kMaxSceneMagnitude)) broken(loader, who + ": reaches beyond 1e12 in world space");
        if (const auto* sphere = std::get_if<Sphere>(&o.shape)) {
            // Beyond these the tessellation (done when rendering) would not fit in memory.
            if (sphere->segments < kMinSphereSegments || sphere->segments > kMaxSphereSegments ||
                sphere->rings < kMinSphereRings || sphere->rings > kMaxSphereRings)
                broken(loader, who + ": sphere tessellation beyond the limits");
            if (!std::isfinite(sphere->radius) || !(sphere->radius > 0)) broken(loader, who + ": sphere radius not > 0");
        } else if (const auto* mesh = std::get_if<TriangleMesh>(&o.shape)) {
            check_mesh(*mesh, loader, who);
        }
    }
}

void note_outcome(const char* loader, const std::string* error) {
    static const bool verbose = std::getenv("PHONGREF_FUZZ_VERBOSE") != nullptr;
    if (verbose) std::fprintf(stderr, "%s: %s\n", loader, error ? error->c_str() : "loaded");
}

std::optional<Scene> load_native_input(const uint8_t* data, size_t size) {
    const auto parts = split_parts({reinterpret_cast<const char*>(data), size}, 3);
    put_parts({parts.begin() + 1, parts.end()}, {"mesh.obj", "mesh.mtl"});
    // base_dir is the scratch folder: relative mesh paths resolve there and nothing outside it
    // may be read (allow_outside stays off).
    auto scene = load_scene_text(std::string(parts[0]), "fuzz.json", scratch_dir().string());
    note_outcome("load_scene_text", scene ? nullptr : &scene.error().message);
    if (!scene) return std::nullopt;
    check_scene(*scene, "load_scene_text");
    return std::move(*scene);
}

}  // namespace phongref::fuzz
