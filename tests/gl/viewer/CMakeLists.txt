# Tests of the viewer: camera paths (unit), the out-of-core frame renderer and pw-server's
# standalone mode on the cpu backend (gl: they build small models and may use GL contexts).
pw_add_test(viewer_camera_path_test SOURCES camera_path_test.cpp walk_test.cpp DEPS pw::viewer LABELS unit
            TIMEOUT 60)
pw_add_test(gl_viewer_renderer_test SOURCES renderer_test.cpp scene.h
            DEPS pw::viewer pw::octree pw::server_standalone nlohmann_json::nlohmann_json
            LABELS gl TIMEOUT 300)
# The GL backends through the frame renderer (whole views and wall tiles) against cpu.
pw_add_test(gl_viewer_backends_test SOURCES gl_backends_test.cpp scene.h
            DEPS pw::viewer pw::octree pw::gfx pw::wall LABELS gl TIMEOUT 300)
set_tests_properties(gl_viewer_backends_test PROPERTIES
  ENVIRONMENT "EGL_PLATFORM=surfaceless;LP_NUM_THREADS=2")
pw_add_test(gl_viewer_memory_test SOURCES memory_test.cpp scene.h DEPS pw::viewer pw::octree
            LABELS gl TIMEOUT 600)
pw_add_test(gl_viewer_window_test SOURCES window_test.cpp scene.h
            DEPS pw::viewer pw::octree pw::gfx pw::server_standalone LABELS gl TIMEOUT 120)
# Under a virtual X server (the plain registration above skips where there is no display). Without
# xvfb-run the test is still registered, and fails saying so (deploy/setup.sh installs xvfb).
find_program(PW_XVFB_RUN xvfb-run)
if(PW_XVFB_RUN)
  add_test(NAME gl_viewer_window_xvfb_test
           COMMAND ${PW_XVFB_RUN} -a -s "-screen 0 1280x1024x24 -noreset" $<TARGET_FILE:gl_viewer_window_test>
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
else()
  add_test(NAME gl_viewer_window_xvfb_test
           COMMAND sh -c "echo 'xvfb-run not found (apt-get install xvfb)'; exit 1")
endif()
set_tests_properties(gl_viewer_window_xvfb_test PROPERTIES LABELS gl TIMEOUT 120
                     SKIP_RETURN_CODE 77 RESOURCE_LOCK xvfb  # one virtual X server at a time
                     ENVIRONMENT "LP_NUM_THREADS=2;PW_REQUIRE_DISPLAY=1")
# Wall tiles with splats wider than a pixel: the grown culling frustum (cpu backend).
pw_add_test(viewer_tile_cull_test SOURCES tile_cull_test.cpp scene.h DEPS pw::viewer pw::octree
            LABELS gl TIMEOUT 120)
# Closed surfaces (adaptive splats), intensity stretch and UTM offsets in every backend.
pw_add_test(gl_viewer_surfaces_test SOURCES surfaces_test.cpp scene.h
            DEPS pw::viewer pw::octree pw::gfx pw::render LABELS gl TIMEOUT 600)
set_tests_properties(gl_viewer_surfaces_test PROPERTIES
  ENVIRONMENT "EGL_PLATFORM=surfaceless;LP_NUM_THREADS=2")
# Paper 001's hybrid rendering (quads + remaining points) against the point render, every backend.
pw_add_test(gl_viewer_hybrid_test SOURCES hybrid_test.cpp scene.h
            DEPS pw::viewer pw::octree pw::gfx pw::prep_planes LABELS gl TIMEOUT 600)
set_tests_properties(gl_viewer_hybrid_test PROPERTIES
  ENVIRONMENT "EGL_PLATFORM=surfaceless;LP_NUM_THREADS=2")
