#!/usr/bin/env bash
# oct-add benchmark (called by tests/bench/octree_bench.sh, so by deploy/bench.sh): oct-add of 10%
# more points to a model of a generated LAS file, against oct-gen of the union (the baseline, run
# in the same round), for three kinds of added scan: an adjacent tile inside the root cube's slack,
# a tile beyond the root cube (the root grows and its new levels are filled fairly), and a scan
# spread over the whole area. Writes docs/benchmarks-octree-add.md.
# Environment: PW_BUILD (default build), PW_BENCH_DIR (scratch, default /tmp/pw-bench-octree-add),
# PW_BENCH_ADD_BASE (points of the model, default 10000000), PW_BENCH_REPEAT (rounds, default 3;
# the report gives medians).
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PW_BUILD:-build}
PREP=$BUILD/bin/pw-prep
GEN=$BUILD/tests/bench/octree_gen_las
WORK=${PW_BENCH_DIR:-/tmp/pw-bench-octree-add}
BASE=${PW_BENCH_ADD_BASE:-10000000}
REPEAT=${PW_BENCH_REPEAT:-3}
mkdir -p "$WORK"
RESULTS=$WORK/results.jsonl
: > "$RESULTS"

# run NAME KIND ROUND -- command...: wall, CPU and peak RSS from /usr/bin/time -v, the tool's own
# time from its --json summary, the load average at the end.
run() {
  local name=$1 kind=$2 round=$3
  shift 4
  echo "bench octree-add: $name (round $round)" >&2
  /usr/bin/time -v "$@" > "$WORK/$name.out" 2> "$WORK/$name.time"
  local wall rss user sys load own
  wall=$(grep "Elapsed (wall clock)" "$WORK/$name.time" | awk '{print $NF}')
  rss=$(grep "Maximum resident set size" "$WORK/$name.time" | awk '{print $NF}')
  user=$(grep "User time (seconds)" "$WORK/$name.time" | awk '{print $NF}')
  sys=$(grep "System time (seconds)" "$WORK/$name.time" | awk '{print $NF}')
  load=$(cut -d' ' -f1 /proc/loadavg)
  own=$(grep -m1 '"seconds"' "$WORK/$name.out" | tr -dc '0-9.' || true)
  echo "{\"name\":\"$name\",\"kind\":\"$kind\",\"round\":$round,\"wall\":\"$wall\",\"rss_kb\":$rss,\"user\":$user,\"sys\":$sys,\"load\":$load,\"own\":${own:-null}}" >> "$RESULTS"
}

tenth=$((BASE / 10))
base=$WORK/gen-$BASE.las
[ -s "$base" ] || "$GEN" "$base" "$BASE" --seed 1
"$PREP" oct-gen "$base" -o "$WORK/m-base" --force > /dev/null
# The generated area is 2 km x 2 km from (500000, 5000000).
tile=$WORK/add-tile.las   # next to the area, inside the root cube's slack
[ -s "$tile" ] || "$GEN" "$tile" "$tenth" --seed 2 --origin 502000 5000000 --extent 632
far=$WORK/add-far.las     # beyond the root cube: the root grows once
[ -s "$far" ] || "$GEN" "$far" "$tenth" --seed 3 --origin 503400 5000000 --extent 632
over=$WORK/add-over.las   # spread over the whole area
[ -s "$over" ] || "$GEN" "$over" "$tenth" --seed 4
echo "{\"base_points\":$BASE,\"added_points\":$tenth}" > "$WORK/sizes.json"

for round in $(seq 1 "$REPEAT"); do
  for kind in tile far over; do
    rm -rf "$WORK/add-$kind"
    cp -r "$WORK/m-base" "$WORK/add-$kind"
    sync
    run "add-$kind" "add-$kind" "$round" -- "$PREP" oct-add "$WORK/add-$kind" "$WORK/add-$kind.las" --json
    run "rebuild-$kind" "rebuild-$kind" "$round" -- "$PREP" oct-gen "$base" "$WORK/add-$kind.las" \
      -o "$WORK/rebuild-$kind" --force --json
    "$PREP" oct-verify "$WORK/add-$kind" > "$WORK/verify-$kind.out"
  done
done

/usr/bin/python3 tests/bench/octree_add_report.py "$WORK" docs/benchmarks-octree-add.md
