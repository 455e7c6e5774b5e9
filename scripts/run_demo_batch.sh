#!/usr/bin/env bash
# The batch workflow of a dispersal study, with known truth: scripts/run_demo_batch.sh BIN_DIR OUT_DIR
# (scripts/demo.sh builds and calls it after the single-video demo; the test suite calls it too).
#   1. discsim fly     five Ruellia seed flights, one per video, with known C_D, C_M, e
#   2. discsim render  one 2000 frames/s video per seed
#   3. disctrack       all five videos at once: one track folder per video and summary.csv
#   4. discfit         --per-track --ground-height 1: every seed's own coefficients and where it
#                      lands from 1 m below its first tracked point, with a 95 % interval; the
#                      population summary, the per-seed table and the dispersal map
#   5. discsim fly     the true landing of each seed (the same launch with the true coefficients,
#                      to a ground 1 m below that seed's first tracked point), against the interval
set -euo pipefail
B=${1:?usage: run_demo_batch.sh BIN_DIR OUT_DIR}
OUT=${2:?usage: run_demo_batch.sh BIN_DIR OUT_DIR}
rm -rf "$OUT"
mkdir -p "$OUT/truth" "$OUT/videos" "$OUT/figures"

# Ruellia morphology and spin (thesis Table 4.3), coefficients of the thesis. Planar backspin
# launches (alpha0 0, phi0 270): what a 2-D camera sees is the whole flight.
CD=0.301 CM=0.035 E=0.5
MORPH=(--mass 1.7e-6 --radius 0.00125 --thickness 0.00046)
TRUTH=(--preset ruellia --model vector --cd $CD --cm $CM --e $E --spin-hz 1040 --alpha-deg 0
       --phi-deg 270)
CAMERA=(--scale 6e-4 --origin 40 600)
# height above the camera's lab origin (m), elevation (deg), speed (m/s)
LAUNCHES=("0.03 30 10" "0.05 38 11" "0.04 45 9" "0.06 25 12" "0.02 42 10.5")

echo "== 1-2. five seed flights (40 ms each, as the camera sees them), one 2000 frames/s video each"
for i in "${!LAUNCHES[@]}"; do
  read -r h beta speed <<<"${LAUNCHES[$i]}"
  n=$((i + 1))
  $B/discsim fly "${TRUTH[@]}" --height "$h" --beta-deg "$beta" --speed "$speed" --t-max 0.04 \
      --dt 1e-4 --trajectory "$OUT/truth/seed$n.csv" >/dev/null 2>&1
  $B/discsim render "$OUT/truth/seed$n.csv" -o "$OUT/videos/seed$n.mkv" --frame-width 800 \
      --frame-height 640 "${CAMERA[@]}" --fps 2000 --exposure 5e-5 --noise 0.01 --seed "$n" \
      >/dev/null
  echo "   seed $n: V0 $speed m/s, beta0 $beta deg, from $h m -> $OUT/videos/seed$n.mkv"
done

echo "== 3. disctrack over the folder of videos (morphology and spin go into every track file)"
$B/disctrack "$OUT/videos" --fps 2000 "${CAMERA[@]}" "${MORPH[@]}" --spin-hz 1040 \
    --out "$OUT/tracks" -q
echo "   $OUT/tracks/summary.csv: one row per seed"

echo "== 4. discfit --per-track --ground-height 1 (each track's morphology from its metadata)"
$B/discfit "$OUT"/tracks/seed*/track_*.csv --per-track --ground-height 1 \
    --fit C_D,C_M -o "$OUT/fit.json" --table "$OUT/seeds.csv" --plot "$OUT/figures/batch"

echo "== 5. the true landing of every seed: its launch with the true coefficients, to a ground"
echo "   1 m below its first tracked point"
for i in "${!LAUNCHES[@]}"; do
  read -r h beta speed <<<"${LAUNCHES[$i]}"
  n=$((i + 1))
  track=$(ls "$OUT"/tracks/seed$n/track_*.csv | head -1)
  # First tracked point: its time and height (t_s and y_m columns of the first data row).
  read -r t0 y0 <<<"$(awk -F, '/^#/ {next} !h {for (c = 1; c <= NF; c++) col[$c] = c; h = 1; next}
                          {print $col["t_s"], $col["y_m"]; exit}' "$track")"
  ground=$(awk -v h="$h" -v y="$y0" 'BEGIN {printf "%.9g", h - y + 1}')
  $B/discsim fly "${TRUTH[@]}" --height "$ground" --beta-deg "$beta" --speed "$speed" --json \
      >"$OUT/truth/landing$n.json"
  echo "$n $track $t0 $y0" >>"$OUT/truth/first_points.txt"
done

python3 - "$OUT" <<'PY'
import json, sys
out = sys.argv[1]
fit = json.load(open(f"{out}/fit.json"))
first = [l.split() for l in open(f"{out}/truth/first_points.txt")]
truth = {"c_d": 0.301, "c_m": 0.035}
print("seed  first t (s)  true range (m)  reported range and 95 % interval (m)       inside")
inside_range = 0
inside_coef = {"c_d": 0, "c_m": 0}
for n, path, t0, y0 in first:
    t = next(t for t in fit["tracks"] if t["file"] == path)
    true_range = json.load(open(f"{out}/truth/landing{n}.json"))["range_m"]
    l = t["landing"]
    lo, hi = l["range_ci95_m"]
    ok = lo <= true_range <= hi
    inside_range += ok
    print(f"{n:>4}  {float(t0):11.4g}  {true_range:14.4f}  {l['range_m']:.4f} [{lo:.4f}, {hi:.4f}]"
          f"{'':>18}{'yes' if ok else 'NO'}")
    for k in truth:
        c = t["coefficients"][k]
        if c.get("ci95") is None:
            print(f"        {k} {c['value']:.4f}: no interval (not identifiable), true {truth[k]}")
            continue
        lo_c, hi_c = c["ci95"]
        inside_coef[k] += lo_c <= truth[k] <= hi_c
        print(f"        {k} {c['value']:.4f} ± {c['stderr']:.4f} [{lo_c:.4f}, {hi_c:.4f}]"
              f" (true {truth[k]})")
m = len(first)
print(f"true range inside the 95 % interval: {inside_range} of {m} seeds")
for k in truth:
    print(f"true {k} inside the seed's 95 % interval: {inside_coef[k]} of {m} seeds")
s = fit["summary"]
for k in ("c_d", "c_m", "range_m"):
    if k in s and s[k]["n"] >= 2:
        print(f"population {k}: n {s[k]['n']}, mean {s[k]['mean']:.4g}, sd {s[k]['sd']:.3g}, "
              f"95 % CI of the mean [{s[k]['ci95'][0]:.4g}, {s[k]['ci95'][1]:.4g}]")
PY
echo
echo "outputs in $OUT/: videos/, tracks/ (one folder per video, summary.csv), fit.json,"
echo "seeds.csv (one row per seed), figures/ (batch_paths, batch_residuals, batch_dispersal)"
