// The sequential out-of-core renderer of paper 000 section 6, as one object: visibility (frustum,
// PLP/cPLP, level of detail), the node cache with its fetch/look-ahead/prefetch threads, and a
// draw backend. pw-server runs one per rank: standalone (whole view) or one wall tile.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "core/box.h"
#include "core/camera.h"
#include "core/result.h"
#include "image/image.h"

namespace pw::gfx {
class Context;
}
namespace pw::octree {
struct Metadata;
}
namespace pw::render {
enum class ColorMode : uint8_t;
}

namespace pw::viewer {

struct RenderSettings {
  std::string backend = "cpu";        // "cpu", "gl-points", "gl-compute"
  int width = 1024, height = 768;     // framebuffer (tile) size in pixels
  double lod = 1.0;                   // fraction of each node's points (1, 1/2, 1/4, ...)
  bool adaptive_lod = false;          // coarser while the viewer moves fast
  uint64_t point_budget = 5'000'000;  // points per frame
  uint64_t cache_bytes = 512ull << 20;
  std::string visibility = "plp";  // "frustum", "plp", "cplp"
  bool complete = false;           // wait for every visible node (reference renders)
  // "auto" (rgb with colour, else intensity stretched to the model's range, else elevation),
  // "rgb", "intensity", "elevation", "normal"
  std::string color_mode = "auto";
  double point_size = 0;         // pixels; 0 = adaptive (each node's spacing projected)
  int max_point_size = 16;       // adaptive splats: at most this many pixels (1..64)
  std::string splat = "square";  // splat shape: "square" or "round"
  bool eye_dome_lighting = false;
  int fetch_threads = 2, prefetch_threads = 1;
  int cpu_threads = 0;  // cpu backend: draw threads (0: the machine's cores)
  // Visibility settings (docs/architecture-viewer.md):
  bool measure_accuracy = false;        // also render the exact frame and compare ID buffers
  std::string priority = "solidity";    // PLP order: "solidity" or "layer"
  std::string cplp_method = "queries";  // cPLP: "queries" (occlusion queries) or "ids" (ID buffer)
  uint64_t prefetch_bytes_per_frame = 32ull << 20;
  // Node reads emulate a disk of this many bytes per second (cache::CacheOptions; 0 = off).
  uint64_t read_bytes_per_second = 0;
  int look_ahead_frames = 8;   // predicted views per frame (0: no look-ahead thread)
  double frame_dt = 1.0 / 30;  // seconds between predicted views
  double reference_speed = 0;  // adaptive LOD halves per doubling of 1 + speed / this;
                               // 0 = a tenth of the root cube's side per second
  int gpu_device = -1;         // EGL device for GL backends (-1: default platform)
  // Paper 001's hybrid level of detail (docs/architecture-viewer.md "Hybrid rendering"): draw
  // the model's hybrid layer (MODEL/hybrid, `pw-prep planes`) instead of its points: a cut of
  // hybrid nodes by projected error <= screen_error pixels, each node's textured quads and
  // remaining points; PLP/cPLP restrict the cut to the subtrees of the nodes they find visible.
  bool hybrid = false;
  double screen_error = 0.5;  // pixels (hybrid)
  bool crack_hiding = true;   // hybrid: quads grown and tilted (hybrid.h CrackHidingGrow)
};

struct FrameStats {
  uint64_t frame = 0;
  double frame_ms = 0;  // render thread time of this frame, draw finished
  uint64_t points_drawn = 0;
  uint64_t quads_drawn = 0;  // hybrid
  uint64_t nodes_visible = 0, nodes_drawn = 0, nodes_missing = 0;
  uint64_t cache_hits = 0, bytes_read = 0, prefetch_hits = 0;
  uint64_t disk_bytes_read = 0;  // read from the model's pack files (prefix reads: a node's
                                 // first points only, grown when the level of detail rises)
  uint64_t nodes_partial = 0;    // drawn with fewer points than wanted (its prefix is growing)
  double accuracy = -1, accuracy_foreground = -1;  // when measured (-1 otherwise)
  double accuracy_surface = -1;  // depth-based: visibility::SurfaceAccuracy (when measured)
  uint64_t accuracy_foreground_pixels = 0;  // pixels where either frame shows a point
  double accuracy_surface_foreground = -1;  // the same over pixels where either shows a point
  double color_psnr = -1;  // dB against the exact frame's colours (visibility::ColorPsnr)
  // Visibility and level of detail of the frame:
  double lod = 1;                // level of detail used this frame
  uint64_t cells_projected = 0;  // PLP/cPLP cells projected (empty ones included)
  uint64_t front_cells = 0;      // cells left in the front
  int cplp_passes = 0;           // ID passes of cPLP
  uint64_t cache_resident_bytes = 0, cache_evictions = 0, prefetched = 0;
  double visibility_ms = 0, draw_ms = 0;
};

// Where a wall tile's framebuffer lies in the whole canvas: the canvas's (global) frustum and
// size, and the tile's lower-left window pixel (x right, y up, bezels included).
struct CanvasPlacement {
  core::Frustum global;
  int width = 0, height = 0;  // 0: no canvas (the frame is the whole view)
  int x = 0, y = 0;
};

class FrameRenderer {
 public:
  virtual ~FrameRenderer() = default;
  // Renders `view` with the projection `tile` (the whole view's frustum, or one tile's
  // off-axis part of it) into the framebuffer and waits until the draw has finished.
  virtual core::Result<FrameStats> Render(const core::View& view, const core::Frustum& tile) = 0;
  virtual core::Result<image::Image> ReadColor() = 0;

  // With defaults, so that other implementations (test renderers) need not provide them:
  // The ID buffer of the last frame (node index + 1 per pixel, encoded as in
  // visibility/raster.h; 0 = background).
  virtual core::Result<image::Image> ReadIds() {
    return core::Fail("viewer: this renderer has no ID buffer");
  }
  // Shows the last frame in a window context (then call context.Present()).
  virtual core::Status Display(gfx::Context& window) {
    return core::Fail("viewer: this renderer cannot display");
  }
  // The time of the next Render, in seconds (path time; speed for adaptive LOD and the
  // look-ahead come from it). Without it the wall clock is used.
  virtual void SetTime(double seconds) {}
  // Wall tiles: the next Renders' `tile` frustum is this part of the canvas; every backend then
  // projects onto the whole canvas and keeps its part (render::FrameParams::canvas_*), so that
  // stitched cpu and gl-compute tiles equal one render of the canvas bit for bit (gl-points: its
  // own canvas render). Culling uses the tile frustum grown by the splat radius (never beyond
  // the canvas), so that splats across tile borders are drawn on both sides. Default: ignored.
  virtual void SetCanvas(const CanvasPlacement& canvas) {}
  virtual core::Box3d model_bounds() const { return {}; }  // tight bounds of the model's points
  // Settings that may be changed between frames (lod, adaptive_lod, point_budget, visibility,
  // priority, color_mode, point_size, max_point_size, splat, eye_dome_lighting, complete,
  // measure_accuracy); null
  // when the renderer does not support it.
  virtual RenderSettings* mutable_settings() { return nullptr; }
};

core::Result<std::unique_ptr<FrameRenderer>> CreateFrameRenderer(const std::string& model_dir,
                                                                 const RenderSettings& settings);
// The colour mode a frame of model `m` is drawn in: `mode` itself, or for "auto" rgb when the
// model stores colour, else intensity when it has an intensity range (stretched to it), else
// elevation.
render::ColorMode ResolveColorMode(const std::string& mode, const octree::Metadata& m);
// With a context the caller owns (a window, or a wall rank's context), current on this thread;
// the GL backends draw through it. Without one, GL backends get their own EGL context.
core::Result<std::unique_ptr<FrameRenderer>> CreateFrameRenderer(const std::string& model_dir,
                                                                 const RenderSettings& settings,
                                                                 gfx::Context* context);

}  // namespace pw::viewer
