// The gl-compute backend: a compute-shader point rasteriser (Schuetz et al. 2021). Draw()
// uploads (or finds) the batch's buffer and records it; End() runs the passes over all recorded
// batches, so that the result follows the frame-wide rule "nearest wins, then first drawn":
//   64-bit atomics (GL_NV_shader_atomic_int64):
//     pass A: atomicMin(key[pixel], depth << 32 | draw index)
//     pass C: the point whose draw index is in key[pixel] writes colour, id and depth
//   32-bit only (Mesa llvmpipe):
//     pass 1: atomicMin(depth[pixel], depth bits)
//     pass 2: where depth[pixel] equals the point's depth: atomicMin(index[pixel], draw index)
//     pass 3: the point whose draw index is in index[pixel] writes colour, id and depth
// Dispatches are split at 65535 work groups. On a wall tile (FrameParams::canvas_*) the points
// are projected onto the whole canvas and the framebuffer keeps its part, with the cpu backend's
// arithmetic, so that stitched tiles equal one render of the canvas bit for bit.
#include <algorithm>
#include <chrono>
#include <string>
#include <thread>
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
namespace {

using Clock = std::chrono::steady_clock;
constexpr int kGroup = 128;

// PASS: 1, 2, 3 (32-bit) or 4 (64-bit key), 5 (64-bit resolve).
std::string ComputeSource(int pass) {
  std::string s = "#version 450\n";
  if (pass >= 4)
    s += "#extension GL_ARB_gpu_shader_int64 : require\n"
         "#extension GL_NV_shader_atomic_int64 : require\n";
  s += "#define PASS " + std::to_string(pass) + "\n";
  s += R"(
layout(local_size_x = 128) in;
layout(std430, binding = 0) readonly buffer Pos { float pos[]; };
layout(std430, binding = 1) readonly buffer C16 { uint c16[]; };
layout(std430, binding = 2) readonly buffer C8 { uint c8[]; };
layout(std430, binding = 3) readonly buffer Inten { float inten[]; };
layout(std430, binding = 4) readonly buffer Nrm { float nrm[]; };
#if PASS >= 4
layout(std430, binding = 5) buffer Key { uint64_t fb_key[]; };
#else
layout(std430, binding = 5) buffer Depth { uint fb_depth[]; };
layout(std430, binding = 6) buffer Index { uint fb_index[]; };
#endif
layout(rgba8, binding = 0) writeonly uniform image2D o_color;
layout(r32ui, binding = 1) writeonly uniform uimage2D o_id;
layout(r32f, binding = 2) writeonly uniform image2D o_depth;
uniform uint u_first;
uniform uint u_count;
uniform uint u_base;
uniform int u_splat;
uniform float u_scale;
uniform int u_max_splat;
uniform int u_round;
uniform ivec2 u_size;
uniform ivec2 u_origin;
uniform uint u_id;
)";
  s += kGlslColor;
  s += kGlslProject;
  s += R"(
uint c16_at(uint byte_off) {
  uint w = c16[byte_off >> 2u];
  return (w >> ((byte_off & 2u) * 8u)) & 0xFFFFu;
}
void write_point(uint i, ivec2 px, uint depth) {
  vec3 p = vec3(pos[3u * i], pos[3u * i + 1u], pos[3u * i + 2u]);
  uvec3 rgb16 = uvec3(0u);
  if ((u_flags & 1u) != 0u) rgb16 = uvec3(c16_at(6u * i), c16_at(6u * i + 2u), c16_at(6u * i + 4u));
  uint rgba8 = (u_flags & 2u) != 0u ? c8[i] : 0u;
  float it = (u_flags & 4u) != 0u ? inten[i] : 0.0;
  vec3 n = (u_flags & 8u) != 0u ? vec3(nrm[3u * i], nrm[3u * i + 1u], nrm[3u * i + 2u]) : vec3(0.0);
  uint c = pw_color(p, rgb16, rgba8, it, n);
  imageStore(o_color, px, unpackUnorm4x8(c));
  imageStore(o_id, px, uvec4(u_id));
  imageStore(o_depth, px, vec4(uintBitsToFloat(depth)));
}
void visit(uint i, uint gidx, ivec2 px, uint depth) {
  uint pix = uint(px.y) * uint(u_size.x) + uint(px.x);
#if PASS == 1
  atomicMin(fb_depth[pix], depth);
#elif PASS == 2
  if (fb_depth[pix] == depth) atomicMin(fb_index[pix], gidx);
#elif PASS == 3
  if (fb_index[pix] == gidx) write_point(i, px, depth);
#elif PASS == 4
  atomicMin(fb_key[pix], (uint64_t(depth) << 32) | uint64_t(gidx));
#else
  if (uint(fb_key[pix] & 0xFFFFFFFFul) == gidx) write_point(i, px, depth);
#endif
}
void main() {
  uint i = u_first + gl_GlobalInvocationID.x;
  if (i >= u_count) return;
  vec3 p = vec3(pos[3u * i], pos[3u * i + 1u], pos[3u * i + 2u]);
  PwProj q = pw_project(p);
  if (!q.keep) return;
  uint gidx = u_base + i;
  // u_origin: the framebuffer's window pixel offset in the canvas ((0, 0) without a canvas); the
  // window coordinates are the canvas's, as in the cpu backend's RasterRange.
  float fx0 = float(u_origin.x), fy0 = float(u_origin.y);
  float fw = float(u_origin.x + u_size.x), fh = float(u_origin.y + u_size.y);
  if (u_splat == 1 && u_scale == 0.0) {
    if (!(q.xw >= fx0 && q.xw < fw && q.yw >= fy0 && q.yw < fh)) return;
    visit(i, gidx, ivec2(int(q.xw) - u_origin.x, int(q.yw) - u_origin.y), q.depth);
    return;
  }
  int n = u_scale > 0.0 ? pw_adaptive_splat(u_scale, q.inv, u_max_splat) : u_splat;
  float fn = float(n);
  precise float xlo = fx0 - fn, xhi = fw + fn, ylo = fy0 - fn, yhi = fh + fn;
  if (!(q.xw > xlo && q.xw < xhi && q.yw > ylo && q.yw < yhi)) return;
  int x0 = pw_splat_start(q.xw, n) - u_origin.x;
  int y0 = pw_splat_start(q.yw, n) - u_origin.y;
  int xa = max(x0, 0), xb = min(x0 + n, u_size.x);
  int ya = max(y0, 0), yb = min(y0 + n, u_size.y);
  for (int y = ya; y < yb; ++y)
    for (int x = xa; x < xb; ++x)
      if (u_round == 0 || pw_round_covers(x - x0, y - y0, n)) visit(i, gidx, ivec2(x, y), q.depth);
}
)";
  return s;
}

// The quads, rasterised on the CPU (quads.h), merged into the point frame: per pixel three uints
// (depth bits, 0xFFFFFFFF where no quad; colour; id); a quad replaces a point only when nearer.
const char* const kQuadMerge = R"(#version 450
layout(local_size_x = 8, local_size_y = 8) in;
layout(std430, binding = 7) readonly buffer Quads { uint q[]; };
layout(rgba8, binding = 0) writeonly uniform image2D o_color;
layout(r32ui, binding = 1) writeonly uniform uimage2D o_id;
layout(r32f, binding = 2) uniform image2D o_depth;
uniform ivec2 u_size;
void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= u_size.x || px.y >= u_size.y) return;
  uint i = 3u * (uint(px.y) * uint(u_size.x) + uint(px.x));
  uint d = q[i];
  if (d == 0xFFFFFFFFu) return;
  float qd = uintBitsToFloat(d);
  float pd = imageLoad(o_depth, px).r;
  if (pd > 0.0 && !(qd < pd)) return;
  imageStore(o_color, px, unpackUnorm4x8(q[i + 1u]));
  imageStore(o_id, px, uvec4(q[i + 2u]));
  imageStore(o_depth, px, vec4(qd));
}
)";

struct Record {
  GpuBatch gpu;
  BatchTransform transform;
  ElevationAB elevation;
  int splat = 1;
  float scale = 0;  // adaptive splats (raster.h AdaptiveSplatSize)
  uint32_t id = 0;
  uint32_t count = 0;
  uint32_t base = 0;
};

struct PassProgram {
  Program prog;
  int u_first = -1, u_count = -1, u_base = -1, u_splat = -1, u_size = -1, u_origin = -1, u_id = -1,
      u_T = -1, u_scale = -1, u_max_splat = -1, u_round = -1;
  int u_flags = -1, u_elev_a = -1, u_elev_b = -1;
};

class GlComputeBackend final : public Backend {
 public:
  explicit GlComputeBackend(const BackendOptions& o) : options_(o), cache_(o.gpu_cache_bytes) {}
  ~GlComputeBackend() override {
    if (fb_a_) glDeleteBuffers(1, &fb_a_);
    if (fb_b_) glDeleteBuffers(1, &fb_b_);
    if (quad_buf_) glDeleteBuffers(1, &quad_buf_);
  }

  core::Status Init() {
    PW_TRY(targets_.Init());
    {
      PW_TRY_ASSIGN(unsigned mp,
                    BuildProgram({{GL_COMPUTE_SHADER, kQuadMerge}}, "gl-compute quad merge"));
      merge_ = Program(mp);
      u_merge_size_ = merge_.uniform("u_size");
    }
    GLint max_x = 0;
    glGetIntegeri_v(GL_MAX_COMPUTE_WORK_GROUP_COUNT, 0, &max_x);
    max_groups_ = std::clamp(options_.max_dispatch_groups, 1, std::max(1, int(max_x)));
    int64_ = options_.allow_int64_atomics && HasGlExtension("GL_NV_shader_atomic_int64") &&
             (HasGlExtension("GL_ARB_gpu_shader_int64") || HasGlExtension("GL_NV_gpu_shader5"));
    std::vector<int> passes = int64_ ? std::vector<int>{4, 5} : std::vector<int>{1, 2, 3};
    for (int pass : passes) {
      auto r = BuildProgram({{GL_COMPUTE_SHADER, ComputeSource(pass)}}, "gl-compute");
      if (!r.ok() && int64_) {  // an extension that does not compile: take the 32-bit passes
        note_ = " (64-bit atomics advertised but unusable: " + r.error().message + ")";
        int64_ = false;
        passes_.clear();
        return Init32();
      }
      if (!r.ok()) return r.error();
      passes_.push_back(MakePass(r.value()));
    }
    return CheckGl("gl-compute setup");
  }

  const char* name() const override { return "gl-compute"; }
  std::string description() const override {
    return std::string("gl-compute (") +
           (int64_ ? "one 64-bit atomicMin pass + resolve"
                   : "32-bit depth, index and colour passes") +
           ")" + note_;
  }

  core::Status Begin(const FrameParams& f) override {
    PW_TRY(targets_.Resize(f.width, f.height));
    size_t px = size_t(f.width) * size_t(f.height);
    if (px != fb_pixels_) {
      if (fb_a_) glDeleteBuffers(1, &fb_a_);
      if (fb_b_) glDeleteBuffers(1, &fb_b_);
      fb_a_ = fb_b_ = 0;
      glCreateBuffers(1, &fb_a_);
      glNamedBufferStorage(fb_a_, GLsizeiptr(px * (int64_ ? 8 : 4)), nullptr,
                           GL_DYNAMIC_STORAGE_BIT);
      if (!int64_) {
        glCreateBuffers(1, &fb_b_);
        glNamedBufferStorage(fb_b_, GLsizeiptr(px * 4), nullptr, GL_DYNAMIC_STORAGE_BIT);
      }
      fb_pixels_ = px;
      PW_TRY(CheckGl("gl-compute: allocating the framebuffer buffers"));
    }
    frame_ = f;
    in_frame_ = true;
    start_ = Clock::now();
    counters_ = {};
    records_.clear();
    total_ = 0;
    cache_.BeginFrame();
    color_ = MakeColorParams(f);
    quads_.Begin(f);
    return core::Ok();
  }

  core::Status DrawQuads(const QuadBatch& b) override {
    if (!in_frame_) return core::Fail("gl-compute: DrawQuads() outside Begin()/End()");
    PW_TRY(ValidateQuads(b, "gl-compute"));
    if (quads_.quads() + b.quads.size() > 0xFFFFFFFFull)
      return core::Fail("gl-compute: quad batch ", std::to_string(b.id),
                        ": the frame would hold more than 4294967295 quads");
    counters_.quads += b.quads.size();
    quads_.Add(b);
    return core::Ok();
  }

  core::Status Draw(const DrawBatch& b) override {
    if (!in_frame_) return core::Fail("gl-compute: Draw() outside Begin()/End()");
    PW_TRY(ValidateBatch(b, "gl-compute"));
    if (total_ + b.count > 0xFFFFFFFFull)
      return core::Fail("gl-compute: batch ", std::to_string(b.id),
                        ": the frame would hold more than 4294967295 points");
    counters_.batches++;
    counters_.points += b.count;
    if (b.count == 0) return core::Ok();
    PW_TRY_ASSIGN(GpuBatch g, cache_.Acquire(b, counters_));
    Record r;
    r.gpu = g;
    r.transform = MakeBatchTransform(frame_, b.origin);
    r.elevation = MakeElevation(frame_, b.origin);
    r.splat = SplatSize(b.point_size, frame_.settings.point_size);
    if (b.spacing > 0) r.scale = AdaptiveSplatScale(frame_, b.spacing);
    r.id = b.id;
    r.count = uint32_t(b.count);
    r.base = uint32_t(total_);
    total_ += b.count;
    records_.push_back(r);
    return core::Ok();
  }

  core::Result<FrameCounters> End() override {
    if (!in_frame_) return core::Fail("gl-compute: End() without Begin()");
    in_frame_ = false;
    targets_.Clear(frame_.settings);
    const GLuint ones[2] = {0xFFFFFFFFu, 0xFFFFFFFFu};
    if (int64_) {
      glClearNamedBufferData(fb_a_, GL_RG32UI, GL_RG_INTEGER, GL_UNSIGNED_INT, ones);
    } else {
      glClearNamedBufferData(fb_a_, GL_R32UI, GL_RED_INTEGER, GL_UNSIGNED_INT, ones);
      glClearNamedBufferData(fb_b_, GL_R32UI, GL_RED_INTEGER, GL_UNSIGNED_INT, ones);
    }
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 5, fb_a_);
    if (!int64_) glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 6, fb_b_);
    glBindImageTexture(0, targets_.color(), 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA8);
    glBindImageTexture(1, targets_.ids(), 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_R32UI);
    glBindImageTexture(2, targets_.depth(), 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_R32F);
    for (size_t k = 0; k < passes_.size(); ++k) {
      const PassProgram& pp = passes_[k];
      GLuint p = pp.prog.id();
      glUseProgram(p);
      glProgramUniform2i(p, pp.u_size, frame_.width, frame_.height);
      const bool canvas = HasCanvas(frame_);
      glProgramUniform2i(p, pp.u_origin, canvas ? frame_.canvas_x : 0,
                         canvas ? frame_.canvas_y : 0);
      glProgramUniform1i(p, pp.u_max_splat, MaxAdaptiveSplat(frame_.settings));
      glProgramUniform1i(p, pp.u_round, frame_.settings.splat_shape == SplatShape::kRound ? 1 : 0);
      bool colour_pass = k + 1 == passes_.size();
      if (colour_pass) SetFrameColorUniforms(p, color_);
      glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
      for (const Record& r : records_) {
        const GpuBatch& g = r.gpu;
        glBindBufferRange(GL_SHADER_STORAGE_BUFFER, 0, g.buffer, GLintptr(g.off_pos),
                          GLsizeiptr(g.size_pos));
        if (colour_pass) {
          auto bind = [&](GLuint slot, unsigned flag, size_t off, size_t size) {
            if (g.flags & flag)
              glBindBufferRange(GL_SHADER_STORAGE_BUFFER, slot, g.buffer, GLintptr(off),
                                GLsizeiptr(size));
            else  // any buffer: the shader does not read it without the flag
              glBindBufferRange(GL_SHADER_STORAGE_BUFFER, slot, g.buffer, GLintptr(g.off_pos),
                                GLsizeiptr(g.size_pos));
          };
          bind(1, kHasRgb16, g.off_rgb16, g.size_rgb16);
          bind(2, kHasRgba8, g.off_rgba8, g.size_rgba8);
          bind(3, kHasIntensity, g.off_intensity, g.size_intensity);
          bind(4, kHasNormal, g.off_normal, g.size_normal);
          glProgramUniform1ui(p, pp.u_flags, g.flags);
          glProgramUniform1f(p, pp.u_elev_a, r.elevation.a);
          glProgramUniform1f(p, pp.u_elev_b, r.elevation.b);
          glProgramUniform1ui(p, pp.u_id, r.id);
        }
        glProgramUniformMatrix4fv(p, pp.u_T, 1, GL_FALSE, r.transform.m.data());
        glProgramUniform1ui(p, pp.u_count, r.count);
        glProgramUniform1ui(p, pp.u_base, r.base);
        glProgramUniform1i(p, pp.u_splat, r.splat);
        glProgramUniform1f(p, pp.u_scale, r.scale);
        const uint64_t per_dispatch = uint64_t(max_groups_) * kGroup;
        for (uint64_t first = 0; first < r.count; first += per_dispatch) {
          uint64_t n = std::min<uint64_t>(r.count - first, per_dispatch);
          glProgramUniform1ui(p, pp.u_first, uint32_t(first));
          glDispatchCompute(GLuint((n + kGroup - 1) / kGroup), 1, 1);
        }
      }
    }
    PW_TRY(CheckGl("gl-compute: dispatching"));
    if (!quads_.empty()) PW_TRY(MergeQuads());
    PW_TRY(targets_.Finish(frame_.settings));
    records_.clear();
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

  void Evict(uint32_t id) override { cache_.Evict(id); }
  void EvictAll() override { cache_.EvictAll(); }
  void SetCacheBudget(uint64_t bytes) override { cache_.SetBudget(bytes); }
  uint64_t cached_bytes() const override { return cache_.bytes(); }
  bool IsCached(uint32_t id) const override { return cache_.contains(id); }

 private:
  core::Status MergeQuads() {
    quads_.Run(int(std::max(1u, std::thread::hardware_concurrency())));
    const size_t px = size_t(frame_.width) * size_t(frame_.height);
    const auto& k = quads_.keys();
    const auto& c = quads_.colors();
    const auto& id = quads_.ids();
    quad_host_.resize(3 * px);
    for (size_t p = 0; p < px; ++p) {
      quad_host_[3 * p] = k[p] == kNoQuad ? 0xFFFFFFFFu : uint32_t(k[p] >> 32);
      quad_host_[3 * p + 1] = c[p];
      quad_host_[3 * p + 2] = id[p];
    }
    if (quad_pixels_ != px) {
      if (quad_buf_) glDeleteBuffers(1, &quad_buf_);
      glCreateBuffers(1, &quad_buf_);
      glNamedBufferStorage(quad_buf_, GLsizeiptr(px * 12), nullptr, GL_DYNAMIC_STORAGE_BIT);
      quad_pixels_ = px;
    }
    glNamedBufferSubData(quad_buf_, 0, GLsizeiptr(px * 12), quad_host_.data());
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 7, quad_buf_);
    glBindImageTexture(2, targets_.depth(), 0, GL_FALSE, 0, GL_READ_WRITE, GL_R32F);
    glUseProgram(merge_.id());
    glProgramUniform2i(merge_.id(), u_merge_size_, frame_.width, frame_.height);
    glDispatchCompute(GLuint((frame_.width + 7) / 8), GLuint((frame_.height + 7) / 8), 1);
    glMemoryBarrier(GL_ALL_BARRIER_BITS);
    return CheckGl("gl-compute: merging the quads");
  }

  core::Status Init32() {
    for (int pass : {1, 2, 3}) {
      PW_TRY_ASSIGN(unsigned p,
                    BuildProgram({{GL_COMPUTE_SHADER, ComputeSource(pass)}}, "gl-compute"));
      passes_.push_back(MakePass(p));
    }
    return CheckGl("gl-compute setup");
  }
  static PassProgram MakePass(unsigned id) {
    PassProgram pp;
    pp.prog = Program(id);
    pp.u_first = pp.prog.uniform("u_first");
    pp.u_count = pp.prog.uniform("u_count");
    pp.u_base = pp.prog.uniform("u_base");
    pp.u_splat = pp.prog.uniform("u_splat");
    pp.u_scale = pp.prog.uniform("u_scale");
    pp.u_max_splat = pp.prog.uniform("u_max_splat");
    pp.u_round = pp.prog.uniform("u_round");
    pp.u_size = pp.prog.uniform("u_size");
    pp.u_origin = pp.prog.uniform("u_origin");
    pp.u_id = pp.prog.uniform("u_id");
    pp.u_T = pp.prog.uniform("u_T");
    pp.u_flags = pp.prog.uniform("u_flags");
    pp.u_elev_a = pp.prog.uniform("u_elev_a");
    pp.u_elev_b = pp.prog.uniform("u_elev_b");
    return pp;
  }
  core::Status CheckFrame() const {
    if (!has_frame_) return core::Fail("gl-compute: no frame has been rendered yet");
    if (in_frame_) return core::Fail("gl-compute: the frame is not finished (call End() first)");
    return core::Ok();
  }

  BackendOptions options_;
  GpuCache cache_;
  GlTargets targets_;
  std::vector<PassProgram> passes_;
  bool int64_ = false;
  std::string note_;
  GLuint fb_a_ = 0, fb_b_ = 0;
  QuadRasterizer quads_;
  Program merge_;
  int u_merge_size_ = -1;
  GLuint quad_buf_ = 0;
  size_t quad_pixels_ = 0;
  std::vector<uint32_t> quad_host_;
  size_t fb_pixels_ = 0;
  int max_groups_ = 65535;
  FrameParams frame_;
  ColorParams color_;
  std::vector<Record> records_;
  uint64_t total_ = 0;
  bool in_frame_ = false, has_frame_ = false;
  Clock::time_point start_;
  FrameCounters counters_;
};

}  // namespace

core::Result<std::unique_ptr<Backend>> CreateGlComputeBackend(gfx::Context& ctx,
                                                              const BackendOptions& o) {
  if (GlVersion() < 45)
    return core::Fail(
        "gl-compute: needs OpenGL 4.5 (compute shaders and direct state access), "
        "the context has ",
        ctx.info().gl_version);
  auto b = std::make_unique<GlComputeBackend>(o);
  PW_TRY(b->Init());
  return std::unique_ptr<Backend>(std::move(b));
}

}  // namespace pw::render::detail
