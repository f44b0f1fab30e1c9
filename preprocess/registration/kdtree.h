// A static 3-D kd-tree over points in double: radius and k-nearest searches (MLS neighbourhoods,
// overlap estimates, colour normals, correspondence sampling). Thread-safe for concurrent queries.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/vec.h"

namespace pw::reg {

struct Neighbor {
  uint32_t index = 0;
  double sqr_distance = 0;
};

class KdTree {
 public:
  KdTree() = default;
  // Copies the points; the tree is built once and never changes.
  explicit KdTree(std::vector<core::Vec3d> points, int leaf_size = 12);

  size_t size() const { return points_.size(); }
  const std::vector<core::Vec3d>& points() const { return points_; }

  // All points with |p - q| <= radius (the query itself included when it is a tree point),
  // unordered. `out` is cleared first.
  void RadiusSearch(const core::Vec3d& q, double radius, std::vector<Neighbor>& out) const;
  // The k nearest points, nearest first (fewer when the tree holds fewer).
  void KnnSearch(const core::Vec3d& q, size_t k, std::vector<Neighbor>& out) const;
  // The nearest point; false when the tree is empty or nothing lies within max_distance.
  bool Nearest(const core::Vec3d& q, double max_distance, Neighbor& out) const;

 private:
  struct Node {
    uint32_t begin = 0, end = 0;    // leaf range in order_
    int32_t left = -1, right = -1;  // children (-1 for leaves)
    int axis = 0;
    double split = 0;
  };
  int32_t Build(uint32_t begin, uint32_t end, int depth);

  std::vector<core::Vec3d> points_;
  std::vector<uint32_t> order_;
  std::vector<Node> nodes_;
  int leaf_size_ = 12;
};

}  // namespace pw::reg
