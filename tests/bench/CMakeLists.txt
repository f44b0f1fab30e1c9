# Benchmarks: built with the project, never run by ctest. deploy/bench.sh runs them and writes
# docs/benchmarks.md. Each area lists its benchmarks in its own file.
include(${CMAKE_CURRENT_SOURCE_DIR}/io.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/laz.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/octree.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/render.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/viewer.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/walk.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/wall.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/registration.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/mesh_color.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/soi.cmake)
