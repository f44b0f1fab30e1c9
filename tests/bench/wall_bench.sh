#!/usr/bin/env bash
# Display-wall benchmark: pw-server under mpirun on loopback with 1, 2 and 4 ranks covering the
# same 1024x768 canvas (1x1, 2x1 and 2x2 tiles), the synthetic test scene, and pw-client.
#  - paced: as fast as the wall renders; wall frame time against the slowest tile's own render
#    time (synchronisation overhead = wall - slowest tile), frames per second;
#  - real time at 5 views/s with a small scene (PW_BENCH_LATENCY_POINTS, default 10000):
#    client-to-frame latency (send -> statistics back) when the wall is not saturated.
# Writes $OUT/wall_bench.json and prints a Markdown table. The machine's core count is stated:
# with more ranks than cores the ranks time-share, which inflates tile times and overhead.
# Environment: PW_BUILD (default build), PW_BENCH_DIR (default /tmp/pw-bench-wall),
# PW_BENCH_FRAMES (default 60), PW_BENCH_POINTS (test-scene points, default 400000).
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PW_BUILD:-build}
OUT=${PW_BENCH_DIR:-/tmp/pw-bench-wall}
FRAMES=${PW_BENCH_FRAMES:-60}
POINTS=${PW_BENCH_POINTS:-400000}
LAT_POINTS=${PW_BENCH_LATENCY_POINTS:-10000}
mkdir -p "$OUT"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
MPI=(mpirun --oversubscribe --bind-to none --mca btl self,vader --mca oob_tcp_if_include lo)
VE=tcp://127.0.0.1:25760
SE=tcp://127.0.0.1:25761

write_cfg() {  # columns rows width height file
  cat > "$5" <<CFG
[wall]
columns = $1
rows = $2
tile_width = $3
tile_height = $4
[view]
fov_y_deg = 60.0
CFG
}
write_cfg 1 1 1024 768 "$OUT/r1.toml"
write_cfg 2 1 512 768 "$OUT/r2.toml"
write_cfg 2 2 512 384 "$OUT/r4.toml"

run() {  # ranks mode(paced|rt) -> client JSON on stdout
  local n=$1 mode=$2 points=$POINTS
  [ "$mode" = rt ] && points=$LAT_POINTS
  "${MPI[@]}" -n "$n" "$BUILD/bin/pw-server" --wall "$OUT/r$n.toml" --renderer test \
      --test-points "$points" --no-model-check --view-endpoint $VE --stats-endpoint $SE \
      --poll-ms 5 --json > "$OUT/server_${n}_$mode.log" 2>&1 &
  local spid=$!
  local args=(--view-endpoint $VE --stats-endpoint $SE --quit --json --orbit-radius 2.6
              --stats-json "$OUT/client_${n}_$mode.json")
  if [ "$mode" = paced ]; then args+=(--paced --frames "$FRAMES"); else args+=(--rate 5 --frames 30); fi
  "$BUILD/bin/pw-client" "${args[@]}" > "$OUT/summary_${n}_$mode.json"
  wait $spid
}

for n in 1 2 4; do
  run $n paced
  run $n rt
done

python3 - "$OUT" "$(nproc)" <<'PY'
import json, sys
out, cores = sys.argv[1], sys.argv[2]
rows, data = [], {}
for n in (1, 2, 4):
    p = json.load(open(f"{out}/summary_{n}_paced.json"))
    r = json.load(open(f"{out}/summary_{n}_rt.json"))
    data[n] = {"paced": p, "realtime": r}
    rows.append(f"| {n} | {p['frames_per_s']:.1f} | {p['wall_ms']['mean']:.1f} | {p['slowest_tile_ms']['mean']:.1f} | "
                f"{p['sync_overhead_ms']['mean']:.2f} ({100 * p['sync_overhead_fraction']:.1f}%) | "
                f"{p['latency_ms']['p50']:.1f} | {r['latency_ms']['p50']:.1f} / {r['latency_ms']['p95']:.1f} | "
                f"{r['wall_ms']['mean']:.1f} | {p['coherence_violations']} |")
json.dump({"cores": int(cores), "runs": data}, open(f"{out}/wall_bench.json", "w"), indent=2)
print(f"Wall benchmark: synthetic test scene (every rank projects every point: no culling), 1024x768 canvas, "
      f"{cores} cores (ranks beyond that time-share). Idle columns: 5 views/s with a small scene.\n")
print("| ranks | paced fps | wall ms | slowest tile ms | sync overhead ms | paced latency p50 ms | idle latency p50 / p95 ms | idle wall ms | coherence violations |")
print("|---|---|---|---|---|---|---|---|---|")
print("\n".join(rows))
PY
