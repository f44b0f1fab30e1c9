#include "render/backend.h"

#include <string>

namespace pw::render {

core::Result<std::unique_ptr<Backend>> CreateBackend(std::string_view name, gfx::Context* context,
                                                     const BackendOptions& options) {
  if (name == "cpu") return CreateCpuBackend(options);
  return core::Fail("render: backend \"", std::string(name),
                    "\" is unknown (expected cpu, gl-points or gl-compute)");
}

}  // namespace pw::render
