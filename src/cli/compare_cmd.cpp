// `phongref compare A B`: two images (or a scene, rendered) compared as OpenImageIO's idiff
// compares them: RMSE, largest difference and where, PSNR, the share of pixels over the
// thresholds; exit 0 pass, 1 warning, 2 failure (idiff's codes), 3 a file that cannot be read or
// images of different sizes.
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli/checks.h"
#include "cli/commands.h"
#include "compare/verdict.h"
#include "grade/measure.h"
#include "image/image.h"
#include "raster/render.h"
#include "scene/import_scene.h"

namespace phongref::cli {

namespace {

struct CompareCommand {
    std::string a, b, diff;
    bool linear = false, json = false;
    DiffThresholds t;
    double hard_fail = -1, hard_warn = -1, diff_scale = 100;
};

// An image file, or a scene file rendered by phongref (linear RGB either way).
Expected<Image> load_side(const std::string& path, bool linear_png) {
    if (scene_format_of(path)) {
        auto scene = load_scene_or_report(path);
        if (!scene) return scene.error();
        return render(*scene).color;
    }
    auto image = read_image(path, linear_png);
    if (!image) return image.error();
    if (image->channels() < 3) {  // grey: the same value in R, G and B
        Image rgb(image->width(), image->height(), 3);
        for (int y = 0; y < rgb.height(); ++y)
            for (int x = 0; x < rgb.width(); ++x)
                for (int c = 0; c < 3; ++c) rgb.at(x, y, c) = image->at(x, y, 0);
        return rgb;
    }
    if (image->channels() == 3) return image;
    Image rgb(image->width(), image->height(), 3);  // alpha is not compared
    for (int y = 0; y < rgb.height(); ++y)
        for (int x = 0; x < rgb.width(); ++x)
            for (int c = 0; c < 3; ++c) rgb.at(x, y, c) = image->at(x, y, c);
    return rgb;
}

int run_compare(CompareCommand cmd) {
    std::vector<NamedFile> inputs = scene_inputs(cmd.a, "input A");
    for (const NamedFile& f : scene_inputs(cmd.b, "input B")) inputs.push_back(f);
    if (!cmd.diff.empty() && !outputs_spare_inputs("compare", {{"--diff", cmd.diff}}, inputs)) return kUsage;
    if (cmd.hard_fail >= 0) cmd.t.hard_fail = cmd.hard_fail;
    if (cmd.hard_warn >= 0) cmd.t.hard_warn = cmd.hard_warn;
    auto a = load_side(cmd.a, cmd.linear);
    if (!a) {
        if (!scene_format_of(cmd.a)) report_error(a.error().message);
        return kBadInput;
    }
    auto b = load_side(cmd.b, cmd.linear);
    if (!b) {
        if (!scene_format_of(cmd.b)) report_error(b.error().message);
        return kBadInput;
    }
    if (a->width() != b->width() || a->height() != b->height()) {
        report_error("compare: " + cmd.a + " is " + std::to_string(a->width()) + "x" + std::to_string(a->height()) + ", " + cmd.b +
                     " is " + std::to_string(b->width()) + "x" + std::to_string(b->height()));
        return kBadInput;
    }
    // A rendered scene against a PNG: compare what a PNG can hold, values clamped to [0, 1].
    auto is_png = [&](const std::string& p) { return lower_extension(p) == ".png"; };
    if (scene_format_of(cmd.a) && is_png(cmd.b)) *a = displayable(*a, Encoding::srgb_png);
    if (scene_format_of(cmd.b) && is_png(cmd.a)) *b = displayable(*b, Encoding::srgb_png);
    DiffReport r = diff_images(*a, *b, cmd.t);
    // A scene as the reference: the grader's falloff and highlight measurements on the image.
    std::vector<CriterionResult> checks;
    if (scene_format_of(cmd.a) && !scene_format_of(cmd.b)) {
        auto scene = load_scene_or_report(cmd.a);
        if (!scene) return kBadInput;
        AssignmentScene as{"a", cmd.a, cmd.b, std::move(*scene)};
        const bool png = lower_extension(cmd.b) == ".png" && !cmd.linear;
        const SceneReference ref = make_reference(as, png ? Encoding::srgb_png : Encoding::linear_exr);
        for (CriterionKind k : {CriterionKind::falloff, CriterionKind::highlight_position, CriterionKind::highlight_size}) {
            checks.push_back(measure_criterion(ref, *b, Criterion{k, 1, default_tolerance(k)}));
            if (checks.back().verdict == Verdict::fail) r.verdict = DiffVerdict::fail;
        }
    }
    if (!cmd.diff.empty())
        if (auto ok = write_image(cmd.diff, heat_map(*a, *b, cmd.diff_scale)); !ok) {
            report_error(ok.error().message);
            return kRuntime;
        }
    const ImageMetrics& m = r.metrics;
    if (cmd.json) {
        nlohmann::json metrics;
        to_json(metrics, m);
        nlohmann::json j = {{"a", cmd.a}, {"b", cmd.b}, {"metrics", metrics}, {"verdict", to_string(r.verdict)},
                            {"thresholds", {{"fail", cmd.t.fail}, {"fail_percent", cmd.t.fail_percent}, {"warn", cmd.t.warn},
                                            {"warn_percent", cmd.t.warn_percent}}},
                            {"share_over_warn", r.share_over_warn}};
        if (cmd.t.hard_fail) j["thresholds"]["hard_fail"] = *cmd.t.hard_fail;
        if (cmd.t.hard_warn) j["thresholds"]["hard_warn"] = *cmd.t.hard_warn;
        if (!checks.empty()) {
            j["checks"] = nlohmann::json::array();
            for (const CriterionResult& c : checks)
                j["checks"].push_back({{"check", criterion_name(c.kind)}, {"status", to_string(c.verdict)},
                                       {"figure", std::isfinite(c.figure) ? nlohmann::json(c.figure) : nlohmann::json("inf")},
                                       {"tolerance", c.tolerance}, {"detail", c.detail}, {"reason", c.reason}});
        }
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        std::printf("compare %s %s (%dx%d, linear RGB)\n", cmd.a.c_str(), cmd.b.c_str(), a->width(), a->height());
        std::printf("  rmse %.6g, max |difference| %.6g at (%d, %d), psnr %.4g dB\n", m.rmse, m.max_abs, m.worst_x, m.worst_y, m.psnr);
        std::printf("  %.4g%% of pixels over the fail threshold %.3g, %.4g%% over the warn threshold %.3g\n",
                    100 * m.share_over_threshold, cmd.t.fail, 100 * r.share_over_warn, cmd.t.warn);
        for (const CriterionResult& c : checks)
            std::printf("  %s: %s (%s)\n", criterion_name(c.kind), to_string(c.verdict),
                        (c.verdict == Verdict::not_measurable ? c.reason : c.detail).c_str());
        std::printf("%s\n", to_string(r.verdict));
    }
    return int(r.verdict);
}

}  // namespace

void add_compare_command(CLI::App& app, Action& action) {
    auto cmd = std::make_shared<CompareCommand>();
    CLI::App* sub = app.add_subcommand("compare", "Compare two images (PNG, EXR, or a scene file, rendered) as idiff does; "
                                                  "exit 0 pass, 1 warning, 2 failure");
    sub->add_option("a", cmd->a, "Reference: an image or a scene file")->required();
    sub->add_option("b", cmd->b, "The image to judge (or a scene file)")->required();
    sub->add_flag("--linear", cmd->linear, "PNG values are linear (default: sRGB-encoded, decoded before comparing)");
    const CLI::Validator non_negative = number_in(0, 1e30);
    sub->add_option("--fail", cmd->t.fail, "A pixel fails when a channel differs by more than this")->check(non_negative)->capture_default_str();
    sub->add_option("--failpercent", cmd->t.fail_percent, "Failure when more than this percent of pixels fail")
        ->check(number_in(0, 100))->capture_default_str();
    sub->add_option("--hardfail", cmd->hard_fail, "Failure when any pixel differs by more than this")->check(non_negative);
    sub->add_option("--warn", cmd->t.warn, "A pixel warns when a channel differs by more than this")->check(non_negative)->capture_default_str();
    sub->add_option("--warnpercent", cmd->t.warn_percent, "Warning when more than this percent of pixels warn")
        ->check(number_in(0, 100))->capture_default_str();
    sub->add_option("--hardwarn", cmd->hard_warn, "Warning when any pixel differs by more than this")->check(non_negative);
    sub->add_option("--diff", cmd->diff, "Write a heat map of |A - B| (PNG)");
    sub->add_option("--diff-scale", cmd->diff_scale, "Heat map: white at |difference| = 1 / this")->check(number_in(1e-6, 1e9))->capture_default_str();
    sub->add_flag("--json", cmd->json, "Print the report as JSON");
    sub->callback([cmd, &action] { action = [cmd] { return run_compare(*cmd); }; });
}

}  // namespace phongref::cli
