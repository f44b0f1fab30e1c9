#!/usr/bin/env bash
# Display-wall benchmark with the real out-of-core renderer (viewer::FrameRenderer) on a model of
# 10 million points: 1, 2 and 4 local ranks cover the same canvas (1x1, 2x1 and 2x2 tiles) on the
# same model and orbit (pw-client, paced: each view waits for its frame's statistics). Per rank
# count: synchronisation overhead (wall time against the slowest tile's own render time), where
# the rest of the wall time goes (the tiles' wait_ms: view delivery and start, the report's way
# back), client latency (publish -> statistics received), load imbalance and sort-first overlap.
# Baseline of the same run: 4 ranks with --cpu-threads 2, the previous default (every rank draws
# with all the machine's cores); and 4 ranks without the prefetch look-ahead thread (its
# predictions compete for the cores at the start of each frame). Rewrites the measured section of
# docs/benchmarks-wall.md.
# Environment: PW_BUILD (default build), PW_BENCH_DIR (default /tmp/pw-bench-wall-model),
# PW_BENCH_MODEL (a model directory; default: the generated scene of PW_BENCH_POINTS points,
# default 10000000, built with pw-prep oct-gen --capacity 20000), PW_BENCH_FRAMES (default 40; the
# first 5 of each run, when nodes are still loading, are left out), PW_BENCH_LOD (default 0.125),
# PW_BENCH_SIZE (canvas, default 1024x768), PW_BENCH_DOC (default docs/benchmarks-wall.md; empty:
# print only).
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PW_BUILD:-build}
OUT=${PW_BENCH_DIR:-/tmp/pw-bench-wall-model}
FRAMES=${PW_BENCH_FRAMES:-40}
POINTS=${PW_BENCH_POINTS:-10000000}
LOD=${PW_BENCH_LOD:-0.125}
SIZE=${PW_BENCH_SIZE:-1024x768}
DOC=${PW_BENCH_DOC-docs/benchmarks-wall.md}
W=${SIZE%x*}
H=${SIZE#*x}
mkdir -p "$OUT"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
MPI=(mpirun --oversubscribe --bind-to none --mca btl self,vader --mca oob_tcp_if_include lo)
VE=tcp://127.0.0.1:25770
SE=tcp://127.0.0.1:25771

MODEL=${PW_BENCH_MODEL:-}
ORIGIN="the script's generated scene, \`pw-prep oct-gen --capacity 20000\`"
[ -n "$MODEL" ] && ORIGIN="PW_BENCH_MODEL"
if [ -z "$MODEL" ]; then
  MODEL="$OUT/model-$POINTS"
  if [ ! -f "$MODEL/model.json" ]; then
    echo "wall_model_bench: writing a scene of $POINTS points" >&2
    # Binary PLY (x, y, z double; red, green, blue uchar): a checkered ground, a sphere and two
    # walls, coloured; y is up.
    python3 - "$OUT/scene.ply" "$POINTS" <<'PY'
import math, random, struct, sys
path, n = sys.argv[1], int(sys.argv[2])
random.seed(7)
rec = struct.Struct("<dddBBB")
rnd = random.random
with open(path, "wb") as f:
    f.write(b"ply\nformat binary_little_endian 1.0\nelement vertex %d\n" % n)
    f.write(b"property double x\nproperty double y\nproperty double z\n")
    f.write(b"property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n")
    buf = bytearray()
    for k in range(n):
        c = k % 10
        if c < 4:    # checkered ground
            x, z = -4 + 8 * rnd(), -4 + 8 * rnd()
            d = (math.floor(x) + math.floor(z)) & 1
            buf += rec.pack(x, -1.0, z, 50 if d else 200, 80 if d else 200, 120 if d else 160)
        elif c < 7:  # sphere
            zz = 2 * rnd() - 1; a = 2 * math.pi * rnd(); s = math.sqrt(1 - zz * zz)
            dx, dy, dz = s * math.cos(a), zz, s * math.sin(a)
            buf += rec.pack(dx, dy, dz, int(127 * (dx + 1)), int(127 * (dy + 1)), int(127 * (dz + 1)))
        else:        # two walls at the back
            a, h = -4 + 8 * rnd(), -1 + 4 * rnd()
            buf += rec.pack(a, h, -4.0, 230, 80, 40) if k & 1 else rec.pack(-4.0, h, a, 40, 120, 230)
        if len(buf) >= 1 << 24:
            f.write(buf)
            buf = bytearray()
    f.write(buf)
PY
    "$BUILD/bin/pw-prep" oct-gen "$OUT/scene.ply" -o "$MODEL" --capacity 20000 > "$OUT/prep.log" 2>&1
    rm -f "$OUT/scene.ply"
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

LOAD_BEFORE=$(cut -d' ' -f1-3 /proc/loadavg)
run() {  # tag ranks [server options...]
  local tag=$1 n=$2
  shift 2
  echo "wall_model_bench: $tag ($n ranks; load $(cut -d' ' -f1-3 /proc/loadavg))" >&2
  "${MPI[@]}" -n "$n" "$BUILD/bin/pw-server" --wall "$OUT/r$n.toml" --renderer model \
      --backend cpu --visibility frustum --complete --lod "$LOD" --budget 100000000 \
      --view-endpoint $VE --stats-endpoint $SE --poll-ms 5 --json "$@" > "$OUT/server_$tag.log" 2>&1 &
  local spid=$!
  "$BUILD/bin/pw-client" --view-endpoint $VE --stats-endpoint $SE --quit --json \
      --orbit-center 0 0 0 --orbit-radius 5 --orbit-height 0.8 --paced --frames "$FRAMES" \
      --stats-timeout 30 --connect-timeout 120 --stats-json "$OUT/client_$tag.json" \
      > "$OUT/summary_$tag.json"
  wait $spid
}
run r1 1
run r2 2
run r4 4
run r4-cores 4 --cpu-threads 2
run r4-nola 4 --look-ahead 0
LOAD_AFTER=$(cut -d' ' -f1-3 /proc/loadavg)

python3 - "$OUT" "$(nproc)" "$W" "$H" "$MODEL" "$LOD" "$LOAD_BEFORE" "$LOAD_AFTER" "$DOC" "$ORIGIN" <<'PY'
import datetime, json, statistics as st, subprocess, sys
out, cores, W, H, model, lod, load0, load1, doc, origin = sys.argv[1:11]
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
points = subprocess.run(["sh", "-c", f"grep -o '\"points\": *[0-9]*' '{model}/model.json' | head -1 | grep -o '[0-9]*$'"],
                        capture_output=True, text=True).stdout.strip() or "?"
SKIP = 5
def frames(tag):
    j = json.load(open(f"{out}/client_{tag}.json"))
    return [f for f in j["frames"] if f.get("answered") and "tiles" in f][SKIP:]
def q(v, p):  # nearest-rank quantile
    v = sorted(v)
    return v[min(len(v) - 1, max(0, int(round(p * (len(v) - 1)))))]
one = {f["seq"]: f for f in frames("r1")}
rows, res = [], {}
labels = {"r1": "1", "r2": "2", "r4": "4", "r4-cores": "4, baseline: every rank draws with all cores (`--cpu-threads 2`)",
          "r4-nola": "4, no prefetch look-ahead (`--look-ahead 0`)"}
for tag in ("r1", "r2", "r4", "r4-cores", "r4-nola"):
    fr = frames(tag)
    wall = [f["wall_ms"] for f in fr]
    slow = [f["slowest_tile_ms"] for f in fr]
    ovh = [f["wall_ms"] - f["slowest_tile_ms"] for f in fr]
    lat = [f["latency_ms"] for f in fr]
    way = [f["latency_ms"] - f["wall_ms"] for f in fr]
    wait = [max(t["wait_ms"] for t in f["tiles"]) for f in fr]
    imb = [max(t["render_ms"] for t in f["tiles"]) / st.mean(t["render_ms"] for t in f["tiles"])
           for f in fr if st.mean(t["render_ms"] for t in f["tiles"]) > 0]
    ovl = [sum(t["points_drawn"] for t in f["tiles"]) / sum(t["points_drawn"] for t in one[f["seq"]]["tiles"])
           for f in fr if f["seq"] in one and sum(t["points_drawn"] for t in one[f["seq"]]["tiles"]) > 0]
    r = {"frames": len(fr), "wall_ms_median": st.median(wall), "slowest_tile_ms_median": st.median(slow),
         "wall_over_slowest_mean": st.mean(wall) / st.mean(slow),
         "overhead_ms_median": st.median(ovh), "overhead_ms_p95": q(ovh, 0.95),
         "largest_tile_wait_ms_median": st.median(wait),
         "latency_ms_median": st.median(lat), "latency_ms_p95": q(lat, 0.95),
         "latency_minus_wall_ms_median": st.median(way),
         "imbalance_max_over_mean": st.mean(imb) if imb else 1.0,
         "overlap": st.mean(ovl) if ovl else 0.0,
         "points_per_frame": st.mean(sum(t["points_drawn"] for t in f["tiles"]) for f in fr)}
    res[tag] = r
    rows.append(f"| {labels[tag]} | {r['frames']} | {r['wall_ms_median']:.1f} | {r['slowest_tile_ms_median']:.1f} | "
                f"**{r['wall_over_slowest_mean']:.3f}** | {r['overhead_ms_median']:.1f} / {r['overhead_ms_p95']:.1f} | "
                f"{r['largest_tile_wait_ms_median']:.1f} | {r['latency_ms_median']:.1f} / {r['latency_ms_p95']:.1f} | "
                f"{r['latency_minus_wall_ms_median']:.1f} | {r['imbalance_max_over_mean']:.2f} | {r['overlap']:.3f} | "
                f"{r['points_per_frame'] / 1e6:.2f} M |")
date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
json.dump({"date": date, "cores": int(cores), "cpu": cpu, "load_before": load0, "load_after": load1,
           "canvas": [int(W), int(H)], "lod": float(lod), "model_points": points, "runs": res},
          open(f"{out}/wall_model_bench.json", "w"), indent=2)
text = f"""Measured {date} by `tests/bench/wall_model_bench.sh` on {cores} cores ({cpu}), shared with
other work: 1-minute load average {load0.split()[0]} before and {load1.split()[0]} after the runs.
Model: {points} points ({origin}); canvas
{W}x{H} split into 1x1, 2x1 and 2x2 tiles; cpu backend, `--visibility frustum --complete --lod {lod}`;
pw-client orbit, paced (each view waits for its statistics); {res['r1']['frames']} frames per run after 5
warm-up frames. All ranks on this machine over loopback: **4 ranks share {cores} cores**.

| ranks | frames | wall ms (median) | slowest tile ms (median) | wall / slowest tile (means) | overhead ms median / p95 | largest tile wait ms (median) | latency ms median / p95 | latency - wall ms (median) | imbalance max/mean | overlap (points vs 1 rank) | points / frame |
|---|---|---|---|---|---|---|---|---|---|---|---|
""" + "\n".join(rows) + "\n"
print(text)
if doc:
    begin, end = "<!-- wall_model_bench: begin -->", "<!-- wall_model_bench: end -->"
    page = open(doc).read()
    a, b = page.index(begin) + len(begin), page.index(end)
    open(doc, "w").write(page[:a] + "\n" + text + page[b:])
PY
