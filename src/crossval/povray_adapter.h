// POV-Ray 3.7 as a cross-validation adapter (adapter.h): exports each term image the checks
// need (exporters/povray/), renders every pass of every scene in parallel POV-Ray processes
// (povray_runner.h) and decodes the coverage pass. Its thresholds and what it checks:
// docs/crossval-report.md. Not for: the checks (core.h).
#pragma once
#include "crossval/adapter.h"

namespace phongref {

struct PovrayAdapterOptions {
    bool analytic = false;  // spheres and planes exported exact (match CrossvalOptions::analytic)
    int jobs = 0;           // POV-Ray processes at a time (0: run_povray_batch's default)
};

// POV-Ray is exact for every term the export writes (docs/povray.md), so its images are held to
// the whole-image figures term by term, each light's Lambert falloff and its highlights.
Adapter povray_adapter(const PovrayAdapterOptions& options = {});

// The defaults, each measured on the reference scenes (docs/crossval-report.md).
Thresholds povray_thresholds();

}  // namespace phongref
