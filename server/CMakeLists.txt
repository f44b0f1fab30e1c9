# pw-server: the MPI render server (the only place that includes mpi.h).
find_package(MPI REQUIRED COMPONENTS CXX)

pw_add_library(server_wall SOURCES test_renderer.cpp wall_server.cpp test_renderer.h wall_server.h
               DEPS pw::core pw::image pw::wall pw::net
               PRIVATE_DEPS MPI::MPI_CXX nlohmann_json::nlohmann_json)
# Server headers are included as "server/....h".
target_include_directories(pw_server_wall PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
if(TARGET pw::viewer)
  target_link_libraries(pw_server_wall PRIVATE pw::viewer)
  target_compile_definitions(pw_server_wall PRIVATE PW_HAVE_VIEWER=1)
endif()
if(TARGET pw::gfx)  # tiles in windows (--present window)
  target_link_libraries(pw_server_wall PRIVATE pw::gfx)
  target_compile_definitions(pw_server_wall PRIVATE PW_HAVE_GFX=1)
endif()

add_executable(pw-server main.cpp)
target_link_libraries(pw-server PRIVATE pw::server_wall CLI11::CLI11 pw::warnings)
# Open MPI's link flags carry their own run path; CMake's would only duplicate it and cannot be
# rewritten at install time.
set_target_properties(pw-server PROPERTIES SKIP_BUILD_RPATH ON)

# The standalone renderer (the viewer area's server/standalone.{h,cpp}), dispatched by --standalone.
include(${CMAKE_CURRENT_SOURCE_DIR}/standalone.cmake OPTIONAL)
foreach(t pw_server_standalone pw::server_standalone pw_standalone pw::standalone)
  if(TARGET ${t} AND NOT PW_STANDALONE_LINKED)
    target_link_libraries(pw-server PRIVATE ${t})
    target_compile_definitions(pw-server PRIVATE PW_HAVE_STANDALONE=1)
    set(PW_STANDALONE_LINKED ON)
  endif()
endforeach()
