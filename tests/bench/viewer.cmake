# Visibility against time in the sequential renderer: exact, PLP at several budgets and cPLP (both
# methods) on the occluded indoor scene, cpu backend; see docs/architecture-viewer.md.
# Run: build/tests/bench/viewer_bench [--points N] [--views V] [--width W --height H] [--json FILE]
add_executable(viewer_bench ${CMAKE_CURRENT_LIST_DIR}/viewer_bench.cpp)
target_include_directories(viewer_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/gl/viewer)
target_link_libraries(viewer_bench PRIVATE pw::viewer pw::octree nlohmann_json::nlohmann_json pw::warnings)
set_target_properties(viewer_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests/bench)
# The stress model of the renderer at scale (docs/tools/building_gen.md): a furnished building
# written as LAS. Run: build/tests/bench/building_gen OUT.las [--floors F] [--rooms N] [--spacing M]
add_executable(building_gen ${CMAKE_CURRENT_LIST_DIR}/building_gen.cpp)
target_link_libraries(building_gen PRIVATE pw::io pw::core pw::viewer nlohmann_json::nlohmann_json pw::warnings)
set_target_properties(building_gen PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests/bench)
