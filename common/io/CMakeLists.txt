pw_add_library(io SOURCES rtpi_math.cpp point_chunk.h reader.h writer.h rtpi.h
               DEPS pw::core)
