#!/usr/bin/env bash
# Regenerates the reference-scene table of docs/study.md: runs the quick work-precision study
# (docs/study.md) on every scene in reference_scenes/ with phongref, POV-Ray and Cycles, then prints
# one markdown row per scene from DIR/study.json. Scenes without an analytic reference (meshes,
# boxes) are skipped by the study, in one line each. About 6 minutes on two cores.
# Usage: bash scripts/study_reference_table.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build}
out=${2:-$here/study-reference}
status=0
"$build/phongref" study "$here"/reference_scenes/*.json --with phongref,povray,blender --quick --quiet --out "$out" || status=$?
python3 - "$out/study.json" <<'EOF'
import json, sys
doc = json.load(open(sys.argv[1]))

def fit(sc, renderer, knob, variant):
    for f in sc["orders"]:
        if f["renderer"] == renderer and f["knob"] == knob and f["variant"] == variant and f["error"] == "covered rmse":
            return "%.2f" % f["order"] if "order" in f else "–"
    return "–"

def rmse(sc, renderer, knob, value=None):
    vals = [p["covered"].get("rmse") for p in sc["points"]
            if p["renderer"] == renderer and p["knob"] == knob and (value is None or p["value"] == value)]
    vals = [v for v in vals if v is not None]
    return "%.2g" % vals[-1] if vals else "–"

print("| scene | points (failed) | raster segments order: flat, gouraud, phong | POV-Ray mesh2 order | POV-Ray exact sphere rmse | Cycles exact rmse (64 seg.) | Cycles physical diffuse rmse (16 spp) |")
print("|---|---|---|---|---|---|---|")
for sc in doc["scenes"]:
    failed = sum(1 for p in sc["points"] if p.get("note", "").startswith("failed"))
    orders = ", ".join(fit(sc, "phongref-raster", "segments", v) for v in ("flat", "gouraud", "phong"))
    print("| %s | %d (%d) | %s | %s | %s | %s | %s |" % (
        sc["name"], len(sc["points"]), failed, orders, fit(sc, "povray", "segments", "mesh2"),
        rmse(sc, "povray", "exact"), rmse(sc, "cycles", "segments"), rmse(sc, "cycles", "samples", 16)))
print()
print("renderers: " + ", ".join("%s (start-up %.3g s)" % (r["name"], r["startup_seconds"]) if "unavailable" not in r
                                else "%s: %s" % (r["name"], r["unavailable"]) for r in doc["renderers"]))
print("wall: %.0f s" % doc["wall_seconds"])
EOF
exit $status
