#!/usr/bin/env bash
# What accuracy costs in time in the acquisition pipeline (called by deploy/bench.sh): MLS support
# radius and degree, ICP iterations and subsampling, number of photos, on the office scene
# simulated in-process (build/tests/bench/acquisition_bench). Writes the "acquisition" section of
# docs/benchmarks.md and docs/benchmarks-{mls,icp,colour}.png. Builds nothing.
# Environment: PW_BUILD (default build), PW_BENCH_DIR (scratch, default /tmp/pw-bench-acquisition).
# Arguments go to acquisition_bench (e.g. --step 0.75 --reps 5; see its --help).
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PW_BUILD:-build}
BENCH=$BUILD/tests/bench/acquisition_bench
WORK=${PW_BENCH_DIR:-/tmp/pw-bench-acquisition}
if [ ! -x "$BENCH" ]; then
  echo "acquisition_bench.sh: $BENCH not built (cmake --build $BUILD --target acquisition_bench)" >&2
  exit 1
fi
mkdir -p "$WORK"
"$BENCH" --out "$WORK" "$@"
/usr/bin/python3 tests/bench/acquisition_report.py "$WORK/acquisition.json" docs/benchmarks.md docs
