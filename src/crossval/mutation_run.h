// Mutation runs: how often the cross-validation passes a wrong external render. The external
// renderer draws a mutated scene (src/scenegen/mutate.h) while phongref renders the original;
// phongref itself, held to the same renderer's checks and thresholds (phongref_adapter.h), says
// whether the mutation changes the image by more than those thresholds. A detectable mutation
// that passes is a false pass. Not for: choosing thresholds, or printing.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "crossval/core.h"
#include "scenegen/mutate.h"

namespace phongref {

// One mutated case per input (in input order, inputs no mutation applies to left out): case i
// gets the first class, starting at kAllMutations[i % 8] (or `only`), that applies to it, with
// the target chosen from `seed` and i. The external renderer draws the mutated scene; phongref
// the input's own; `mutation` says "<class>: <what changed>".
std::vector<CrossvalCase> mutated_cases(const std::vector<CrossvalCase>& inputs, std::optional<Mutation> only,
                                        uint64_t seed);

// A mutation is clearly detectable when phongref's own render of it fails the renderer's checks
// even with every threshold doubled. The renderers' agreement on correct scenes uses at most 0.40
// of a threshold (docs/crossval-report.md, over 200 generated scenes per renderer), so a change of
// more than twice the threshold cannot hide behind it; between once and twice the threshold a
// correct renderer's own error can cancel part of the change, and those are counted apart.
inline constexpr double kClearMargin = 2.0;

struct MutationVerdict {
    std::string mutation_class;  // to_string(Mutation)
    Report report;               // the external renderer's, against phongref's original
    Report self;                 // phongref's own render of the mutated scene, against the same
    bool detectable = false;     // some check of `self` failed: the change exceeds the thresholds
    bool clearly_detectable = false;  // ... even with the thresholds times kClearMargin
    bool passed = false;         // the external renderer's report passed
    bool false_pass = false;     // clearly detectable, and passed
};

// Runs the adapter and phongref-with-the-adapter's-checks over the same mutated cases.
std::vector<MutationVerdict> judge_mutations(const Adapter& adapter, const std::vector<CrossvalCase>& mutated,
                                             const CrossvalOptions& options);

}  // namespace phongref
