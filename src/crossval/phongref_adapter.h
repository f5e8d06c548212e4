// phongref's own rasteriser as a cross-validation adapter (adapter.h), with another adapter's
// checks and thresholds. A mutation run uses it to tell which mutations change the image by more
// than that renderer's thresholds: phongref's render of the mutated scene, held to the same
// checks against phongref's render of the original. Not for: validating phongref (it agrees
// with itself by construction).
#pragma once
#include "crossval/adapter.h"

namespace phongref {

// The policy's name, thresholds, checks, sampling offset and output precision; phongref renders.
// The policy's substitutions and approximations are dropped (phongref renders what it is
// given); its shading exclusions and specular lobe too.
Adapter phongref_adapter(const Adapter& policy);

}  // namespace phongref
