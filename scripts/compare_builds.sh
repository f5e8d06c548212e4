#!/usr/bin/env bash
# Renders every reference scene (reference_scenes/*.json and stiff/*.json) with two phongref
# builds, each with 1, 2 and 3 threads, colour and every pass (--passes --per-light), and reports
# whether the images are the same bits: across thread counts within each build, and between the
# builds (for a difference: how many values and the largest distance in float ulps).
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
      # PFM: raw 32-bit floats, so the colour's bits are what the file holds; passes are EXR.
      $cmd render "$scene" -o "$dir.pfm" --passes "$dir" --per-light --threads $t >/dev/null 2>&1 \
        || { echo "render failed: $side $name --threads $t" >&2; exit 1; }
    done
  done
done
python3 - "$out" <<'PY'
import os, subprocess, sys, tempfile
import numpy as np
out = sys.argv[1]

def floats(path):
    # PFM as written by src/image/image_io.cpp; an EXR pass through oiiotool to PFM first.
    if path.endswith(".exr"):
        tmp = tempfile.NamedTemporaryFile(suffix=".pfm", delete=False).name
        subprocess.run(["oiiotool", path, "-d", "float", "-o", tmp], check=True, capture_output=True)
        path = tmp
    with open(path, "rb") as f:
        f.readline(); f.readline(); scale = float(f.readline())
        return np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4").copy()

def ulps(x, y):
    # Distance in representable floats: map each float's bits to a monotone integer line.
    def line(v):
        i = v.view(np.int32).astype(np.int64)
        return np.where(i < 0, -(i & 0x7fffffff), i)
    return np.abs(line(x) - line(y))

def files(root):
    for d, _, names in os.walk(root):
        for n in names:
            yield os.path.relpath(os.path.join(d, n), root)

def compare(p, q):
    if open(p, "rb").read() == open(q, "rb").read(): return 0, 0
    x, y = floats(p), floats(q)
    if x.shape != y.shape: return -1, -1
    same = (x.view(np.uint32) == y.view(np.uint32))
    if same.all(): return 0, 0
    return int((~same).sum()), int(ulps(x, y).max())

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
        values += max(count, 0)
        worst = max(worst, worst_ulp)
        scene = n.split("/")[0].rsplit("-t", 1)[0].removesuffix(".pfm")
        c, w = per_scene.get(scene, (0, 0))
        per_scene[scene] = (c + max(count, 0), max(w, worst_ulp))
print(f"A against B: {total} images, {total - differing} bit-identical, {differing} differ"
      + (f" ({values} float values, at most {worst} ulp)" if differing else ""))
for scene, (c, w) in sorted(per_scene.items()):
    print(f"  {scene}: {c} values differ, at most {w} ulp")
PY
