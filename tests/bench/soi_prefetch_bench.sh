#!/usr/bin/env bash
# Sea of Images prefetch benchmark (paper 002, like its Table 3): `pw-prep simulate` of
# config/scenes/soi-office-512.toml at each resolution (the same 867 viewpoints), `pw-prep
# soi-build`, then tests/bench/soi_prefetch_bench.cpp walks each SOI file at each speed with the
# cut cache and, in the same run, with the on-demand LRU baseline; reads throttled to a disk-like
# rate, capacity a fraction of the decoded data. Writes docs/benchmarks-soi-prefetch.md.
# Environment: PW_BUILD (default build), PW_BENCH_DIR (scratch, default /tmp/pw-bench-soi-prefetch),
# PW_BENCH_SIZES (default "256 512"), PW_BENCH_SPEEDS (default 0.25,0.5,1.0), PW_BENCH_READ_MBPS
# (default 4), PW_BENCH_SIGMA (cut cache sigma in metres, default 0.25), PW_BENCH_FPS (default 30),
# PW_BENCH_ROWS (legs of the walk, default 1: straight), PW_BENCH_CLOCK (simulated or real,
# default simulated),
# PW_BENCH_REUSE=1 keeps SOI files already built in PW_BENCH_DIR, PW_BENCH_APPEND=1 adds to the
# results already in PW_BENCH_DIR (one size at a time; the page shows them all), PW_BENCH_REAL
# (speeds walked again on the real clock at the smallest size, default 0.25; empty: none),
# PW_BENCH_OUT (default docs/benchmarks-soi-prefetch.md).
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PW_BUILD:-build}
PREP=$BUILD/bin/pw-prep
BENCH=$BUILD/bench/soi_prefetch_bench
WORK=${PW_BENCH_DIR:-/tmp/pw-bench-soi-prefetch}
SIZES=${PW_BENCH_SIZES:-"256 512"}
SPEEDS=${PW_BENCH_SPEEDS:-0.25,0.5,1.0}
MBPS=${PW_BENCH_READ_MBPS:-4}
SIGMA=${PW_BENCH_SIGMA:-0.25}
FPS=${PW_BENCH_FPS:-30}
ROWS=${PW_BENCH_ROWS:-1}
CLOCK=${PW_BENCH_CLOCK:-simulated}
OUT=${PW_BENCH_OUT:-docs/benchmarks-soi-prefetch.md}
SCENE=config/scenes/soi-office-512.toml
for t in "$PREP" "$BENCH"; do
  [ -x "$t" ] || { echo "soi_prefetch_bench.sh: build $t first (pw-prep, soi_prefetch_bench)" >&2; exit 1; }
done
mkdir -p "$WORK"
RESULTS=$WORK/results.jsonl
[ "${PW_BENCH_APPEND:-0}" = 1 ] || : > "$RESULTS"
START=$(date -u '+%Y-%m-%d %H:%M UTC')
LOAD_BEFORE=$(cut -d' ' -f1-3 /proc/loadavg)
T0=$(date +%s)
for s in $SIZES; do
  soi=$WORK/office-$s.soi
  if [ "${PW_BENCH_REUSE:-0}" != 1 ] || [ ! -f "$soi" ]; then
    echo "soi_prefetch_bench.sh: simulate and build $s x $s" >&2
    rm -rf "$WORK/capture-$s"
    "$PREP" simulate "$SCENE" -o "$WORK/capture-$s" --size "$s" --threads 2 > /dev/null
    "$PREP" soi-build "$WORK/capture-$s/capture.json" -o "$soi" --json > "$WORK/build-$s.json"
    rm -rf "$WORK/capture-$s"
  fi
  echo "soi_prefetch_bench.sh: walks at $s x $s" >&2
  echo "{\"kind\": \"load\", \"size\": $s, \"when\": \"before\", \"date\": \"$(date -u '+%H:%M')\", \"load\": \"$(cut -d' ' -f1-3 /proc/loadavg)\"}" >> "$RESULTS"
  "$BENCH" "$soi" --speeds "$SPEEDS" --read-mbps "$MBPS" --sigma "$SIGMA" --fps "$FPS" \
    --rows "$ROWS" --clock "$CLOCK" >> "$RESULTS"
  echo "{\"kind\": \"load\", \"size\": $s, \"when\": \"after\", \"date\": \"$(date -u '+%H:%M')\", \"load\": \"$(cut -d' ' -f1-3 /proc/loadavg)\"}" >> "$RESULTS"
done
REAL=${PW_BENCH_REAL-0.25}
if [ -n "$REAL" ] && [ "$CLOCK" != real ]; then
  s=$(echo $SIZES | cut -d' ' -f1)
  echo "soi_prefetch_bench.sh: real-clock walks at $s x $s" >&2
  "$BENCH" "$WORK/office-$s.soi" --speeds "$REAL" --read-mbps "$MBPS" --sigma "$SIGMA" \
    --fps "$FPS" --rows "$ROWS" --clock real >> "$RESULTS"
fi
T1=$(date +%s)
LOAD_AFTER=$(cut -d' ' -f1-3 /proc/loadavg)

python3 - "$RESULTS" "$OUT" "$START" "$LOAD_BEFORE" "$LOAD_AFTER" "$((T1 - T0))" "$WORK" "$ROWS" <<'PY'
import json, os, platform, sys
results, out, start, load_before, load_after, run_s, work, legs = sys.argv[1:]
lines = [json.loads(l) for l in open(results) if l.strip()]
loads = [r for r in lines if r.get("kind") == "load"]
real_rows = [r for r in lines if "method" in r and r.get("clock") == "real"]
rows = [r for r in lines if "method" in r and r.get("clock") != "real"]
def cpu():
    for l in open("/proc/cpuinfo"):
        if l.startswith("model name"):
            return l.split(":", 1)[1].strip()
    return platform.processor()
sizes = sorted({r["resolution"] for r in rows})
speeds = sorted({r["speed"] for r in rows})
def get(method, res, speed):
    for r in rows:
        if r["method"] == method and r["resolution"] == res and r["speed"] == speed:
            return r
    return None
L = []
L.append("# Benchmark: Sea of Images prefetching (paper 002, like its Table 3)\n")
L.append("Regenerate with `tests/bench/soi_prefetch_bench.sh` (build `pw-prep` and "
         "`soi_prefetch_bench` first).\n")
L.append("| | |")
L.append("|---|---|")
L.append(f"| machine | {cpu()}, {os.cpu_count()} cores, {platform.system()} {platform.release()} |")
L.append(f"| date | {start} |")
L.append(f"| load (1, 5, 15 min) | before {load_before}, after {load_after} |")
L.append(f"| run time | {run_s} s (walks, plus any capture and build not reused) |")
for res in sizes:
    try:
        b = json.load(open(f"{work}/build-{res}.json"))
        L.append(f"| soi-build {res} | {b['seconds']['total']:.0f} s wall, {b['file_bytes'] / 1e6:.2f} MB, "
                 f"{b['i_frames']} I + {b['p_frames']} P frames |")
    except (OSError, KeyError, ValueError):
        pass
r0 = rows[0]
L.append(f"| disk emulation | {r0['read_mbps']:g} MB/s, one emulated disk per walk (about a "
         "seek-bound hard disk: some 125 random reads a second of the ~30 KB frames of a 512 "
         "file; SoiReader::SetReadBytesPerSecond in the real clock) |")
clock = r0.get("clock", "simulated")
L.append(f"| frame rate | {r0['fps']:g} frames a second of {clock} time |")
L.append("")
L.append("Captures: `pw-prep simulate config/scenes/soi-office-512.toml --size S` (the soi-office "
         "room, 867 viewpoints 5 cm apart along rows 9 cm apart over 2.5 x 1.5 m, exact images "
         "and poses), then `pw-prep soi-build` with its defaults. The area is smaller than "
         "soi-office's 10 m^2 so that the 512 capture builds in minutes on this machine.\n")
walk = "a straight walk along x through the middle of" if legs == "1" else \
    f"a serpentine of {legs} legs along x, joined along y, through"
L.append(f"Walk: {walk} the viewpoints' box shrunk by 0.15 m, looking along the motion, at "
         "constant speed. At each frame the eye moves and is given to the cache (observer: "
         "position, velocity, view direction) or to the baseline (request); the frame is judged "
         "one frame period later (the time a renderer would take to draw it) from what is "
         "resident then. Both start from the same warm state: the first eye's images are loaded "
         "before the clock starts. No frames are drawn (the reconstruction's cost is measured in "
         "docs/benchmarks-soi.md).\n")
if clock == "simulated":
    L.append("Clock: **simulated**. The machine is shared (see the load), so real time would "
             "measure the other users: the cache (or the baseline's loader) runs as one worker "
             "in simulated time, each step (one cut cache update with at most one fetch, or one "
             "on-demand load) costing its thread CPU time (reading, decoding, scoring) plus its "
             "coded bytes at the disk rate; frames tick every 1/fps; a step that ends after a "
             "tick is not seen by the frame judged at that tick. This is one core doing nothing "
             "else plus the emulated disk. *busy* is the worker's simulated time spent working "
             "over the walk's duration. The CPU times are measured, so the counts vary from run "
             "to run, most where the worker is saturated (busy about 1).\n")
else:
    L.append("Clock: **real**. The cache thread (or the baseline's loader thread) runs with "
             "SoiReader's throttle while the bench thread sleeps to the frame clock; the "
             "machine's other load shares the time.\n")
L.append("- **cut**: the cut cache (common/soi/cut_cache.h), sigma "
         f"{r0.get('sigma', 0):g} m, look-ahead {r0.get('lookahead', 0):g} s, view weight 0.5; "
         "re-scored before every fetch and, when idle, "
         f"{r0.get('rate_hz', 20):g} times a second; decoding on the prefetch side.")
L.append("- **lru**: the on-demand baseline (common/soi/lru_baseline.h): per frame the images of "
         "the 3 leaf viewpoints nearest the eye, no tree; misses are read and decoded on demand "
         "by its loader thread through the same throttled reader, a P-frame's I-frame first when "
         "it is not resident (those bytes count); one LRU list bounded by the same capacity.")
L.append("- capacity: 10% of the decoded data (every coded image as RGB); quality ratio: mean "
         "distance from the eye to the frame's 3 images (the 3 nearest cached cut images; the "
         "3 nearest resident images) over the mean distance to the 3 nearest of all images (1 is "
         "perfect, docs/algorithms.md section 8).")
L.append("- *without triangle*: cut frames whose cut had no Delaunay triangle around the eye (the "
         "renderer then uses the 1 or 2 images at the nearest hull point); for lru, frames with "
         "fewer than 3 resident images. *nearest missing*: frames whose 3 nearest images were "
         "not all resident (for lru: the missing frames, the wanted images not there in time).")
L.append("- fetched: images decoded during the walk (lru: wanted + reference I-frames); MB read: "
         "coded bytes read during the walk; late: frames whose clock tick the bench thread "
         "missed by more than 5 ms (the load).\n")
for res in sizes:
    any_row = next(r for r in rows if r["resolution"] == res)
    L.append(f"## {res} x {res}\n")
    for ld in loads:
        if ld["size"] == res:
            L.append(f"- load {ld['when']} these walks ({ld['date']} UTC): {ld['load']}")
    if any(ld["size"] == res for ld in loads):
        L.append("")
    L.append(f"{any_row['leaves']} viewpoints, {any_row['coded_frames']} coded frames, "
             f"{any_row['coded_bytes'] / 1e6:.2f} MB coded, "
             f"{any_row['decoded_bytes'] / 1e6:.1f} MB decoded; capacity "
             f"{any_row['capacity_bytes'] / 1e6:.1f} MB ({any_row['capacity_images']} images); "
             f"walk {any_row['walk_m']:.2f} m.\n")
    L.append("| speed m/s | method | frames | mean ratio | p95 ratio | max ratio | without triangle | nearest missing | fetched | MB read | busy | late |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for sp in speeds:
        for m in ("cut", "lru"):
            r = get(m, res, sp)
            if not r:
                continue
            L.append(f"| {sp:g} | {m} | {r['frames']} | {r['mean_ratio']:.3f} | "
                     f"{r['p95_ratio']:.3f} | {r['max_ratio']:.3f} | "
                     f"{r['frames_without_triangle']} | {r['frames_missing_nearest']} | "
                     f"{r['fetched']} | {r['bytes_read'] / 1e6:.2f} | "
                     f"{r['busy_s'] / (r['walk_m'] / r['speed']):.2f} | {r['late_frames']} |")
    L.append("")
L.append("## Against the issue's targets\n")
def verdict(ok):
    return "met" if ok else "NOT met"
def trend(seq):
    if all(b > a + 5e-4 for a, b in zip(seq, seq[1:])):
        return "yes"
    if all(abs(b - a) <= 5e-4 for a, b in zip(seq, seq[1:])):
        return "no, flat"
    if all(b >= a - 5e-4 for a, b in zip(seq, seq[1:])):
        return "not decreasing, not strictly rising"
    return "no"
c = get("cut", 256, 0.25)
if c:
    L.append(f"- cut, 0.25 m/s, 256: mean ratio {c['mean_ratio']:.3f} (target <= 1.10, paper "
             f"1.00): {verdict(c['mean_ratio'] <= 1.10)}.")
cuts = [r for r in rows if r["method"] == "cut"]
if cuts:
    n = sum(r["frames_without_triangle"] for r in cuts)
    L.append(f"- cut frames without a cached surrounding triangle, all runs: {n} (target 0): "
             f"{verdict(n == 0)}.")
for res in sizes:
    seq = [get("cut", res, sp) for sp in speeds]
    seq = [r["mean_ratio"] for r in seq if r]
    if len(seq) > 1:
        L.append(f"- cut at {res}: mean ratio by speed " + ", ".join(f"{v:.3f}" for v in seq) +
                 f" (rising with speed: {trend(seq)}).")
for sp in speeds:
    seq = [get("cut", res, sp) for res in sizes]
    seq = [r["mean_ratio"] for r in seq if r]
    if len(seq) > 1:
        L.append(f"- cut at {sp:g} m/s: mean ratio by resolution " +
                 ", ".join(f"{v:.3f}" for v in seq) +
                 f" (rising with resolution: {trend(seq)}).")
worse = []
for res in sizes:
    for sp in speeds:
        c, l = get("cut", res, sp), get("lru", res, sp)
        if c and l:
            worse.append(l["mean_ratio"] > c["mean_ratio"] and
                         l["frames_missing_nearest"] > c["frames_missing_nearest"])
if worse:
    L.append(f"- lru baseline with a higher mean ratio and more missing frames than cut: "
             f"{sum(worse)} of {len(worse)} speed x resolution cells.")
L.append("- 1024 x 1024: not run (its capture and build do not fit this machine's time budget).")
L.append("- No plot: the machine has no plotting library.")
if real_rows:
    L.append("\n## The same walk on the real clock (this machine, with its load)\n")
    L.append("The cut cache on its own thread, the baseline's loader on its own, SoiReader's "
             "throttle at the same rate; the bench thread sleeps to the frame clock. The load "
             "above shares the two cores, so these rows measure this machine at this moment, "
             "not the method.\n")
    L.append("| size | speed m/s | method | frames | mean ratio | p95 ratio | without triangle | nearest missing | fetched | MB read | late |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in real_rows:
        L.append(f"| {r['resolution']} | {r['speed']:g} | {r['method']} | {r['frames']} | "
                 f"{r['mean_ratio']:.3f} | {r['p95_ratio']:.3f} | "
                 f"{r['frames_without_triangle']} | {r['frames_missing_nearest']} | "
                 f"{r['fetched']} | {r['bytes_read'] / 1e6:.2f} | {r['late_frames']} |")
    L.append("")
open(out, "w").write("\n".join(L) + "\n")
print(f"soi_prefetch_bench.sh: wrote {out}", file=sys.stderr)
PY
