#!/usr/bin/env bash
# The main job on the embedded default: builds what is needed and runs the pipeline into out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)"
mkdir -p out/demo
echo "demo: build finished; the pipeline steps are added as the tools land"
