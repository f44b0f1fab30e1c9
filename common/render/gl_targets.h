// Internal to pw::render: our own GL framebuffer, shared by the GL backends. Textures: colour
// RGBA8, batch id R32UI, linear depth R32F (0 = background), the eye-dome-lighting output RGBA8,
// and a DEPTH_COMPONENT32F renderbuffer for gl-points' depth test. Readback flips rows to top-down.
#pragma once

#include <cstdint>

#include "core/result.h"
#include "image/image.h"
#include "render/batch.h"
#include "render/gl_util.h"

namespace pw::gfx {
class Context;
}

namespace pw::render::detail {

class GlTargets {
 public:
  GlTargets() = default;
  ~GlTargets();
  GlTargets(const GlTargets&) = delete;
  GlTargets& operator=(const GlTargets&) = delete;

  core::Status Init();  // compiles the EDL program (context current)
  core::Status Resize(int w, int h);
  // Clears colour to the background, id and depth to 0 (and the depth renderbuffer to 1).
  void Clear(const DrawSettings& s);
  // Runs EDL when asked (colour -> edl texture) and selects the result for readback/display.
  core::Status Finish(const DrawSettings& s);

  core::Result<image::Image> ReadColor() const;
  core::Result<IdImage> ReadIds() const;
  core::Result<image::FloatImage> ReadDepth() const;
  core::Status Display(gfx::Context& context);

  unsigned fbo() const { return fbo_; }  // colour, id, depth (attachments 0, 1, 2) + depth test
  unsigned color() const { return color_; }
  unsigned ids() const { return ids_; }
  unsigned depth() const { return depth_; }
  int width() const { return w_; }
  int height() const { return h_; }

 private:
  void Destroy();
  int w_ = 0, h_ = 0;
  unsigned fbo_ = 0, color_ = 0, ids_ = 0, depth_ = 0, edl_ = 0, zbuf_ = 0, display_fbo_ = 0;
  unsigned result_ = 0;  // color_ or edl_
  Program edl_program_;
};

}  // namespace pw::render::detail
