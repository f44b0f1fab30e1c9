#include "gfx/context.h"

#include <cstdlib>
#include <cstring>
#include <string>

#define GL_GLEXT_PROTOTYPES 1
#include <GL/gl.h>
#include <GL/glext.h>

#include "gfx/gl_info.h"

namespace pw::gfx {

namespace detail {

void FillGlStrings(ContextInfo& info) {
  auto str = [](GLenum e) {
    const GLubyte* s = glGetString(e);
    return s ? std::string(reinterpret_cast<const char*>(s)) : std::string("?");
  };
  info.gl_vendor = str(GL_VENDOR);
  info.gl_renderer = str(GL_RENDERER);
  info.gl_version = str(GL_VERSION);
}

core::Status CheckGlVersion(int major, int minor, const char* who) {
  GLint ma = 0, mi = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &ma);
  glGetIntegerv(GL_MINOR_VERSION, &mi);
  if (ma * 10 + mi < major * 10 + minor) {
    return core::Fail(who, ": OpenGL ", std::to_string(major), ".", std::to_string(minor),
                      " asked for, the context has ", std::to_string(ma), ".", std::to_string(mi));
  }
  return core::Ok();
}

}  // namespace detail

bool WindowSystemAvailable() {
  const char* d = std::getenv("DISPLAY");
  const char* w = std::getenv("WAYLAND_DISPLAY");
  return (d && *d) || (w && *w);
}

core::Result<std::unique_ptr<Context>> CreateContext(const ContextOptions& options) {
  if (options.backend == "egl") return CreateEglContext(options);
  if (options.backend == "glfw") return CreateGlfwContext(options);
  return core::Fail("gfx: context backend \"", options.backend,
                    "\" is unknown (expected \"egl\" or \"glfw\")");
}

}  // namespace pw::gfx
