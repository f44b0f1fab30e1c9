// View-frustum culling of node boxes, in double. The near plane is replaced by the plane through
// the eye (docs/algorithms.md section 4, "near plane"): a box cut by the near plane, or containing
// the eye, counts as visible, so the PLP front can start in and pass through the cell around the
// eye.
#pragma once

#include <array>

#include "core/box.h"
#include "core/camera.h"

namespace pw::visibility {

enum class Containment { kOutside, kIntersects, kInside };

class FrustumCuller {
 public:
  FrustumCuller() = default;
  FrustumCuller(const core::View& view, const core::Frustum& frustum);

  // Conservative plane/box test (positive-vertex): kOutside only when the box lies entirely
  // on the outer side of one plane. Boxes that contain the eye are never outside.
  Containment Test(const core::Box3d& box) const;
  bool Visible(const core::Box3d& box) const { return Test(box) != Containment::kOutside; }
  const core::Vec3d& eye() const { return eye_; }

 private:
  std::array<core::Plane, 6> planes_{};  // left, right, bottom, top, eye plane, far
  core::Vec3d eye_;
};

// Distance from p to the closed box (0 inside).
double DistanceToBox(const core::Vec3d& p, const core::Box3d& box);

}  // namespace pw::visibility
