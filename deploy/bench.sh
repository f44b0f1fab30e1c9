#!/usr/bin/env bash
# Regenerates every benchmark table and plot in docs/ (docs/benchmarks.md). Not part of the
# test command. Each area's benchmark script rewrites its own section of docs/benchmarks.md.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "${PW_JOBS:-$(nproc)}"
tests/bench/octree_bench.sh
