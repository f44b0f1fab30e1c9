// The gl-points backend: GL_POINTS from one cached GPU buffer per batch, position, colour and
// splat size (gl_PointSize, fixed or adaptive) computed in the vertex shader by the rules of
// raster.h; the fragment shader discards the corners of round splats and writes the linear depth,
// scaled by a power of two, as gl_FragDepth for a GL_LESS test (the first point drawn wins ties,
// as in cpu and gl-compute); rendering into GlTargets (colour, id, linear depth).
//
// Viewport: GL drops a point whose centre is outside the viewport, so the viewport is the
// framebuffer grown by a margin of N/2 + 1 pixels for N-pixel splats (N > 1; the largest
// adaptive size for batches with a spacing), with a scissor on
// the framebuffer: a splat whose centre lies just outside draws its inside part, as in cpu and
// gl-compute. On a wall tile (FrameParams::canvas_*) the points are projected onto the whole
// canvas (MakeBatchTransform) and the vertex shader subtracts the tile's canvas offset, so the
// viewport never spans more than the tile plus the margin (GL_MAX_VIEWPORT_DIMS limits the tile,
// not the canvas).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <string>
#include <unordered_map>
#include <vector>

#include "gfx/context.h"
#include "render/gl_api.h"
#include "render/gl_backends.h"
#include "render/gl_targets.h"
#include "render/glsl_common.h"
#include "render/gpu_cache.h"
#include "render/quads.h"
#include "render/raster.h"

namespace pw::render::detail {

void SetFrameColorUniforms(unsigned p, const ColorParams& cp) {
  glProgramUniform1i(p, glGetUniformLocation(p, "u_mode"), int(cp.mode));
  glProgramUniform3f(p, glGetUniformLocation(p, "u_light"), cp.light[0], cp.light[1], cp.light[2]);
  glProgramUniform1uiv(p, glGetUniformLocation(p, "u_ramp"), 256, cp.ramp.data());
  glProgramUniform1f(p, glGetUniformLocation(p, "u_ilo"), cp.intensity_low);
  glProgramUniform1f(p, glGetUniformLocation(p, "u_iscale"), cp.intensity_scale);
  glProgramUniform1ui(p, glGetUniformLocation(p, "u_rgb_mul"), cp.rgb16_multiplier);
}

void SetBatchColorUniforms(unsigned p, unsigned flags, const ElevationAB& e) {
  glProgramUniform1ui(p, glGetUniformLocation(p, "u_flags"), flags);
  glProgramUniform1f(p, glGetUniformLocation(p, "u_elev_a"), e.a);
  glProgramUniform1f(p, glGetUniformLocation(p, "u_elev_b"), e.b);
}

namespace {

using Clock = std::chrono::steady_clock;

const char* const kVertexHead = R"(#version 450
layout(location = 0) in vec3 a_pos;
layout(location = 1) in uvec3 a_rgb16;
layout(location = 2) in uint a_rgba8;
layout(location = 3) in float a_intensity;
layout(location = 4) in vec3 a_normal;
uniform vec2 u_size;  // viewport size in pixels
uniform vec2 u_vp;    // the viewport's lower-left corner in (canvas) window coordinates
uniform int u_splat;      // fixed splat side (u_scale == 0)
uniform float u_scale;    // adaptive splats: side = pw_adaptive_splat(u_scale, 1/w, u_max_splat)
uniform int u_max_splat;
flat out uint v_color;
flat out float v_depth;
flat out vec2 v_centre;   // the splat centre in viewport coordinates
flat out int v_n;         // its side
)";
// The point is placed on the pixel grid by the rule of batch.h (the same window position as the
// cpu and gl-compute backends), so that GL's own rounding and sub-pixel snapping cannot move it
// to a neighbouring pixel: the centre of an odd splat is a pixel centre, of an even one a corner.
// Both are exact in float, and so is their offset from the viewport corner.
const char* const kVertexMain = R"(
void main() {
  PwProj q = pw_project(a_pos);
  int n = u_scale > 0.0 ? pw_adaptive_splat(u_scale, q.inv, u_max_splat) : u_splat;
  float cx = (n & 1) != 0 ? floor(q.xw) + 0.5 : floor(q.xw + 0.5);
  float cy = (n & 1) != 0 ? floor(q.yw) + 0.5 : floor(q.yw + 0.5);
  float cz = u_T[0][2] * a_pos.x + u_T[1][2] * a_pos.y + u_T[2][2] * a_pos.z + u_T[3][2];
  float w = uintBitsToFloat(q.depth);
  float vx = cx - u_vp.x, vy = cy - u_vp.y;
  gl_Position = q.keep ? vec4(vx / u_size.x * 2.0 - 1.0, vy / u_size.y * 2.0 - 1.0, cz / w, 1.0)
                       : vec4(0.0, 0.0, 2.0, 1.0);
  gl_PointSize = float(n);
  v_depth = w;
  v_centre = vec2(vx, vy);
  v_n = n;
  v_color = pw_color(a_pos, a_rgb16, a_rgba8, a_intensity, a_normal);
}
)";
const char* const kFragment = R"(#version 450
flat in uint v_color;
flat in float v_depth;
flat in vec2 v_centre;
flat in int v_n;
uniform uint u_id;
uniform int u_round;
uniform float u_margin;  // the viewport starts at (-u_margin, -u_margin) of the framebuffer
uniform float u_depth_scale;  // a power of two: linear depth * scale lies in (0, 1)
layout(location = 0) out vec4 o_color;
layout(location = 1) out uint o_id;
layout(location = 2) out float o_depth;
void main() {
  if (u_round != 0) {
    // Twice the pixel centre's offset from the splat centre: 2i - n + 1 (exact in float).
    int a = int(2.0 * (gl_FragCoord.x + u_margin - v_centre.x));
    int b = int(2.0 * (gl_FragCoord.y + u_margin - v_centre.y));
    if (a * a + b * b > v_n * v_n) discard;
  }
  // The depth test on the linear depth itself (scaled exactly), so that GL orders and ties
  // fragments as cpu and gl-compute do (GL's own z/w collapses nearby depths).
  gl_FragDepth = v_depth * u_depth_scale;
  o_color = unpackUnorm4x8(v_color);
  o_id = u_id;
  o_depth = v_depth;
}
)";

// Quads (batch.h DrawQuad) as two GL triangles each, six vertices per quad: the stored corner,
// the quad's axes A = c1 - c0 and B = c3 - c0, the corner's signs along them, its atlas texel
// coordinates and the quad's texel rectangle. The vertex shader grows and tilts the quad as
// detail::QuadVertices does (crack hiding, in float); the fragment shader looks up the nearest
// texel clamped to the quad's own, cuts out alpha < 128 and writes colour, id and linear depth.
const char* const kQuadVertex = R"(#version 450
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_A;
layout(location = 2) in vec3 a_B;
layout(location = 3) in vec2 a_sign;
layout(location = 4) in vec2 a_uv;
layout(location = 5) in vec4 a_rect;
uniform mat4 u_T;     // window coordinates times w, as the points' transform
uniform vec2 u_size;  // viewport size in pixels
uniform vec2 u_vp;    // the viewport's lower-left corner in (canvas) window coordinates
uniform vec3 u_eye;   // the eye relative to the batch origin
uniform float u_grow;
out vec2 v_uv;
flat out vec4 v_rect;
flat out float v_tpu;
void main() {
  float la = length(a_A), lb = length(a_B);
  vec3 ah = la > 0.0 ? a_A / la : vec3(0.0), bh = lb > 0.0 ? a_B / lb : vec3(0.0);
  float ta = la > 0.0 ? (a_rect.z - a_rect.x) / la : 0.0;
  float tb = lb > 0.0 ? (a_rect.w - a_rect.y) / lb : 0.0;
  vec3 c = a_pos - 0.5 * a_sign.x * a_A - 0.5 * a_sign.y * a_B;  // the centre
  vec3 ha = 0.5 * a_A + u_grow * ah, hb = 0.5 * a_B + u_grow * bh;
  vec3 r = a_sign.x * ha + a_sign.y * hb;
  vec3 n = cross(a_A, a_B);
  float k = 0.0;
  vec3 t = vec3(0.0);
  if (u_grow > 0.0 && length(n) > 0.0) {
    n = normalize(n);
    vec3 e = u_eye - c;
    if (length(e) > 0.0) {
      e = normalize(e);
      if (dot(n, e) < 0.0) n = -n;
      t = e - n * dot(e, n);
      float den = abs(dot(t, ha)) + abs(dot(t, hb));
      if (den > 0.0) k = -u_grow * length(t) / den;
    }
  }
  vec3 p = c + r + n * (k * dot(t, r));
  vec4 q = u_T * vec4(p, 1.0);
  gl_Position = vec4((q.x - u_vp.x * q.w) * 2.0 / u_size.x - q.w,
                     (q.y - u_vp.y * q.w) * 2.0 / u_size.y - q.w, q.z, q.w);
  v_uv = a_uv + vec2(a_sign.x * u_grow * ta, a_sign.y * u_grow * tb);
  v_rect = a_rect;
  v_tpu = ta;
}
)";
const char* const kQuadFragment = R"(#version 450
in vec2 v_uv;
flat in vec4 v_rect;
flat in float v_tpu;   // texels per world unit
uniform float u_focal;  // pixels per unit at depth 1 (projection[1][1] * height / 2)
uniform sampler2D u_atlas;
uniform uint u_id;
uniform float u_depth_scale;
layout(location = 0) out vec4 o_color;
layout(location = 1) out uint o_id;
layout(location = 2) out float o_depth;
void main() {
  // detail::QuadTexel: the nearest texel, else the first opaque of the bilinear 2 x 2 block.
  vec2 lo = v_rect.xy, hi = v_rect.zw - vec2(1.0);
  vec4 c = texelFetch(u_atlas, ivec2(clamp(floor(v_uv), lo, hi)), 0);
  vec2 b = floor(v_uv - vec2(0.5));
  bool minified = (1.0 / gl_FragCoord.w) * v_tpu >= u_focal;
  for (int k = 0; k < 4 && minified && c.a * 255.0 < 127.5; ++k)
    c = texelFetch(u_atlas, ivec2(clamp(b + vec2(float(k & 1), float(k >> 1)), lo, hi)), 0);
  if (c.a * 255.0 < 127.5) discard;
  float w = 1.0 / gl_FragCoord.w;
  gl_FragDepth = w * u_depth_scale;
  o_color = vec4(c.rgb, 1.0);
  o_id = u_id;
  o_depth = w;
}
)";
constexpr int kQuadFloats = 17;  // per vertex: pos 3, A 3, B 3, sign 2, uv 2, rect 4

// 2^-k with 2^k > twice the far plane's depth (of the canvas projection on a wall tile): every
// kept point's linear depth w (<= far) times it lies in (0, 0.5], exactly (a power of two).
float DepthScale(const FrameParams& f) {
  const core::Mat4d& p = HasCanvas(f) ? f.canvas_projection : f.projection;
  const double far = std::fabs(p[10] + 1) > 0 ? p[14] / (p[10] + 1) : 0;
  int k = 1;
  if (std::isfinite(far) && far > 0) k = std::max(1, int(std::ceil(std::log2(far))) + 1);
  return std::ldexp(1.0f, -std::min(k, 120));
}

class GlPointsBackend final : public Backend {
 public:
  explicit GlPointsBackend(const BackendOptions& o) : cache_(o.gpu_cache_bytes) {}
  ~GlPointsBackend() override {
    if (vao_) glDeleteVertexArrays(1, &vao_);
    if (quad_vao_) glDeleteVertexArrays(1, &quad_vao_);
    EvictQuads();
  }

  core::Status Init() {
    PW_TRY(targets_.Init());
    std::string vs = std::string(kVertexHead) + kGlslColor + kGlslProject + kVertexMain;
    PW_TRY_ASSIGN(
        unsigned p,
        BuildProgram({{GL_VERTEX_SHADER, vs}, {GL_FRAGMENT_SHADER, kFragment}}, "gl-points"));
    program_ = Program(p);
    u_T_ = program_.uniform("u_T");
    u_size_ = program_.uniform("u_size");
    u_vp_ = program_.uniform("u_vp");
    u_splat_ = program_.uniform("u_splat");
    u_scale_ = program_.uniform("u_scale");
    u_max_splat_ = program_.uniform("u_max_splat");
    u_round_ = program_.uniform("u_round");
    u_margin_ = program_.uniform("u_margin");
    u_depth_scale_ = program_.uniform("u_depth_scale");
    u_id_ = program_.uniform("u_id");
    glCreateVertexArrays(1, &vao_);
    glVertexArrayAttribFormat(vao_, 0, 3, GL_FLOAT, GL_FALSE, 0);
    glVertexArrayAttribIFormat(vao_, 1, 3, GL_UNSIGNED_SHORT, 0);
    glVertexArrayAttribIFormat(vao_, 2, 1, GL_UNSIGNED_INT, 0);
    glVertexArrayAttribFormat(vao_, 3, 1, GL_FLOAT, GL_FALSE, 0);
    glVertexArrayAttribFormat(vao_, 4, 3, GL_FLOAT, GL_FALSE, 0);
    for (GLuint a = 0; a < 5; ++a) glVertexArrayAttribBinding(vao_, a, a);
    glEnableVertexArrayAttrib(vao_, 0);
    PW_TRY_ASSIGN(unsigned qp, BuildProgram({{GL_VERTEX_SHADER, kQuadVertex},
                                             {GL_FRAGMENT_SHADER, kQuadFragment}},
                                            "gl-points quads"));
    quad_program_ = Program(qp);
    glCreateVertexArrays(1, &quad_vao_);
    const int sizes[6] = {3, 3, 3, 2, 2, 4};
    GLuint off = 0;
    for (GLuint a = 0; a < 6; ++a) {
      glVertexArrayAttribFormat(quad_vao_, a, sizes[a], GL_FLOAT, GL_FALSE, off);
      glVertexArrayAttribBinding(quad_vao_, a, 0);
      glEnableVertexArrayAttrib(quad_vao_, a);
      off += GLuint(sizes[a]) * 4;
    }
    return CheckGl("gl-points setup");
  }

  const char* name() const override { return "gl-points"; }
  std::string description() const override { return "gl-points (GL_POINTS, glPointSize)"; }

  core::Status Begin(const FrameParams& f) override {
    // Canvas window coordinates must keep half a pixel in float (the vertex shader's snapping).
    constexpr int kMaxCanvas = 1 << 22;
    if (HasCanvas(f) && (f.canvas_width > kMaxCanvas || f.canvas_height > kMaxCanvas ||
                         std::abs(f.canvas_x) > kMaxCanvas || std::abs(f.canvas_y) > kMaxCanvas))
      return core::Fail("gl-points: canvas ", std::to_string(f.canvas_width), "x",
                        std::to_string(f.canvas_height), " at tile offset ",
                        std::to_string(f.canvas_x), ",", std::to_string(f.canvas_y), " is beyond ",
                        std::to_string(kMaxCanvas), " pixels");
    PW_TRY(targets_.Resize(f.width, f.height));
    frame_ = f;
    in_frame_ = true;
    start_ = Clock::now();
    counters_ = {};
    cache_.BeginFrame();
    color_ = MakeColorParams(f);
    targets_.Clear(f.settings);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, targets_.fbo());
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
    glDisable(GL_FRAMEBUFFER_SRGB);
    glEnable(GL_PROGRAM_POINT_SIZE);     // the vertex shader sets gl_PointSize (adaptive splats)
    glScissor(0, 0, f.width, f.height);  // the viewport may be larger (SetViewport)
    glEnable(GL_SCISSOR_TEST);
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    glUseProgram(program_.id());
    glBindVertexArray(vao_);
    SetFrameColorUniforms(program_.id(), color_);
    glProgramUniform1i(program_.id(), u_round_,
                       f.settings.splat_shape == SplatShape::kRound ? 1 : 0);
    glProgramUniform1i(program_.id(), u_max_splat_, MaxAdaptiveSplat(f.settings));
    glProgramUniform1f(program_.id(), u_depth_scale_, DepthScale(f));
    margin_ = -1;
    if (auto st = SetViewport(0); !st.ok()) {
      in_frame_ = false;
      glDisable(GL_SCISSOR_TEST);
      return st;
    }
    return CheckGl("gl-points: starting a frame");
  }

  core::Status Draw(const DrawBatch& b) override {
    if (!in_frame_) return core::Fail("gl-points: Draw() outside Begin()/End()");
    PW_TRY(ValidateBatch(b, "gl-points"));
    counters_.batches++;
    counters_.points += b.count;
    if (b.count == 0) return core::Ok();
    PW_TRY_ASSIGN(GpuBatch g, cache_.Acquire(b, counters_));
    BatchTransform t = MakeBatchTransform(frame_, b.origin);
    int splat = SplatSize(b.point_size, frame_.settings.point_size);
    const float scale = b.spacing > 0 ? AdaptiveSplatScale(frame_, b.spacing) : 0.0f;
    const int widest = scale > 0 ? MaxAdaptiveSplat(frame_.settings) : splat;
    PW_TRY(SetViewport(widest == 1 ? 0 : widest / 2 + 1));
    GLuint p = program_.id();
    glProgramUniformMatrix4fv(p, u_T_, 1, GL_FALSE, t.m.data());
    glProgramUniform1i(p, u_splat_, splat);
    glProgramUniform1f(p, u_scale_, scale);
    glProgramUniform1ui(p, u_id_, b.id);
    SetBatchColorUniforms(p, g.flags, MakeElevation(frame_, b.origin));
    glVertexArrayVertexBuffer(vao_, 0, g.buffer, GLintptr(g.off_pos), 12);
    auto attrib = [&](GLuint a, unsigned flag, size_t off, GLsizei stride) {
      if (g.flags & flag) {
        glVertexArrayVertexBuffer(vao_, a, g.buffer, GLintptr(off), stride);
        glEnableVertexArrayAttrib(vao_, a);
      } else {
        glDisableVertexArrayAttrib(vao_, a);
      }
    };
    attrib(1, kHasRgb16, g.off_rgb16, 6);
    attrib(2, kHasRgba8, g.off_rgba8, 4);
    attrib(3, kHasIntensity, g.off_intensity, 4);
    attrib(4, kHasNormal, g.off_normal, 12);
    glDrawArrays(GL_POINTS, 0, GLsizei(b.count));
    return core::Ok();
  }

  core::Status DrawQuads(const QuadBatch& b) override {
    if (!in_frame_) return core::Fail("gl-points: DrawQuads() outside Begin()/End()");
    PW_TRY(ValidateQuads(b, "gl-points"));
    counters_.quads += b.quads.size();
    if (b.quads.empty()) return core::Ok();
    // Vertices (cached by batch id) and the atlas texture (cached by its key).
    auto vb = quad_buffers_.find(b.id);
    if (vb == quad_buffers_.end() || vb->second.quads != b.quads.size()) {
      if (vb != quad_buffers_.end()) glDeleteBuffers(1, &vb->second.buffer);
      std::vector<float> v;
      v.reserve(b.quads.size() * 6 * kQuadFloats);
      static constexpr int kCorner[6] = {0, 1, 2, 0, 2, 3};
      static constexpr float kSign[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
      for (const DrawQuad& q : b.quads) {
        const core::Vec3f &c0 = q.corner[0], &c1 = q.corner[1], &c3 = q.corner[3];
        const float A[3] = {c1.x - c0.x, c1.y - c0.y, c1.z - c0.z};
        const float B[3] = {c3.x - c0.x, c3.y - c0.y, c3.z - c0.z};
        for (int k : kCorner) {
          const core::Vec3f& c = q.corner[size_t(k)];
          const float sa = kSign[k][0], sb = kSign[k][1];
          const float u = float(sa < 0 ? q.tex_min[0] : q.tex_max[0]);
          const float w = float(sb < 0 ? q.tex_min[1] : q.tex_max[1]);
          const float rec[kQuadFloats] = {c.x,
                                          c.y,
                                          c.z,
                                          A[0],
                                          A[1],
                                          A[2],
                                          B[0],
                                          B[1],
                                          B[2],
                                          sa,
                                          sb,
                                          u,
                                          w,
                                          float(q.tex_min[0]),
                                          float(q.tex_min[1]),
                                          float(q.tex_max[0]),
                                          float(q.tex_max[1])};
          v.insert(v.end(), rec, rec + kQuadFloats);
        }
      }
      GLuint buf = 0;
      glCreateBuffers(1, &buf);
      glNamedBufferStorage(buf, GLsizeiptr(v.size() * 4), v.data(), 0);
      vb = quad_buffers_.insert_or_assign(b.id, QuadBuffer{buf, b.quads.size()}).first;
      counters_.uploads++;
      counters_.upload_bytes += v.size() * 4;
    } else {
      counters_.cache_hits++;
    }
    auto tex = atlases_.find(b.atlas.key);
    if (tex == atlases_.end()) {
      GLuint t = 0;
      glCreateTextures(GL_TEXTURE_2D, 1, &t);
      glTextureStorage2D(t, 1, GL_RGBA8, b.atlas.width, b.atlas.height);
      glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
      glTextureSubImage2D(t, 0, 0, 0, b.atlas.width, b.atlas.height, GL_RGBA, GL_UNSIGNED_BYTE,
                          b.atlas.rgba.data());
      glTextureParameteri(t, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTextureParameteri(t, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
      tex = atlases_.emplace(b.atlas.key, t).first;
      counters_.upload_bytes += b.atlas.rgba.size();
    }
    PW_TRY(SetViewport(0));
    const GLuint p = quad_program_.id();
    glUseProgram(p);
    glBindVertexArray(quad_vao_);
    const BatchTransform t = MakeBatchTransform(frame_, b.origin);
    const core::Vec3d eye = frame_.eye - b.origin;
    glProgramUniformMatrix4fv(p, quad_program_.uniform("u_T"), 1, GL_FALSE, t.m.data());
    glProgramUniform3f(p, quad_program_.uniform("u_eye"), float(eye.x), float(eye.y), float(eye.z));
    glProgramUniform1f(p, quad_program_.uniform("u_grow"), float(b.grow));
    glProgramUniform1ui(p, quad_program_.uniform("u_id"), b.id);
    glProgramUniform1f(p, quad_program_.uniform("u_depth_scale"), DepthScale(frame_));
    const bool canvas = HasCanvas(frame_);
    glProgramUniform2f(p, quad_program_.uniform("u_vp"), float(canvas ? frame_.canvas_x : 0),
                       float(canvas ? frame_.canvas_y : 0));
    glProgramUniform2f(p, quad_program_.uniform("u_size"), float(frame_.width),
                       float(frame_.height));
    glProgramUniform1i(p, quad_program_.uniform("u_atlas"), 0);
    const core::Mat4d& P = canvas ? frame_.canvas_projection : frame_.projection;
    glProgramUniform1f(p, quad_program_.uniform("u_focal"),
                       float(P[5] * (canvas ? frame_.canvas_height : frame_.height) / 2));
    glBindTextureUnit(0, tex->second);
    glVertexArrayVertexBuffer(quad_vao_, 0, vb->second.buffer, 0, kQuadFloats * 4);
    glDrawArrays(GL_TRIANGLES, 0, GLsizei(b.quads.size() * 6));
    glUseProgram(program_.id());
    glBindVertexArray(vao_);
    return core::Ok();
  }

  core::Result<FrameCounters> End() override {
    if (!in_frame_) return core::Fail("gl-points: End() without Begin()");
    in_frame_ = false;
    glDisable(GL_SCISSOR_TEST);
    PW_TRY(CheckGl("gl-points: drawing"));
    PW_TRY(targets_.Finish(frame_.settings));
    cache_.EndFrame(counters_);
    has_frame_ = true;
    counters_.draw_ms = std::chrono::duration<double, std::milli>(Clock::now() - start_).count();
    return counters_;
  }

  core::Result<image::Image> ReadColor() override {
    PW_TRY(CheckFrame());
    return targets_.ReadColor();
  }
  core::Result<IdImage> ReadIds() override {
    PW_TRY(CheckFrame());
    return targets_.ReadIds();
  }
  core::Result<image::FloatImage> ReadDepth() override {
    PW_TRY(CheckFrame());
    return targets_.ReadDepth();
  }
  core::Status Display(gfx::Context& context) override {
    PW_TRY(CheckFrame());
    return targets_.Display(context);
  }

  void Evict(uint32_t id) override {
    cache_.Evict(id);
    auto it = quad_buffers_.find(id);
    if (it != quad_buffers_.end()) {
      glDeleteBuffers(1, &it->second.buffer);
      quad_buffers_.erase(it);
    }
  }
  void EvictAll() override {
    cache_.EvictAll();
    EvictQuads();
  }
  void SetCacheBudget(uint64_t bytes) override { cache_.SetBudget(bytes); }
  uint64_t cached_bytes() const override { return cache_.bytes(); }
  bool IsCached(uint32_t id) const override { return cache_.contains(id); }

 private:
  // Quad vertex buffers and atlas textures are kept until Evict/EvictAll (outside the budget).
  struct QuadBuffer {
    GLuint buffer = 0;
    size_t quads = 0;
  };
  void EvictQuads() {
    for (auto& [id, q] : quad_buffers_) glDeleteBuffers(1, &q.buffer);
    quad_buffers_.clear();
    for (auto& [key, t] : atlases_) glDeleteTextures(1, &t);
    atlases_.clear();
  }

  // Viewport of the framebuffer grown by `margin` pixels on every side, and the shader's mapping
  // from (canvas) window coordinates to it.
  core::Status SetViewport(int margin) {
    if (margin == margin_) return core::Ok();
    const int vw = frame_.width + 2 * margin, vh = frame_.height + 2 * margin;
    GLint max_dims[2] = {0, 0};
    glGetIntegerv(GL_MAX_VIEWPORT_DIMS, max_dims);
    if (vw > max_dims[0] || vh > max_dims[1])
      return core::Fail("gl-points: viewport ", std::to_string(vw), "x", std::to_string(vh),
                        " (the ", std::to_string(frame_.width), "x", std::to_string(frame_.height),
                        " framebuffer and a ", std::to_string(margin),
                        "-pixel splat margin) exceeds GL_MAX_VIEWPORT_DIMS ",
                        std::to_string(max_dims[0]), "x", std::to_string(max_dims[1]));
    const bool canvas = HasCanvas(frame_);
    const int x0 = (canvas ? frame_.canvas_x : 0) - margin;
    const int y0 = (canvas ? frame_.canvas_y : 0) - margin;
    glViewport(-margin, -margin, vw, vh);
    glProgramUniform2f(program_.id(), u_vp_, float(x0), float(y0));
    glProgramUniform2f(program_.id(), u_size_, float(vw), float(vh));
    glProgramUniform1f(program_.id(), u_margin_, float(margin));
    margin_ = margin;
    return core::Ok();
  }
  core::Status CheckFrame() const {
    if (!has_frame_) return core::Fail("gl-points: no frame has been rendered yet");
    if (in_frame_) return core::Fail("gl-points: the frame is not finished (call End() first)");
    return core::Ok();
  }

  GpuCache cache_;
  GlTargets targets_;
  Program program_;
  int u_T_ = -1, u_size_ = -1, u_vp_ = -1, u_splat_ = -1, u_id_ = -1, u_scale_ = -1,
      u_max_splat_ = -1, u_round_ = -1, u_margin_ = -1, u_depth_scale_ = -1;
  int margin_ = -1;  // of the current viewport (SetViewport)
  GLuint vao_ = 0;
  Program quad_program_;
  GLuint quad_vao_ = 0;
  std::unordered_map<uint32_t, QuadBuffer> quad_buffers_;
  std::unordered_map<uint64_t, GLuint> atlases_;
  FrameParams frame_;
  ColorParams color_;
  bool in_frame_ = false, has_frame_ = false;
  Clock::time_point start_;
  FrameCounters counters_;
};

}  // namespace

core::Result<std::unique_ptr<Backend>> CreateGlPointsBackend(gfx::Context& ctx,
                                                             const BackendOptions& o) {
  if (GlVersion() < 45)
    return core::Fail("gl-points: needs OpenGL 4.5, the context has ", ctx.info().gl_version);
  auto b = std::make_unique<GlPointsBackend>(o);
  PW_TRY(b->Init());
  return std::unique_ptr<Backend>(std::move(b));
}

}  // namespace pw::render::detail
