# libFuzzer targets, built only in the clang build (PW_FUZZ=ON, see deploy/test.sh).
# pw_add_fuzzer(NAME SOURCES ... DEPS ...): corpus in tests/fuzz/corpus/<NAME>; CTest runs each
# for PW_FUZZ_SECONDS seconds.
set(PW_FUZZ_SECONDS 8 CACHE STRING "Seconds per fuzz target in the test run")
function(pw_add_fuzzer name)
  cmake_parse_arguments(A "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE ${A_DEPS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set(work ${PROJECT_BINARY_DIR}/fuzz/work/${name})
  add_test(NAME ${name}
           COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1
                   ${CMAKE_COMMAND} -DFUZZER=$<TARGET_FILE:${name}> -DCORPUS=${corpus} -DWORK=${work}
                   -DSECONDS=${PW_FUZZ_SECONDS} -P ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.cmake)
  set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT 300)
  add_dependencies(fuzz_all ${name})
endfunction()
add_custom_target(fuzz_all)
# Each area lists its fuzzers here (one file per area).
include(${CMAKE_CURRENT_SOURCE_DIR}/io_fuzzers.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/e57_fuzzers.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/octree_fuzzers.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/net_fuzzers.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/text_fuzzers.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/planes_fuzzers.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/mesh_color_fuzzers.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/soi_fuzzers.cmake)
