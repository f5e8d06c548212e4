// phongref's own rasteriser as a cross-validation adapter (adapter.h), with another adapter's
// checks and thresholds. A mutation run uses it to tell which mutations change the image by more
// than that renderer's thresholds: phongref's render of the mutated scene, held to the same
// checks against phongref's render of the original. Not for: validating phongref (it agrees
// with itself by construction).
#pragma once
#include <memory>

#include "crossval/adapter.h"

namespace phongref {

// The policy's name, thresholds, checks, sampling offset and output precision; phongref renders.
// The policy's substitutions and approximations are dropped (phongref renders what it is
// given); its shading exclusions and specular lobe too.
// With `visibility` (what the policy's renderer returned for the same cases, by case index),
// the coverage, object ids, depth and extras come from there, and the policy's shading
// exclusions apply: the masks are then exactly the renderer's run's.
Adapter phongref_adapter(const Adapter& policy,
                         std::shared_ptr<const std::vector<ExternalImages>> visibility = nullptr);

}  // namespace phongref
