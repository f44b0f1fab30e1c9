# Fuzz targets of pw::io (one per reader, all from tests/fuzz/io/io_fuzzer.cpp).
# pw::io itself is built without coverage instrumentation, so the fuzzers link an instrumented
# copy of its sources (pw_io_fuzz); otherwise libFuzzer would only see the harness.
get_target_property(pw_io_sources pw_io SOURCES)
get_target_property(pw_io_dir pw_io SOURCE_DIR)
set(pw_io_fuzz_sources)
foreach(s IN LISTS pw_io_sources)
  if(s MATCHES "\\.cpp$")
    if(IS_ABSOLUTE ${s})
      list(APPEND pw_io_fuzz_sources ${s})
    else()
      list(APPEND pw_io_fuzz_sources ${pw_io_dir}/${s})
    endif()
  endif()
endforeach()
add_library(pw_io_fuzz STATIC ${pw_io_fuzz_sources})
target_include_directories(pw_io_fuzz PUBLIC ${PROJECT_SOURCE_DIR}/common)
target_link_libraries(pw_io_fuzz PUBLIC pw::core)
target_compile_options(pw_io_fuzz PRIVATE -fsanitize=fuzzer-no-link,address,undefined)

foreach(fmt IN ITEMS ply:1 pcd:2 las:3 pts:4 xyz:5 rtpi:6 ptx:7 vtk:8)
  string(REPLACE ":" ";" parts ${fmt})
  list(GET parts 0 name)
  list(GET parts 1 id)
  pw_add_fuzzer(fuzz_io_${name} SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/io/io_fuzzer.cpp DEPS pw_io_fuzz)
  target_compile_definitions(fuzz_io_${name} PRIVATE PW_FUZZ_FORMAT=${id})
endforeach()
# The LAZ decoder (tests/fuzz/io/laz_fuzzer.cpp); seeds: tests/fuzz/corpus/fuzz_io_laz (small
# files from pw::io's LAZ writer, and layered files of one-point chunks).
pw_add_fuzzer(fuzz_io_laz SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/io/laz_fuzzer.cpp DEPS pw_io_fuzz)
# The COPC reader (tests/fuzz/io/copc_fuzzer.cpp); seeds: tests/fuzz/corpus/fuzz_io_copc (small
# files from export-copc).
pw_add_fuzzer(fuzz_io_copc SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/io/copc_fuzzer.cpp DEPS pw_io_fuzz)
