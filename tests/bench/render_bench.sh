#!/usr/bin/env bash
# Draw-backend benchmark: runs build/tests/bench/render_bench --markdown and rewrites the "draw
# backends" section of docs/benchmarks.md (between <!-- render:begin --> and <!-- render:end -->)
# with the machine, date, load, the table and the ratios of the same run (the naive point loop is
# the baseline). Builds nothing. Environment: PW_BUILD (default build). Arguments go to
# render_bench (default: --frames 7 and every mode, GL included).
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PW_BUILD:-build}
BENCH=$BUILD/tests/bench/render_bench
if [ ! -x "$BENCH" ]; then
  echo "render_bench.sh: $BENCH not built (cmake --build $BUILD --target render_bench)" >&2
  exit 1
fi
ARGS=("$@")
if [ ${#ARGS[@]} -eq 0 ]; then
  ARGS=(--frames 11 --modes naive,cpu,cpu1,pipeline,cpu-nodes,naive-adaptive,cpu-adaptive,gl-compute,gl-points)
fi
export EGL_PLATFORM=${EGL_PLATFORM:-surfaceless} LP_NUM_THREADS=${LP_NUM_THREADS:-2}
OUT=docs/benchmarks.md
LOAD_BEFORE=$(cut -d' ' -f1-3 /proc/loadavg)
TABLE=$("$BENCH" --markdown "${ARGS[@]}")
LOAD_AFTER=$(cut -d' ' -f1-3 /proc/loadavg)
CPU=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')
SECTION=$(
  echo "Measured $(date -u '+%Y-%m-%d %H:%M UTC') on $CPU, $(nproc) cores available,"
  echo "$(uname -sr), by \`tests/bench/render_bench.sh ${ARGS[*]}\`; load average (1/5/15 min)"
  echo "before: $LOAD_BEFORE, after: $LOAD_AFTER (the machine is shared: wall-clock times grow"
  echo "with the load, the process CPU time per frame much less)."
  echo
  echo "1024x768, 5M random points filling the view at depths 2 to 10 (50 batches of 100k, rgb"
  echo "colour), median frame over the measured frames after one warm-up frame; the modes' frames"
  echo "are interleaved (round r draws frame r of every mode), so the load falls on all alike."
  echo "\`naive\` is the baseline: one thread, one loop over the points (project, depth test, write"
  echo "colour, id and depth). \`cpu\` is the bare cpu backend (Begin, 50 Draw, End), \`cpu1\` the"
  echo "same on one thread, \`pipeline\` the viewer's frame renderer with the cpu backend on a model"
  echo "built from the same points (frustum visibility, complete frames, warm cache, one-pixel"
  echo "points), \`cpu-nodes\` the bare cpu backend drawing that model's nodes (one batch per node,"
  echo "read beforehand: the pipeline's draw without visibility and cache). The adaptive modes draw splats of 1 to 16 pixels (batch k: spacing 0.002 (1 + k %"
  echo "16)). \"equals\": every pixel of the last frame is the same in colour, id and depth as the"
  echo "naive loop's (the run fails otherwise). M points/s = points / median wall-clock frame time."
  echo
  echo "$TABLE"
)
python3 - "$OUT" "$SECTION" <<'PY'
import sys
path, section = sys.argv[1], sys.argv[2]
text = open(path).read()
begin, end = "<!-- render:begin -->", "<!-- render:end -->"
block = f"{begin}\n{section}\n{end}"
if begin in text and end in text:
    text = text[: text.index(begin)] + block + text[text.index(end) + len(end):]
else:
    heading = "## draw backends (render)\n"
    i = text.index(heading) + len(heading)
    j = text.index("\n## ", i)
    text = text[:i] + "\n" + block + "\n" + text[j:]
open(path, "w").write(text)
PY
echo "render_bench.sh: wrote the draw backends section of $OUT"
