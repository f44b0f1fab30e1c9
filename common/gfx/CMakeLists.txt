# pw::gfx: the small graphics context interface with EGL (offscreen) and GLFW (window) backends.
# The only module that includes EGL and GLFW headers (docs/architecture-render.md).
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(glfw3 REQUIRED)
pw_add_library(gfx SOURCES context.cpp egl_context.cpp glfw_context.cpp context.h gl_info.h
               DEPS pw::core
               PRIVATE_DEPS OpenGL::OpenGL OpenGL::EGL glfw)
