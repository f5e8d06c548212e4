#!/usr/bin/env bash
# The short fuzz run behind the ctest test fuzz_run (label `fuzz`; README.md here): configures a
# Clang build of the libFuzzer targets in its own folder (once; later runs only rebuild what
# changed), builds just those targets, and fuzzes each for --seconds on a copy of its seed
# corpus and crash regressions, at nice 19 so that it never starves other work. Fails, naming
# the reproducer, if any target crashes, leaks, trips a sanitizer, times out or runs out of memory.
#
#   run_fuzzers.sh --source REPO --build DIR [--cxx clang++] [--seconds 20] [--jobs 2] [TARGET...]
set -euo pipefail

source_dir="" build_dir="" cxx="clang++" seconds=20 jobs=2 targets=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --source) source_dir="$2"; shift 2 ;;
    --build) build_dir="$2"; shift 2 ;;
    --cxx) cxx="$2"; shift 2 ;;
    --seconds) seconds="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    -*) echo "run_fuzzers.sh: unknown option $1" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
[[ -n "$source_dir" && -n "$build_dir" ]] || { echo "usage: run_fuzzers.sh --source REPO --build DIR [--cxx CXX] [--seconds N] [TARGET...]" >&2; exit 2; }
[[ ${#targets[@]} -gt 0 ]] || targets=(scene_json gltf obj command)
fuzz_dir="$source_dir/tests/fuzz"

# -O1 -g without NDEBUG: fast enough to fuzz, asserts on, readable stack traces.
if [[ ! -f "$build_dir/CMakeCache.txt" ]]; then
  nice -n 19 cmake -S "$source_dir" -B "$build_dir" -DCMAKE_CXX_COMPILER="$cxx" -DPHONGREF_FUZZ=ON \
    -DPHONGREF_BUILD_TESTS=OFF -DPHONGREF_BUILD_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" >"$build_dir.configure.log" 2>&1 \
    || { cat "$build_dir.configure.log" >&2; exit 1; }
fi
build_targets=()
for t in "${targets[@]}"; do build_targets+=("fuzz_$t"); done
nice -n 19 cmake --build "$build_dir" --target "${build_targets[@]}" -j "$jobs"

work="$build_dir/runs"
status=0
for t in "${targets[@]}"; do
  # A copy, so that what libFuzzer adds to the corpus never lands in the source tree.
  rm -rf "$work/$t"
  mkdir -p "$work/$t/corpus" "$work/$t/artifacts"
  cp "$fuzz_dir/corpus/$t/"* "$work/$t/corpus/"
  find "$fuzz_dir/regressions/$t" -type f ! -name '.*' -exec cp {} "$work/$t/corpus/" \;
  echo "== fuzz_$t: ${seconds} s on $(ls "$work/$t/corpus" | wc -l) seed files"
  # -timeout=60: a hang still ends the run, while a unit of ~1 s at nice 19 on a loaded machine
  # (one took 12 s beside an ASan test run) does not count as one.
  # -malloc_limit_mb: no input of at most max_len bytes should make a loader ask for 0.5 GB
  # (import_gltf.h promises to refuse before anything large is allocated).
  set +e
  nice -n 19 "$build_dir/tests/fuzz/fuzz_$t" -max_total_time="$seconds" -timeout=60 -rss_limit_mb=2048 \
    -malloc_limit_mb=512 -dict="$fuzz_dir/dict/$t.dict" -artifact_prefix="$work/$t/artifacts/" \
    -print_final_stats=1 "$work/$t/corpus" >"$work/$t/log" 2>&1
  rc=$?
  set -e
  grep -E '^(#[0-9]+: *DONE|Done [0-9]+ runs|stat::number_of_executed_units)' "$work/$t/log" || true
  artifacts=$(find "$work/$t/artifacts" -type f)
  if [[ $rc -ne 0 || -n "$artifacts" ]]; then
    status=1
    echo "!! fuzz_$t failed (exit $rc); the end of its log ($work/$t/log):"
    tail -n 60 "$work/$t/log"
    for a in $artifacts; do
      echo "!! reproducer: $a"
      echo "   replay: $build_dir/tests/fuzz/fuzz_$t $a"
    done
  fi
done
exit $status
