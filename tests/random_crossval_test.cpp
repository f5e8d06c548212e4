// Generated scenes against POV-Ray and Blender, both really running (ctest label "random"):
// 20 scenes nobody wrote by hand must all pass (a failure of a correct render is a defect of the
// checks), and the same scenes with one mutation injected into what the external renderer draws
// must fail wherever the mutation changes the image by more than twice that renderer's
// thresholds (phongref held to the same checks says so; mutation_run.h says why twice). The 200-scene measurement of both rates is the
// documented command in docs/crossval-report.md; this is its quick form for every run.
#include <gtest/gtest.h>

#include <map>

#include "crossval/blender_adapter.h"
#include "crossval/blender_runner.h"
#include "crossval/mutation_run.h"
#include "crossval/povray_adapter.h"
#include "crossval/povray_runner.h"
#include "scene/load_scene.h"
#include "scenegen/random_scene.h"
#include "support.h"

namespace phongref {
namespace {

// Scenes per run: 20, as the issue asks of the normal suite; 2 minutes on this 2-core machine.
constexpr int kScenes = 20;
// A seed of its own, so that this run is not one the thresholds were looked at on.
constexpr uint64_t kSeed = 20261215;

std::vector<CrossvalCase> generated() {
    RandomSceneOptions o;
    o.mesh_dir = test::source_dir() + "/reference_scenes/meshes";
    std::vector<CrossvalCase> cases;
    for (int i = 0; i < kScenes; ++i) {
        const std::string name = "random-" + std::to_string(i);
        auto s = load_scene_text(random_scene_json(kSeed, uint64_t(i), o), name + ".json", o.mesh_dir);
        if (!s) {
            ADD_FAILURE() << "the generator made a scene its loader refuses: " << s.error().message;
            continue;
        }
        cases.push_back({std::move(*s), std::nullopt, name, name, ""});
    }
    return cases;
}

void expect_all_pass(const Adapter& adapter) {
    const std::vector<Report> reports = crossval(adapter, generated());
    ASSERT_EQ(reports.size(), size_t(kScenes));
    int measured = 0;
    for (const Report& r : reports) {
        EXPECT_TRUE(r.error.empty()) << r.scene_label << ": " << r.error;
        EXPECT_TRUE(r.passed) << report_summary(r);
        for (const CheckResult& c : r.checks) measured += c.status == Status::pass;
    }
    // Something was measured on most scenes: at least two checks a scene on average (measured
    // ~7 for POV-Ray, ~5 for Blender), so a mask that swallowed everything would not pass here.
    EXPECT_GE(measured, 2 * kScenes);
}

void expect_mutations_caught(const Adapter& adapter) {
    const std::vector<CrossvalCase> mutated = mutated_cases(generated(), std::nullopt, kSeed);
    // Every class of kAllMutations applies to most scenes (spot_exponent to ~40%): the
    // cycling picks one for nearly all of them.
    ASSERT_GE(mutated.size(), size_t(kScenes - 2));
    const std::vector<MutationVerdict> verdicts = judge_mutations(adapter, mutated, {});
    std::map<std::string, int> clear;
    int beyond = 0, passed_beyond = 0;
    for (const MutationVerdict& v : verdicts) {
        EXPECT_TRUE(v.report.error.empty()) << v.report.scene_label << ": " << v.report.error;
        if (v.clearly_detectable) ++clear[v.mutation_class];
        beyond += v.detectable;
        passed_beyond += v.detectable && v.passed;
        EXPECT_FALSE(v.false_pass) << "a mutation beyond twice the thresholds passed:\n"
                                   << report_summary(v.report) << "phongref held to the same checks:\n"
                                   << report_summary(v.self);
    }
    int total = 0;
    for (const auto& [name, n] : clear) total += n;
    std::printf("%s: %zu mutated scenes, %d beyond the thresholds (%d of them passed), %d beyond twice the thresholds, "
                "in %zu classes\n",
                adapter.name.c_str(), verdicts.size(), beyond, passed_beyond, total, clear.size());
    // Most mutations exceed twice the thresholds (measured 13 of 20 for POV-Ray, 14 for Blender;
    // the rest change only what is not measurable or change it by less): fewer would mean the
    // mutations or phongref's own checks stopped seeing them, and the test above would be empty.
    EXPECT_GE(total, kScenes / 2);
    EXPECT_GE(clear.size(), 5u) << "mutation classes with a clearly detectable case";
}

TEST(RandomCrossval, GeneratedScenesAgreeWithPovray) {
    ASSERT_TRUE(find_povray()) << "POV-Ray 3.7 is needed: run the README's set-up";
    expect_all_pass(povray_adapter());
}

TEST(RandomCrossval, GeneratedScenesAgreeWithBlender) {
    ASSERT_TRUE(find_blender()) << "Blender 3.4 is needed: run the README's set-up";
    expect_all_pass(blender_adapter());
}

TEST(RandomCrossval, PovrayMutationsAreCaught) {
    ASSERT_TRUE(find_povray()) << "POV-Ray 3.7 is needed: run the README's set-up";
    expect_mutations_caught(povray_adapter());
}

TEST(RandomCrossval, BlenderMutationsAreCaught) {
    ASSERT_TRUE(find_blender()) << "Blender 3.4 is needed: run the README's set-up";
    expect_mutations_caught(blender_adapter());
}

}  // namespace
}  // namespace phongref
