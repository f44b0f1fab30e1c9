// Internal to pw::gfx: reads GL_VENDOR/RENDERER/VERSION of the current context.
#pragma once

#include "gfx/context.h"

namespace pw::gfx::detail {

void FillGlStrings(ContextInfo& info);
// Checks that the current context is at least major.minor; error names what was found.
core::Status CheckGlVersion(int major, int minor, const char* who);

}  // namespace pw::gfx::detail
