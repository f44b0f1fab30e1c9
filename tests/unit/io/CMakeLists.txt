pw_add_test(io_ply_test SOURCES io_ply_test.cpp DEPS pw::io LABELS unit TIMEOUT 120)
pw_add_test(io_rtpi_test SOURCES io_rtpi_test.cpp DEPS pw::io LABELS unit TIMEOUT 120)
pw_add_test(io_las_test SOURCES io_las_test.cpp DEPS pw::io LABELS unit TIMEOUT 120)
include(${CMAKE_CURRENT_SOURCE_DIR}/e57.cmake OPTIONAL)
