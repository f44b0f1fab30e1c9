# pw-client: headless camera-path playback and statistics (client/playback.*), the window mode
# (client/interactive.*), thin main.
pw_add_library(client_playback SOURCES playback.cpp playback.h
               DEPS pw::core pw::net pw::viewer PRIVATE_DEPS nlohmann_json::nlohmann_json)
target_include_directories(pw_client_playback PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)

# Window mode: a GLFW window (pw::gfx), the shared walk controller and the optional local
# preview (pw::viewer).
pw_add_library(client_interactive SOURCES interactive.cpp interactive.h
               DEPS pw::core pw::net pw::client_playback PRIVATE_DEPS pw::gfx pw::viewer)
target_include_directories(pw_client_interactive PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)

add_executable(pw-client main.cpp)
target_link_libraries(pw-client PRIVATE pw::client_playback pw::client_interactive pw::wall pw::net
                      pw::viewer CLI11::CLI11 pw::warnings)
