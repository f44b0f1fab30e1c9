// The Sea of Images on the display wall (pw-server --wall CONFIG --soi SOI; docs/wall.md): each
// rank opens the SOI file itself and keeps its own cut cache, updated once per frame from the
// broadcast view and frame time (the observer prediction of the standalone walkthrough), so
// that every rank holds the same cut and picks the same three images; it then reconstructs only
// its tile, the off-axis part of the canvas (soi::OutputView's canvas fields), which stitches to
// the whole-canvas reconstruction.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "core/result.h"
#include "viewer/frame_renderer.h"

namespace pw::server {

// What a tile's frame took from the cut cache (the figures after this frame's update).
struct WallSoiFrame {
  double quality_ratio = -1;  // soi::CutCache::QualityRatio at the eye
  uint64_t cut_nodes = 0, cache_bytes = 0, fetched = 0, evicted = 0;
  int images = 0;  // 1 to 3
  bool clamped = false;
  std::array<int, 3> nodes{-1, -1, -1};
  uint64_t sources_fingerprint = 0;  // soi::EyeSources::fingerprint
};

class WallSoiRenderer : public viewer::FrameRenderer {
 public:
  // Opens `soi` (errors name the file) for tiles of width x height with a cut cache of
  // `cache_bytes` of decoded images, reconstructing on `threads` threads.
  static core::Result<std::unique_ptr<WallSoiRenderer>> Create(const std::string& soi, int width,
                                                               int height, uint64_t cache_bytes,
                                                               int threads = 1);
  ~WallSoiRenderer() override;

  // The tile: `tile` is ignored in favour of the canvas placement (the tile's pixels are the
  // canvas's, so that the frustum's rounding cannot shift a ray); without a placement the
  // frame is the whole view, centred (with square pixels) or off-axis as `tile` says.
  core::Result<viewer::FrameStats> Render(const core::View& view,
                                          const core::Frustum& tile) override;
  core::Result<image::Image> ReadColor() override;
  void SetTime(double seconds) override;
  void SetCanvas(const viewer::CanvasPlacement& canvas) override;
  const WallSoiFrame& last_frame() const;

 private:
  struct Impl;
  explicit WallSoiRenderer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace pw::server
