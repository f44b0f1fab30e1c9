# The standalone renderer of pw-server (server/standalone.{h,cpp}); server/CMakeLists.txt links
# it into pw-server. Needs the full viewer (octree, render and gfx present).
if(TARGET pw_server_standalone OR NOT (TARGET pw_octree AND TARGET pw_render AND TARGET pw_gfx))
  return()
endif()
pw_add_library(server_standalone
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/standalone.cpp ${CMAKE_CURRENT_LIST_DIR}/standalone.h
          ${CMAKE_CURRENT_LIST_DIR}/soi_view.cpp ${CMAKE_CURRENT_LIST_DIR}/soi_view.h
  DEPS pw::core pw::viewer CLI11::CLI11
  PRIVATE_DEPS pw::image pw::gfx pw::soi nlohmann_json::nlohmann_json)
# Server headers are included as "server/....h".
target_include_directories(pw_server_standalone PUBLIC ${CMAKE_CURRENT_LIST_DIR}/..)
