// Novel views from the image tree (docs/algorithms.md section 8): the Delaunay triangle of the
// cut's viewpoints around the eye (clamped to the hull outside it), each of its three images
// warped to the novel view through the proxy (every output ray is cast against the proxy and the
// hit projected into the source camera), blended with the barycentric weights.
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
// camera's image.
bool OutputRay(const OutputView& view, int x, int y, core::Vec3d& dir);

// Blends the sources (weights renormalised over the sources that see each point).
Pixels8 Reconstruct(const OmniCamera& cam, const Proxy& proxy, const OutputView& view,
                    const std::vector<Source>& sources, WarpMode mode = WarpMode::kProxy);

}  // namespace pw::soi
