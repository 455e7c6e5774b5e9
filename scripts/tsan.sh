#!/usr/bin/env bash
# ThreadSanitizer run of the sweep's worker threads and its SIGINT handler (issue 13): builds
# discsim and apps_tests with GCC's -fsanitize=thread in build/tsan (tracking and fitting off),
# then
#   1. a multi-threaded `discsim sweep -j 4` interrupted by SIGINT part way (exit 1, the partial
#      file kept), then `--resume`d to the end, compared row for row with an uninterrupted run;
#   2. the sweep tests of apps_tests (RunSweep.*, the CLI's kill/resume, lock, shard and
#      partial-file tests, which run the TSan discsim too).
# Every TSan report goes to build/tsan/reports/; the script fails when there is one. Not in CI
# (a TSan build of its own). Measured on the shared 2-core machine at load 20: the runs 280 s
# (the two CLI kill/lock tests most of it), an incremental build 181 s; the first build took
# about an hour there (ccache had nothing for these flags).
#   scripts/tsan.sh
set -euo pipefail
cd "$(dirname "$0")/.."
build=build/tsan
start=$SECONDS
launcher=()
command -v ccache > /dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS="-fsanitize=thread -fno-omit-frame-pointer" \
  -DCMAKE_EXE_LINKER_FLAGS=-fsanitize=thread -DCMAKE_SHARED_LINKER_FLAGS=-fsanitize=thread \
  -DDISC_WITH_TRACKING=OFF -DDISC_WITH_FITTING=OFF -DDISC_BUILD_BENCH=OFF "${launcher[@]}" \
  > "$build.configure.log" 2>&1 || { cat "$build.configure.log"; exit 1; }
cmake --build "$build" -j2 --target discsim apps_tests
echo "tsan.sh: build took $((SECONDS - start)) s"
reports="$PWD/$build/reports"
rm -rf "$reports" && mkdir -p "$reports"
export TSAN_OPTIONS="log_path=$reports/tsan second_deadlock_stack=1 history_size=4"
exe="$PWD/$build/apps/discsim"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
run_start=$SECONDS

# 1. SIGINT during a 4-thread sweep, then --resume.
grid=(sweep --preset ruellia --phi-deg 90:270:2 --beta-deg 0:60:4 --spin-hz 500,1500)
"$exe" "${grid[@]}" -q -j 4 -o "$work/full.csv" > /dev/null
"$exe" "${grid[@]}" -j 4 -o "$work/part.csv" > "$work/int.out" 2> "$work/int.err" &
pid=$!
# Interrupt once the partial file holds 100 flights (polled: a fixed delay may miss the sweep).
for _ in $(seq 3000); do
  n=$(grep -vc '^#' "$work/part.csv.partial" 2> /dev/null || echo 0)
  [ "$n" -gt 100 ] && break
  kill -0 "$pid" 2> /dev/null || break
  sleep 0.02
done
kill -INT "$pid"
rc=0
wait "$pid" || rc=$?
if [ "$rc" -ne 1 ] || ! grep -q "interrupted" "$work/int.err"; then
  echo "tsan.sh: the interrupted sweep exited $rc (expected 1, 'interrupted'):"
  cat "$work/int.err"
  exit 1
fi
grep -o "interrupted; .* flights kept" "$work/int.err" | sed 's/^/tsan.sh: /'
"$exe" "${grid[@]}" -q -j 4 --resume -o "$work/part.csv" 2> "$work/resume.err" > /dev/null
grep -o "resuming .*" "$work/resume.err" | sed 's/^/tsan.sh: /'
if ! cmp -s <(grep -v '^#' "$work/full.csv") <(grep -v '^#' "$work/part.csv"); then
  echo "tsan.sh: the resumed sweep differs from the uninterrupted one"
  exit 1
fi
echo "tsan.sh: interrupted and resumed sweep equals the uninterrupted one ($(grep -vc '^#' "$work/full.csv") rows incl. header)"

# 2. The sweep tests (the CLI ones start the TSan discsim above).
"$build/tests/apps/apps_tests" \
  --gtest_filter='RunSweep.*:ComputeSweep.*:DiscsimCli.*Sweep*:DiscsimCli.*Shards*:DiscsimCli.*Partial*'
echo "tsan.sh: runs took $((SECONDS - run_start)) s"
if compgen -G "$reports/tsan*" > /dev/null; then
  echo "tsan.sh: ThreadSanitizer reports:"
  grep -h -A12 "WARNING: ThreadSanitizer" "$reports"/tsan* | head -200
  exit 1
fi
echo "tsan.sh: no ThreadSanitizer report ($((SECONDS - start)) s in all)"
