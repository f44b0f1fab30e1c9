// Internal to pw::render: shows an RGBA8 image (rows bottom-up) in a context's default
// framebuffer through a texture (used by the cpu backend's Display()).
#pragma once

#include <cstdint>
#include <memory>

#include "core/result.h"

namespace pw::gfx {
class Context;
}

namespace pw::render::detail {

class GlDisplay {
 public:
  GlDisplay();
  ~GlDisplay();
  GlDisplay(const GlDisplay&) = delete;
  GlDisplay& operator=(const GlDisplay&) = delete;
  core::Status Show(const uint32_t* rgba_bottom_up, int width, int height, gfx::Context& context);

 private:
  unsigned tex_ = 0, fbo_ = 0;
  int width_ = 0, height_ = 0;
};

// Blits the read framebuffer `fbo` (size w x h, colour attachment `attachment`) into the default
// framebuffer of `context`, scaled to the context's size.
core::Status BlitToDefault(unsigned fbo, unsigned attachment, int w, int h, gfx::Context& context);

}  // namespace pw::render::detail
