#!/usr/bin/env bash
# The demo pipeline with already built tools: scripts/run_demo.sh BIN_DIR OUT_DIR
# (scripts/demo.sh installs, builds and calls this; the test suite calls it too).
set -euo pipefail
B=${1:?usage: run_demo.sh BIN_DIR OUT_DIR}
OUT=${2:?usage: run_demo.sh BIN_DIR OUT_DIR}
rm -rf "$OUT"
mkdir -p "$OUT/truth" "$OUT/tracks" "$OUT/residuals" "$OUT/figures"

# The truth: Ruellia morphology and spin (thesis Table 4.3), coefficients of the thesis.
CD=0.301 CM=0.035 E=0.5
TRUTH=(--preset ruellia --model vector --cd $CD --cm $CM --e $E)
echo "== 1. three seed flights (60 ms each, as the camera sees them)"
i=0
# height (m) above the camera's lab origin, elevation (deg), phi0 (deg), alpha0 (deg), speed (m/s)
for launch in "0.05 35 270 0.1 10" "0.10 45 255 8 11" "0.15 55 285 12 9"; do
  read -r h beta phi alpha speed <<<"$launch"
  i=$((i + 1))
  $B/discsim fly "${TRUTH[@]}" --height "$h" --beta-deg "$beta" --phi-deg "$phi" \
      --alpha-deg "$alpha" --speed "$speed" --t-max 0.06 --dt 1e-4 \
      --trajectory "$OUT/truth/seed$i.csv" >/dev/null 2>&1
  echo "   seed $i: V0 $speed m/s, beta0 $beta deg, phi0 $phi deg, alpha0 $alpha deg -> $OUT/truth/seed$i.csv"
done

echo "== 2. render a 2000 frames/s video (1024x640 px, 0.6 mm/px, 50 us exposure, noise)"
$B/discsim render "$OUT"/truth/seed*.csv -o "$OUT/video.mkv" --frame-width 1024 --frame-height 640 \
    --scale 6e-4 --origin 40 600 --fps 2000 --exposure 5e-5 --noise 0.01

echo "== 3. disctrack (the Matroska container cannot store 2000 frames/s: give --fps)"
$B/disctrack "$OUT/video.mkv" --fps 2000 --scale 6e-4 --origin 40 600 --out "$OUT/tracks" \
    --mass 1.7e-6 --radius 0.00125 --thickness 0.00046

echo "== 4. discfit with its defaults (orientation decided per track by the data, spin sense"
echo "   tried both ways, outliers down-weighted at a scale from each track's tracking noise)"
$B/discfit "$OUT"/tracks/track_*.csv --preset ruellia --spin-hz 1040 -o "$OUT/fit.json" \
    --residuals-dir "$OUT/residuals" --plot "$OUT/figures/fit"

echo "== 5. dispersal range from 1 m, V0 10 m/s, beta0 40 deg, backspin"
LAUNCH=(--preset ruellia --model vector --height 1 --speed 10 --beta-deg 40 --phi-deg 270 --json)
$B/discsim fly "${LAUNCH[@]}" --cd $CD --cm $CM --e $E >"$OUT/flight_true.json"
$B/discsim fly "${LAUNCH[@]}" --coefficients "$OUT/fit.json" --plot "$OUT/figures/flight" \
    >"$OUT/flight_fitted.json"
$B/demo_report "$OUT/fit.json" $CD $CM $E "$OUT/flight_true.json" "$OUT/flight_fitted.json"

echo
echo "== 6. range over launch orientation with the fitted coefficients (Figs 4.31-4.34 style)"
$B/discsim sweep -q --coefficients "$OUT/fit.json" --preset ruellia --phi 90:270:5 --beta 0:60:5 \
    --spin 500,1000,1500 -o "$OUT/sweep.csv" --plot "$OUT/figures/sweep"
echo
echo "outputs in $OUT/: video.mkv (+ truth CSV), tracks/ (track CSVs, qa.png), fit.json,"
echo "residuals/, sweep.csv, figures/ (fit, predicted flight, sweep maps)"
