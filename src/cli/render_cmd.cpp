// `phongref render`: rasterise (or ray-cast, --analytic) a scene to PNG or EXR, with passes.
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include "cli/checks.h"
#include "cli/commands.h"
#include "image/image.h"
#include "analytic/raycast.h"
#include "raster/render.h"
#include "scene/load_scene.h"
#include "base/format.h"
#include "base/text_file.h"

namespace phongref::cli {

namespace {

struct RenderCommand {
    std::string scene, output, shading, passes_dir;
    int aa = 1, threads = 0;
    bool analytic = false, per_light = false, quiet = false;
    std::vector<std::string> mistake_names;
    double shininess_factor = 1;
    bool shininess_factor_given = false;
    bool skip_outside_cone = false;
    Mistakes mistakes;  // from the three above
};

// --mistake NAME (repeatable) and --shininess-factor X into a Mistakes; false after reporting.
bool parse_mistakes(RenderCommand& cmd) {
    for (const std::string& name : cmd.mistake_names) {
        const std::optional<Mistake> m = parse_mistake(name);
        if (!m) {
            std::string known;
            for (Mistake k : kAllMistakes) known += (known.empty() ? "" : ", ") + std::string(mistake_name(k));
            report_error("--mistake " + name + ": unknown mistake; known: " + known);
            return false;
        }
        cmd.mistakes.add(*m);
    }
    const bool scaled = cmd.mistakes.has(Mistake::shininess_scaled);
    if (cmd.shininess_factor_given && !scaled) {
        report_error("--shininess-factor needs --mistake shininess-scaled");
        return false;
    }
    if (scaled && !cmd.shininess_factor_given) {
        report_error("--mistake shininess-scaled needs --shininess-factor X");
        return false;
    }
    if (cmd.shininess_factor_given) {
        const double f = cmd.shininess_factor;
        if (!(f >= 0) || !std::isfinite(f)) {
            report_error("--shininess-factor " + format_shortest(f) + ": must be a finite number >= 0");
            return false;
        }
        cmd.mistakes.shininess_factor = f;
    }
    // The loop's second form (docs/mistakes.md, specular-unclamped) only changes the mistakes
    // whose terms can be NaN at a spot light.
    if (cmd.skip_outside_cone && !cmd.mistakes.has(Mistake::specular_unclamped) && !cmd.mistakes.has(Mistake::unnormalised_half_vector)) {
        report_error("--skip-outside-cone needs --mistake specular-unclamped or --mistake unnormalised-half-vector");
        return false;
    }
    cmd.mistakes.skip_outside_cone = cmd.skip_outside_cone;
    if (cmd.analytic && !cmd.mistakes.empty()) {
        report_error("--mistake is an option of the rasteriser; --analytic renders the model as specified");
        return false;
    }
    return true;
}

// Case-insensitive, as the image writer treats extensions.
bool has_extension(const std::string& path, const char* ext) {
    std::string e = std::filesystem::path(path).extension().string();
    for (char& ch : e) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    return e == ext;
}

// The passes' file stems in the order write_passes writes them, with per-light passes for
// `lights` lights (0: none).
std::vector<std::string> pass_names(size_t lights) {
    std::vector<std::string> names = {"ambient", "diffuse", "specular", "normal", "depth", "coverage"};
    for (size_t i = 0; i < lights; ++i)
        for (const char* kind : {"diffuse_light", "specular_light", "lambert_light"}) names.push_back(kind + std::to_string(i));
    return names;
}

// Every file the render writes, for the check against its inputs.
std::vector<NamedFile> render_outputs(const RenderCommand& cmd, size_t lights) {
    std::vector<NamedFile> outputs = {{"-o", cmd.output}};
    if (!cmd.passes_dir.empty())
        for (const std::string& name : pass_names(cmd.per_light ? lights : 0))
            outputs.push_back({"--passes", (std::filesystem::path(cmd.passes_dir) / (name + ".exr")).string()});
    return outputs;
}

// Writes the passes as linear float EXR files into dir (docs/cli.md lists the names).
int write_passes(const RenderPasses& p, const std::string& dir) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) {
        report_error(dir + ": cannot create the passes folder: " + ec.message());
        return kRuntime;
    }
    const std::vector<std::string> names = pass_names(p.diffuse_light.size());
    std::vector<const Image*> images = {&p.ambient, &p.diffuse, &p.specular, &p.normal, &p.depth, &p.coverage};
    for (size_t i = 0; i < p.diffuse_light.size(); ++i)
        images.insert(images.end(), {&p.diffuse_light[i], &p.specular_light[i], &p.lambert_light[i]});
    for (size_t k = 0; k < names.size(); ++k) {
        auto written = write_image((std::filesystem::path(dir) / (names[k] + ".exr")).string(), *images[k]);
        if (!written) {
            report_error(written.error().message);
            return kRuntime;
        }
    }
    return kOk;
}

int run_render(const RenderCommand& cmd, const Scene& scene) {
    RenderOptions options;
    options.aa = cmd.aa;
    options.threads = cmd.threads;
    if (cmd.shading == "flat") options.shading = ShadingMode::flat;
    if (cmd.shading == "gouraud") options.shading = ShadingMode::gouraud;
    if (cmd.shading == "phong") options.shading = ShadingMode::phong;
    options.passes = !cmd.passes_dir.empty();
    options.per_light = cmd.per_light;
    options.mistakes = cmd.mistakes;
    const int64_t samples = int64_t(scene.camera.width) * scene.camera.height * cmd.aa * cmd.aa;
    if (samples > kMaxImagePixels) {
        report_error("--aa " + std::to_string(cmd.aa) + " asks for " + std::to_string(samples) +
                     " samples, more than the limit of " + std::to_string(kMaxImagePixels));
        return kUsage;
    }
    // Per-light passes of many lights at the pixel limit would be tens of GB of float images.
    // Refuse before allocating rather than be killed half-way.
    const int64_t pixels = int64_t(scene.camera.width) * scene.camera.height;
    const int64_t floats_per_pixel = 3 + (options.passes ? 14 : 0) + (options.per_light ? 7 * int64_t(scene.lights.size()) : 0);
    const int64_t bytes = pixels * floats_per_pixel * int64_t(sizeof(float));
    if (bytes > kMaxRenderBytes) {
        report_error(cmd.scene + ": the " + (options.per_light ? "per-light passes" : options.passes ? "passes" : "image") +
                     " at " + std::to_string(pixels) + " pixels need " + std::to_string(bytes >> 20) +
                     " MiB of float images, more than the limit of " + std::to_string(kMaxRenderBytes >> 20) +
                     " MiB (lower the image size or the number of lights)");
        return kUsage;
    }
    RenderResult result;
    if (cmd.analytic) {
        // The exact reference has no facets or vertices to shade flat or Gouraud: say so rather
        // than let a scene that asks for them look as if it had been honoured.
        if (!options.shading && scene.shading != ShadingMode::phong && !cmd.quiet)
            std::printf("note: %s asks for %s shading; --analytic evaluates the model at every sample (Phong shading)\n",
                        cmd.scene.c_str(), scene.shading == ShadingMode::flat ? "flat" : "Gouraud");
        auto r = render_analytic(scene, options);
        if (!r) {
            report_error(cmd.scene + ": " + r.error().message);
            return kBadInput;
        }
        result = std::move(r.value());
    } else {
        result = render(scene, options);
    }
    {
        // The colour image and every pass, or none of them: a failing pass must not leave the
        // image (and the passes before it) looking like a finished render.
        OutputBatch batch;
        auto written = write_image(cmd.output, result.color);
        if (!written) {
            report_error(written.error().message);
            return kRuntime;
        }
        if (options.passes) {
            if (int code = write_passes(result.passes, cmd.passes_dir); code != kOk) return code;
        }
        if (auto ok = batch.commit(); !ok) {
            report_error(ok.error().message);
            return kRuntime;
        }
    }
    if (std::getenv("PHONGREF_STAGE_TIMES"))
        std::fprintf(stderr, "stages (ms): tessellate %.2f vertex %.2f setup %.2f tiles %.2f\n",
                     result.stats.tessellate_seconds * 1e3, result.stats.vertex_seconds * 1e3, result.stats.setup_seconds * 1e3,
                     result.stats.tiles_seconds * 1e3);
    if (!cmd.quiet && cmd.analytic)
        std::printf("wrote %s (%dx%d, analytic ray casting, %.1f ms)\n", cmd.output.c_str(), result.color.width(),
                    result.color.height(), result.stats.seconds * 1e3);
    else if (!cmd.quiet)
        std::printf("wrote %s (%dx%d, %zu triangles, rasterised, %.1f ms)\n", cmd.output.c_str(), result.color.width(),
                    result.color.height(), result.stats.triangles_in, result.stats.seconds * 1e3);
    return kOk;
}

}  // namespace

int render_default_scene() {
    auto scene = load_scene_text(default_scene_json(), "<default scene>", ".");
    if (!scene) {
        report_error(scene.error().message);
        return kRuntime;
    }
    RenderCommand cmd;
    cmd.scene = "<default scene>";
    cmd.output = "phongref-default.png";
    return run_render(cmd, scene.value());
}

void add_render_command(CLI::App& app, Action& action) {
    auto cmd = std::make_shared<RenderCommand>();
    CLI::App* sub = app.add_subcommand("render", "Render a scene with the system-of-record rasteriser (or --analytic)");
    sub->add_option("scene", cmd->scene, "Scene file (JSON, docs/scene-format.md); omit for the embedded default scene");
    sub->add_option("-o,--output", cmd->output, "Output image: .png (sRGB, clamped) or .exr (linear float)")
        ->required();
    sub->add_option("--aa", cmd->aa, "N x N ordered-grid samples per pixel")->check(CLI::Range(1, 16));
    sub->add_option("--threads", cmd->threads, "Worker threads (0: all cores)")->check(CLI::Range(0, 256));
    sub->add_option("--shading", cmd->shading, "Override the scene's shading mode")
        ->check(CLI::IsMember({"flat", "gouraud", "phong"}));
    sub->add_option("--passes", cmd->passes_dir, "Also write the passes (AOVs) as EXR files into this folder");
    sub->add_flag("--per-light", cmd->per_light, "With --passes: also per-light diffuse, specular and n.l passes");
    sub->add_flag("--analytic", cmd->analytic, "Ray-cast the exact spheres and planes in double precision instead");
    sub->add_option("--mistake", cmd->mistake_names,
                    "Inject a common student mistake (repeatable; docs/mistakes.md lists the names)")
        ->expected(1)
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
    CLI::Option* factor_option = sub->add_option("--shininess-factor", cmd->shininess_factor,
                                                 "With --mistake shininess-scaled: the factor on every shininess")
                                      // 1e12: the scene loader's bound on any number it reads
                                      ->check(number_in(0, 1e12));
    sub->add_flag("--skip-outside-cone", cmd->skip_outside_cone,
                  "With --mistake specular-unclamped or unnormalised-half-vector: the light loop skips a spot "
                  "light outside its cone (`continue`), so its NaN stays inside the cone");
    sub->add_flag("-q,--quiet", cmd->quiet, "Print nothing on success");
    sub->callback([cmd, factor_option, &action] {
        action = [cmd, factor_option] {
            if (!has_extension(cmd->output, ".png") && !has_extension(cmd->output, ".exr")) {
                report_error(cmd->output + ": output must end in .png or .exr");
                return int(kUsage);
            }
            if (cmd->per_light && cmd->passes_dir.empty()) {
                report_error("--per-light needs --passes DIR");
                return int(kUsage);
            }
            // Before loading, -o and the passes every render writes; the per-light passes are
            // named after the scene's lights, so they are checked once it is loaded.
            if (!cmd->scene.empty() && !outputs_spare_inputs("render", render_outputs(*cmd, 0), scene_inputs(cmd->scene)))
                return int(kUsage);
            cmd->shininess_factor_given = factor_option->count() > 0;
            if (!parse_mistakes(*cmd)) return int(kUsage);
            Expected<Scene> scene = cmd->scene.empty() ? load_scene_text(default_scene_json(), "<default scene>", ".")
                                                       : load_scene_or_report(cmd->scene);
            if (!scene) return int(kBadInput);
            if (!cmd->scene.empty() && cmd->per_light && !outputs_spare_inputs("render", render_outputs(*cmd, scene->lights.size()),
                                                             scene_inputs(cmd->scene)))
                return int(kUsage);
            if (cmd->scene.empty()) cmd->scene = "<default scene>";
            return run_render(*cmd, scene.value());
        };
    });
}

}  // namespace phongref::cli
