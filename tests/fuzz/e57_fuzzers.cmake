# Fuzz targets of the E57 reader: the whole reader on file bytes, and its XML parser alone.
# They link pw_io_fuzz, the instrumented copy of pw::io made by io_fuzzers.cmake.
pw_add_fuzzer(e57_fuzz_reader SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/e57/e57_fuzzer.cpp DEPS pw_io_fuzz)
target_compile_definitions(e57_fuzz_reader PRIVATE PW_E57_FUZZ_XML=0)
pw_add_fuzzer(e57_fuzz_xml SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/e57/e57_fuzzer.cpp DEPS pw_io_fuzz)
target_compile_definitions(e57_fuzz_xml PRIVATE PW_E57_FUZZ_XML=1)
