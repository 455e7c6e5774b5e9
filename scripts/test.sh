#!/usr/bin/env bash
# Installs what is missing, builds everything with warnings as errors (preset ci) and runs the
# whole test suite; then builds with address and undefined-behaviour sanitizers (preset
# ci-sanitize) and runs the suite again there, but for the labels heavy and testbed (statistical
# tests of hundreds of fits: over an hour under the sanitizers); last, every libFuzzer target of
# fuzz/ for 30 s (scripts/fuzz.sh; 5 targets, about 3 min with the build). This is what CI runs
# (.ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
start=$SECONDS
cmake --preset ci
cmake --build --preset ci
ctest --preset ci
echo "test.sh: release build and tests took $((SECONDS - start)) s"
start=$SECONDS
cmake --preset ci-sanitize
cmake --build --preset ci-sanitize
ctest --preset ci-sanitize
echo "test.sh: sanitizer build and tests took $((SECONDS - start)) s"
start=$SECONDS
scripts/fuzz.sh --seconds 30
echo "test.sh: fuzz build and runs took $((SECONDS - start)) s"
