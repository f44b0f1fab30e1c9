#include "visibility/culling.h"

#include <algorithm>
#include <cmath>

namespace pw::visibility {

FrustumCuller::FrustumCuller(const core::View& view, const core::Frustum& frustum)
    : planes_(core::FrustumPlanes(view, frustum)), eye_(view.position) {
  // Near plane -> the parallel plane through the eye (d such that the eye lies on it).
  core::Plane& nearp = planes_[4];
  nearp.d = -core::Dot(nearp.n, eye_);
}

Containment FrustumCuller::Test(const core::Box3d& box) const {
  if (box.empty()) return Containment::kOutside;
  if (box.contains_closed(eye_)) return Containment::kIntersects;
  bool inside = true;
  for (const core::Plane& p : planes_) {
    core::Vec3d pv{p.n.x >= 0 ? box.max.x : box.min.x, p.n.y >= 0 ? box.max.y : box.min.y,
                   p.n.z >= 0 ? box.max.z : box.min.z};
    core::Vec3d nv{p.n.x >= 0 ? box.min.x : box.max.x, p.n.y >= 0 ? box.min.y : box.max.y,
                   p.n.z >= 0 ? box.min.z : box.max.z};
    if (core::Dot(p.n, pv) + p.d < 0) return Containment::kOutside;
    if (core::Dot(p.n, nv) + p.d < 0) inside = false;
  }
  return inside ? Containment::kInside : Containment::kIntersects;
}

double DistanceToBox(const core::Vec3d& p, const core::Box3d& b) {
  double dx = std::max({b.min.x - p.x, 0.0, p.x - b.max.x});
  double dy = std::max({b.min.y - p.y, 0.0, p.y - b.max.y});
  double dz = std::max({b.min.z - p.z, 0.0, p.z - b.max.z});
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

}  // namespace pw::visibility
