# oct-gen / oct-add benchmarks: deploy/bench.sh generates LAS files with octree_gen_las and
# times `pw-prep oct-gen` / `oct-add` on them (throughput, peak RSS), writing docs/benchmarks.md.
add_executable(octree_gen_las ${CMAKE_CURRENT_LIST_DIR}/octree_gen_las.cpp)
target_link_libraries(octree_gen_las PRIVATE pw::io pw::warnings)
set_target_properties(octree_gen_las PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests/bench)
