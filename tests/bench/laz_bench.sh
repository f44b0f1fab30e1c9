#!/usr/bin/env bash
# LAZ benchmark: decoding throughput of pw::io's LAZ decoder on one and two threads (real LAZ files of
# ../shared/data/laz, and a point-format-1 file that pw::io's LAZ writer makes from autzen_trim),
# next to reading the same points from the uncompressed LAS twin in the same run; laz-perf (npm
# package, under node, installed into the build folder) decoding the same files when npm can
# install it; and `pw-prep oct-gen` from autzen_trim.laz against autzen_trim.las.
# Writes docs/benchmarks-laz.md. Environment: PW_BUILD (default build), PW_BENCH_REPEAT (default 5;
# medians), PW_BENCH_DIR (scratch, default $PW_BUILD/laz-bench), PW_BENCH_NO_LAZPERF=1,
# PW_BENCH_BASELINE (a laz_bench binary built from an earlier commit, e.g. main before a decoder
# change: it decodes the same files in the same run, right before the current one, and the decoded
# records of both are compared byte for byte) with PW_BENCH_BASELINE_NAME (its label, e.g. the commit).
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PW_BUILD:-build}
DATA=../shared/data
WORK=${PW_BENCH_DIR:-$BUILD/laz-bench}
REPEAT=${PW_BENCH_REPEAT:-5}
BENCH=$BUILD/bench/laz_bench
PREP=$BUILD/bin/pw-prep
OUT=docs/benchmarks-laz.md
[ -x "$BENCH" ] || { echo "laz_bench.sh: build the laz_bench target first" >&2; exit 1; }
[ -d "$DATA/laz" ] || { echo "laz_bench.sh: $DATA/laz is absent" >&2; exit 1; }
mkdir -p "$WORK"
: > "$WORK/results.jsonl"

echo "bench laz: making a format-1 LAZ with pw::io's writer" >&2
"$BENCH" --repeat 1 --make-format1 "$DATA/laz/autzen_trim.laz" "$WORK/autzen_trim_f1.laz" \
  >> "$WORK/results.jsonl"
echo "bench laz: writing autzen_trim_7.las as LAZ compressor 3 with pw-prep convert" >&2
t0=$(date +%s.%N)
"$PREP" convert "$DATA/laz/autzen_trim_7.las" -o "$WORK/autzen_trim_7.laz" > /dev/null
t1=$(date +%s.%N)
echo "{\"encode3\": \"autzen_trim_7.laz\", \"points\": 110000, \"seconds\": $(awk -v a="$t1" -v b="$t0" 'BEGIN { printf "%.6f", a - b }')}" \
  >> "$WORK/results.jsonl"
FILES=("$DATA/laz/autzen_trim.laz" "$WORK/autzen_trim_f1.laz" "$DATA/autzen-las/autzen_trim.las"
       "$WORK/autzen_trim_7.laz" "$DATA/laz/autzen_trim_7.las"
       "$DATA/laz/las_with_several_extra_byte_bloc.laz" "$DATA/laz/1.2-with-color.copc.laz"
       "$DATA/laz/simple.laz")
LAZ_FILES=()
for f in "${FILES[@]}"; do case $f in *.laz) LAZ_FILES+=("$f");; esac; done
BASELINE=${PW_BENCH_BASELINE:-}
if [ -n "$BASELINE" ]; then
  [ -x "$BASELINE" ] || { echo "laz_bench.sh: PW_BENCH_BASELINE=$BASELINE is not executable" >&2; exit 1; }
  echo "bench laz: baseline decoder (${REPEAT} runs each), one thread" >&2
  "$BASELINE" --repeat "$REPEAT" --threads 1 "${LAZ_FILES[@]}" |
    sed 's/^{/{"baseline": true, /' >> "$WORK/results.jsonl"
fi
echo "bench laz: decoding (${REPEAT} runs each), one thread" >&2
"$BENCH" --repeat "$REPEAT" --threads 1 "${FILES[@]}" >> "$WORK/results.jsonl"
if [ -n "$BASELINE" ]; then
  # The same records from both decoders, byte for byte.
  for f in "${LAZ_FILES[@]}"; do
    "$BASELINE" --repeat 1 --dump "$f" "$WORK/base.bin" > /dev/null
    "$BENCH" --repeat 1 --dump "$f" "$WORK/now.bin" > /dev/null
    if cmp -s "$WORK/base.bin" "$WORK/now.bin"; then same=true; else same=false; fi
    echo "{\"baseline_same\": \"$f\", \"same\": $same}" >> "$WORK/results.jsonl"
  done
  rm -f "$WORK/base.bin" "$WORK/now.bin"
fi
echo "bench laz: decoding (${REPEAT} runs each), two threads" >&2
"$BENCH" --repeat "$REPEAT" --threads 2 "${LAZ_FILES[@]}" >> "$WORK/results.jsonl"

# laz-perf under node: the same files, records only.
LAZPERF=""
if [ -z "${PW_BENCH_NO_LAZPERF:-}" ] && command -v node >/dev/null && command -v npm >/dev/null; then
  mkdir -p "$BUILD/lazperf"
  if [ -d "$BUILD/lazperf/node_modules/laz-perf" ] ||
     (cd "$BUILD/lazperf" && timeout 300 npm install --no-audit --no-fund laz-perf@0.0.6 >/dev/null 2>&1); then
    LAZPERF=$(cd "$BUILD/lazperf" && node -e 'console.log(require("laz-perf/package.json").version)')
    cat > "$BUILD/lazperf/bench.js" <<'JS'
const fs = require('fs');
const { createLazPerf } = require('laz-perf');
(async () => {
  const L = await createLazPerf();
  const repeat = parseInt(process.argv[2]);
  for (const f of process.argv.slice(3)) {
    const file = fs.readFileSync(f);
    const times = [], cpus = [];
    let n = 0;
    for (let k = 0; k < repeat; ++k) {
      const t0 = process.hrtime.bigint();
      const c0 = process.cpuUsage();
      const ptr = L._malloc(file.length);
      L.HEAPU8.set(file, ptr);
      const z = new L.LASZip();
      z.open(ptr, file.length);
      n = z.getCount();
      const out = L._malloc(z.getPointLength());
      for (let i = 0; i < n; ++i) z.getPoint(out);
      z.delete();
      L._free(out);
      L._free(ptr);
      times.push(Number(process.hrtime.bigint() - t0) / 1e9);
      const c = process.cpuUsage(c0);
      cpus.push((c.user + c.system) / 1e6);
    }
    if (process.env.LAZPERF_DUMP && f.endsWith(process.env.LAZPERF_DUMP_NAME)) {
      const z = new L.LASZip();
      const ptr = L._malloc(file.length);
      L.HEAPU8.set(file, ptr);
      z.open(ptr, file.length);
      const len = z.getPointLength(), out = L._malloc(len), all = Buffer.alloc(n * len);
      for (let i = 0; i < n; ++i) {
        z.getPoint(out);
        all.set(L.HEAPU8.subarray(out, out + len), i * len);
      }
      fs.writeFileSync(process.env.LAZPERF_DUMP, all);
    }
    times.sort((a, b) => a - b);
    cpus.sort((a, b) => a - b);
    const s = times[Math.floor(times.length / 2)], cpu = cpus[Math.floor(cpus.length / 2)];
    console.log(JSON.stringify({ lazperf: f, points: n, seconds: s, cpu: cpu }));
  }
})();
JS
    echo "bench laz: laz-perf $LAZPERF" >&2
    LP_FILES=()
    for f in "${FILES[@]}"; do case $f in *.laz) LP_FILES+=("$(realpath "$f")");; esac; done
    rm -f "$WORK/f1.lazperf.bin"
    LAZPERF_DUMP="$WORK/f1.lazperf.bin" LAZPERF_DUMP_NAME=autzen_trim_f1.laz \
      node "$BUILD/lazperf/bench.js" "$REPEAT" "${LP_FILES[@]}" >> "$WORK/results.jsonl" || LAZPERF=""
    # Interoperability: laz-perf decoding the file pw::io's writer made, against our decoder.
    "$BENCH" --repeat 1 --dump "$WORK/autzen_trim_f1.laz" "$WORK/f1.pw.bin" > /dev/null
    if cmp -s "$WORK/f1.lazperf.bin" "$WORK/f1.pw.bin"; then same=true; else same=false; fi
    echo "{\"interop\": \"autzen_trim_f1.laz\", \"same\": $same}" >> "$WORK/results.jsonl"
    # The same for the compressor-3 file, against the records of the LAS file it was made from.
    rm -f "$WORK/f7.lazperf.bin"
    LAZPERF_DUMP="$WORK/f7.lazperf.bin" LAZPERF_DUMP_NAME=autzen_trim_7.laz \
      node "$BUILD/lazperf/bench.js" 1 "$(realpath "$WORK/autzen_trim_7.laz")" > /dev/null
    "$BENCH" --repeat 1 --dump "$DATA/laz/autzen_trim_7.las" "$WORK/f7.las.bin" > /dev/null
    if cmp -s "$WORK/f7.lazperf.bin" "$WORK/f7.las.bin"; then same=true; else same=false; fi
    echo "{\"interop\": \"autzen_trim_7.laz\", \"same\": $same}" >> "$WORK/results.jsonl"
  fi
fi

# oct-gen from LAZ and from LAS (whole process, /usr/bin/time).
OCT=""
if [ -x "$PREP" ]; then
  OCT=yes
  for k in $(seq 1 3); do
    for src in "$DATA/laz/autzen_trim.laz" "$DATA/autzen-las/autzen_trim.las"; do
      rm -rf "$WORK/oct.model"
      /usr/bin/time -f "%e %M" -o "$WORK/time.txt" "$PREP" oct-gen "$src" -o "$WORK/oct.model" >/dev/null 2>&1
      read -r wall rss < "$WORK/time.txt"
      echo "{\"octgen\": \"$src\", \"run\": $k, \"seconds\": $wall, \"rss_kb\": $rss}" >> "$WORK/results.jsonl"
    done
  done
fi

python3 - "$WORK/results.jsonl" "$OUT" "$REPEAT" "$LAZPERF" "$OCT" "${PW_BENCH_BASELINE_NAME:-baseline}" <<'PY'
import json, os, platform, statistics, subprocess, sys, time
res = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
out, repeat, lazperf, oct, base_name = sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5], sys.argv[6]
base = {r["file"]: r for r in res if r.get("baseline")}
res = [r for r in res if not r.get("baseline")]
cpu = "unknown"
for l in open("/proc/cpuinfo"):
    if l.startswith("model name"):
        cpu = l.split(":", 1)[1].strip(); break
mem = int(open("/proc/meminfo").readline().split()[1]) // 1024 // 1024
load = open("/proc/loadavg").read().split()[:3]
name = lambda p: os.path.basename(p)
L = []
L.append("# LAZ decoding benchmark\n")
L.append("Regenerated by `tests/bench/laz_bench.sh` (not part of the test command). Measured %s on %s, "
         "%d cores, %d GiB RAM, Linux %s; load average at the end %s (the machine's cores are "
         "shared, so absolute numbers move with the load; compare rows of the same run).\n" %
         (time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), cpu, os.cpu_count(), mem,
          platform.release(), " / ".join(load)))
L.append("## pw::io, one thread\n")
L.append("Median of %s runs; *CPU* is the thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), the "
         "number to compare on a loaded machine, *wall* the elapsed time. *records*: `LasRecordReader` decoding the point records (LAZ) or reading "
         "them (LAS); *points*: `OpenPointReader` + `Read`, i.e. also converting to positions, "
         "intensity and colour (what every tool does). `autzen_trim_f1.laz` is autzen_trim written "
         "as point format 1 by pw::io's LAZ writer; `autzen_trim.las` is the uncompressed baseline "
         "of the same 110,000 points; `autzen_trim_7.laz` is `autzen_trim_7.las` (point format 7) "
         "written by `pw-prep convert` with LAZ compressor 3 (records copied).\n" % repeat)
L.append("| file | format | LAZ | points | records CPU s | records M pts/s CPU | records M pts/s wall | points CPU s | points M pts/s CPU | points M pts/s wall |")
L.append("|---|---|---|---|---|---|---|---|---|---|")
mp = lambda n, s: n / s / 1e6 if s > 0 else float("nan")
for r in res:
    if "file" in r and r.get("threads", 1) == 1:
        n = r["points"]
        L.append("| %s | %d | %s | %d | %.4f | %.2f | %.2f | %.4f | %.2f | %.2f |" % (
            name(r["file"]), r["format"], "yes" if r["compressed"] else "no", n,
            r["records_cpu"], mp(n, r["records_cpu"]), mp(n, r["records_seconds"]),
            r["points_cpu"], mp(n, r["points_cpu"]), mp(n, r["points_seconds"])))
if base:
    L.append("\n### Against the baseline decoder (same run)\n")
    L.append("`laz_bench` built from %s decoded the same files on one thread right before the "
             "rows above (median of %s runs); *ratio* = baseline CPU time / current CPU time "
             "(above 1: the current decoder is faster). *same records*: both decoders' records "
             "compared byte for byte in this run.\n" % (base_name, repeat))
    L.append("| file | format | points | baseline records M pts/s CPU | current records M pts/s CPU | ratio (CPU) | baseline M pts/s wall | current M pts/s wall | same records |")
    L.append("|---|---|---|---|---|---|---|---|---|")
    same = {r["baseline_same"]: r["same"] for r in res if "baseline_same" in r}
    for r in res:
        b = base.get(r.get("file"))
        if not b or r.get("threads", 1) != 1:
            continue
        n = r["points"]
        L.append("| %s | %d | %d | %.2f | %.2f | %.2f | %.2f | %.2f | %s |" % (
            name(r["file"]), r["format"], n, mp(n, b["records_cpu"]), mp(n, r["records_cpu"]),
            b["records_cpu"] / r["records_cpu"], mp(n, b["records_seconds"]),
            mp(n, r["records_seconds"]),
            {True: "yes", False: "**no**"}.get(same.get(r["file"]), "not compared")))
for r in [r for r in res if "encode3" in r]:
    L.append("\nEncoding `%s` (%d points, format 7, compressor 3; `pw-prep convert` from the LAS "
             "file, whole process, wall): %.3f s, %.2f M points/s (one run).\n" % (
                 r["encode3"], r["points"], r["seconds"], r["points"] / r["seconds"] / 1e6))
enc = [r for r in res if "encode" in r]
for r in enc:
    L.append("\nEncoding `%s` (%d points, format 1, compressor 2): %.4f s, %.2f M points/s (one run).\n" % (
        name(r["encode"]), r["points"], r["seconds"], r["points"] / r["seconds"] / 1e6))
two = [r for r in res if "file" in r and r.get("threads", 1) == 2]
if two:
    L.append("## pw::io, two threads against one (same run)\n")
    L.append("`laz_bench --threads 2`: chunks decoded on two threads (`LazDecoder::SetThreads`), "
             "records handed out in file order. *wall* is the elapsed time (median of %s runs), "
             "the only number that shows a parallel speed-up; *CPU* for two threads is the "
             "process's CPU time (all threads). On a machine whose cores are busy with other work "
             "(see the load average above) the two threads do not get two cores and the wall "
             "speed-up stays near 1; files of 1 to 3 chunks cannot gain much.\n" % repeat)
    L.append("*CPU 2 / CPU 1* is the two threads' total CPU time over the one thread's: the work "
             "the second thread adds (1.0 = none); a wall speed-up needs a free second core on top.\n")
    L.append("| file | points | records wall s, 1 thread | records wall s, 2 threads | speed-up (wall) | records CPU s, 1 thread | records CPU s, 2 threads | CPU 2 / CPU 1 | points wall s, 1 thread | points wall s, 2 threads |")
    L.append("|---|---|---|---|---|---|---|---|---|---|")
    ones = {r["file"]: r for r in res if "file" in r and r.get("threads", 1) == 1}
    for r in two:
        o = ones.get(r["file"])
        if not o:
            continue
        L.append("| %s | %d | %.4f | %.4f | %.2f | %.4f | %.4f | %.2f | %.4f | %.4f |" % (
            name(r["file"]), r["points"], o["records_seconds"], r["records_seconds"],
            o["records_seconds"] / r["records_seconds"], o["records_cpu"], r["records_cpu"],
            r["records_cpu"] / o["records_cpu"], o["points_seconds"], r["points_seconds"]))
    L.append("")
lp = [r for r in res if "lazperf" in r]
if lazperf and lp:
    L.append("## laz-perf %s (npm, WebAssembly under node %s), same run\n" % (
        lazperf, subprocess.run(["node", "--version"], capture_output=True, text=True).stdout.strip()))
    L.append("An independent LAZ decoder; median of %s runs, reading the whole file from memory; CPU "
             "is the node process's user + system time (`process.cpuUsage`).\n" % repeat)
    L.append("| file | points | CPU s | M pts/s CPU | M pts/s wall |")
    L.append("|---|---|---|---|---|")
    for r in lp:
        L.append("| %s | %d | %.4f | %.2f | %.2f |" % (name(r["lazperf"]), r["points"], r["cpu"],
                                                      mp(r["points"], r["cpu"]), mp(r["points"], r["seconds"])))
    L.append("")
    for r in res:
        if "interop" in r:
            L.append("laz-perf decodes `%s` (written by pw::io's LAZ writer) to %s records as pw::io "
                     "(its decoder, or the LAS file it was made from; compared byte for byte in "
                     "this run).\n" % (
                         r["interop"], "the same" if r["same"] else "**different**"))
oc = [r for r in res if "octgen" in r]
if oct and oc:
    L.append("## pw-prep oct-gen, LAZ against LAS (same run)\n")
    L.append("Whole process (`/usr/bin/time`), default options, median of 3 runs.\n")
    L.append("| input | s | peak RSS MiB |")
    L.append("|---|---|---|")
    for src in sorted(set(r["octgen"] for r in oc)):
        rs = [r for r in oc if r["octgen"] == src]
        L.append("| %s | %.2f | %.0f |" % (name(src), statistics.median(r["seconds"] for r in rs),
                                          statistics.median(r["rss_kb"] for r in rs) / 1024))
    L.append("")
open(out, "w").write("\n".join(L) + "\n")
print("wrote", out)
PY
