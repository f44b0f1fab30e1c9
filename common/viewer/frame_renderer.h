// The sequential out-of-core renderer of paper 000 section 6, as one object: visibility (frustum,
// PLP/cPLP, level of detail), the node cache with its fetch/look-ahead/prefetch threads, and a
// draw backend. pw-server runs one per rank: standalone (whole view) or one wall tile.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "core/camera.h"
#include "core/result.h"
#include "image/image.h"

namespace pw::viewer {

struct RenderSettings {
  std::string backend = "cpu";        // "cpu", "gl-points", "gl-compute"
  int width = 1024, height = 768;     // framebuffer (tile) size in pixels
  double lod = 1.0;                   // fraction of each node's points (1, 1/2, 1/4, ...)
  bool adaptive_lod = false;          // coarser while the viewer moves fast
  uint64_t point_budget = 5'000'000;  // points per frame
  uint64_t cache_bytes = 512ull << 20;
  std::string visibility = "plp";     // "frustum", "plp", "cplp"
  bool complete = false;              // wait for every visible node (reference renders)
  std::string color_mode = "rgb";     // "rgb", "intensity", "elevation", "normal"
  double point_size = 0;              // pixels; 0 = adaptive to level of detail
  bool eye_dome_lighting = false;
  int fetch_threads = 2, prefetch_threads = 1;
};

struct FrameStats {
  uint64_t frame = 0;
  double frame_ms = 0;         // render thread time of this frame, draw finished
  uint64_t points_drawn = 0;
  uint64_t nodes_visible = 0, nodes_drawn = 0, nodes_missing = 0;
  uint64_t cache_hits = 0, bytes_read = 0, prefetch_hits = 0;
  double accuracy = -1, accuracy_foreground = -1;  // when measured (-1 otherwise)
};

class FrameRenderer {
 public:
  virtual ~FrameRenderer() = default;
  // Renders `view` with the projection `tile` (the whole view's frustum, or one tile's
  // off-axis part of it) into the framebuffer and waits until the draw has finished.
  virtual core::Result<FrameStats> Render(const core::View& view, const core::Frustum& tile) = 0;
  virtual core::Result<image::Image> ReadColor() = 0;
};

core::Result<std::unique_ptr<FrameRenderer>> CreateFrameRenderer(const std::string& model_dir,
                                                                 const RenderSettings& settings);

}  // namespace pw::viewer
