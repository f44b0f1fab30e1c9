#!/usr/bin/env bash
# The main job on the embedded default scene, no arguments, no downloads: builds pointwall, then
# runs the whole pipeline of paper 000 on a simulated office and shows it on a 2x2 display wall
# of four local MPI ranks. Everything goes to out/demo/ (see docs/demo.md).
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

step "simulate the calibration board and build the intensity-bias table"
$P simulate config/scenes/calibration-board.toml -o "$OUT/board" --no-photos
BOARD_SCAN=$(ls "$OUT"/board/*.rtpi | head -1)
$P bias-calibrate "$BOARD_SCAN" -o "$OUT/bias.table"

step "simulate the office: three scanner stations and three photographs"
$P simulate config/scenes/office.toml -o "$OUT/acquisition" --json > "$OUT/simulate.json"
cat "$OUT/simulate.json"

SCANS=()
for scan in "$OUT"/acquisition/*.rtpi; do
  s=$(basename "$scan" .rtpi)
  step "station $s: histogram, bias correction, MLS denoising"
  $P rtpi-histogram "$scan" --png "$OUT/histograms/$s.png" --csv "$OUT/histograms/$s.csv" -q
  $P bias-correct "$scan" -t "$OUT/bias.table" -o "$OUT/clean/$s.rtpi"
  $P denoise "$OUT/clean/$s.rtpi" -o "$OUT/denoised/$s.ply" --accuracy 0.0127
  SCANS+=("$OUT/denoised/$s.ply")
done

step "register the stations (starting from the recorded station poses: ICP and the global pose graph)"
# The scans carry their station poses (as a surveyed scanner setup gives them); rtpi-register
# refines them. Without poses, replace --no-auto by --levelled to start from FPFH features
# (docs/pipeline.md, where the test registers the office that way).
$P rtpi-register "${SCANS[@]}" --no-auto -o "$OUT/office.transforms" --json > "$OUT/register.json"
cat "$OUT/register.json"

step "colour the points from the photographs (visibility + median/cos-d blending)"
PHOTO_ARGS=()
while read -r img k pose; do
  PHOTO_ARGS+=(--photo "$img" --intrinsics "$k" --pose "$pose")
done < <(deploy/demo_cameras.py "$OUT/acquisition/ground-truth.json" "$OUT/cameras")
COLORED=()
for scan in "${SCANS[@]}"; do
  s=$(basename "$scan")
  $P colorize "$scan" -o "$OUT/colored/$s" "${PHOTO_ARGS[@]}"
  COLORED+=("$OUT/colored/$s")
done

step "build the out-of-core octree model and verify it"
TRANSFORMS=()
if $P oct-gen --help 2>/dev/null | grep -q -- --transforms; then
  TRANSFORMS=(--transforms "$OUT/office.transforms")
fi
$P oct-gen "${COLORED[@]}" "${TRANSFORMS[@]}" -o "$OUT/model" --json > "$OUT/oct-gen.json"
cat "$OUT/oct-gen.json"
$P oct-verify "$OUT/model"
$P info "$OUT/model" > "$OUT/model-info.txt"
cat "$OUT/model-info.txt"

step "2x2 display wall: four local MPI ranks with offscreen tiles and a client walking through the office"
deploy/launch-local.sh --wall config/walls/local-2x2.toml --out "$OUT/wall" --frames 24 \
  --path config/paths/office-walk.path -- --point-size 2
/usr/bin/python3 deploy/wall_report.py "$OUT/wall/frames" "$OUT/wall/stats.json" "$OUT"

step "done: results in $OUT/"
echo "  wall frames        $OUT/wall/frames/"
echo "  contact sheet      $OUT/contact_sheet.png"
echo "  frame time plot    $OUT/frame_time.png"
echo "  frame statistics   $OUT/wall/stats.json, $OUT/wall/stats.csv"
echo "  model              $OUT/model ($OUT/model-info.txt)"
