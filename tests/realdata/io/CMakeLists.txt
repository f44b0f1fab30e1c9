pw_add_test(io_realdata_test SOURCES io_realdata_test.cpp DEPS pw::io LABELS realdata TIMEOUT 300)
include(${CMAKE_CURRENT_SOURCE_DIR}/e57.cmake)
pw_add_test(io_laz_realdata_test SOURCES laz_realdata_test.cpp DEPS pw::io LABELS realdata TIMEOUT 300)
