// Mutation runs (mutation_run.h).
#include "crossval/mutation_run.h"

#include <iterator>

#include "crossval/phongref_adapter.h"

namespace phongref {

std::vector<CrossvalCase> mutated_cases(const std::vector<CrossvalCase>& inputs, std::optional<Mutation> only,
                                        uint64_t seed) {
    std::vector<CrossvalCase> out;
    const size_t classes = std::size(kAllMutations);
    for (size_t i = 0; i < inputs.size(); ++i) {
        for (size_t k = 0; k < (only ? 1 : classes); ++k) {
            const Mutation m = only ? *only : kAllMutations[(i + k) % classes];
            // Large odd multiplier: the targets of neighbouring seeds do not line up.
            auto ms = mutate(inputs[i].scene, m, seed * 1000003u + i);
            if (!ms) continue;
            CrossvalCase c = inputs[i];
            c.phongref_scene = inputs[i].phongref_scene ? *inputs[i].phongref_scene : inputs[i].scene;
            c.scene = std::move(ms->scene);
            c.mutation = std::string(to_string(m)) + ": " + ms->what;
            c.name += "-" + std::string(to_string(m));
            out.push_back(std::move(c));
            break;
        }
    }
    return out;
}

std::vector<MutationVerdict> judge_mutations(const Adapter& adapter, const std::vector<CrossvalCase>& mutated,
                                             const CrossvalOptions& options) {
    auto externals = std::make_shared<std::vector<ExternalImages>>();
    std::vector<Report> reports = crossval(adapter, mutated, options, externals.get());
    CrossvalOptions quiet = options;
    quiet.out_dir.clear();  // phongref's own side writes no files
    // phongref with the renderer's checks and what the renderer saw: only what the renderer's
    // run could compare counts towards a mutation being detectable.
    const Adapter own = phongref_adapter(adapter, externals);
    std::vector<Report> self = crossval(own, mutated, quiet);
    CrossvalOptions doubled = quiet;
    doubled.threshold_scale = kClearMargin;
    const std::vector<Report> clear = crossval(own, mutated, doubled);
    std::vector<MutationVerdict> out;
    for (size_t i = 0; i < mutated.size(); ++i) {
        MutationVerdict v;
        v.mutation_class = mutated[i].mutation.substr(0, mutated[i].mutation.find(':'));
        for (const CheckResult& c : self[i].checks) v.detectable = v.detectable || c.status == Status::fail;
        for (const CheckResult& c : clear[i].checks) v.clearly_detectable = v.clearly_detectable || c.status == Status::fail;
        v.passed = reports[i].error.empty() && reports[i].passed;
        v.false_pass = v.clearly_detectable && v.passed;
        v.report = std::move(reports[i]);
        v.self = std::move(self[i]);
        out.push_back(std::move(v));
    }
    return out;
}

}  // namespace phongref
