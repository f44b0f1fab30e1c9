#!/usr/bin/env bash
# The test command: installs packages, configures and builds (build/, binaries in build/bin/),
# builds the fuzz targets with clang (build/fuzz/), and runs every test that can run here.
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/setup.sh
# Every C++ file follows .clang-format (deploy/format.sh formats them).
deploy/format.sh --check

JOBS=${PW_JOBS:-$(nproc)}
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DPW_WERROR=ON
cmake --build build -j "$JOBS"

cmake -S . -B build/fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPW_FUZZ=ON \
      -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++
cmake --build build/fuzz -j "$JOBS" --target fuzz_all

export EGL_PLATFORM=surfaceless LP_NUM_THREADS=${LP_NUM_THREADS:-2}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1 OMPI_MCA_btl=self,vader OMPI_MCA_oob_tcp_if_include=lo
# Here a missing GL context, test tool or CURVE support fails a test instead of skipping it
# (tests/support/require.h).
export PW_REQUIRE_GL=1 PW_REQUIRE_TOOLS=1 PW_REQUIRE_CURVE=1

echo "== unit, gl, mpi, realdata, e2e, cluster, interop tests"
ctest --test-dir build --output-on-failure --no-tests=error -j 2 -L 'unit|gl|mpi|realdata|e2e|cluster|interop'
echo "== fuzz (short run)"
ctest --test-dir build/fuzz --output-on-failure --no-tests=error -L fuzz
echo "== soak test of the display wall (docs/wall.md \"Soak test\")"
PW_SOAK_FRAMES=${PW_SOAK_FRAMES:-10000} PW_SOAK_MODEL_FRAMES=${PW_SOAK_MODEL_FRAMES:-3000} \
  ctest --test-dir build --output-on-failure --no-tests=error -L soak

# Sanitizers: the unit tests of the shared library under AddressSanitizer and
# UndefinedBehaviorSanitizer, and the cache's fetch/prefetch/look-ahead threads under
# ThreadSanitizer, each in a small build of its own.
SAN_TESTS=(core_test io_ply_test io_rtpi_test io_las_test io_pcd_test io_text_test io_open_test
           e57_test io_laz_test io_ptx_test net_messages_test net_transport_test wall_geometry_test
           wall_config_test octree_test octree_spacing_test visibility_test cache_test image_test
           raster_test io_mesh_test io_pcd_writer_test io_vtk_test soi_camera_test soi_file_test
           viewer_camera_path_test octree_prefix_test export_copc_test render_cpu_raster_test
           soi_reconstruct_test)
echo "== unit tests under ASan+UBSan"
cmake -S . -B build/asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPW_SANITIZE=address,undefined >/dev/null
cmake --build build/asan -j "$JOBS" --target "${SAN_TESTS[@]}"
# Full stacks on malloc, so the suppressions can name the library a leak comes from.
# The memory-budget tests measure resident memory, which ASan's shadow memory and quarantine inflate
# (they run in the plain build above).
GTEST_FILTER=-OctGen.PeakMemoryStaysWithinTheBudget:OctAdd.DepthCapLeafLargerThanTheBudgetStaysWithinMemory \
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:fast_unwind_on_malloc=0 LSAN_OPTIONS=suppressions=$PWD/tests/support/lsan.supp \
UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build/asan --output-on-failure --no-tests=error -j 2 \
        -R "^($(IFS='|'; echo "${SAN_TESTS[*]}"))\$"
echo "== cache threads, LAZ chunk threads and the cpu backend's workers under TSan"
cmake -S . -B build/tsan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPW_SANITIZE=thread >/dev/null
cmake --build build/tsan -j "$JOBS" --target cache_test io_laz_test render_cpu_raster_test
TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 \
  ctest --test-dir build/tsan --output-on-failure --no-tests=error \
        -R '^(cache_test|io_laz_test|render_cpu_raster_test)$'
