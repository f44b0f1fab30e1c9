# Benchmarks: built with the project, never run by ctest. deploy/bench.sh runs them and writes
# docs/benchmarks.md. Each area lists its benchmarks in its own file.
include(${CMAKE_CURRENT_SOURCE_DIR}/io.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/octree.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/render.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/viewer.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/wall.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/acquisition.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/registration.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/mesh_color.cmake)
