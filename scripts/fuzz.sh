#!/usr/bin/env bash
# Builds the libFuzzer targets of fuzz/ with clang (-DDISC_FUZZ=ON: coverage instrumentation,
# address and undefined-behaviour sanitizers) in build/fuzz and runs each on its seed corpus
# (fuzz/corpus/TARGET) for --seconds S (default 30). New inputs collect in build/fuzz/corpus,
# never in the repository; a crashing input is saved as build/fuzz/artifacts/TARGET-crash-*
# and the script exits 1.
#   scripts/fuzz.sh                      every target, 30 s each
#   scripts/fuzz.sh --seconds 3600 grid  one target for an hour (README, "Fuzzing")
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=30
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) targets+=("$1"); shift ;;
  esac
done
[ ${#targets[@]} -gt 0 ] || targets=(track_csv tracker_export coefficients_json config_toml grid)
build=build/fuzz
CC=clang CXX=clang++ cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDISC_FUZZ=ON \
  -DDISC_BUILD_TESTS=OFF -DDISC_BUILD_BENCH=OFF -DDISC_WITH_TRACKING=OFF \
  -DDISC_WITH_FITTING=OFF > "$build.configure.log" 2>&1 || { cat "$build.configure.log"; exit 1; }
cmake --build "$build" -j2 --target "${targets[@]/#/fuzz_}"
mkdir -p "$build/artifacts"
for t in "${targets[@]}"; do
  mkdir -p "$build/corpus/$t"
  echo "fuzz.sh: fuzz_$t for $seconds s"
  rc=0
  "$build/fuzz/fuzz_$t" -max_total_time="$seconds" -timeout=10 -print_final_stats=1 \
    -artifact_prefix="$build/artifacts/$t-" "$build/corpus/$t" "fuzz/corpus/$t" \
    > "$build/$t.log" 2>&1 || rc=$?
  grep -E "stat::number_of_executed_units|stat::new_units_added|ERROR|SUMMARY|Test unit written" \
    "$build/$t.log" || true
  if [ "$rc" -ne 0 ]; then
    tail -40 "$build/$t.log"
    echo "fuzz.sh: fuzz_$t FAILED (exit $rc; log $build/$t.log, input in $build/artifacts)"
    exit 1
  fi
done
echo "fuzz.sh: ${#targets[@]} target(s), $seconds s each, no fault found"
