#!/usr/bin/env bash
# The test command: installs packages, configures and builds (build/, binaries in build/bin/),
# builds the fuzz targets with clang (build/fuzz/), and runs every test that can run here.
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/setup.sh

JOBS=${PW_JOBS:-$(nproc)}
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DPW_WERROR=ON
cmake --build build -j "$JOBS"

cmake -S . -B build/fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPW_FUZZ=ON \
      -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++
cmake --build build/fuzz -j "$JOBS" --target fuzz_all

export EGL_PLATFORM=surfaceless LP_NUM_THREADS=${LP_NUM_THREADS:-2}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1 OMPI_MCA_btl=self,vader OMPI_MCA_oob_tcp_if_include=lo
# Here a missing GL context or test tool fails a test instead of skipping it (tests/support/require.h).
export PW_REQUIRE_GL=1 PW_REQUIRE_TOOLS=1

echo "== unit, gl, mpi, realdata, e2e tests"
ctest --test-dir build --output-on-failure --no-tests=error -j 2 -L 'unit|gl|mpi|realdata|e2e'
echo "== fuzz (short run)"
ctest --test-dir build/fuzz --output-on-failure --no-tests=error -L fuzz
