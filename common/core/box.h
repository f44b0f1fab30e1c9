// Axis-aligned boxes in double. Octree rule (docs/algorithms.md section 5): boxes are half-open
// [min, max) except that the root's max faces are inclusive.
#pragma once

#include <algorithm>
#include <limits>

#include "core/vec.h"

namespace pw::core {

struct Box3d {
  Vec3d min{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
            std::numeric_limits<double>::infinity()};
  Vec3d max{-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
            -std::numeric_limits<double>::infinity()};

  constexpr Box3d() = default;
  constexpr Box3d(const Vec3d& lo, const Vec3d& hi) : min(lo), max(hi) {}

  bool empty() const { return !(min.x <= max.x && min.y <= max.y && min.z <= max.z); }
  Vec3d center() const { return (min + max) * 0.5; }
  Vec3d size() const { return max - min; }
  double max_extent() const {
    auto s = size();
    return std::max({s.x, s.y, s.z});
  }
  void extend(const Vec3d& p) {
    min = {std::min(min.x, p.x), std::min(min.y, p.y), std::min(min.z, p.z)};
    max = {std::max(max.x, p.x), std::max(max.y, p.y), std::max(max.z, p.z)};
  }
  void extend(const Box3d& b) {
    if (b.empty()) return;
    extend(b.min);
    extend(b.max);
  }
  // Closed containment (both faces inclusive).
  bool contains_closed(const Vec3d& p) const {
    return p.x >= min.x && p.x <= max.x && p.y >= min.y && p.y <= max.y && p.z >= min.z &&
           p.z <= max.z;
  }
  bool intersects(const Box3d& b) const {
    return min.x <= b.max.x && b.min.x <= max.x && min.y <= b.max.y && b.min.y <= max.y &&
           min.z <= b.max.z && b.min.z <= max.z;
  }
  bool operator==(const Box3d&) const = default;
};

}  // namespace pw::core
