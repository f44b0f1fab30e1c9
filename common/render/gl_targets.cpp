#include "render/gl_targets.h"

#include <cstring>
#include <string>
#include <vector>

#include "gfx/context.h"
#include "render/gl_api.h"
#include "render/gl_display.h"
#include "render/raster.h"

namespace pw::render::detail {
namespace {

const char* const kEdlShader = R"(#version 430
layout(local_size_x = 16, local_size_y = 16) in;
layout(rgba8, binding = 0) readonly uniform image2D u_in;
layout(r32f, binding = 1) readonly uniform image2D u_depth;
layout(rgba8, binding = 2) writeonly uniform image2D u_out;
uniform ivec2 u_size;
uniform ivec2 u_off[8];
uniform float u_scale;
void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x >= u_size.x || p.y >= u_size.y) return;
  float dp = imageLoad(u_depth, p).r;
  float sum = 0.0;
  for (int k = 0; k < 8; ++k) {
    ivec2 q = p + u_off[k];
    if (q.x < 0 || q.y < 0 || q.x >= u_size.x || q.y >= u_size.y) continue;
    float dn = imageLoad(u_depth, q).r;
    if (dn <= 0.0) continue;
    sum += dp <= 0.0 ? 100.0 : max(0.0, log2(dp) - log2(dn));
  }
  vec4 c = imageLoad(u_in, p);
  if (sum == 0.0) {
    imageStore(u_out, p, c);
    return;
  }
  float shade = exp(-(sum / 8.0) * u_scale);
  // Truncate like the cpu backend (EDL only darkens).
  vec3 v = floor(c.rgb * 255.0 * shade + 0.5) / 255.0;
  imageStore(u_out, p, vec4(v, c.a));
}
)";

}  // namespace

GlTargets::~GlTargets() { Destroy(); }

void GlTargets::Destroy() {
  GLuint tex[] = {color_, ids_, depth_, edl_};
  for (GLuint t : tex)
    if (t) glDeleteTextures(1, &t);
  if (zbuf_) glDeleteRenderbuffers(1, &zbuf_);
  if (fbo_) glDeleteFramebuffers(1, &fbo_);
  if (display_fbo_) glDeleteFramebuffers(1, &display_fbo_);
  color_ = ids_ = depth_ = edl_ = zbuf_ = fbo_ = display_fbo_ = result_ = 0;
  w_ = h_ = 0;
}

core::Status GlTargets::Init() {
  PW_TRY_ASSIGN(unsigned p, BuildProgram({{GL_COMPUTE_SHADER, kEdlShader}}, "eye-dome lighting"));
  edl_program_ = Program(p);
  return core::Ok();
}

core::Status GlTargets::Resize(int w, int h) {
  if (w == w_ && h == h_ && fbo_) return core::Ok();
  GLint max_size = 0;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
  if (w <= 0 || h <= 0 || w > max_size || h > max_size)
    return core::Fail("render: framebuffer size ", std::to_string(w), "x", std::to_string(h),
                      " is outside 1..", std::to_string(max_size));
  Destroy();
  auto make = [&](GLenum fmt) {
    GLuint t = 0;
    glCreateTextures(GL_TEXTURE_2D, 1, &t);
    glTextureStorage2D(t, 1, fmt, w, h);
    glTextureParameteri(t, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTextureParameteri(t, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    return t;
  };
  color_ = make(GL_RGBA8);
  ids_ = make(GL_R32UI);
  depth_ = make(GL_R32F);
  edl_ = make(GL_RGBA8);
  glCreateRenderbuffers(1, &zbuf_);
  glNamedRenderbufferStorage(zbuf_, GL_DEPTH_COMPONENT32F, w, h);
  glCreateFramebuffers(1, &fbo_);
  glNamedFramebufferTexture(fbo_, GL_COLOR_ATTACHMENT0, color_, 0);
  glNamedFramebufferTexture(fbo_, GL_COLOR_ATTACHMENT1, ids_, 0);
  glNamedFramebufferTexture(fbo_, GL_COLOR_ATTACHMENT2, depth_, 0);
  glNamedFramebufferRenderbuffer(fbo_, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, zbuf_);
  const GLenum bufs[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
  glNamedFramebufferDrawBuffers(fbo_, 3, bufs);
  GLenum st = glCheckNamedFramebufferStatus(fbo_, GL_DRAW_FRAMEBUFFER);
  if (st != GL_FRAMEBUFFER_COMPLETE) {
    Destroy();
    return core::Fail("render: framebuffer ", std::to_string(w), "x", std::to_string(h),
                      " is incomplete (status ", std::to_string(st), ")");
  }
  glCreateFramebuffers(1, &display_fbo_);
  w_ = w;
  h_ = h;
  result_ = color_;
  return CheckGl("framebuffer allocation");
}

void GlTargets::Clear(const DrawSettings& s) {
  const uint8_t* bg = s.background.data();
  glClearTexImage(color_, 0, GL_RGBA, GL_UNSIGNED_BYTE, bg);
  const GLuint zero = 0;
  glClearTexImage(ids_, 0, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
  const float fz = 0;
  glClearTexImage(depth_, 0, GL_RED, GL_FLOAT, &fz);
  const float one = 1;
  glClearNamedFramebufferfv(fbo_, GL_DEPTH, 0, &one);
  result_ = color_;
}

core::Status GlTargets::Finish(const DrawSettings& s) {
  result_ = color_;
  if (s.eye_dome_lighting) {
    glMemoryBarrier(GL_ALL_BARRIER_BITS);
    GLuint p = edl_program_.id();
    glUseProgram(p);
    glBindImageTexture(0, color_, 0, GL_FALSE, 0, GL_READ_ONLY, GL_RGBA8);
    glBindImageTexture(1, depth_, 0, GL_FALSE, 0, GL_READ_ONLY, GL_R32F);
    glBindImageTexture(2, edl_, 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA8);
    glProgramUniform2i(p, edl_program_.uniform("u_size"), w_, h_);
    EdlOffsets off = MakeEdlOffsets(s.edl_radius);
    glProgramUniform2iv(p, edl_program_.uniform("u_off"), 8, off.xy.data());
    glProgramUniform1f(p, edl_program_.uniform("u_scale"), 300.0f * s.edl_strength);
    glDispatchCompute(GLuint((w_ + 15) / 16), GLuint((h_ + 15) / 16), 1);
    glMemoryBarrier(GL_ALL_BARRIER_BITS);
    result_ = edl_;
  }
  glFinish();
  return CheckGl("finishing the frame");
}

namespace {
template <class T>
void FlipRows(const std::vector<T>& in, int w, int h, int comps, T* out) {
  size_t row = size_t(w) * size_t(comps);
  for (int y = 0; y < h; ++y)
    std::memcpy(out + size_t(h - 1 - y) * row, in.data() + size_t(y) * row, row * sizeof(T));
}
}  // namespace

core::Result<image::Image> GlTargets::ReadColor() const {
  if (!fbo_) return core::Fail("render: no frame has been rendered yet");
  std::vector<uint8_t> buf(size_t(w_) * size_t(h_) * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glGetTextureImage(result_, 0, GL_RGBA, GL_UNSIGNED_BYTE, GLsizei(buf.size()), buf.data());
  PW_TRY(CheckGl("reading the colour buffer"));
  image::Image img(w_, h_);
  FlipRows(buf, w_, h_, 4, img.rgba.data());
  return img;
}

core::Result<IdImage> GlTargets::ReadIds() const {
  if (!fbo_) return core::Fail("render: no frame has been rendered yet");
  std::vector<uint32_t> buf(size_t(w_) * size_t(h_));
  glGetTextureImage(ids_, 0, GL_RED_INTEGER, GL_UNSIGNED_INT, GLsizei(buf.size() * 4), buf.data());
  PW_TRY(CheckGl("reading the id buffer"));
  IdImage img{w_, h_, std::vector<uint32_t>(buf.size())};
  FlipRows(buf, w_, h_, 1, img.ids.data());
  return img;
}

core::Result<image::FloatImage> GlTargets::ReadDepth() const {
  if (!fbo_) return core::Fail("render: no frame has been rendered yet");
  std::vector<float> buf(size_t(w_) * size_t(h_));
  glGetTextureImage(depth_, 0, GL_RED, GL_FLOAT, GLsizei(buf.size() * 4), buf.data());
  PW_TRY(CheckGl("reading the depth buffer"));
  image::FloatImage img;
  img.width = w_;
  img.height = h_;
  img.channels = 1;
  img.data.resize(buf.size());
  FlipRows(buf, w_, h_, 1, img.data.data());
  return img;
}

core::Status GlTargets::Display(gfx::Context& context) {
  if (!fbo_) return core::Fail("render: no frame has been rendered yet");
  glNamedFramebufferTexture(display_fbo_, GL_COLOR_ATTACHMENT0, result_, 0);
  return BlitToDefault(display_fbo_, GL_COLOR_ATTACHMENT0, w_, h_, context);
}

}  // namespace pw::render::detail
