// The draw backends behind one interface (docs/architecture.md design decision 7,
// docs/architecture-render.md):
//   "cpu"        multi-threaded software rasteriser (no GL needed to render; a context is used
//                only by Display()); each thread draws a share of the points into its own
//                64-bit (depth << 32 | draw index) buffer, the buffers are merged by minimum, and
//                colours are resolved per pixel.
//   "gl-points"  GL_POINTS from one GPU buffer per batch, shaders, glPointSize (the reference).
//   "gl-compute" GL 4.3 compute rasteriser: with 64-bit atomics (GL_NV_shader_atomic_int64) one
//                atomicMin of (depth << 32 | draw index) then a colour pass; without them (Mesa
//                llvmpipe) atomicMin on 32-bit depth, then atomicMin of the draw index where the
//                depth matches, then the colour pass where the index matches.
// All write the same framebuffer: colour RGBA8, linear depth, and the per-pixel batch id.
//
// Use: Begin(frame); Draw(batch)...; End() (waits until the frame is complete); then
// ReadColor/ReadIds/ReadDepth, or Display() into a window. GL backends (and cpu's Display) must
// be called on the thread where their context is current.
//
// GPU buffer cache (GL backends): buffers are keyed by DrawBatch::id. A batch is uploaded when
// its id is not resident, or is resident with fewer points or other attributes than asked for
// (an upload takes every point the spans hold, so a later, longer prefix needs none). The caller
// (the node cache) calls Evict(id) when it drops or changes a node's data. Beyond the byte
// budget, buffers are evicted least recently used first: during a frame only those not used in
// it (a frame that alone needs more than the budget is still drawn completely), and at End()
// any, so that cached_bytes() <= budget after every End().
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "core/result.h"
#include "image/image.h"
#include "render/batch.h"

namespace pw::gfx {
class Context;
}

namespace pw::render {

struct BackendOptions {
  int threads = 0;                          // cpu: worker threads (0 = hardware concurrency)
  uint64_t gpu_cache_bytes = 512ull << 20;  // GL backends: byte budget of cached GPU buffers
  bool allow_int64_atomics = true;          // gl-compute: false forces the 32-bit passes
  int max_dispatch_groups = 65535;          // gl-compute: work groups per dispatch (GL's minimum
                                            // maximum); larger batches are split (tests lower it)
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual const char* name() const = 0;         // "cpu", "gl-points", "gl-compute"
  virtual std::string description() const = 0;  // name plus the path taken, for logs

  // Starts a frame: (re)sizes the framebuffer and clears it to the background.
  virtual core::Status Begin(const FrameParams& frame) = 0;
  // Validates and records (cpu) or uploads if needed and queues (GL) one batch.
  virtual core::Status Draw(const DrawBatch& batch) = 0;
  // Records (cpu, gl-compute: rasterised on the CPU at End()) or draws (gl-points) one batch of
  // textured quads (batch.h DrawQuad).
  virtual core::Status DrawQuads(const QuadBatch& batch) = 0;
  // Finishes the frame (eye-dome lighting included) and waits for completion.
  virtual core::Result<FrameCounters> End() = 0;

  virtual core::Result<image::Image> ReadColor() = 0;       // top-down RGBA8
  virtual core::Result<IdImage> ReadIds() = 0;              // top-down batch ids
  virtual core::Result<image::FloatImage> ReadDepth() = 0;  // top-down linear depth, 0 = none
  // Draws the last frame into the context's default framebuffer (scaled to its size); the
  // caller then calls context.Present().
  virtual core::Status Display(gfx::Context& context) = 0;

  // GPU buffer cache (no-ops for cpu).
  virtual void Evict(uint32_t id) = 0;
  virtual void EvictAll() = 0;
  virtual void SetCacheBudget(uint64_t bytes) = 0;
  virtual uint64_t cached_bytes() const = 0;
  virtual bool IsCached(uint32_t id) const = 0;
};

// Creates a backend by name. The GL backends need `context` current on this thread; cpu accepts
// nullptr (then Display() fails).
core::Result<std::unique_ptr<Backend>> CreateBackend(std::string_view name, gfx::Context* context,
                                                     const BackendOptions& options = {});
core::Result<std::unique_ptr<Backend>> CreateCpuBackend(const BackendOptions& options = {});

// Reads the default framebuffer of a window context (its back buffer: call before Present)
// top-down, for window screenshots and tests. Fails for offscreen contexts.
core::Result<image::Image> ReadWindow(gfx::Context& context);

}  // namespace pw::render
