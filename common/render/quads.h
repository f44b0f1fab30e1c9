// Internal to pw::render: the textured quads of batch.h (DrawQuad) on the CPU, shared by the cpu
// and gl-compute backends: crack hiding (QuadVertices, mirrored line by line by the gl-points
// vertex shader) and the frame's quad rasteriser on pw::raster.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/result.h"
#include "core/vec.h"
#include "render/batch.h"

namespace pw::render::detail {

// A quad's corner after crack hiding: position relative to the batch origin and atlas texel
// coordinates (u along c0 -> c1, v along c0 -> c3; texel (i, j) covers [i, i + 1) x [j, j + 1)).
struct QuadVertex {
  core::Vec3d p;
  double u = 0, v = 0;
};
// The four corners c0..c3 of `q` grown by `grow` and tilted towards `eye_local` (the eye relative
// to the batch origin) by at most `grow` (batch.h); grow = 0 gives the stored quad.
std::array<QuadVertex, 4> QuadVertices(const DrawQuad& q, const core::Vec3d& eye_local,
                                       double grow);

// The texel a quad fragment at atlas texel coordinates (u, v) shows, with texels clamped to
// [u0, u1] x [v0, v1] (the quad's own): the nearest, (floor u, floor v), when opaque (alpha >=
// 128); else, when `minified` (a texel projects to at most one pixel there: depth * texels per
// unit >= focal in pixels), the first opaque of the 2 x 2 texels around (u, v) that bilinear
// filtering would blend, (floor(u - 1/2) + (0, 1), floor(v - 1/2) + (0, 1)) in x-then-y order,
// which then lie in the pixel's footprint; else none (the fragment is cut out). A drawn node's
// texels project to at most the screen error (half a pixel by default), so a pixel is covered
// when one of the texels it spans is.
const uint8_t* QuadTexel(const QuadAtlas& atlas, double u, double v, int u0, int u1, int v0, int v1,
                         bool minified);

// Non-zero id, a non-zero atlas key with a size and pixels that match, texel rectangles inside
// the atlas and not empty, finite corners, finite grow >= 0.
core::Status ValidateQuads(const QuadBatch& b, const char* backend);

// Per pixel of the framebuffer (rows bottom-up, as the backends' buffers): the key
// depth bits << 32 | frame-wide quad index (kNoQuad where no quad is), the texel colour and the
// batch id.
inline constexpr uint64_t kNoQuad = ~uint64_t(0);

class QuadRasterizer {
 public:
  void Begin(const FrameParams& f);
  // Records a batch (its spans must stay valid until Run); ValidateQuads first.
  void Add(const QuadBatch& b);
  bool empty() const { return quads_ == 0; }
  uint64_t quads() const { return quads_; }
  // Rasterises every recorded quad with `threads` threads into keys(), colors(), ids().
  void Run(int threads);
  const std::vector<uint64_t>& keys() const { return key_; }
  const std::vector<uint32_t>& colors() const { return color_; }
  const std::vector<uint32_t>& ids() const { return id_; }

 private:
  struct Record {
    QuadBatch batch;
    uint64_t first = 0;  // frame-wide index of its first quad
  };
  FrameParams frame_;
  std::vector<Record> records_;
  uint64_t quads_ = 0;
  std::vector<uint64_t> key_;
  std::vector<uint32_t> color_, id_;
  std::vector<std::vector<uint64_t>> thread_key_;
  std::vector<std::vector<uint32_t>> thread_color_;
};

}  // namespace pw::render::detail
