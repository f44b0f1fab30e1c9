// Internal to pw::render: shader programs and GL error checks.
#pragma once

#include <string>
#include <vector>

#include "core/result.h"

namespace pw::render::detail {

struct ShaderSource {
  unsigned stage;  // GL_VERTEX_SHADER, GL_FRAGMENT_SHADER, GL_COMPUTE_SHADER
  std::string text;
};
// Compiles and links; the error names `what` and carries the driver's log (first line).
core::Result<unsigned> BuildProgram(const std::vector<ShaderSource>& stages, const char* what);
// GL_NO_ERROR or a failure naming `what` and the error code.
core::Status CheckGl(const char* what);
bool HasGlExtension(const char* name);
// GL version of the current context as major * 10 + minor (45 for 4.5).
int GlVersion();

// RAII for a program name.
class Program {
 public:
  Program() = default;
  explicit Program(unsigned id) : id_(id) {}
  Program(Program&& o) noexcept : id_(o.id_) { o.id_ = 0; }
  Program& operator=(Program&& o) noexcept;
  ~Program();
  unsigned id() const { return id_; }
  int uniform(const char* name) const;

 private:
  unsigned id_ = 0;
};

}  // namespace pw::render::detail
