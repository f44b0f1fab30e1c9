# Draw-backend throughput (points/s at 1024x768, 5M random points): the naive point loop as the
# baseline, the cpu backend, the frame renderer on the same points, adaptive splats; see
# docs/architecture-render.md. Run: tests/bench/render_bench.sh (writes docs/benchmarks.md), or
# build/tests/bench/render_bench [--points N] [--frames F] [--modes ...] [--json | --markdown]
add_executable(render_bench ${CMAKE_CURRENT_LIST_DIR}/render_bench.cpp)
target_include_directories(render_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/gl/viewer)
target_link_libraries(render_bench PRIVATE pw::render pw::gfx pw::viewer pw::octree pw::warnings)
set_target_properties(render_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests/bench)
