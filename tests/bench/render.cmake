# Draw-backend throughput (points/s per backend at 1024x768, 5M random points); see
# docs/architecture-render.md. Run: build/tests/bench/render_bench [--points N] [--frames F] [--json]
add_executable(render_bench ${CMAKE_CURRENT_LIST_DIR}/render_bench.cpp)
target_link_libraries(render_bench PRIVATE pw::render pw::gfx pw::warnings)
set_target_properties(render_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests/bench)
