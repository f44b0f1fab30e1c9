#!/usr/bin/env bash
# pw-prep planes benchmark: simulated office and building-facade scenes (config/scenes), built
# with oct-gen, then `pw-prep planes --json` REPEAT times. The baseline of the same run is
# oct-gen on the same scans (the step before planes), timed the same number of times, interleaved.
# Writes docs/benchmarks-planes.md: machine, date, load, medians, the per-level table, the time
# split (clustering, planes, textures, writing), input points/s and bits per simplified point
# against the 42-bit point encoding and the model's own records. Then render speed: the same
# orbit of each model drawn by `pw-server --standalone` points-only (the baseline) and with
# --hybrid at --screen-error 0.5, per backend, interleaved, REPEAT times; median draw time per
# frame and the speed-up.
# Environment: PW_BUILD (default build), PW_BENCH_DIR (scratch, default /tmp/pw-bench-planes),
# PW_BENCH_REPEAT (default 3), PW_BENCH_SCENES (default "office utm-site"),
# PW_BENCH_BACKENDS (default "cpu gl-compute gl-points"), PW_BENCH_FRAMES (orbit frames,
# default 12), PW_BENCH_SIZE (default 640x480), PW_BENCH_OUT (default docs/benchmarks-planes.md).
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PW_BUILD:-build}
PREP=$BUILD/bin/pw-prep
SERVER=$BUILD/bin/pw-server
BACKENDS=${PW_BENCH_BACKENDS:-"cpu gl-compute gl-points"}
FRAMES=${PW_BENCH_FRAMES:-12}
SIZE=${PW_BENCH_SIZE:-640x480}
WORK=${PW_BENCH_DIR:-/tmp/pw-bench-planes}
REPEAT=${PW_BENCH_REPEAT:-3}
SCENES=${PW_BENCH_SCENES:-"office utm-site"}
OUT=${PW_BENCH_OUT:-docs/benchmarks-planes.md}
mkdir -p "$WORK"
RESULTS=$WORK/results.jsonl
RENDER=$WORK/render.jsonl
: > "$RESULTS"
: > "$RENDER"
export EGL_PLATFORM=${EGL_PLATFORM:-surfaceless}

for s in $SCENES; do
  echo "bench planes: simulate $s" >&2
  "$PREP" simulate "config/scenes/$s.toml" -o "$WORK/sim-$s" --no-photos > /dev/null
  for rep in $(seq 1 "$REPEAT"); do
    echo "bench planes: $s run $rep" >&2
    load=$(cut -d' ' -f1 /proc/loadavg)
    t0=$(date +%s.%N)
    "$PREP" oct-gen "$WORK/sim-$s"/*.rtpi -o "$WORK/m-$s" --force --json > "$WORK/gen-$s.json"
    t1=$(date +%s.%N)
    "$PREP" planes "$WORK/m-$s" --json > "$WORK/planes-$s.json"
    t2=$(date +%s.%N)
    python3 - "$s" "$rep" "$load" "$t0" "$t1" "$t2" "$WORK" >> "$RESULTS" <<'PY'
import json, sys
s, rep, load, t0, t1, t2, work = sys.argv[1:]
gen = json.load(open(f"{work}/gen-{s}.json"))
pl = json.load(open(f"{work}/planes-{s}.json"))
print(json.dumps({"scene": s, "rep": int(rep), "load": float(load),
                  "gen_wall": float(t1) - float(t0), "planes_wall": float(t2) - float(t1),
                  "gen": gen, "planes": pl}))
PY
  done
  "$PREP" info "$WORK/m-$s" --json > "$WORK/info-$s.json"
  # Render speed on the model and layer of the last run: the same orbit, points then hybrid.
  for rep in $(seq 1 "$REPEAT"); do
    for b in $BACKENDS; do
      for mode in points hybrid; do
        echo "bench planes: render $s $b $mode run $rep" >&2
        extra=""
        [ "$mode" = hybrid ] && extra="--hybrid --screen-error 0.5"
        load=$(cut -d' ' -f1 /proc/loadavg)
        # shellcheck disable=SC2086
        "$SERVER" --standalone --model "$WORK/m-$s" --orbit "$FRAMES" --backend "$b" \
          --width "${SIZE%x*}" --height "${SIZE#*x}" --visibility frustum --complete --no-png \
          --look-ahead 0 --out "$WORK/r-$s-$b-$mode" $extra > /dev/null
        python3 - "$s" "$b" "$mode" "$rep" "$load" "$WORK/r-$s-$b-$mode/stats.json" >> "$RENDER" <<'PY'
import json, statistics, sys
s, b, mode, rep, load, stats = sys.argv[1:]
f = json.load(open(stats))
print(json.dumps({"scene": s, "backend": b, "mode": mode, "rep": int(rep), "load": float(load),
                  "draw_ms": statistics.median(x["draw_ms"] for x in f),
                  "points": statistics.median(x["points_drawn"] for x in f),
                  "quads": statistics.median(x.get("quads_drawn", 0) for x in f),
                  "nodes": statistics.median(x["nodes_drawn"] for x in f)}))
PY
      done
    done
  done
done

python3 - "$RESULTS" "$WORK" "$OUT" "$REPEAT" "$RENDER" "$FRAMES" "$SIZE" <<'PY'
import json, os, platform, statistics, subprocess, sys, datetime
results, work, out, repeat = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
render_file, frames, size = sys.argv[5], sys.argv[6], sys.argv[7]
rows = [json.loads(l) for l in open(results)]
rrows = [json.loads(l) for l in open(render_file)]
def cpu():
    for l in open("/proc/cpuinfo"):
        if l.startswith("model name"):
            return l.split(":", 1)[1].strip()
    return platform.processor()
med = statistics.median
L = []
L.append("# Benchmark: pw-prep planes (hybrid layer, paper 001)\n")
L.append("Regenerate with `tests/bench/planes_bench.sh` (simulated scenes from config/scenes, "
         "built with `pw-prep oct-gen`, then `pw-prep planes --json`; defaults: res 64, phi 8, "
         "k 5, p_f 1e-6).\n")
L.append(f"- machine: {cpu()}, {os.cpu_count()} cores; date: "
         f"{datetime.datetime.utcnow().strftime('%Y-%m-%d %H:%M UTC')}")
L.append(f"- load average (1 min) at the runs: " +
         ", ".join(f"{r['load']:.2f}" for r in rows))
L.append(f"- {repeat} runs per scene, medians; the baseline of the same run is `oct-gen` on the "
         "same scans, run before each `planes` run.\n")
L.append("## Time\n")
L.append("| scene | input points | oct-gen (baseline) s | planes s | clustering s | planes (RANSAC) s | textures s | writing s | planes input points/s | planes / oct-gen |")
L.append("|---|---|---|---|---|---|---|---|---|---|")
for s in dict.fromkeys(r["scene"] for r in rows):
    rs = [r for r in rows if r["scene"] == s]
    p = [r["planes"] for r in rs]
    sec = lambda k: med(x["seconds"][k] for x in p)
    gw = med(r["gen_wall"] for r in rs)
    pw = med(r["planes_wall"] for r in rs)
    n = p[0]["input_points"]
    L.append(f"| {s} | {n} | {gw:.2f} | {pw:.2f} | {sec('clustering'):.2f} | {sec('planes'):.2f} | "
             f"{sec('textures'):.2f} | {sec('writing'):.2f} | {n / sec('total'):.0f} | {pw / gw:.2f} |")
L.append("\n`planes s` and `oct-gen s` are wall times of the whole command; the split is the tool's "
         "own (`seconds` in its JSON; writing includes the PNG codec's first load).\n")
L.append("## Size\n")
L.append("| scene | simplified points | quads | texels | remaining points | layer bytes | atlas bytes | bits per simplified point (layer + atlases) | all as 42-bit points | model's own (bits per stored point) | atlas bits per texel |")
L.append("|---|---|---|---|---|---|---|---|---|---|---|")
for s in dict.fromkeys(r["scene"] for r in rows):
    p = [r for r in rows if r["scene"] == s][-1]["planes"]
    info = json.load(open(f"{work}/info-{s}.json"))
    rec = info.get("record_bytes") or info.get("metadata", {}).get("record_bytes")
    own = f"{8 * rec}" if rec else "?"
    L.append(f"| {s} | {p['simplified_points']} | {p['quads']} | {p['texels']} | {p['remaining_points']} | "
             f"{p['layer_bytes']} | {p['atlas_bytes']} | {p['bits_per_simplified_point']:.1f} | 42 | {own} | "
             f"{p['bits_per_texel_atlas']:.2f} |")
L.append("\n## Per level\n")
L.append("Predicted speedup of the paper, (v_s/r_v) / ((v_r + 4q)/r_v + t/r_f) with its "
         "r_v = 6e8 vertices/s and r_f = 6.4e9 texels/s (a model figure, not a measurement).\n")
for s in dict.fromkeys(r["scene"] for r in rows):
    p = [r for r in rows if r["scene"] == s][-1]["planes"]
    L.append(f"### {s}\n")
    L.append("| level | nodes | simpl. p. | planes | quads | texels | remain. p. | predicted speedup |")
    L.append("|---|---|---|---|---|---|---|---|")
    for lv in p["levels"]:
        rv, rf = 6e8, 6.4e9
        den = (lv["remaining_points"] + 4 * lv["quads"]) / rv + lv["texels"] / rf
        sp = (lv["simplified_points"] / rv) / den if den > 0 else float("nan")
        L.append(f"| {lv['level']} | {lv['nodes']} | {lv['simplified_points']} | {lv['planes']} | {lv['quads']} | "
                 f"{lv['texels']} | {lv['remaining_points']} | {sp:.2f} |")
    L.append("")
if rrows:
    L.append("## Render speed, hybrid against points-only\n")
    L.append(f"`pw-server --standalone --orbit {frames}` at {size}, `--visibility frustum "
             "--complete`, adaptive splats; points-only (the baseline) and `--hybrid "
             "--screen-error 0.5` on the same views, interleaved, "
             f"{repeat} runs; the median over frames of the backend's draw time (`draw_ms`), "
             "then the median over runs. Load average (1 min) at the runs: " +
             ", ".join(f"{r['load']:.2f}" for r in rrows) + ". Targets: >= 4x on gl-points, "
             ">= 1.5x on cpu (on a GPU; gl-points and gl-compute here run on the context the "
             "machine has, Mesa llvmpipe where there is no GPU).\n")
    L.append("| scene | backend | points-only ms | points drawn | hybrid ms | hybrid points | hybrid quads | speed-up |")
    L.append("|---|---|---|---|---|---|---|---|")
    for s in dict.fromkeys(r["scene"] for r in rrows):
        for b in dict.fromkeys(r["backend"] for r in rrows if r["scene"] == s):
            pick = lambda m: [r for r in rrows if r["scene"] == s and r["backend"] == b and r["mode"] == m]
            p, h = pick("points"), pick("hybrid")
            pm, hm = med(r["draw_ms"] for r in p), med(r["draw_ms"] for r in h)
            L.append(f"| {s} | {b} | {pm:.1f} | {med(r['points'] for r in p):.0f} | {hm:.1f} | "
                     f"{med(r['points'] for r in h):.0f} | {med(r['quads'] for r in h):.0f} | "
                     f"{pm / hm:.2f}x |")
    L.append("")
open(out, "w").write("\n".join(L) + "\n")
print(f"wrote {out}")
PY
