#!/usr/bin/env bash
# The main job on the embedded default scene, no arguments, no downloads: builds pointwall, then
# runs the whole pipeline of paper 000 on a simulated office as a user without ground truth would
# (cameras calibrated from checkerboard photos, camera poses by PnP from picked pairs, scans
# registered from no start poses) and shows it on a 2x2 display wall of four local MPI ranks.
# deploy/demo_user.py stands in for the user's hand work. Everything goes to out/demo/ (see
# docs/demo.md).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=out/demo
B=build/bin
P=$B/pw-prep
T0=$(date +%s)
step() { printf '\n== demo [%3ds] %s\n' $(( $(date +%s) - T0 )) "$*"; }

step "install packages and build"
deploy/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DPW_WERROR=ON >/dev/null
cmake --build build -j "$(nproc)" --target pw-prep pw-server pw-client

rm -rf "$OUT"
mkdir -p "$OUT"/{histograms,clean,denoised,colored,cameras}
PY=/usr/bin/python3
CAMERAS=(photo-desk photo-shelf photo-cabinet)

step "simulate the calibration board and build the intensity-bias table"
$P simulate config/scenes/calibration-board.toml -o "$OUT/board" --no-photos
BOARD_SCAN=$(ls "$OUT"/board/*.rtpi | head -1)
$P bias-calibrate "$BOARD_SCAN" -o "$OUT/bias.table"

step "calibrate the three cameras from simulated checkerboard photos (11 views each)"
$P simulate config/scenes/checkerboard.toml -o "$OUT/checkerboard"
for c in "${CAMERAS[@]}"; do
  printf '  %-14s ' "$c"
  $P colorize --calibrate "$OUT/cameras/$c.intrinsics.json" --board 9x6 --square 0.08 \
    "$OUT"/checkerboard/"$c"-board-*.png
done

step "simulate the office: three scanner stations (0.4 degree steps) and three photographs"
$P simulate config/scenes/office-fine.toml -o "$OUT/acquisition" --json > "$OUT/simulate.json"
cat "$OUT/simulate.json"

SCANS=()
REFERENCE=
for scan in "$OUT"/acquisition/*.rtpi; do
  s=$(basename "$scan" .rtpi)
  step "station $s: histogram, bias correction, equalization, MLS denoising"
  $P rtpi-histogram "$scan" --png "$OUT/histograms/$s.png" --csv "$OUT/histograms/$s.csv" -q
  $P bias-correct "$scan" -t "$OUT/bias.table" -o "$OUT/clean/$s.corrected.rtpi"
  $P rtpi-equalize "$OUT/clean/$s.corrected.rtpi" -o "$OUT/clean/$s.equalized.rtpi"
  if [ -z "$REFERENCE" ]; then
    # The reference station keeps its surveyed pose: it fixes the world frame of the model.
    REFERENCE=$s
    mv "$OUT/clean/$s.equalized.rtpi" "$OUT/clean/$s.rtpi"
  else
    # The other stations were not surveyed: their points stay in their scanner frames.
    $PY deploy/demo_user.py strip-pose "$OUT/clean/$s.equalized.rtpi" "$OUT/clean/$s.rtpi"
    rm "$OUT/clean/$s.equalized.rtpi"
  fi
  $P denoise "$OUT/clean/$s.rtpi" -o "$OUT/denoised/$s.ply" --accuracy 0.0127
  SCANS+=("$OUT/denoised/$s.ply")
done

step "register the stations from no start poses (levelled FPFH search, ICP, global pose graph)"
$P rtpi-register "${SCANS[@]}" --levelled --max-distance 0.15 --rounds 4 \
  -o "$OUT/office.transforms" --json > "$OUT/register.json"
cat "$OUT/register.json"

step "camera poses by PnP from picked 2-D/3-D pairs (0.5 px pixel noise), colour the reference scan"
PICK_ARGS=()
seed=1
for c in "${CAMERAS[@]}"; do
  $PY deploy/demo_user.py picks "$OUT/acquisition/ground-truth.json" "$c" "$OUT/cameras/$c.picks" \
    --noise-px 0.5 --seed $seed
  seed=$((seed + 1))
  PICK_ARGS+=(--photo "$OUT/acquisition/$c.png" --intrinsics "$OUT/cameras/$c.intrinsics.json"
              --picks "$OUT/cameras/$c.picks" --pose-out "$OUT/cameras/$c.pose.json")
done
$P colorize "$OUT/denoised/$REFERENCE.ply" -o "$OUT/colored/$REFERENCE.ply" "${PICK_ARGS[@]}" \
  --undistort --json > "$OUT/colorize-$REFERENCE.json"
$PY -c '
import json, sys
r = json.load(open(sys.argv[1]))
for p in r["photos"]:
    q = p["pnp"]
    print("  %s: PnP %s (%s, %d inliers, RMS %.2f px), %d points visible"
          % (p["photo"], q["status"], q["method"], len(q["inliers"]), q["rms_px"], p["stats"]["visible"]))
print("  %d of %d points coloured" % (r["colored"], r["points"]))' "$OUT/colorize-$REFERENCE.json"
COLORED=("$OUT/colored/$REFERENCE.ply")

step "colour the other stations with the same cameras (poses through the registration)"
for scan in "${SCANS[@]}"; do
  s=$(basename "$scan" .ply)
  [ "$s" = "$REFERENCE" ] && continue
  PHOTO_ARGS=()
  for c in "${CAMERAS[@]}"; do
    $PY deploy/demo_user.py scan-pose "$OUT/cameras/$c.pose.json" "$OUT/office.transforms" \
      "$s.ply" "$OUT/cameras/$c.$s.pose.json"
    PHOTO_ARGS+=(--photo "$OUT/acquisition/$c.png" --intrinsics "$OUT/cameras/$c.intrinsics.json"
                 --pose "$OUT/cameras/$c.$s.pose.json")
  done
  $P colorize "$scan" -o "$OUT/colored/$s.ply" "${PHOTO_ARGS[@]}" --undistort
  COLORED+=("$OUT/colored/$s.ply")
done

step "build the out-of-core octree model and verify it"
$P oct-gen "${COLORED[@]}" --transforms "$OUT/office.transforms" -o "$OUT/model" --json > "$OUT/oct-gen.json"
cat "$OUT/oct-gen.json"
$P oct-verify "$OUT/model"
$P info "$OUT/model" > "$OUT/model-info.txt"
cat "$OUT/model-info.txt"

step "2x2 display wall: four local MPI ranks with offscreen tiles and a client walking through the office"
deploy/launch-local.sh --wall config/walls/local-2x2.toml --out "$OUT/wall" --frames 24 \
  --path config/paths/office-walk.path
/usr/bin/python3 deploy/wall_report.py "$OUT/wall/frames" "$OUT/wall/stats.json" "$OUT"

step "done: results in $OUT/"
echo "  wall frames        $OUT/wall/frames/"
echo "  contact sheet      $OUT/contact_sheet.png"
echo "  frame time plot    $OUT/frame_time.png"
echo "  frame statistics   $OUT/wall/stats.json, $OUT/wall/stats.csv"
echo "  model              $OUT/model ($OUT/model-info.txt)"
echo "  cameras            $OUT/cameras/ (intrinsics, picks, PnP poses)"
echo "  registration       $OUT/register.json, $OUT/office.transforms"
echo "  histograms         $OUT/histograms/"
