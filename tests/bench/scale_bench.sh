#!/usr/bin/env bash
# The renderer on a model far larger than a frame (docs/benchmarks-scale.md): builds the
# building stress model (building_gen at its defaults, about 105 M points) with pw-prep oct-gen
# unless it is already complete, then runs viewer_bench --model on it and on the 3 M point
# scenes (exact, PLP budgets, cPLP; ID and surface accuracy, colour PSNR), writes
# docs/benchmarks-scale.md and the plot docs/benchmarks-scale.png. Builds nothing (needs
# pw-prep, building_gen and viewer_bench built). Work dir: ${PW_BENCH_DIR:-/tmp/pw-bench-scale}.
# --model-only: stop after the model is built.
set -euo pipefail
cd "$(dirname "$0")/../.."
W=${PW_BENCH_DIR:-/tmp/pw-bench-scale}
B=build/tests/bench
VIEWS=${PW_SCALE_VIEWS:-24}
mkdir -p "$W"
if [ ! -e "$W/building.done" ]; then
  echo "== building_gen (load: $(cut -d' ' -f1-3 /proc/loadavg))"
  rm -rf "$W/building"
  mkdir -p "$W/building"
  nice $B/building_gen "$W/building/building.las" --json >"$W/building/gen.json"
  echo "== pw-prep oct-gen (load: $(cut -d' ' -f1-3 /proc/loadavg))"
  nice build/bin/pw-prep oct-gen "$W/building/building.las" -o "$W/building/model" \
    --capacity 4000 --memory 2G --json --progress >"$W/building/octgen.json"
  rm -f "$W/building/building.las"
  touch "$W/building.done"
fi
[ "${1:-}" = "--model-only" ] && exit 0
J=$W/scale-json
mkdir -p "$J"
# Interior views: inside random rooms of the same building (building_gen's defaults and seed).
$B/building_gen --dry-run --views "$VIEWS" "$J/views.path" >/dev/null
BUDGETS=100000,300000,1000000,3000000,10000000
LOADS=()
echo "== viewer_bench on the building model (load: $(cut -d' ' -f1-3 /proc/loadavg))"
LOADS+=("building: $(cut -d' ' -f1-3 /proc/loadavg)")
$B/viewer_bench --model "$W/building/model" --path "$J/views.path" --views "$VIEWS" \
  --width 1024 --height 768 --budgets $BUDGETS --cplp-budgets 100000 \
  --json "$J/building.json" 2>/dev/null
for scene in rooms indoor; do
  echo "== viewer_bench, $scene scene, 3 M points (load: $(cut -d' ' -f1-3 /proc/loadavg))"
  LOADS+=("$scene: $(cut -d' ' -f1-3 /proc/loadavg)")
  $B/viewer_bench --scene "$scene" --views "$VIEWS" --width 1024 --height 768 \
    --budgets $BUDGETS --cplp-budgets 100000 --json "$J/$scene.json" 2>/dev/null
done
/usr/bin/python3 tests/bench/viewer_report.py --scale docs/benchmarks-scale.md \
  docs/benchmarks-scale.png --load "$(IFS=';'; echo "${LOADS[*]}")" \
  "$J/building.json" "$J/rooms.json" "$J/indoor.json"
