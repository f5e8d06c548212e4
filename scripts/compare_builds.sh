#!/usr/bin/env bash
# Renders every reference scene (reference_scenes/*.json and stiff/*.json) with two phongref
# builds, each with 1, 2 and 3 threads, colour and every pass (--passes --per-light), and reports
# whether the images are the same bits: across thread counts within each build, and between the
# builds (for a difference: how many pixels, idiff's largest difference in float ulps).
# Not for: accuracy (docs/stability.md's tables) or speed (bench/).
# Usage: scripts/compare_builds.sh OUT 'COMMAND_A' 'COMMAND_B'
#   e.g. scripts/compare_builds.sh /tmp/arch build/phongref \
#          'qemu-aarch64 -L /usr/aarch64-linux-gnu -E LD_LIBRARY_PATH=/opt/phongref-arm64/usr/lib/aarch64-linux-gnu build-aarch64/phongref'
set -euo pipefail
[ $# -eq 3 ] || { echo "usage: $0 OUT 'COMMAND_A' 'COMMAND_B'" >&2; exit 2; }
out=$1 a=$2 b=$3
here=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out/a" "$out/b"
for scene in "$here"/reference_scenes/*.json "$here"/reference_scenes/stiff/*.json; do
  name=$(basename "$scene" .json)
  for side in a b; do
    cmd=$a; [ $side = b ] && cmd=$b
    for t in 1 2 3; do
      dir="$out/$side/$name-t$t"
      # EXR (32-bit float, uncompressed): equal bytes are equal bits; others go to idiff.
      $cmd render "$scene" -o "$dir.exr" --passes "$dir" --per-light --threads $t >/dev/null 2>&1 \
        || { echo "render failed: $side $name --threads $t" >&2; exit 1; }
    done
  done
done
/usr/bin/python3 - "$out" <<'PY'  # Debian's, which has python3-numpy
import os, re, subprocess, sys
import numpy as np
out = sys.argv[1]

def idiff(p, q):
    # OpenImageIO's idiff with every threshold 0: the pixels that differ at all, and the largest
    # difference with the two values there (printed to 8 digits: the ulp figure is approximate).
    r = subprocess.run(["idiff", "-fail", "0", "-failpercent", "0", "-warn", "0", "-warnpercent", "0", p, q],
                       capture_output=True, text=True).stdout
    pixels = re.search(r"(\d+) pixels \([^)]*\) over 0", r)
    peak = re.search(r"Max error\s*=\s*([0-9.eE+-]+).*values are ([0-9.eE+-]+).* vs ([0-9.eE+-]+)", r)
    if not pixels: return 0, 0
    ulp = abs(float(peak.group(2)) - float(peak.group(3))) / np.spacing(np.float32(max(abs(float(peak.group(2))), 1e-38))) if peak else -1
    return int(pixels.group(1)), float(ulp)

def files(root):
    for d, _, names in os.walk(root):
        for n in names:
            yield os.path.relpath(os.path.join(d, n), root)

def compare(p, q):
    if open(p, "rb").read() == open(q, "rb").read(): return 0, 0
    return idiff(p, q)

names = sorted(files(os.path.join(out, "a")))
for side in "ab":
    bad = [n for n in names if "-t1" in n.split("/")[0]
           for t in ("2", "3") if compare(os.path.join(out, side, n), os.path.join(out, side, n.replace("-t1", "-t" + t, 1)))[0] != 0]
    print(f"build {side.upper()}: {len([n for n in names if '-t1' in n])} images x threads 1/2/3: "
          + ("all bit-identical" if not bad else f"{len(bad)} differ across thread counts: {bad[:5]}"))
total = differing = values = worst = 0
per_scene = {}
for n in names:
    total += 1
    count, worst_ulp = compare(os.path.join(out, "a", n), os.path.join(out, "b", n))
    if count != 0:
        differing += 1
        values += count
        worst = max(worst, worst_ulp)
        scene = n.split("/")[0].rsplit("-t", 1)[0].removesuffix(".exr")
        c, w = per_scene.get(scene, (0, 0))
        per_scene[scene] = (c + count, max(w, worst_ulp))
print(f"A against B: {total} images, {total - differing} bit-identical, {differing} differ"
      + (f" ({values} pixels, at most about {worst:.0f} ulp)" if differing else ""))
for scene, (c, w) in sorted(per_scene.items()):
    print(f"  {scene}: {c} pixels differ, at most about {w:.0f} ulp")
PY
