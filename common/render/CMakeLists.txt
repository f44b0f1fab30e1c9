# pw::render: our framebuffer, the draw backends (cpu, gl-points, gl-compute), colour modes and
# eye-dome lighting (docs/architecture-render.md). GL headers are included only here and in gfx.
find_package(OpenGL REQUIRED COMPONENTS OpenGL)
pw_add_library(render
  SOURCES backend.cpp raster.cpp cpu_raster.cpp cpu_backend.cpp gl_display.cpp gl_util.cpp glsl_common.cpp
          gl_targets.cpp gpu_cache.cpp gl_points.cpp gl_compute.cpp quads.cpp
          backend.h batch.h node_batch.h raster.h cpu_raster.h gl_api.h gl_display.h gl_util.h glsl_common.h
          gl_targets.h gpu_cache.h gl_backends.h quads.h
  DEPS pw::core pw::image pw::gfx
  PRIVATE_DEPS pw::raster OpenGL::OpenGL Threads::Threads)
# The pixel and colour rules must round the same in C++ and GLSL: no fused multiply-add.
target_compile_options(pw_render PRIVATE -ffp-contract=off)
