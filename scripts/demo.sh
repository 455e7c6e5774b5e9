#!/usr/bin/env bash
# The whole pipeline on bundled data, with known truth:
#   1. discsim fly     three Ruellia seed flights with known C_D, C_M, e (the truth)
#   2. discsim render  a 2000 frames/s video of them as a high-speed camera films it
#   3. disctrack       finds and tracks the seeds, calibrates to metres, ballistic k_D, k_M
#   4. discfit         fits C_D, C_M, e by shooting the model at the tracks
#   5. discsim fly     predicts the dispersal range with the fitted coefficients
# and prints true against recovered values; then the batch workflow of a dispersal study
# (scripts/run_demo_batch.sh): five seed videos -> disctrack over all of them -> discfit
# --per-track --ground-height 1 -> per-seed table, population summary, dispersal map, each seed's
# true landing range against its 95 % interval.
# Output folder: $DEMO_OUT (default demo_out/), the batch in $DEMO_OUT/batch.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release
scripts/run_demo.sh build/release/apps "${DEMO_OUT:-demo_out}"
echo
echo "==== the batch: one video per seed, per-seed answers"
scripts/run_demo_batch.sh build/release/apps "${DEMO_OUT:-demo_out}/batch"
