#!/usr/bin/env bash
# Sea of Images benchmark: compression against flat JPEG q75 at equal PSNR, leave-one-out
# reconstruction against the nearest image and the unwarped blend, and the frame rate of planar
# 640x480 reconstruction from 256^2 and 512^2 images (tests/bench/soi_bench.cpp). Writes
# docs/benchmarks-soi.md. Environment: PW_BUILD (default build), PW_BENCH_LOO (held-back
# viewpoints, default 100), PW_BENCH_FRAMES (frames for the medians, default 9).
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PW_BUILD:-build}
BENCH=$BUILD/bench/soi_bench
OUT=docs/benchmarks-soi.md
[ -x "$BENCH" ] || { echo "soi_bench.sh: build the soi_bench target first" >&2; exit 1; }
LOAD_BEFORE=$(cut -d' ' -f1-3 /proc/loadavg)
START=$(date -u '+%Y-%m-%d %H:%M UTC')
T0=$(date +%s)
BODY=$("$BENCH" all "${PW_BENCH_LOO:-100}" "${PW_BENCH_FRAMES:-9}")
T1=$(date +%s)
LOAD_AFTER=$(cut -d' ' -f1-3 /proc/loadavg)
CPU=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')
{
  echo "# Sea of Images benchmarks"
  echo
  echo "Regenerate with \`tests/bench/soi_bench.sh\` (build the \`soi_bench\` target first)."
  echo
  echo "| | |"
  echo "|---|---|"
  echo "| machine | $CPU, $(nproc) cores, $(uname -sr) |"
  echo "| date | $START |"
  echo "| load (1, 5, 15 min) | before $LOAD_BEFORE, after $LOAD_AFTER |"
  echo "| run time | $((T1 - T0)) s |"
  echo
  echo "Scene: a 4 x 3 x 2.5 m box room with a procedural texture per wall (the unit tests' room,"
  echo "tests/unit/soi/synthetic_room.h), rendered analytically; the box is the proxy (exact: no proxy"
  echo "error, no sensor noise). Viewpoints: a zig-zag grid of 24 x 20 at 3.8 cm spacing (1.5 in) at"
  echo "1.5 m eye height, headings changing by 0.05 rad per row; catadioptric camera, 100 degree"
  echo "max zenith. The flat baseline is every image as JPEG at quality 75 through the same"
  echo "libturbojpeg wrapper and chroma setting, in the same run; the SOI bytes at the flat files'"
  echo "mean PSNR are interpolated linearly between the two qualities around it. The second"
  echo "compression table repeats the first with Gaussian sensor noise (sigma 2 levels) in every image"
  echo "and a proxy whose walls sit 5 cm inside the room; PSNR is against the noisy images the coder"
  echo "was given, for both sides."
  echo "Frame rate: the exact per-pixel mapping (every output ray cast against the proxy, the"
  echo "baseline) and the grid (exact at cell corners and centres, interpolated where that is within"
  echo "0.25 source pixels, docs/algorithms.md section 8) in the same run. fps comes from the one"
  echo "thread's CPU time (the machine is shared); stage and frame wall times are beside it, and the"
  echo "two-thread wall time shows what the second core adds under the machine's load."
  echo "$BODY"
} > "$OUT"
echo "soi_bench.sh: wrote $OUT" >&2
