# gl tests of pw::gfx and pw::render. They run on Mesa llvmpipe (EGL surfaceless); a test that
# cannot get a GL context skips with the reason.
pw_add_test(gl_render_backend_test
  SOURCES render_backend_test.cpp render_test_util.cpp render_test_util.h
  DEPS pw::render pw::gfx
  LABELS gl TIMEOUT 300)
set_tests_properties(gl_render_backend_test PROPERTIES
  ENVIRONMENT "EGL_PLATFORM=surfaceless;LP_NUM_THREADS=2")

pw_add_test(gl_gfx_context_test
  SOURCES gfx_context_test.cpp
  DEPS pw::render pw::gfx
  LABELS gl TIMEOUT 120)
set_tests_properties(gl_gfx_context_test PROPERTIES
  ENVIRONMENT "EGL_PLATFORM=surfaceless;LP_NUM_THREADS=2")
# The window cases need a display: run the same binary under a virtual X server when available.
find_program(PW_XVFB_RUN xvfb-run)
if(PW_XVFB_RUN)
  add_test(NAME gl_gfx_window_test
           COMMAND ${PW_XVFB_RUN} -a -s "-screen 0 1280x1024x24 -noreset"
                   $<TARGET_FILE:gl_gfx_context_test> --gtest_filter=GlfwContext.*
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  # RESOURCE_LOCK xvfb: `xvfb-run -a` picks its display number racily, so tests that start a
  # virtual X server never run at the same time.
  set_tests_properties(gl_gfx_window_test PROPERTIES LABELS gl TIMEOUT 120 SKIP_RETURN_CODE 77
                       RESOURCE_LOCK xvfb
                       ENVIRONMENT "EGL_PLATFORM=surfaceless;LP_NUM_THREADS=2;PW_REQUIRE_DISPLAY=1")
endif()

# No GL needed (cpu backend), but it belongs with the render tests.
pw_add_test(gl_render_node_batch_test
  SOURCES node_batch_test.cpp
  DEPS pw::render
  LABELS gl TIMEOUT 60)
set_tests_properties(gl_render_node_batch_test PROPERTIES
  ENVIRONMENT "EGL_PLATFORM=surfaceless;LP_NUM_THREADS=2")

# Wall tiles (FrameParams canvas fields) through every backend against one canvas render.
pw_add_test(gl_render_tiles_test
  SOURCES wall_tiles_test.cpp render_test_util.cpp render_test_util.h
  DEPS pw::render pw::gfx pw::wall
  LABELS gl TIMEOUT 300)
set_tests_properties(gl_render_tiles_test PROPERTIES
  ENVIRONMENT "EGL_PLATFORM=surfaceless;LP_NUM_THREADS=2")

# Textured quads (paper 001) on the cpu backend: no GL context needed.
pw_add_test(render_quads_test SOURCES quads_test.cpp DEPS pw::render LABELS unit TIMEOUT 60)

# The cpu backend's fast point path (SIMD kernels, screen-tile bins, threads) against a
# straightforward reference of the pixel rules: no GL context needed.
pw_add_test(render_cpu_raster_test SOURCES cpu_raster_test.cpp DEPS pw::render LABELS unit
            TIMEOUT 120)
