#!/usr/bin/env bash
# Regenerates the measured table of docs/stability.md: runs the stiff-case suite
# (tests/stability_test.cpp: phongref's analytic mode and rasteriser) and its external part
# (tests/stability_external_test.cpp: POV-Ray 3.7 and Cycles exact mode, needs both installed)
# and prints one markdown row per case and renderer, every error against the long-double
# evaluation of the same pixels. Usage: bash scripts/stability_table.sh [BUILD_DIR] [--phongref-only]
# (build the two tests first: cmake --build BUILD_DIR --target stability_test stability_external_test).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build}
tests=("$build/stability_test")
[[ "${2:-}" == --phongref-only ]] || tests+=("$build/stability_external_test")
rows=$(for t in "${tests[@]}"; do "$t" --gtest_brief=1 2>&1 | grep '^STABILITY|' || true; done)
echo "| case | renderer | pixels compared | peak | max abs error | max abs / peak | worst error / tolerance (phongref); p99 abs / peak (external) | coverage differences | note |"
echo "|---|---|---|---|---|---|---|---|---|"
# Rows grouped by case, in the order the suite lists them.
printf '%s\n' "$rows" | sed 's/^STABILITY| */| /; s/ *$/ |/' | sort -t'|' -k2,2 -s
