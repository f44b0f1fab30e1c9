#!/usr/bin/env bash
# Display-wall benchmark with the real out-of-core renderer (viewer::FrameRenderer): 1, 2 and 4
# ranks cover the same canvas (1x1, 2x1 and 2x2 tiles) on the same model and camera path
# (pw-client orbit, paced: each view waits for its frame). Run by hand, not by ctest.
# Per rank count: frames per second, wall frame time, slowest tile; load imbalance (max/mean of
# the tiles' render times, per frame, averaged over frames); sort-first overlap (points drawn by
# all tiles together / points drawn by the 1-rank render of the same view, per frame).
# Environment: PW_BUILD (default build), PW_BENCH_DIR (default /tmp/pw-bench-wall-model),
# PW_BENCH_MODEL (a model directory; default: a generated scene of PW_BENCH_POINTS points,
# default 400000, built with pw-prep oct-gen), PW_BENCH_FRAMES (default 40), PW_BENCH_BACKEND
# (default cpu), PW_BENCH_VISIBILITY (default frustum), PW_BENCH_SIZE (canvas, default 1024x768).
# Writes $OUT/wall_model_bench.json and prints a Markdown table.
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PW_BUILD:-build}
OUT=${PW_BENCH_DIR:-/tmp/pw-bench-wall-model}
FRAMES=${PW_BENCH_FRAMES:-40}
POINTS=${PW_BENCH_POINTS:-400000}
BACKEND=${PW_BENCH_BACKEND:-cpu}
VIS=${PW_BENCH_VISIBILITY:-frustum}
SIZE=${PW_BENCH_SIZE:-1024x768}
W=${SIZE%x*}
H=${SIZE#*x}
mkdir -p "$OUT"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
MPI=(mpirun --oversubscribe --bind-to none --mca btl self,vader --mca oob_tcp_if_include lo)
VE=tcp://127.0.0.1:25770
SE=tcp://127.0.0.1:25771

MODEL=${PW_BENCH_MODEL:-}
if [ -z "$MODEL" ]; then
  MODEL="$OUT/model"
  if [ ! -f "$MODEL/model.json" ]; then
    python3 - "$OUT/scene.ply" "$POINTS" <<'PY'
import math, random, sys
path, n = sys.argv[1], int(sys.argv[2])
random.seed(7)
rows = []
for k in range(n):
    c = k % 10
    if c < 4:    # checkered ground
        x, z = -4 + 8 * random.random(), -4 + 8 * random.random()
        d = (math.floor(x) + math.floor(z)) & 1
        rows.append((x, -1.0, z, 50 if d else 200, 80 if d else 200, 120 if d else 160))
    elif c < 7:  # sphere
        zz = 2 * random.random() - 1; a = 2 * math.pi * random.random(); s = math.sqrt(1 - zz * zz)
        d = (s * math.cos(a), zz, s * math.sin(a))
        rows.append((d[0], d[1], d[2], int(127 * (d[0] + 1)), int(127 * (d[1] + 1)), int(127 * (d[2] + 1))))
    else:        # two walls at the back
        a, h = -4 + 8 * random.random(), -1 + 4 * random.random()
        rows.append((a, h, -4.0, 230, 80, 40) if k & 1 else (-4.0, h, a, 40, 120, 230))
with open(path, "w") as f:
    f.write("ply\nformat ascii 1.0\nelement vertex %d\n" % len(rows))
    f.write("".join("property double %s\n" % c for c in "xyz"))
    f.write("".join("property uchar %s\n" % c for c in ("red", "green", "blue")))
    f.write("end_header\n")
    f.writelines("%.9g %.9g %.9g %d %d %d\n" % r for r in rows)
PY
    "$BUILD/bin/pw-prep" oct-gen "$OUT/scene.ply" -o "$MODEL" --capacity 5000 > "$OUT/prep.log" 2>&1
  fi
fi

write_cfg() {  # columns rows file
  cat > "$3" <<CFG
[wall]
columns = $1
rows = $2
tile_width = $((W / $1))
tile_height = $((H / $2))
[view]
fov_y_deg = 60.0
[model]
path = "$MODEL"
CFG
  local r=0
  for ((row = 0; row < $2; ++row)); do
    for ((col = 0; col < $1; ++col)); do
      printf '[[tile]]\nrank = %d\ncolumn = %d\nrow = %d\n' $r $col $row >> "$3"
      r=$((r + 1))
    done
  done
}
write_cfg 1 1 "$OUT/r1.toml"
write_cfg 2 1 "$OUT/r2.toml"
write_cfg 2 2 "$OUT/r4.toml"

for n in 1 2 4; do
  "${MPI[@]}" -n "$n" "$BUILD/bin/pw-server" --wall "$OUT/r$n.toml" --renderer model \
      --backend "$BACKEND" --visibility "$VIS" --complete --lod 1 --budget 100000000 \
      --view-endpoint $VE --stats-endpoint $SE --poll-ms 5 --json > "$OUT/server_$n.log" 2>&1 &
  spid=$!
  "$BUILD/bin/pw-client" --view-endpoint $VE --stats-endpoint $SE --quit --json \
      --orbit-center 0 0 0 --orbit-radius 5 --orbit-height 0.8 --paced --frames "$FRAMES" \
      --stats-timeout 30 --connect-timeout 120 --stats-json "$OUT/client_$n.json" > "$OUT/summary_$n.json"
  wait $spid
done

python3 - "$OUT" "$(nproc)" "$BACKEND" "$VIS" "$W" "$H" "$MODEL" <<'PY'
import json, statistics, sys
out, cores, backend, vis, W, H, model = sys.argv[1:8]
runs = {n: json.load(open(f"{out}/client_{n}.json")) for n in (1, 2, 4)}
def frames(n):  # answered frames by view sequence
    return {f["seq"]: f for f in runs[n]["frames"] if f.get("answered") and "tiles" in f}
one = frames(1)
res, rows = {}, []
for n in (1, 2, 4):
    fr = frames(n)
    wall = [f["wall_ms"] for f in fr.values()]
    slow = [f["slowest_tile_ms"] for f in fr.values()]
    imb = [max(t["render_ms"] for t in f["tiles"]) / statistics.mean(t["render_ms"] for t in f["tiles"])
           for f in fr.values() if statistics.mean(t["render_ms"] for t in f["tiles"]) > 0]
    ovl = [sum(t["points_drawn"] for t in f["tiles"]) / sum(t["points_drawn"] for t in one[s]["tiles"])
           for s, f in fr.items() if s in one and sum(t["points_drawn"] for t in one[s]["tiles"]) > 0]
    pts = [sum(t["points_drawn"] for t in f["tiles"]) for f in fr.values()]
    r = {"frames": len(fr), "wall_ms_mean": statistics.mean(wall), "wall_ms_median": statistics.median(wall),
         "slowest_tile_ms_mean": statistics.mean(slow), "fps": 1000 / statistics.mean(wall),
         "imbalance_max_over_mean": statistics.mean(imb) if imb else 1.0,
         "imbalance_worst_frame": max(imb) if imb else 1.0,
         "overlap": statistics.mean(ovl) if ovl else 0.0, "points_per_frame": statistics.mean(pts)}
    res[n] = r
    rows.append(f"| {n} | {r['frames']} | {r['fps']:.2f} | {r['wall_ms_mean']:.1f} | {r['slowest_tile_ms_mean']:.1f} | "
                f"{r['imbalance_max_over_mean']:.2f} (worst {r['imbalance_worst_frame']:.2f}) | {r['overlap']:.3f} | "
                f"{r['points_per_frame'] / 1e3:.0f}k |")
json.dump({"cores": int(cores), "backend": backend, "visibility": vis, "canvas": [int(W), int(H)],
           "model": model, "runs": res}, open(f"{out}/wall_model_bench.json", "w"), indent=2)
print(f"Wall with the out-of-core renderer: {backend} backend, {vis} visibility, --complete, lod 1, "
      f"{W}x{H} canvas, {cores} cores (ranks beyond that time-share the cores).\n")
print("| ranks | frames | fps | wall ms | slowest tile ms | imbalance max/mean | overlap (points vs 1 rank) | points drawn / frame |")
print("|---|---|---|---|---|---|---|---|")
print("\n".join(rows))
PY
