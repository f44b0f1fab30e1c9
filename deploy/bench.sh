#!/usr/bin/env bash
# Regenerates every benchmark table and plot in docs/ (docs/benchmarks.md). Not part of the
# test command. Each area's benchmark script rewrites its own section of docs/benchmarks.md.
set -euo pipefail
cd "$(dirname "$0")/.."
# The same configuration as deploy/test.sh and deploy/demo.sh, so the three share one build.
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DPW_WERROR=ON >/dev/null
cmake --build build -j "${PW_JOBS:-$(nproc)}"
tests/bench/octree_bench.sh
tests/bench/acquisition_bench.sh
# Areas with a page of their own: LAZ decoding (docs/benchmarks-laz.md), the hybrid plane layer
# (docs/benchmarks-planes.md), mesh colouring (docs/benchmarks-mesh-color.md and, at 279k
# triangles, docs/benchmarks-mesh-color-time.md), the Sea of Images
# capture (docs/benchmarks-soi-capture.md) and image tree (docs/benchmarks-soi.md).
tests/bench/laz_bench.sh
tests/bench/planes_bench.sh
tests/bench/mesh_color_bench.sh
tests/bench/mesh_color_time_bench.sh
tests/bench/soi_capture_bench.sh
tests/bench/soi_bench.sh
# The cut cache against an on-demand LRU (docs/benchmarks-soi-prefetch.md; builds its captures).
tests/bench/soi_prefetch_bench.sh

# Reading/writing throughput of the scan formats, and the draw backends (printed; copy the medians
# into docs/benchmarks.md together with the date and the machine).
echo "== io"
build/bench/io_bench --points 2000000
# The draw backends against a naive point loop of the same run (docs/benchmarks.md).
tests/bench/render_bench.sh
echo "== display wall (synthetic scene; then the real-model renderer)"
tests/bench/wall_bench.sh
tests/bench/wall_model_bench.sh
echo "== visibility against time (exact, PLP, cPLP; docs/architecture-viewer.md)"
tests/bench/viewer_bench.sh
# Prefix reads and prefetching on a walk (docs/benchmarks-walk.md).
tests/bench/walk_bench.sh
# The renderer at scale: the 105M-point building against the 3M-point scenes
# (docs/benchmarks-scale.md; about 4 GB of temporary disk, half an hour).
tests/bench/scale_bench.sh
