#include "render/gl_display.h"

#include <cstring>
#include <string>
#include <vector>

#include "gfx/context.h"
#include "render/backend.h"
#include "render/gl_api.h"

namespace pw::render::detail {

GlDisplay::GlDisplay() = default;

GlDisplay::~GlDisplay() {
  if (fbo_) glDeleteFramebuffers(1, &fbo_);
  if (tex_) glDeleteTextures(1, &tex_);
}

core::Status GlDisplay::Show(const uint32_t* rgba, int w, int h, gfx::Context& context) {
  if (!tex_ || w != width_ || h != height_) {
    if (fbo_) glDeleteFramebuffers(1, &fbo_);
    if (tex_) glDeleteTextures(1, &tex_);
    glCreateTextures(GL_TEXTURE_2D, 1, &tex_);
    glTextureStorage2D(tex_, 1, GL_RGBA8, w, h);
    glCreateFramebuffers(1, &fbo_);
    glNamedFramebufferTexture(fbo_, GL_COLOR_ATTACHMENT0, tex_, 0);
    width_ = w;
    height_ = h;
  }
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTextureSubImage2D(tex_, 0, 0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rgba);
  return BlitToDefault(fbo_, GL_COLOR_ATTACHMENT0, w, h, context);
}

core::Status BlitToDefault(unsigned fbo, unsigned attachment, int w, int h, gfx::Context& context) {
  int dw = context.width(), dh = context.height();
  if (dw <= 0 || dh <= 0) return core::Ok();  // minimised window: nothing to show
  glNamedFramebufferReadBuffer(fbo, attachment);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  glBlitNamedFramebuffer(fbo, 0, 0, 0, w, h, 0, 0, dw, dh, GL_COLOR_BUFFER_BIT,
                         (dw == w && dh == h) ? GL_NEAREST : GL_LINEAR);
  GLenum e = glGetError();
  if (e != GL_NO_ERROR)
    return core::Fail("render: display: blit to the window failed (GL error ", std::to_string(e),
                      ")");
  return core::Ok();
}

}  // namespace pw::render::detail

namespace pw::render {

core::Result<image::Image> ReadWindow(gfx::Context& context) {
  if (!context.has_window()) return core::Fail("render: ReadWindow: the context has no window");
  int w = context.width(), h = context.height();
  if (w <= 0 || h <= 0) return core::Fail("render: ReadWindow: the window has no area");
  image::Image img(w, h);
  std::vector<uint8_t> rows(size_t(w) * size_t(h) * 4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  glReadBuffer(GL_BACK);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rows.data());
  GLenum e = glGetError();
  if (e != GL_NO_ERROR)
    return core::Fail("render: ReadWindow: glReadPixels failed (GL error ", std::to_string(e), ")");
  for (int y = 0; y < h; ++y)
    std::memcpy(img.at(0, h - 1 - y), &rows[size_t(y) * size_t(w) * 4], size_t(w) * 4);
  return img;
}

}  // namespace pw::render
