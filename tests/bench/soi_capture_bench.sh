#!/usr/bin/env bash
# Sea of Images capture benchmark (paper 002, like its Table 1): `pw-prep simulate` on the shipped
# soi-office scenes (images, area, mean distance to the nearest image, time per stage), and
# `pw-prep capture-refine` on the noisy one (pose error before and after). The baseline of the
# same run is the same capture's first BASE views with one thread against the same views with
# two, interleaved, REPEAT times: CPU seconds per view (what the cost is) and wall seconds (what
# the load let through).
# Writes docs/benchmarks-soi-capture.md: machine, date, load, medians.
# Environment: PW_BUILD (default build), PW_BENCH_DIR (scratch, default /tmp/pw-bench-soi-capture),
# PW_BENCH_SCENES (default "soi-office soi-office-noisy soi-office-dense"), PW_BENCH_REPEAT
# (default 3), PW_BENCH_BASE (default 200), PW_BENCH_MAX_VIEWS (default 0: whole paths),
# PW_BENCH_OUT (default docs/benchmarks-soi-capture.md); PW_BENCH_REPORT_ONLY=1 rewrites the page
# from the results already in PW_BENCH_DIR (e.g. after an interrupted run) without running.
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PW_BUILD:-build}
PREP=$BUILD/bin/pw-prep
WORK=${PW_BENCH_DIR:-/tmp/pw-bench-soi-capture}
SCENES=${PW_BENCH_SCENES:-"soi-office soi-office-noisy soi-office-dense"}
REPEAT=${PW_BENCH_REPEAT:-3}
BASE=${PW_BENCH_BASE:-200}
MAXV=${PW_BENCH_MAX_VIEWS:-0}
OUT=${PW_BENCH_OUT:-docs/benchmarks-soi-capture.md}
mkdir -p "$WORK"
RESULTS=$WORK/results.jsonl
REPORT_ONLY=${PW_BENCH_REPORT_ONLY:-0}
[ "$REPORT_ONLY" = 1 ] || : > "$RESULTS"

# run KIND SCENE REP THREADS MAXVIEWS: one simulate, its JSON, CPU time and peak memory.
run() {
  local kind=$1 s=$2 rep=$3 threads=$4 maxv=$5
  local dir=$WORK/$kind-$s
  rm -rf "$dir"
  local load
  load=$(cut -d' ' -f1 /proc/loadavg)
  /usr/bin/time -f "%e %U %S %M" -o "$WORK/time.txt" \
    "$PREP" simulate "config/scenes/$s.toml" -o "$dir" --threads "$threads" --max-views "$maxv" \
    --json > "$WORK/sim.json"
  python3 - "$kind" "$s" "$rep" "$threads" "$load" "$WORK" >> "$RESULTS" <<'PY'
import json, sys
kind, s, rep, threads, load, work = sys.argv[1:]
sim = json.load(open(f"{work}/sim.json"))
wall, user, sys_, rss = open(f"{work}/time.txt").read().split()
print(json.dumps({"kind": kind, "scene": s, "rep": int(rep), "threads": int(threads),
                  "load": float(load), "wall": float(wall), "cpu": float(user) + float(sys_),
                  "rss_mb": int(rss) / 1024, "capture": sim["capture"]}))
PY
}

for s in $SCENES; do
  [ "$REPORT_ONLY" = 1 ] && break
  for rep in $(seq 1 "$REPEAT"); do
    echo "bench soi capture: $s baseline run $rep ($BASE views, 1 and 2 threads)" >&2
    run base1 "$s" "$rep" 1 "$BASE"
    run base2 "$s" "$rep" 2 "$BASE"
  done
  echo "bench soi capture: $s whole capture" >&2
  run full "$s" 1 2 "$MAXV"
  if [ "$s" = soi-office-noisy ]; then
    echo "bench soi capture: capture-refine $s" >&2
    t0=$(date +%s.%N)
    "$PREP" capture-refine "$WORK/full-$s/capture.json" -o "$WORK/full-$s/refined.json" --json \
      > "$WORK/refine.json"
    t1=$(date +%s.%N)
    python3 - "$s" "$t0" "$t1" "$WORK" >> "$RESULTS" <<'PY'
import json, sys
s, t0, t1, work = sys.argv[1:]
print(json.dumps({"kind": "refine", "scene": s, "wall": float(t1) - float(t0),
                  "refine": json.load(open(f"{work}/refine.json"))}))
PY
  fi
  rm -rf "$WORK"/base1-"$s" "$WORK"/base2-"$s"
done

python3 - "$RESULTS" "$OUT" "$REPEAT" "$BASE" "$SCENES" <<'PY'
import json, os, platform, statistics, sys, datetime
results, out, repeat, base, asked = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5]
rows = [json.loads(l) for l in open(results)]
def cpu():
    for l in open("/proc/cpuinfo"):
        if l.startswith("model name"):
            return l.split(":", 1)[1].strip()
    return platform.processor()
med = statistics.median
scenes = list(dict.fromkeys(r["scene"] for r in rows))
missing = [s for s in asked.split() if s not in scenes or
           not any(r["scene"] == s and r["kind"] == "full" for r in rows)]
L = []
L.append("# Benchmark: Sea of Images capture (paper 002)\n")
L.append("Regenerate with `tests/bench/soi_capture_bench.sh` (`pw-prep simulate` on the shipped "
         "config/scenes/soi-office*.toml, then `pw-prep capture-refine` on the noisy one; "
         "docs/tools/simulate.md, docs/tools/capture-refine.md).\n")
L.append(f"- machine: {cpu()}, {os.cpu_count()} cores; date: "
         f"{datetime.datetime.utcnow().strftime('%Y-%m-%d %H:%M UTC')}")
L.append("- load average (1 min) at the runs: " +
         ", ".join(f"{r['load']:.2f}" for r in rows if "load" in r))
L.append(f"- scenes asked: {asked}; repeats {repeat}, baseline views {base}" +
         (f"; not (fully) measured in this run: {', '.join(missing)}" if missing else ""))
L.append("- CPU seconds are user + system time of the process (`/usr/bin/time`); on a shared "
         "machine they measure the cost, while wall seconds depend on the load.\n")
L.append("## Captures (like Table 1)\n")
L.append("| scene | images | size | area m^2 | mean distance to the nearest image m | fiducial observations | proxy triangles | wall s | CPU s | CPU ms per image | ray casting CPU s | PNG CPU s | plan s | proxy s | capture file s | M rays per CPU s | peak MB |")
L.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for s in scenes:
    for r in [r for r in rows if r["scene"] == s and r["kind"] == "full"]:
        c = r["capture"]
        L.append(f"| {s} | {c['views']} | {c['width']}x{c['height']} {c['model']} | "
                 f"{c['area_m2']:.2f} | {c['mean_nearest_m']:.4f} | {c['observations']} | "
                 f"{c['proxy_triangles']} | {r['wall']:.1f} | {r['cpu']:.1f} | "
                 f"{1000 * r['cpu'] / c['views']:.1f} | {c['render_cpu_seconds']:.1f} | "
                 f"{c['write_cpu_seconds']:.1f} | {c['plan_seconds']:.3f} | "
                 f"{c['proxy_seconds']:.3f} | {c['capture_file_seconds']:.2f} | "
                 f"{c['rays'] / c['render_cpu_seconds'] / 1e6:.2f} | {r['rss_mb']:.0f} |")
L.append("\nImages are ray-cast per pixel (Unproject, CameraToWorld, the simulator's ray caster); "
         "`ray casting CPU s` and `PNG CPU s` are the CPU time of all threads in each part of "
         "the image stage; plan (path, poses, fiducial observations), proxy and capture file "
         "are wall seconds.\n")
L.append(f"## Baseline of the same run: one thread against two ({base} views, {repeat} runs, medians)\n")
L.append("| scene | 1 thread wall s | 2 threads wall s | wall speed-up | 1 thread CPU ms per image | 2 threads CPU ms per image |")
L.append("|---|---|---|---|---|---|")
for s in scenes:
    b1 = [r for r in rows if r["scene"] == s and r["kind"] == "base1"]
    b2 = [r for r in rows if r["scene"] == s and r["kind"] == "base2"]
    if not b1 or not b2:
        continue
    n = b1[0]["capture"]["views"]
    w1, w2 = med(r["wall"] for r in b1), med(r["wall"] for r in b2)
    c1, c2 = med(r["cpu"] for r in b1), med(r["cpu"] for r in b2)
    L.append(f"| {s} | {w1:.2f} | {w2:.2f} | {w1 / w2:.2f} | {1000 * c1 / n:.1f} | {1000 * c2 / n:.1f} |")
ref = [r for r in rows if r["kind"] == "refine"]
if ref:
    L.append("\n## Pose refinement from fiducials (capture-refine)\n")
    L.append("| scene | views | refined | too few observations | ill-conditioned | position RMS before m | after m | heading RMS before deg | after deg | wall s |")
    L.append("|---|---|---|---|---|---|---|---|---|---|")
    for r in ref:
        f = r["refine"]
        L.append(f"| {r['scene']} | {f['views']} | {f['refined']} | {f['too_few_observations']} | "
                 f"{f['ill_conditioned']} | {f['position_rms_before_m']:.4f} | "
                 f"{f['position_rms_after_m']:.4f} | {f['heading_rms_before_deg']:.3f} | "
                 f"{f['heading_rms_after_deg']:.3f} | {r['wall']:.2f} |")
    L.append("\nThe noisy scene's stored poses carry 2 cm / 1 degree pose noise and its "
             "observations 0.5 px fiducial noise (config/scenes/soi-office-noisy.toml); errors "
             "are against the true poses in the capture file.")
open(out, "w").write("\n".join(L) + "\n")
print(f"wrote {out}")
PY
