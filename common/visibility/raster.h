// A small CPU rasterizer for visibility work: node-ID and depth buffers of points, node boxes
// drawn in ID colours for cPLP, and accuracy of two ID buffers (docs/algorithms.md section 4).
// Pixel convention: row 0 is the top of the image; pixel (x, y) covers NDC
// [2x/W - 1, 2(x+1)/W - 1) horizontally. Depth is the distance along the view axis (-z camera).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "core/box.h"
#include "core/camera.h"
#include "core/result.h"
#include "image/image.h"
#include "octree/model.h"

namespace pw::visibility {

// Node or cell IDs in 8-bit RGB (0 = background): r = id & 0xFF, g = (id >> 8) & 0xFF,
// b = (id >> 16) & 0xFF, alpha 255. Never ORs or truncates bytes (the gtb bug of section 4).
inline constexpr uint32_t kMaxId = (1u << 24) - 1;
inline void EncodeId(uint32_t id, uint8_t* rgba) {
  rgba[0] = uint8_t(id & 0xFF);
  rgba[1] = uint8_t((id >> 8) & 0xFF);
  rgba[2] = uint8_t((id >> 16) & 0xFF);
  rgba[3] = 255;
}
inline uint32_t DecodeId(const uint8_t* rgba) {
  return uint32_t(rgba[0]) | (uint32_t(rgba[1]) << 8) | (uint32_t(rgba[2]) << 16);
}

class Projector {
 public:
  Projector(const core::View& view, const core::Frustum& frustum, int width, int height);
  int width() const { return w_; }
  int height() const { return h_; }
  const core::Frustum& frustum() const { return fr_; }
  // World -> camera, relative to the eye in double (camera-relative rendering).
  core::Vec3d ToCamera(const core::Vec3d& world) const { return Rotate(world - eye_); }
  core::Vec3d Rotate(const core::Vec3d& v) const {
    return {r_[0] * v.x + r_[3] * v.y + r_[6] * v.z, r_[1] * v.x + r_[4] * v.y + r_[7] * v.z,
            r_[2] * v.x + r_[5] * v.y + r_[8] * v.z};
  }
  // Camera-space point -> pixel and depth; false outside the view volume [near, far].
  bool Project(const core::Vec3d& cam, int* px, int* py, float* depth) const;
  // Camera-space point -> window coordinates (x right, y up, in pixels, not clipped to the
  // image) and depth; false outside [near, far].
  bool ProjectWindow(const core::Vec3d& cam, double* xw, double* yw, float* depth) const;
  // Pixels per unit of (size / depth): projection[1][1] * height / 2.
  double focal_px() const { return sy_ * 0.5 * h_; }

  struct Rect {
    int x0 = 0, y0 = 0, x1 = -1, y1 = -1;  // inclusive pixel range
    float depth = 0;                       // at most the nearest depth of the box
    bool valid() const { return x0 <= x1 && y0 <= y1; }
  };
  // Conservative screen rectangle of a box (the bounding rectangle of its projected corners,
  // grown by `margin` pixels) with the box's nearest depth. A box reaching the eye plane covers
  // the whole screen at depth 0. Invalid when the box is beyond the far plane or off screen.
  Rect BoxRect(const core::Box3d& box, int margin) const;

 private:
  core::Vec3d eye_;
  std::array<double, 9> r_{};  // world -> camera rotation, column-major
  core::Frustum fr_;
  int w_, h_;
  double sx_, sy_, ox_, oy_;  // ndc = s * x / d - o  (per axis)
};

// Depth and ID per pixel; ties in depth go to the smaller ID, so the result does not depend on
// the order in which points are drawn.
struct DepthIdBuffer {
  int width = 0, height = 0;
  std::vector<float> depth;
  std::vector<uint32_t> id;
  DepthIdBuffer() = default;
  DepthIdBuffer(int w, int h) { Resize(w, h); }
  void Resize(int w, int h);
  void Clear();
  void Put(int x, int y, float d, uint32_t node_id) {
    size_t i = size_t(y) * size_t(width) + size_t(x);
    if (d < depth[i] || (d == depth[i] && node_id < id[i])) {
      depth[i] = d;
      id[i] = node_id;
    }
  }
  image::Image ToImage() const;  // IDs encoded as above
};

// The square a point covers in SplatPoints, by the draw backends' pixel rule
// (render/batch.h): N = `size` pixels, or when `spacing` > 0 (adaptive splats)
// N = round(spacing * focal / depth) clamped to [1, max_size], focal = Projector::focal_px();
// columns [x0, x0 + N) with x0 = floor(xw) - (N - 1) / 2 for odd N, floor(xw + 0.5) - N / 2
// for even N, rows alike in window coordinates (y up); `round` keeps the pixels (i, j) of the
// square with (2i - N + 1)^2 + (2j - N + 1)^2 <= N^2. Pixels outside the image are dropped;
// a splat whose centre is off the image still draws its pixels inside it.
struct Splat {
  int size = 1;
  double spacing = 0;
  int max_size = 16;
  bool round = false;
};

// Draws the first `count` points of a node with ID `node_id` (1 pixel each, or `splat`'s
// squares: cPLP's depth of the visible set then covers what the frame's splats cover).
void SplatPoints(const Projector& proj, const octree::NodePoints& pts, size_t count,
                 uint32_t node_id, DepthIdBuffer& buf);
void SplatPoints(const Projector& proj, const octree::NodePoints& pts, size_t count,
                 uint32_t node_id, DepthIdBuffer& buf, const Splat& splat);

// The 64x64 tiles of the cPLP ID pass that still may show a front cell.
struct TileMask {
  static constexpr int kTile = 64;
  int tiles_x = 0, tiles_y = 0;
  std::vector<uint8_t> active;
  TileMask() = default;
  TileMask(int width, int height);
  int active_count() const;
};

// cPLP ID pass: draws box j with ID j + 1 (farthest boxes first, so the nearest box at a pixel
// keeps its ID) as a solid rectangle where the box's depth is at most
// the depth buffer (depth test on, depth writes off), only inside active tiles, into `ids`
// (cleared to background on the active tiles first). Boxes must number at most kMaxId.
void DrawBoxIds(const Projector& proj, std::span<const core::Box3d> boxes, int margin,
                const DepthIdBuffer& depth, const TileMask& tiles, image::Image& ids);
// Reads back the active tiles of `ids`: the sorted distinct IDs seen; tiles without any ID are
// deactivated.
std::vector<uint32_t> ReadBackIds(const image::Image& ids, TileMask& tiles);

// cPLP occlusion queries: the farthest depth of the depth buffer per 8x8 block and per 64x64
// tile, so that "does any pixel of this rectangle lie at or behind the box's nearest depth?"
// (the answer of an occlusion query for the rectangle drawn at that depth) is usually answered
// without touching pixels: a block entirely inside the rectangle answers yes as soon as its
// farthest depth is behind the box; only blocks on the rectangle's border look at pixels.
class DepthMax {
 public:
  static constexpr int kBlock = 8, kTile = 64;
  void Build(const DepthIdBuffer& depth);
  bool RectVisible(const Projector::Rect& r) const;

 private:
  const DepthIdBuffer* depth_ = nullptr;
  int bw_ = 0, bh_ = 0, tw_ = 0, th_ = 0;
  std::vector<float> block_, tile_;
};

struct Accuracy {
  double all = 1;         // matching pixels / all pixels
  double foreground = 1;  // matching / pixels where either buffer is not background
  uint64_t pixels = 0, foreground_pixels = 0, wrong = 0;
};
Accuracy CompareIds(std::span<const uint32_t> a, std::span<const uint32_t> b);
core::Result<Accuracy> CompareIdImages(const image::Image& a, const image::Image& b);

// Surface accuracy of a frame against the exact frame (docs/architecture-viewer.md): a pixel is
// correct when both show background (id 0), or both show a point and the linear depths agree
// within max(2 * spacing, 0.005 * the exact depth), spacing being the larger of the two winning
// nodes' (a coarse node's splat is flat over its own spacing). Ids are node index + 1 into
// `nodes`; the spans are per pixel, of equal size.
double SurfaceAccuracy(std::span<const uint32_t> ids, std::span<const float> depth,
                       std::span<const uint32_t> exact_ids, std::span<const float> exact_depth,
                       const std::vector<octree::Node>& nodes);
// The same over all pixels and over the foreground (pixels where either frame shows a point).
Accuracy SurfaceAccuracies(std::span<const uint32_t> ids, std::span<const float> depth,
                           std::span<const uint32_t> exact_ids, std::span<const float> exact_depth,
                           const std::vector<octree::Node>& nodes);

// Colour PSNR of a frame against the exact frame in dB: 10 log10(255^2 / MSE) over the RGB
// channels of every pixel (alpha ignored), 100 for identical images (the cap); -1 when the
// sizes differ.
double ColorPsnr(const image::Image& frame, const image::Image& exact);

}  // namespace pw::visibility
