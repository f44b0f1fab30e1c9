#include "render/backend.h"

#include <string>

#include "gfx/context.h"
#include "render/gl_backends.h"

namespace pw::render {

core::Result<std::unique_ptr<Backend>> CreateBackend(std::string_view name, gfx::Context* context,
                                                     const BackendOptions& options) {
  if (name == "cpu") return CreateCpuBackend(options);
  if (name == "gl-points" || name == "gl-compute") {
    if (!context)
      return core::Fail("render: backend ", std::string(name), " needs a GL context (none given)");
    PW_TRY(context->MakeCurrent());
    if (name == "gl-points") return detail::CreateGlPointsBackend(*context, options);
    return detail::CreateGlComputeBackend(*context, options);
  }
  return core::Fail("render: backend \"", std::string(name),
                    "\" is unknown (expected cpu, gl-points or gl-compute)");
}

}  // namespace pw::render
