include(${CMAKE_CURRENT_SOURCE_DIR}/e57.cmake)
pw_add_library(io SOURCES rtpi_math.cpp point_chunk.h reader.h writer.h rtpi.h ${PW_IO_E57_SOURCES}
               DEPS pw::core)
