#!/usr/bin/env bash
# oct-gen / oct-add benchmark (called by deploy/bench.sh): generated LAS files of 1M, 10M and
# 50M points and the real autzen LAS, timed with /usr/bin/time -v; then tests/bench/octree_add_bench.sh
# (oct-add of 10% more points against a full rebuild, docs/benchmarks-octree-add.md). Writes the
# "octree" section of docs/benchmarks.md and docs/benchmarks-octree.png.
# Environment: PW_BUILD (default build), PW_BENCH_DIR (scratch, default /tmp/pw-bench-octree),
# PW_BENCH_SIZES (default "1000000 10000000 50000000"), PW_BENCH_ADD_BASE (default 10000000),
# PW_BENCH_APPEND=1 (keep earlier results), PW_BENCH_SKIP_ADD=1 (only the oct-gen runs),
# PW_BENCH_REPEAT (runs of each oct-gen measurement, default 3; the report gives medians),
# PW_BENCH_BASELINE (another pw-prep binary, e.g. of an earlier commit: its oct-gen runs are
# interleaved with these and the report gives the ratio).
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PW_BUILD:-build}
PREP=$BUILD/bin/pw-prep
GEN=$BUILD/tests/bench/octree_gen_las
WORK=${PW_BENCH_DIR:-/tmp/pw-bench-octree}
SIZES=${PW_BENCH_SIZES:-"1000000 10000000 50000000"}
BASE=${PW_BENCH_ADD_BASE:-10000000}
REPEAT=${PW_BENCH_REPEAT:-3}
BASELINE=${PW_BENCH_BASELINE:-}
mkdir -p "$WORK"
RESULTS=$WORK/results.jsonl
[ -n "${PW_BENCH_APPEND:-}" ] || : > "$RESULTS"

# run NAME KIND POINTS -- command...: records wall seconds and peak RSS (REP: the repetition).
REP=0
run() {
  local name=$1 kind=$2 points=$3
  shift 4
  echo "bench octree: $name" >&2
  /usr/bin/time -v "$@" > "$WORK/$name.out" 2> "$WORK/$name.time"
  local wall rss user sys load
  wall=$(grep "Elapsed (wall clock)" "$WORK/$name.time" | awk '{print $NF}')
  rss=$(grep "Maximum resident set size" "$WORK/$name.time" | awk '{print $NF}')
  user=$(grep "User time (seconds)" "$WORK/$name.time" | awk '{print $NF}')
  sys=$(grep "System time (seconds)" "$WORK/$name.time" | awk '{print $NF}')
  load=$(cut -d' ' -f1 /proc/loadavg)
  # The tool's own time from its --json summary (without the process start), when it prints one.
  own=$(grep -m1 '"seconds"' "$WORK/$name.out" | tr -dc '0-9.' || true)
  echo "{\"name\":\"$name\",\"kind\":\"$kind\",\"points\":$points,\"rep\":$REP,\"wall\":\"$wall\",\"rss_kb\":$rss,\"user\":$user,\"sys\":$sys,\"load\":$load,\"own\":${own:-null}}" >> "$RESULTS"
}

# gen KEY FILE POINTS: REPEAT rounds of info, oct-gen and (with a baseline) the baseline's oct-gen.
gen() {
  local key=$1 f=$2 n=$3
  for REP in $(seq 1 "$REPEAT"); do
    run "read-$key" read "$n" -- "$PREP" info "$f"
    run "gen-$key" gen "$n" -- "$PREP" oct-gen "$f" -o "$WORK/m-$key" --force --json
    if [ -n "$BASELINE" ]; then
      run "base-gen-$key" base-gen "$n" -- "$BASELINE" oct-gen "$f" -o "$WORK/m-base-$key" --force --json
    fi
  done
  REP=0
  "$PREP" oct-verify "$WORK/m-$key" > "$WORK/verify-gen-$key.out"
  rm -rf "$WORK/m-base-$key"
}

for n in $SIZES; do
  f=$WORK/gen-$n.las
  [ -s "$f" ] || "$GEN" "$f" "$n" --seed 1
  gen "$n" "$f" "$n"
done

AUTZEN=../shared/data/autzen-las/autzen_trim.las
if [ -f "$AUTZEN" ]; then
  gen autzen "$AUTZEN" 110000
fi

# oct-add of 10% more points against a full rebuild of the union: its own script and page.
if [ -z "${PW_BENCH_SKIP_ADD:-}" ]; then
  PW_BENCH_DIR=$WORK/add PW_BENCH_ADD_BASE=$BASE PW_BENCH_REPEAT=$REPEAT tests/bench/octree_add_bench.sh
fi

/usr/bin/python3 tests/bench/octree_report.py "$WORK" docs/benchmarks.md docs/benchmarks-octree.png
