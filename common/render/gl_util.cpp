#include "render/gl_util.h"

#include <cstring>

#include "render/gl_api.h"

namespace pw::render::detail {

namespace {
std::string FirstLines(std::string log) {
  for (char& c : log)
    if (c == '\n' || c == '\r') c = ' ';
  if (log.size() > 600) log.resize(600);
  while (!log.empty() && (log.back() == ' ' || log.back() == '\0')) log.pop_back();
  return log;
}
}  // namespace

core::Result<unsigned> BuildProgram(const std::vector<ShaderSource>& stages, const char* what) {
  GLuint prog = glCreateProgram();
  std::vector<GLuint> shaders;
  auto cleanup = [&]() {
    for (GLuint s : shaders) glDeleteShader(s);
  };
  for (const ShaderSource& st : stages) {
    GLuint s = glCreateShader(st.stage);
    shaders.push_back(s);
    const char* src = st.text.c_str();
    glShaderSource(s, 1, &src, nullptr);
    glCompileShader(s);
    GLint ok = 0;
    glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
      GLint n = 0;
      glGetShaderiv(s, GL_INFO_LOG_LENGTH, &n);
      std::string log(size_t(std::max(n, 1)), '\0');
      glGetShaderInfoLog(s, n, nullptr, log.data());
      cleanup();
      glDeleteProgram(prog);
      return core::Fail("render: ", what, ": shader does not compile: ", FirstLines(log));
    }
    glAttachShader(prog, s);
  }
  glLinkProgram(prog);
  cleanup();
  GLint ok = 0;
  glGetProgramiv(prog, GL_LINK_STATUS, &ok);
  if (!ok) {
    GLint n = 0;
    glGetProgramiv(prog, GL_INFO_LOG_LENGTH, &n);
    std::string log(size_t(std::max(n, 1)), '\0');
    glGetProgramInfoLog(prog, n, nullptr, log.data());
    glDeleteProgram(prog);
    return core::Fail("render: ", what, ": program does not link: ", FirstLines(log));
  }
  return unsigned(prog);
}

core::Status CheckGl(const char* what) {
  GLenum e = glGetError();
  if (e == GL_NO_ERROR) return core::Ok();
  std::string name;
  switch (e) {
    case GL_INVALID_ENUM:
      name = "GL_INVALID_ENUM";
      break;
    case GL_INVALID_VALUE:
      name = "GL_INVALID_VALUE";
      break;
    case GL_INVALID_OPERATION:
      name = "GL_INVALID_OPERATION";
      break;
    case GL_OUT_OF_MEMORY:
      name = "GL_OUT_OF_MEMORY";
      break;
    case GL_INVALID_FRAMEBUFFER_OPERATION:
      name = "GL_INVALID_FRAMEBUFFER_OPERATION";
      break;
    default:
      name = "GL error " + std::to_string(e);
  }
  while (glGetError() != GL_NO_ERROR) {
  }
  return core::Fail("render: ", what, ": ", name);
}

bool HasGlExtension(const char* name) {
  GLint n = 0;
  glGetIntegerv(GL_NUM_EXTENSIONS, &n);
  for (GLint i = 0; i < n; ++i) {
    const char* e = reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, GLuint(i)));
    if (e && std::strcmp(e, name) == 0) return true;
  }
  return false;
}

int GlVersion() {
  GLint ma = 0, mi = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &ma);
  glGetIntegerv(GL_MINOR_VERSION, &mi);
  return ma * 10 + mi;
}

Program& Program::operator=(Program&& o) noexcept {
  if (this != &o) {
    if (id_) glDeleteProgram(id_);
    id_ = o.id_;
    o.id_ = 0;
  }
  return *this;
}

Program::~Program() {
  if (id_) glDeleteProgram(id_);
}

int Program::uniform(const char* name) const { return glGetUniformLocation(id_, name); }

}  // namespace pw::render::detail
