// Internal to pw::render: constructors of the GL backends (context current on this thread).
#pragma once

#include <memory>

#include "core/result.h"
#include "render/backend.h"
#include "render/raster.h"

namespace pw::render::detail {

core::Result<std::unique_ptr<Backend>> CreateGlPointsBackend(gfx::Context& ctx,
                                                             const BackendOptions& o);
core::Result<std::unique_ptr<Backend>> CreateGlComputeBackend(gfx::Context& ctx,
                                                              const BackendOptions& o);

// Frame-level colour uniforms (u_mode, u_light, u_ramp) and per-batch ones (u_flags, u_elev_*).
void SetFrameColorUniforms(unsigned program, const ColorParams& cp);
void SetBatchColorUniforms(unsigned program, unsigned flags, const ElevationAB& e);

}  // namespace pw::render::detail
