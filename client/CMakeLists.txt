# pw-client: headless camera-path playback and statistics (client/playback.*), thin main.
pw_add_library(client_playback SOURCES playback.cpp playback.h
               DEPS pw::core pw::net PRIVATE_DEPS nlohmann_json::nlohmann_json)
target_include_directories(pw_client_playback PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)

# Window mode: needs pw::gfx (GLFW); the local preview also needs pw::viewer.
pw_add_library(client_interactive SOURCES interactive.cpp interactive.h
               DEPS pw::core pw::net pw::client_playback)
target_include_directories(pw_client_interactive PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
if(TARGET pw::gfx)
  target_link_libraries(pw_client_interactive PRIVATE pw::gfx)
  target_compile_definitions(pw_client_interactive PRIVATE PW_HAVE_GFX=1)
endif()
if(TARGET pw::viewer)
  target_link_libraries(pw_client_interactive PRIVATE pw::viewer)
  target_compile_definitions(pw_client_interactive PRIVATE PW_HAVE_VIEWER=1)
endif()

add_executable(pw-client main.cpp)
target_link_libraries(pw-client PRIVATE pw::client_playback pw::client_interactive pw::wall pw::net
                      CLI11::CLI11 pw::warnings)
if(TARGET pw::viewer AND EXISTS ${PROJECT_SOURCE_DIR}/common/viewer/camera_path.h)
  target_link_libraries(pw-client PRIVATE pw::viewer)
  target_compile_definitions(pw-client PRIVATE PW_HAVE_CAMERA_PATH=1)
endif()
