#!/usr/bin/env bash
# Visibility against time for both scenes and every draw backend; the plot goes to
# docs/benchmarks-visibility.png and the tables to stdout (copy them into
# docs/architecture-viewer.md with the date, the machine and the load). Builds nothing.
set -euo pipefail
cd "$(dirname "$0")/../.."
B=build/tests/bench/viewer_bench
W=${PW_BENCH_DIR:-/tmp/pw-bench-viewer}
mkdir -p "$W"
export EGL_PLATFORM=${EGL_PLATFORM:-surfaceless}
JSONS=()
for scene in indoor rooms; do
  for backend in cpu gl-compute gl-points; do
    echo "== $scene, $backend (load: $(cut -d' ' -f1-3 /proc/loadavg))"
    $B --scene "$scene" --backend "$backend" --json "$W/$scene-$backend.json" 2>/dev/null
    JSONS+=("$W/$scene-$backend.json")
  done
done
for scene in indoor rooms; do
  echo "== prefetching on a walk, $scene (load: $(cut -d' ' -f1-3 /proc/loadavg))"
  $B --scene "$scene" --prefetch --json "$W/prefetch-$scene.json" 2>/dev/null
done
/usr/bin/python3 tests/bench/viewer_report.py docs/benchmarks-visibility.png "${JSONS[@]}"
