// `phongref crossval`: render scenes (files, or generated with --random) with phongref and with
// POV-Ray and/or Blender and compare them through the cross-validation core; with --mutate the
// external renderer draws a deliberately wrong scene, to measure that the checks catch it.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <thread>

#include "cli/checks.h"
#include "cli/commands.h"
#include "cli/progress.h"
#include "crossval/blender_adapter.h"
#include "crossval/core.h"
#include "crossval/mutation_run.h"
#include "crossval/povray_adapter.h"
#include "crossval/subprocess.h"
#include "runreport/html_page.h"
#include "runreport/run_doc.h"
#include "scene/load_scene.h"
#include "scene/read_file.h"
#include "scene/safe_copy.h"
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
// batch's external renders are back (~10 MB a scene at the generator's sizes, so ~640 MB), and
// Blender starts once per batch (~2-6 s): the reference scenes are one batch.
constexpr size_t kBatchScenes = 64;

struct CrossvalCommand {
    std::vector<std::string> scenes;
    std::vector<std::string> with{"povray"};
    std::string out_dir, seed_text = "1", mutate, mesh_dir = PHONGREF_MESH_DIR;
    long random = 0;
    bool analytic = false, json = false, quiet = false, exact_only = false, physical_only = false;
    std::string shard;
    int threads = 0, samples = 1;
    double timeout = 120;
};

// Bytes of a scene's name before its "-N" (a second scene of the same stem) and a mutation's
// "-attenuation_distance" (mutation_run.cpp): 64 + 8 + 21 stays within one safe component's
// 100 (safe_copy.h), for up to 10^7 scenes of one stem.
constexpr size_t kMaxStemBytes = 64;

// A scene file's stem as one safe component (safe_copy.h), the folder of its reports: every
// byte outside [A-Za-z0-9_.-] (a space, each byte of a UTF-8 letter) as '_', a leading '.' as
// '_', cut at kMaxStemBytes. The same stem gives the same name on every shard.
std::string safe_stem(const std::string& s) {
    std::string out;
    for (char c : s) {
        if (out.size() == kMaxStemBytes) break;
        const bool plain = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' || c == '_' ||
                           (c == '.' && !out.empty());
        out += plain ? c : '_';
    }
    return out.empty() ? "scene" : out;
}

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


// One scene of the run, before it is loaded: the run's document lists them all, shards too.
struct Planned {
    std::string label, name, path;  // path: a file; empty: generated scene `random`
    long random = -1;
};

// A report for a scene the renderers never saw (it did not load, or the run was interrupted).
nlohmann::json error_report(const Planned& p, const std::string& renderer, const std::string& error) {
    Report r;
    r.renderer = renderer;
    r.scene_label = p.label;
    r.error = error;
    return nlohmann::json::parse(report_json(r));
}

Expected<bool> write_run(const std::string& dir, const nlohmann::json& doc) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) return Error{dir + ": cannot create the output folder: " + ec.message()};
    if (auto ok = write_text_file_atomically((fs::path(dir) / "crossval.json").string(), doc.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n"); !ok) return ok;
    // With a study written into the same folder (study.json), the page holds its section too.
    return write_index_html(dir, &doc, nullptr);
}

// Whether no scene file is a file the run writes: --out's crossval.json and index.html, a
// generated scene's kept copy, or anything inside a scene's folder (its images, heat maps and
// renderer files). Prints one line otherwise.
bool run_spares_inputs(const CrossvalCommand& cmd, const std::vector<Planned>& planned) {
    const fs::path out(cmd.out_dir);
    std::vector<NamedFile> inputs, outputs = {{"--out's", (out / "crossval.json").string()}, {"--out's", (out / "index.html").string()}};
    for (const Planned& p : planned) {
        if (!p.path.empty())
            for (const NamedFile& f : scene_inputs(p.path)) inputs.push_back(f);
        else outputs.push_back({"--out's kept failure", (out / "failed" / (p.name + ".json")).string()});
    }
    if (!outputs_spare_inputs("crossval", outputs, inputs)) return false;
    std::vector<std::string> folders, paths;
    for (const Planned& p : planned) folders.push_back((out / p.name).string());
    for (const NamedFile& in : inputs) paths.push_back(in.path);
    if (const auto held = path_in_folders(paths, folders)) {
        const NamedFile& in = inputs[held->first];
        report_error("crossval: " + in.what + " " + in.path + " lies in " + held->second +
                     ", which the run writes into; refusing to overwrite an input");
        return false;
    }
    return true;
}

int run_crossval(const CrossvalCommand& cmd) {
    const auto wall_start = std::chrono::steady_clock::now();
    if (cmd.scenes.empty() && cmd.random == 0) {
        report_error("crossval: give scene files, or --random N");
        return kUsage;
    }
    const auto seed = parse_seed(cmd.seed_text);
    if (!seed) {
        report_error("crossval: --seed must be a non-negative integer below 2^64, not '" + cmd.seed_text + "'");
        return kUsage;
    }
    std::pair<long, long> shard{1, 1};
    if (!cmd.shard.empty()) {
        auto sh = parse_shard(cmd.shard);
        if (!sh) {
            report_error("crossval: --shard must be I/N with 1 <= I <= N, not '" + cmd.shard + "'");
            return kUsage;
        }
        shard = *sh;
        if (!cmd.mutate.empty()) {
            report_error("crossval: --shard cannot be combined with --mutate (mutations are drawn over the whole scene list)");
            return kUsage;
        }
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
    std::vector<std::string> renderers;
    for (const char* name : {"povray", "blender"})
        if (std::find(cmd.with.begin(), cmd.with.end(), name) != cmd.with.end()) renderers.push_back(name);
    const bool blender = std::find(renderers.begin(), renderers.end(), "blender") != renderers.end();
    if (cmd.analytic && blender) {
        report_error("crossval: --analytic applies to POV-Ray only: Blender renders the tessellated meshes");
        return kUsage;
    }

    // ---- Every scene of the run, then this shard's.
    std::vector<Planned> planned;
    // Names are unique in the run (two stems can map to one, "a b" and "a_b", and a file can be
    // called random-s1-0): a taken name gets the first free "-2", "-3", ...
    std::set<std::string> taken;
    auto unique_name = [&](const std::string& base) {
        std::string name = base;
        for (int k = 2; !taken.insert(name).second; ++k) name = base + "-" + std::to_string(k);
        return name;
    };
    for (const std::string& path : cmd.scenes) planned.push_back({path, unique_name(safe_stem(fs::path(path).stem().string())), path, -1});
    for (long i = 0; i < cmd.random; ++i) {
        const std::string label = "random-s" + std::to_string(*seed) + "-" + std::to_string(i);
        planned.push_back({label, unique_name(label), "", i});
    }
    if (!cmd.out_dir.empty() && !run_spares_inputs(cmd, planned)) return kUsage;
    nlohmann::json run = {{"phongref_version", PHONGREF_VERSION}, {"renderers", renderers}};
    run["scenes"] = nlohmann::json::array();
    for (size_t i = 0; i < planned.size(); ++i)
        run["scenes"].push_back({{"index", i}, {"scene", planned[i].label}, {"name", planned[i].name}});
    // The options that change what a report says (not threads, which only change times).
    run["options"] = {{"analytic", cmd.analytic}, {"exact_only", cmd.exact_only}, {"physical_only", cmd.physical_only},
                      {"samples", cmd.samples}, {"timeout", cmd.timeout}, {"mutate", cmd.mutate}, {"seed", *seed},
                      {"random", cmd.random}};
    if (shard.second > 1) run["shard"] = {{"index", shard.first}, {"count", shard.second}};

    struct Input {
        CrossvalCase c;
        std::string json;  // generated scenes: the text, kept in the output folder when they fail
        size_t index;      // in `planned`
    };
    std::vector<Input> inputs;
    nlohmann::json reports = nlohmann::json::array();
    auto add_report = [&](nlohmann::json j, size_t index) {
        j["index"] = index;
        j["name"] = planned[index].name;
        reports.push_back(std::move(j));
    };
    RandomSceneOptions ro;
    ro.mesh_dir = cmd.mesh_dir;
    int load_failures = 0;
    for (size_t i = size_t(shard.first - 1); i < planned.size(); i += size_t(shard.second)) {
        const Planned& p = planned[i];
        if (p.random < 0) {
            auto scene = load_scene_or_report(p.path);
            if (!scene) {  // reported, and a row of the table: the other scenes still run
                ++load_failures;
                for (const std::string& r : renderers) add_report(error_report(p, r, scene.error().message), i);
                continue;
            }
            inputs.push_back({{std::move(*scene), std::nullopt, p.label, p.name, ""}, "", i});
            continue;
        }
        std::string text = random_scene_json(*seed, uint64_t(p.random), ro);
        auto scene = load_scene_text(text, p.name + ".json", cmd.mesh_dir);
        if (!scene) {  // the generator promises valid scenes: this is phongref's bug, not the user's
            report_error("crossval: internal error: generated scene " + p.name + " does not load: " + scene.error().message);
            return kRuntime;
        }
        inputs.push_back({{std::move(*scene), std::nullopt, p.label, p.name, ""}, std::move(text), i});
    }
    if (inputs.empty() && load_failures > 0 && load_failures == int(planned.size())) return kBadInput;  // nothing could run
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
        for (CrossvalCase& c : mutated)
            for (const Input& in : inputs)
                if (in.c.label == c.label) {
                    kept_inputs.push_back({std::move(c), in.json, in.index});
                    break;
                }
        inputs = std::move(kept_inputs);
    }

    std::vector<std::unique_ptr<Adapter>> adapters;
    for (const std::string& r : renderers) {
        if (r == "povray") adapters.push_back(std::make_unique<Adapter>(povray_adapter({.analytic = cmd.analytic})));
        else
            adapters.push_back(std::make_unique<Adapter>(
                blender_adapter({.exact = !cmd.physical_only, .physical = !cmd.exact_only, .samples = cmd.samples})));
    }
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

    // ---- Run, a batch at a time; the renderers side by side.
    Progress progress(inputs.size() * adapters.size(), !cmd.json && !cmd.quiet);
    options.run.on_rendered = [&](size_t) { progress.rendered(); };
    // Ctrl-C, SIGTERM or SIGHUP: the first one stops the run (children are killed and waited
    // for, their temporary folders removed, the scenes not yet done are reported as interrupted,
    // the table, crossval.json and index.html are still written, exit 4); a second one ends
    // phongref at once. The handlers stay until the end, so that the last writes complete.
    stop_children_on_signals();
    for (size_t begin = 0; begin < inputs.size(); begin += kBatchScenes) {
        const size_t end = std::min(inputs.size(), begin + kBatchScenes);
        if (interrupt_requested()) {
            const std::string interrupted_before = interrupt_cause() + ": the run stopped before this scene was rendered";
            for (size_t i = begin; i < end; ++i)
                for (const std::string& r : renderers) add_report(error_report(planned[inputs[i].index], r, interrupted_before), inputs[i].index);
            continue;
        }
        std::vector<CrossvalCase> batch;
        for (size_t i = begin; i < end; ++i) batch.push_back(inputs[i].c);
        std::vector<std::vector<nlohmann::json>> found(adapters.size());
        auto run_adapter = [&](size_t a) {
            const Adapter& adapter = *adapters[a];
            CrossvalOptions o = options;
            std::vector<Report> reports_of;
            std::vector<MutationVerdict> verdicts;
            auto line = [&](const Report& r) {
                std::string worst = r.error.empty() ? (r.failures.empty() ? std::string() : r.failures.front()) : r.error;
                if (r.error.empty() && r.failures.empty()) {
                    double share = -1;
                    for (const CheckResult& c : r.checks)
                        if (c.status != Status::not_measurable && c.threshold_share(r.thresholds) > share)
                            share = c.threshold_share(r.thresholds), worst = c.name() + ": " + c.worst();
                }
                if (const size_t nl = worst.find('\n'); nl != std::string::npos) worst.resize(nl);
                progress.finished(r.scene_label, r.renderer, !r.error.empty() ? "ERROR" : r.passed ? "PASS" : "FAIL", worst);
            };
            if (cmd.mutate.empty()) {
                o.on_report = [&](size_t, const Report& r) { line(r); };
                reports_of = crossval(adapter, batch, o);
            } else {
                verdicts = judge_mutations(adapter, batch, o);
                for (const MutationVerdict& v : verdicts) reports_of.push_back(v.report), line(v.report);
            }
            for (size_t k = 0; k < reports_of.size(); ++k) {
                const Report& r = reports_of[k];
                nlohmann::json j = nlohmann::json::parse(report_json(r));
                const Input& in = inputs[begin + k];
                bool keep = !r.passed;
                if (!cmd.mutate.empty()) {
                    const MutationVerdict& v = verdicts[k];
                    j["mutation_verdict"] = {{"class", v.mutation_class}, {"detectable", v.detectable},
                                             {"clearly_detectable", v.clearly_detectable}, {"false_pass", v.false_pass}};
                    keep = v.false_pass;
                }
                // A generated scene that fails (with --mutate: whose detectable mutation passed)
                // is kept, so that it can be run again by itself.
                if (!in.json.empty() && keep && !cmd.out_dir.empty()) {
                    const std::string rel = "failed/" + in.c.name + ".json";
                    std::error_code ec;
                    fs::create_directories(fs::path(cmd.out_dir) / "failed", ec);
                    if (write_text_file_atomically((fs::path(cmd.out_dir) / rel).string(), in.json)) j["kept"] = rel;
                }
                found[a].push_back(std::move(j));
            }
        };
        std::vector<std::thread> threads;
        for (size_t a = 1; a < adapters.size(); ++a) threads.emplace_back(run_adapter, a);
        if (!adapters.empty()) run_adapter(0);
        for (auto& t : threads) t.join();
        for (size_t a = 0; a < adapters.size(); ++a)
            for (size_t k = 0; k < found[a].size(); ++k) add_report(std::move(found[a][k]), inputs[begin + k].index);
    }
    progress.close();

    nlohmann::json doc = {{"format", kRunFormat}, {"run", run}, {"reports", std::move(reports)}};
    sort_reports(doc);
    doc["summary"] = run_summary(doc["reports"]);
    doc["wall_seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    if (cmd.json) std::printf("%s\n", doc.dump(2, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
    else {
        std::printf("%s", summary_table(doc).c_str());
        if (!cmd.mutate.empty() && !cmd.quiet) {
            std::printf("%-32s %7s %9s %7s %7s %10s %12s\n", "renderer mutation", "scenes", "beyond 1x", "caught", "passed",
                        "beyond 2x", "false passes");
            for (const auto& [k, t] : doc["summary"]["mutations"].items())
                std::printf("%-32s %7d %9d %7d %7d %10d %12d\n", k.c_str(), t["scenes"].get<int>(), t["beyond_thresholds"].get<int>(),
                            t["caught_beyond_thresholds"].get<int>(), t["passed_beyond_thresholds"].get<int>(),
                            t["beyond_twice_thresholds"].get<int>(), t["false_passes"].get<int>());
        }
        if (doc["summary"].contains("kept_failures") && !cmd.quiet)
            std::printf("crossval: %zu failing generated scene(s) kept in %s/failed\n", doc["summary"]["kept_failures"].size(),
                        cmd.out_dir.c_str());
        if (!cmd.out_dir.empty() && !cmd.quiet) std::printf("crossval: report in %s/index.html\n", cmd.out_dir.c_str());
    }
    std::fflush(stdout);
    if (!cmd.out_dir.empty())
        if (auto ok = write_run(cmd.out_dir, doc); !ok) {
            report_error(ok.error().message);
            return kRuntime;
        }
    // A signal after the last scene still stopped the run as asked: its exit code says so.
    return interrupt_requested() ? int(kRuntime) : run_exit_code(doc);
}

struct MergeCommand {
    std::vector<std::string> dirs;
    std::string out_dir;
    bool json = false, quiet = false;
};

// A shard's scene folders (and kept failures) copied into the merged folder TO (WRITE) or only
// checked: the names merge_runs accepted, through copy_shard_folder, which follows no link.
Expected<bool> copy_shard(const std::string& from, const std::string& to, const nlohmann::json& doc, bool write) {
    std::vector<std::string> folders;
    for (const auto& r : doc["reports"]) {
        const std::string name = r.value("name", std::string());
        if (std::find(folders.begin(), folders.end(), name) == folders.end()) folders.push_back(name);
    }
    folders.push_back("failed");
    std::error_code ec;
    const bool in_place = fs::equivalent(from, to, ec);  // merged into one of the shards: checked only
    for (const std::string& f : folders)
        if (auto ok = copy_shard_folder(from, f, in_place ? std::string() : to, write && !in_place); !ok) return ok;
    return true;
}

int run_merge(const MergeCommand& cmd) {
    std::vector<nlohmann::json> docs;
    for (const std::string& d : cmd.dirs) {
        const std::string path = (fs::path(d) / "crossval.json").string();
        auto text = read_regular_file(path);
        if (!text) {
            report_error("crossval merge: " + text.error().message + " (not a crossval --out folder?)");
            return kBadInput;
        }
        nlohmann::json doc = nlohmann::json::parse(*text, nullptr, /*allow_exceptions=*/false);
        if (doc.is_discarded()) {
            report_error("crossval merge: " + path + ": not JSON");
            return kBadInput;
        }
        docs.push_back(std::move(doc));
    }
    // Everything is checked before anything is written: the documents (types, names), then
    // every file that would be copied.
    auto merged = merge_runs(docs, cmd.dirs);
    if (!merged) {
        report_error("crossval " + merged.error().message);
        return kBadInput;
    }
    for (size_t i = 0; i < docs.size(); ++i)
        if (auto ok = copy_shard(cmd.dirs[i], cmd.out_dir, docs[i], /*write=*/false); !ok) {
            report_error("crossval merge: " + ok.error().message + "; nothing written");
            return kBadInput;
        }
    std::error_code ec;
    fs::create_directories(cmd.out_dir, ec);
    if (ec) {
        report_error("crossval merge: " + cmd.out_dir + ": cannot create the output folder: " + ec.message());
        return kRuntime;
    }
    for (size_t i = 0; i < docs.size(); ++i)
        if (auto ok = copy_shard(cmd.dirs[i], cmd.out_dir, docs[i], /*write=*/true); !ok) {
            report_error("crossval merge: " + ok.error().message);
            return kRuntime;
        }
    if (auto ok = write_run(cmd.out_dir, *merged); !ok) {
        report_error("crossval merge: " + ok.error().message);
        return kRuntime;
    }
    if (cmd.json) std::printf("%s\n", merged->dump(2, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
    else std::printf("%s", summary_table(*merged).c_str());
    return run_exit_code(*merged);
}

}  // namespace

std::optional<std::pair<long, long>> parse_shard(const std::string& s) {
    const size_t slash = s.find('/');
    if (slash == std::string::npos) return std::nullopt;
    const auto i = parse_seed(s.substr(0, slash)), n = parse_seed(s.substr(slash + 1));
    if (!i || !n || *i < 1 || *n < 1 || *i > *n || *n > uint64_t(kMaxRandomScenes) * 10) return std::nullopt;
    return std::pair<long, long>{long(*i), long(*n)};
}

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
    // number_in, not CLI::Range: a Range check lets NaN through, and NaN would switch the time
    // limit off.
    sub->add_option("--timeout", cmd->timeout, "Seconds allowed per external render of one scene, in [0.001, 86400]")
        ->check(number_in(0.001, 86400))
        ->capture_default_str();
    sub->add_flag("--json", cmd->json, "Print only the merged JSON report (no progress, no table)");
    sub->add_flag("--quiet", cmd->quiet, "Print only the summary table (no progress)");
    sub->add_option("--shard", cmd->shard, "Run every N-th scene starting at the I-th (I/N, 1-based); merge the folders "
                                           "with `phongref crossval merge`");
    auto merge = std::make_shared<MergeCommand>();
    CLI::App* m = sub->add_subcommand("merge", "Merge the --out folders of shards into one crossval.json and index.html");
    m->add_option("dirs", merge->dirs, "The shards' --out folders")->required();
    m->add_option("--out", merge->out_dir, "Folder for the merged run")->required();
    m->add_flag("--json", merge->json, "Print only the merged JSON report");
    m->callback([merge, &action] { action = [merge] { return run_merge(*merge); }; });
    sub->callback([cmd, m, &action] {
        if (!m->parsed()) action = [cmd] { return run_crossval(*cmd); };
    });
}

}  // namespace phongref::cli
