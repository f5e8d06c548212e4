#!/usr/bin/env bash
# Regenerates the table of docs/grading.md, "Measured margins": every mistake injected into every
# scene of examples/assignment, graded, with the margin by which the diagnosis tells it from the
# correct render, the share of the compared surface outside the named variant's band (the
# absolute test: at most the overall tolerance, and no pixel beyond the outliers tolerance) and
# the criteria it costs.
# Usage: bash scripts/grading_margins.sh [BUILD_DIR]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
scenes=(sphere floor two_lights low_poly)
students=(correct aa4 unnormalised-normal swapped-model unnormalised-half-vector unclamped-n-dot-l highlight-behind
  reversed-light fixed-view-vector light-in-view-space no-attenuation attenuated-ambient flat-normals gamma-missing
  gamma-twice shininess-x0.5 shininess-x2 ld-ls-swapped reflect-wrong-sign half-vector-minus-view per-vertex-lighting
  eye-space-world-lights normals-model-matrix ks-ignored spot-exponent-ignored cutoff-as-angle specular-unclamped
  view-from-origin emission-missing ambient-per-light)
for who in "${students[@]}"; do
  mkdir -p "$work/class/$who"
  case $who in
    correct) args=() ;;
    aa4) args=(--aa 4) ;;
    shininess-x0.5) args=(--mistake shininess-scaled --shininess-factor 0.5) ;;
    shininess-x2) args=(--mistake shininess-scaled --shininess-factor 2) ;;
    *) args=(--mistake "$who") ;;
  esac
  for s in "${scenes[@]}"; do
    "$build/phongref" render "$here/examples/assignment/scenes/$s.json" --output "$work/class/$who/$s.png" "${args[@]}" >/dev/null
  done
done
"$build/phongref" grade "$here/examples/assignment/assignment.toml" "$work/class" --out "$work/out" --quiet >/dev/null
python3 - "$work/out/grades.json" "${scenes[@]}" <<'PY'
import json, sys
doc = json.load(open(sys.argv[1]))
scenes = sys.argv[2:]
print("| image | " + " | ".join(scenes) + " |")
print("|---|" + "---|" * len(scenes))
for st in doc["students"]:
    cells = []
    for sc in st["scenes"]:
        failed = [c["criterion"] for c in sc["criteria"] if c["verdict"] == "fail"]
        d = sc.get("diagnosis")
        if not failed:
            cells.append("full marks")
        elif d and d["diagnosed"]:
            m = d["margin"]
            tie = " (the scene renders %s the same)" % " and ".join(d["equally"]) if d.get("equally") else ""
            cells.append("%s%s, %sx, %.2f%% outside its band; fails %s" % (d["best"], tie, ("%.3g" % m) if isinstance(m, float) else m,
                                                                     100 * d["share_outside"], ", ".join(failed)))
        elif d:
            share = d.get("share_outside")
            share = "%.2f%%" % (100 * share) if isinstance(share, float) else str(share)
            fit = sc.get("fit") or {}
            if fit.get("named") is not None:
                f = fit["tried"][fit["named"]]
                values = ", ".join("%s %.4g +- %.2g" % (p["name"], p["value"], p["sigma"]) for p in f["parameters"]
                                   if isinstance(p["value"], float) and isinstance(p["sigma"], float))
                named = "no mistake named; fit %s (%s)" % (f["group"], values)
            else:
                gross = d.get("gross_pixels")
                gross = ", %d pixels more than %g band widths outside it" % (gross, d["gross_tolerance"]) if isinstance(gross, int) and gross > 0 else ""
                named = "none named (nearest %s, %s outside its band%s)" % (d["best"], share, gross)
            cells.append("%s; fails %s" % (named, ", ".join(failed)))
        else:
            cells.append("not diagnosed; fails %s" % ", ".join(failed))
    print("| %s | %s |" % (st["id"], " | ".join(cells)))
PY
