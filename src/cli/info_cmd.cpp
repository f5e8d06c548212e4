// `phongref info`: validate a scene and summarise what it contains and which terms it uses.
#include <cstdio>
#include <memory>

#include "cli/commands.h"
#include "scene/tessellate.h"
#include "shading/phong.h"

namespace phongref::cli {

namespace {

const char* light_kind(const Light& l) {
    if (std::holds_alternative<PointLight>(l.kind)) return "point";
    if (std::holds_alternative<DirectionalLight>(l.kind)) return "directional";
    return "spot";
}

const char* shape_kind(const Shape& s) {
    switch (s.index()) {
        case 0: return "sphere";
        case 1: return "plane";
        case 2: return "box";
        default: return "mesh";
    }
}

const char* mode_name(ShadingMode m) {
    return m == ShadingMode::flat ? "flat" : (m == ShadingMode::gouraud ? "gouraud" : "phong");
}

void print_rgb(const char* label, Rgbd c) { std::printf(" %s (%g, %g, %g)", label, c.r, c.g, c.b); }

int run_info(const std::string& path) {
    auto loaded = load_scene_or_report(path);
    if (!loaded) return kBadInput;
    const Scene& s = loaded.value();
    const auto meshes = tessellate(s);
    std::printf("%s: valid\n", path.c_str());
    if (!s.description.empty()) std::printf("  %s\n", s.description.c_str());
    const bool perspective = std::holds_alternative<PerspectiveCamera>(s.camera.projection);
    std::printf("image %dx%d, %s camera eye (%g, %g, %g) target (%g, %g, %g)", s.camera.width, s.camera.height,
                perspective ? "perspective" : "orthographic", s.camera.eye.x, s.camera.eye.y, s.camera.eye.z,
                s.camera.target.x, s.camera.target.y, s.camera.target.z);
    if (perspective) std::printf(" fov_y %g", std::get<PerspectiveCamera>(s.camera.projection).fov_y);
    std::printf("\nshading %s, %s-sided", mode_name(s.shading), s.two_sided ? "two" : "one");
    print_rgb("global ambient", s.ambient);
    std::printf("\n%zu light(s):\n", s.lights.size());
    for (const Light& l : s.lights) {
        std::printf("  %s: %s", l.name.c_str(), light_kind(l));
        print_rgb("La", l.colours.La);
        print_rgb("Ld", l.colours.Ld);
        print_rgb("Ls", l.colours.Ls);
        std::visit([](const auto& k) {
            using K = std::decay_t<decltype(k)>;
            if constexpr (!std::is_same_v<K, DirectionalLight>)
                if (!k.attenuation.is_none())
                    std::printf(" attenuation 1/(%g + %g d + %g d^2)", k.attenuation.a, k.attenuation.b, k.attenuation.c);
        }, l.kind);
        std::printf("\n");
    }
    std::printf("%zu material(s):\n", s.materials.size());
    for (const Material& m : s.materials) {
        std::printf("  %s: %s shininess %g", m.name.c_str(), m.model == SpecularModel::phong ? "phong" : "blinn-phong",
                    m.shininess);
        print_rgb("ka", m.ka);
        print_rgb("kd", m.kd);
        print_rgb("ks", m.ks);
        if (!is_black(m.ke)) print_rgb("ke", m.ke);
        std::printf("\n");
    }
    std::printf("%zu object(s), %zu triangles:\n", s.objects.size(), triangle_count(meshes));
    for (size_t i = 0; i < s.objects.size(); ++i)
        std::printf("  %s: %s, material %s, %zu triangles\n", s.objects[i].name.empty() ? ("#" + std::to_string(i)).c_str() : s.objects[i].name.c_str(),
                    shape_kind(s.objects[i].shape), s.materials[s.objects[i].material].name.c_str(),
                    meshes[i].triangles.size());
    return kOk;
}

}  // namespace

void add_info_command(CLI::App& app, Action& action) {
    auto path = std::make_shared<std::string>();
    CLI::App* sub = app.add_subcommand("info", "Validate a scene file and summarise it");
    sub->add_option("scene", *path, "Scene file (JSON)")->required();
    sub->callback([path, &action] { action = [path] { return run_info(*path); }; });
}

}  // namespace phongref::cli
