# pw-server: the MPI render server (the only place that includes mpi.h) and the standalone
# renderer (--standalone: one process, offscreen frames or a window; --soi: Sea of Images).
find_package(MPI REQUIRED COMPONENTS CXX)

pw_add_library(server_wall SOURCES test_renderer.cpp wall_server.cpp wall_soi.cpp test_renderer.h
               wall_server.h wall_soi.h
               DEPS pw::core pw::image pw::wall pw::net pw::viewer
               PRIVATE_DEPS pw::gfx pw::soi MPI::MPI_CXX nlohmann_json::nlohmann_json)
# Server headers are included as "server/....h".
target_include_directories(pw_server_wall PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)

pw_add_library(server_standalone
  SOURCES standalone.cpp standalone.h soi_view.cpp soi_view.h
  DEPS pw::core pw::viewer CLI11::CLI11
  PRIVATE_DEPS pw::image pw::gfx pw::soi nlohmann_json::nlohmann_json)
target_include_directories(pw_server_standalone PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)

add_executable(pw-server main.cpp)
target_link_libraries(pw-server PRIVATE pw::server_wall pw::server_standalone CLI11::CLI11
                      pw::warnings)
# Open MPI's link flags carry their own run path; CMake's would only duplicate it and cannot be
# rewritten at install time.
set_target_properties(pw-server PROPERTIES SKIP_BUILD_RPATH ON)
