include(${CMAKE_CURRENT_SOURCE_DIR}/e57.cmake)
pw_add_library(io SOURCES
               point_chunk.h reader.h writer.h rtpi.h source.h sink.h mesh.h
               source.cpp sink.cpp open.cpp rtpi_math.cpp
               ply_reader.cpp ply_writer.cpp mesh_reader.cpp rtpi.cpp las.cpp pcd_reader.cpp pcd_writer.cpp pcd_writer.h
               vtk_reader.cpp vtk_reader.h text.cpp ptx.cpp
               laz.h laz_codec.h laz_items.h laz_codec.cpp laz_items.cpp laz_layered.cpp
               laz_reader.cpp laz_writer.cpp copc.h copc.cpp
               ${PW_IO_E57_SOURCES}
               DEPS pw::core)
