# Tests of the viewer: camera paths (unit), the out-of-core frame renderer and pw-server's
# standalone mode on the cpu backend (gl: they build small models and may use GL contexts).
pw_add_test(viewer_camera_path_test SOURCES camera_path_test.cpp DEPS pw::viewer LABELS unit TIMEOUT 60)
if(TARGET pw_server_standalone)
  pw_add_test(gl_viewer_renderer_test SOURCES renderer_test.cpp scene.h
              DEPS pw::viewer pw::octree pw_server_standalone nlohmann_json::nlohmann_json
              LABELS gl TIMEOUT 300)
endif()
pw_add_test(gl_viewer_memory_test SOURCES memory_test.cpp scene.h DEPS pw::viewer pw::octree
            LABELS gl TIMEOUT 600)
