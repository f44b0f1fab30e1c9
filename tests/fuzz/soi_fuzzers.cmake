# Fuzz targets of the Sea of Images formats. Corpora: tests/fuzz/corpus/fuzz_soi_<name>.
set(dir ${CMAKE_CURRENT_SOURCE_DIR}/soi)
pw_add_fuzzer(fuzz_soi_capture SOURCES ${dir}/capture_fuzzer.cpp DEPS pw::soi)
target_include_directories(fuzz_soi_capture PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/text)
pw_add_fuzzer(fuzz_soi_file SOURCES ${dir}/soi_file_fuzzer.cpp DEPS pw::soi)
