// Novel views from the image tree (docs/algorithms.md section 8): the Delaunay triangle of the
// cut's viewpoints around the eye (clamped to the hull outside it), each of its three images
// warped to the novel view through the proxy (an output ray is cast against the proxy and the hit
// projected into the source camera), blended with the barycentric weights. Like the paper's
// feature-point morph, the mapping is computed exactly on a grid of output pixels and interpolated
// in between, but only where that is exact to a tolerance (ReconstructOptions).
#pragma once

#include <array>
#include <vector>

#include "soi/coding.h"
#include "soi/delaunay.h"

namespace pw::soi {

struct OutputView {
  enum class Kind { kPlanar, kCylindrical, kOmni } kind = Kind::kPlanar;
  int width = 640, height = 480;
  double hfov = 1.5707963267948966;  // planar and cylindrical: horizontal field of view (radians)
  Pose pose;                         // eye and heading
  OmniCamera omni;                   // kOmni: the camera model (size from here, not width/height)
  // Planar and cylindrical: the view is the width x height part of a larger canvas (a wall
  // tile) whose top-left pixel is (canvas_x, canvas_y), x right and y down; hfov is then the
  // canvas's. Pixel (x, y) gets exactly the ray of canvas pixel (canvas_x + x, canvas_y + y), so
  // that tiles stitch to the canvas bit for bit. canvas_width 0: the view is the whole canvas.
  int canvas_width = 0, canvas_height = 0, canvas_x = 0, canvas_y = 0;
  // Planar: the canvas's off-axis window as tangents at unit distance in front of the eye
  // (right and up positive), instead of the centred window of hfov with square pixels; used
  // when both ranges are non-empty (off_axis(); the all-zero default is not).
  double tan_left = 0, tan_right = 0, tan_bottom = 0, tan_top = 0;
  bool off_axis() const { return tan_left < tan_right && tan_bottom < tan_top; }
};

struct Source {
  Pose pose;
  const Pixels8* image = nullptr;
  double weight = 0;
};

enum class WarpMode {
  kProxy,     // through the proxy (the method)
  kUnwarped,  // each source sampled along the output ray, as if the scene were at infinity
};

// The output view's ray through pixel (x, y) in world coordinates (unit), false outside an omni
// camera's image. Pixel centres sample the canvas: planar (x + 0.5, y + 0.5) of the canvas maps
// to the window linearly (the centred window: focal length width / 2 / tan(hfov / 2)).
bool OutputRay(const OutputView& view, int x, int y, core::Vec3d& dir);

struct ReconstructOptions {
  WarpMode mode = WarpMode::kProxy;
  // The output is cut into cells of `cell` x `cell` pixels. A cell whose corners and centre see
  // one proxy plane (or all miss it), and whose centre's exact source position lies within
  // `tolerance` source pixels of the bilinear interpolation of its corners' in every source, is
  // filled by that interpolation; every other cell is mapped pixel by pixel. cell = 1 maps every
  // pixel exactly.
  int cell = 8;
  double tolerance = 0.25;
  int threads = 1;  // bands of cell rows, one per thread
};

struct ReconstructStats {
  uint64_t cells = 0, interpolated_cells = 0;  // 0 / 0 when every pixel is mapped exactly
  uint64_t exact_pixels = 0;                   // pixels mapped one by one
  // Seconds in each stage, summed over the threads: the grid's exact mappings (vertices and
  // centres), the interpolated cells, the cells mapped pixel by pixel.
  double grid_seconds = 0, interpolated_seconds = 0, exact_seconds = 0;
};

// Blends the sources (weights renormalised over the sources that see each point). Sources
// without an image or with a weight <= 0 are skipped.
Pixels8 Reconstruct(const OmniCamera& cam, const Proxy& proxy, const OutputView& view,
                    const std::vector<Source>& sources, const ReconstructOptions& options = {},
                    ReconstructStats* stats = nullptr);

}  // namespace pw::soi
