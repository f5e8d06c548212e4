// `phongref crossval`: render scenes (files, or generated with --random) with phongref and with
// POV-Ray and/or Blender and compare them through the cross-validation core; with --mutate the
// external renderer draws a deliberately wrong scene, to measure that the checks catch it.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <sstream>

#include "cli/commands.h"
#include "crossval/blender_adapter.h"
#include "crossval/core.h"
#include "crossval/mutation_run.h"
#include "crossval/povray_adapter.h"
#include "scene/load_scene.h"
#include "scene/text_file.h"
#include "scenegen/mutate.h"
#include "scenegen/random_scene.h"

namespace phongref::cli {

namespace {

namespace fs = std::filesystem;

// --random N at most this: 10,000 scenes of both renderers take most of a day on two cores
// (docs/crossval-report.md measures ~2-5 s a scene), so a larger N is far more likely a typo.
constexpr long kMaxRandomScenes = 10000;
// Scenes cross-validated per batch: every scene's phongref passes stay in memory until its
// batch's external renders are back (~10 MB a scene at the generator's sizes), and Blender
// starts once per batch (~2 s).
constexpr size_t kBatchScenes = 16;

struct CrossvalCommand {
    std::vector<std::string> scenes;
    std::vector<std::string> with{"povray"};
    std::string out_dir, seed_text = "1", mutate, mesh_dir = PHONGREF_MESH_DIR;
    long random = 0;
    bool analytic = false, json = false, exact_only = false, physical_only = false;
    int threads = 0, samples = 1;
    double timeout = 120;
};

// A file-name-safe stem: [A-Za-z0-9_.-], others as '_'.
std::string safe_stem(const std::string& s) {
    std::string out;
    for (char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.' || c == '_') ? c : '_';
    return out.empty() ? "scene" : out;
}

struct Input {
    CrossvalCase c;
    std::string json;  // generated scenes: the text, kept in the output folder when they fail
};

// Parses a non-negative decimal integer that fits 64 bits.
std::optional<uint64_t> parse_seed(const std::string& s) {
    if (s.empty() || s.size() > 20) return std::nullopt;
    uint64_t v = 0;
    for (char c : s) {
        if (c < '0' || c > '9') return std::nullopt;
        const uint64_t d = uint64_t(c - '0');
        if (v > (UINT64_MAX - d) / 10) return std::nullopt;
        v = v * 10 + d;
    }
    return v;
}

struct MutationTally {
    int scenes = 0;
    int detectable = 0, caught = 0, passes_beyond_threshold = 0;  // beyond the thresholds
    int clear = 0, false_passes = 0;                               // beyond twice the thresholds
    std::vector<std::string> false_pass_labels;
};

int run_crossval(const CrossvalCommand& cmd) {
    if (cmd.scenes.empty() && cmd.random == 0) {
        report_error("crossval: give scene files, or --random N");
        return kUsage;
    }
    const auto seed = parse_seed(cmd.seed_text);
    if (!seed) {
        report_error("crossval: --seed must be a non-negative integer below 2^64, not '" + cmd.seed_text + "'");
        return kUsage;
    }
    std::optional<Mutation> only_mutation;
    if (!cmd.mutate.empty() && cmd.mutate != "each") {
        only_mutation = mutation_from_string(cmd.mutate);
        if (!only_mutation) {
            std::string names;
            for (Mutation m : kAllMutations) names += std::string(names.empty() ? "" : ", ") + to_string(m);
            report_error("crossval: --mutate must be each or one of " + names + ", not '" + cmd.mutate + "'");
            return kUsage;
        }
    }
    const bool povray = std::find(cmd.with.begin(), cmd.with.end(), "povray") != cmd.with.end();
    const bool blender = std::find(cmd.with.begin(), cmd.with.end(), "blender") != cmd.with.end();
    if (cmd.analytic && blender) {
        report_error("crossval: --analytic applies to POV-Ray only: Blender renders the tessellated meshes");
        return kUsage;
    }

    // ---- The scenes.
    std::vector<Input> inputs;
    std::map<std::string, int> stems;
    for (const std::string& path : cmd.scenes) {
        auto scene = load_scene_or_report(path);
        if (!scene) return kBadInput;
        std::string stem = safe_stem(fs::path(path).stem().string());
        if (int n = stems[stem]++; n > 0) stem += "-" + std::to_string(n + 1);
        inputs.push_back({{std::move(*scene), std::nullopt, path, stem, ""}, ""});
    }
    RandomSceneOptions ro;
    ro.mesh_dir = cmd.mesh_dir;
    for (long i = 0; i < cmd.random; ++i) {
        const std::string name = "random-s" + std::to_string(*seed) + "-" + std::to_string(i);
        std::string text = random_scene_json(*seed, uint64_t(i), ro);
        auto scene = load_scene_text(text, name + ".json", cmd.mesh_dir);
        if (!scene) {  // the generator promises valid scenes: this is phongref's bug, not the user's
            report_error("crossval: internal error: generated scene " + name + " does not load: " + scene.error().message);
            return kRuntime;
        }
        inputs.push_back({{std::move(*scene), std::nullopt, name, name, ""}, std::move(text)});
    }
    // ---- Mutations: the external renderer draws the mutated scene, phongref the original.
    if (!cmd.mutate.empty()) {
        std::vector<CrossvalCase> cases;
        for (const Input& in : inputs) cases.push_back(in.c);
        std::vector<CrossvalCase> mutated = mutated_cases(cases, only_mutation, *seed);
        if (mutated.empty()) {
            report_error("crossval: no scene admits the mutation " + cmd.mutate);
            return kBadInput;
        }
        std::vector<Input> kept_inputs;
        for (CrossvalCase& c : mutated) {
            std::string json;
            for (const Input& in : inputs)
                if (in.c.label == c.label) json = in.json;
            kept_inputs.push_back({std::move(c), std::move(json)});
        }
        inputs = std::move(kept_inputs);
    }

    std::vector<std::unique_ptr<Adapter>> adapters;
    if (povray) adapters.push_back(std::make_unique<Adapter>(povray_adapter({.analytic = cmd.analytic})));
    if (blender)
        adapters.push_back(std::make_unique<Adapter>(
            blender_adapter({.exact = !cmd.physical_only, .physical = !cmd.exact_only, .samples = cmd.samples})));
    CrossvalOptions options;
    options.analytic = cmd.analytic;
    options.out_dir = cmd.out_dir;
    options.run.timeout_seconds = cmd.timeout;
    options.run.threads = cmd.threads;
    // Refused before anything runs: a scene file the renderer cannot take is bad input.
    for (const auto& a : adapters)
        for (const Input& in : inputs)
            if (auto ok = check_crossval_input(*a, in.c, options); !ok) {
                report_error(ok.error().message);
                return in.json.empty() ? kBadInput : kRuntime;
            }

    // ---- Run, a batch at a time.
    nlohmann::json all = nlohmann::json::array();
    int passed = 0, failed = 0, errors = 0;
    std::map<std::string, MutationTally> tally;  // "renderer mutation"
    std::vector<std::string> kept;
    for (size_t begin = 0; begin < inputs.size(); begin += kBatchScenes) {
        const size_t end = std::min(inputs.size(), begin + kBatchScenes);
        std::vector<CrossvalCase> batch;
        for (size_t i = begin; i < end; ++i) batch.push_back(inputs[i].c);
        for (const auto& a : adapters) {
            std::vector<Report> reports;
            std::vector<MutationVerdict> verdicts;
            if (cmd.mutate.empty()) {
                reports = crossval(*a, batch, options);
            } else {
                verdicts = judge_mutations(*a, batch, options);
                for (const MutationVerdict& v : verdicts) reports.push_back(v.report);
            }
            for (size_t k = 0; k < reports.size(); ++k) {
                const Report& r = reports[k];
                if (!cmd.json) std::printf("%s", report_summary(r).c_str());
                nlohmann::json j = nlohmann::json::parse(report_json(r));
                if (!r.error.empty()) ++errors;
                else if (r.passed) ++passed;
                else ++failed;
                bool false_pass = false;
                if (!cmd.mutate.empty()) {
                    const MutationVerdict& v = verdicts[k];
                    j["mutation"] = {{"detectable", v.detectable}, {"clearly_detectable", v.clearly_detectable}, {"false_pass", v.false_pass}};
                    MutationTally& t = tally[r.renderer + " " + v.mutation_class];
                    ++t.scenes;
                    t.detectable += v.detectable;
                    t.clear += v.clearly_detectable;
                    false_pass = v.false_pass;
                    if (v.false_pass) t.false_pass_labels.push_back(r.scene_label);
                    t.false_passes += v.false_pass;
                    t.passes_beyond_threshold += v.detectable && v.passed;
                    t.caught += v.detectable && !v.passed;
                    if (!cmd.json)
                        std::printf("  mutation: %s; %s\n",
                                    v.clearly_detectable ? "beyond twice the thresholds"
                                    : v.detectable       ? "beyond the thresholds"
                                                         : "within the thresholds (not counted)",
                                    v.false_pass ? "FALSE PASS" : v.passed ? "passed" : "caught");
                }
                all.push_back(std::move(j));
                // A generated scene that fails (with --mutate: whose detectable mutation passed)
                // is kept, so that it can be run again by itself.
                const Input& in = inputs[begin + k];
                const bool keep = cmd.mutate.empty() ? !r.passed : false_pass;
                if (!in.json.empty() && keep && !cmd.out_dir.empty()) {
                    const std::string path = (fs::path(cmd.out_dir) / "failed" / (in.c.name + ".json")).string();
                    std::error_code ec;
                    fs::create_directories(fs::path(path).parent_path(), ec);
                    if (std::find(kept.begin(), kept.end(), path) == kept.end() && write_text_file_atomically(path, in.json))
                        kept.push_back(path);
                }
            }
        }
        std::fflush(stdout);
    }
    nlohmann::json summary = {{"passed", passed}, {"failed", failed}, {"errors", errors}};
    if (!cmd.mutate.empty()) {
        nlohmann::json m = nlohmann::json::object();
        for (const auto& [k, t] : tally)
            m[k] = {{"scenes", t.scenes},
                    {"beyond_thresholds", t.detectable},
                    {"caught_beyond_thresholds", t.caught},
                    {"passed_beyond_thresholds", t.passes_beyond_threshold},
                    {"beyond_twice_thresholds", t.clear},
                    {"false_passes", t.false_passes},
                    {"false_pass_scenes", t.false_pass_labels}};
        summary["mutations"] = m;
    }
    if (cmd.random > 0) summary["random"] = {{"count", cmd.random}, {"seed", *seed}, {"kept_failures", kept}};
    const nlohmann::json doc = {{"format", "phongref-crossval-2"}, {"reports", all}, {"summary", summary}};
    if (cmd.json) std::printf("%s\n", doc.dump(2).c_str());
    else {
        std::printf("crossval: %d passed, %d failed, %d errors (%zu scenes x %zu renderers)\n", passed, failed, errors,
                    inputs.size(), adapters.size());
        if (!cmd.mutate.empty()) {
            std::printf("%-32s %7s %9s %7s %7s %10s %12s\n", "renderer mutation", "scenes", "beyond 1x", "caught", "passed",
                        "beyond 2x", "false passes");
            for (const auto& [k, t] : tally)
                std::printf("%-32s %7d %9d %7d %7d %10d %12d\n", k.c_str(), t.scenes, t.detectable, t.caught,
                            t.passes_beyond_threshold, t.clear, t.false_passes);
        }
        if (!kept.empty()) std::printf("crossval: %zu failing generated scene(s) kept in %s/failed\n", kept.size(), cmd.out_dir.c_str());
    }
    if (!cmd.out_dir.empty()) {
        std::error_code ec;
        fs::create_directories(cmd.out_dir, ec);
        auto written = write_text_file_atomically((fs::path(cmd.out_dir) / "crossval.json").string(), doc.dump(2) + "\n");
        if (!written) {
            report_error(written.error().message);
            return kRuntime;
        }
    }
    if (errors > 0) return kRuntime;
    if (!cmd.mutate.empty()) {
        for (const auto& [k, t] : tally)
            if (t.false_passes > 0) return kCheckFailed;
        return kOk;
    }
    return failed > 0 ? kCheckFailed : kOk;
}

}  // namespace

void add_crossval_command(CLI::App& app, Action& action) {
    auto cmd = std::make_shared<CrossvalCommand>();
    CLI::App* sub = app.add_subcommand(
        "crossval", "Cross-validate phongref against POV-Ray 3.7 and/or Blender 3.4 (Cycles): whole image, "
                    "diffuse falloff, highlight placement");
    sub->add_option("scenes", cmd->scenes, "Scene files (JSON); Blender renders a batch of them in one process");
    sub->add_option("--with", cmd->with, "External renderers, comma-separated")
        ->delimiter(',')
        ->check(CLI::IsMember({"povray", "blender"}))
        ->capture_default_str();
    sub->add_option("--out", cmd->out_dir,
                    "Folder for crossval.json and, per scene and renderer, images, heat maps and report.json");
    sub->add_option("--random", cmd->random, "Also cross-validate N generated scenes (at most 10000)")
        ->check(CLI::Range(1L, kMaxRandomScenes));
    sub->add_option("--seed", cmd->seed_text, "Seed of the generated scenes (a non-negative integer)")->capture_default_str();
    sub->add_option("--meshes", cmd->mesh_dir, "Folder of the reference meshes the generator uses")->capture_default_str();
    sub->add_option("--mutate", cmd->mutate,
                    "The external renderer draws a mutated scene (each: one mutation per scene, cycling through "
                    "light_moved, shininess, kd, ks, attenuation_distance, specular_model, spot_exponent, "
                    "light_channel_swap); exit 1 if a mutation the checks should catch passes");
    sub->add_flag("--analytic", cmd->analytic, "POV-Ray: compare the analytic reference (exact spheres and planes)");
    CLI::Option* exact =
        sub->add_flag("--exact", cmd->exact_only, "Blender: only the exact node-built model against the whole image");
    sub->add_flag("--physical", cmd->physical_only, "Blender: only the physical falloff and highlight checks")
        ->excludes(exact);
    sub->add_option("--samples", cmd->samples, "Blender: Cycles samples per pixel")->check(CLI::Range(1, 4096));
    sub->add_option("--threads", cmd->threads, "Render threads (0: all cores)")->check(CLI::Range(0, 256));
    // A Range check alone lets NaN through (every comparison with it is false), and NaN would
    // switch the time limit off.
    sub->add_option("--timeout", cmd->timeout, "Seconds allowed per external render of one scene, in [0.001, 86400]")
        ->check(CLI::Validator(
            [](std::string& s) -> std::string {
                double v = 0;
                try {
                    size_t used = 0;
                    v = std::stod(s, &used);
                    if (used != s.size()) return "'" + s + "' is not a number";
                } catch (const std::exception&) {
                    return "'" + s + "' is not a number";
                }
                if (!(v >= 1e-3 && v <= 86400)) return "must be a number of seconds in [0.001, 86400], not " + s;
                return "";
            },
            "SECONDS in [0.001, 86400]"))
        ->capture_default_str();
    sub->add_flag("--json", cmd->json, "Print the merged JSON report instead of the summaries");
    sub->callback([cmd, &action] { action = [cmd] { return run_crossval(*cmd); }; });
}

}  // namespace phongref::cli
