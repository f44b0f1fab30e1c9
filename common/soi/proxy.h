// The proxy: a triangle mesh of the scene that images are warped through. Rays are cast against
// a bounding-volume hierarchy (median split, 4 triangles a leaf) in double precision.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "core/result.h"
#include "core/vec.h"

namespace pw::soi {

class Proxy {
 public:
  Proxy() = default;
  // Fails on a face index out of range or a non-finite vertex (the message names it).
  static core::Result<Proxy> Build(std::vector<core::Vec3d> vertices,
                                   std::vector<std::array<uint32_t, 3>> faces);
  struct Hit {
    double t = 0;       // distance along the ray (in units of |dir|)
    uint32_t face = 0;  // index into faces()
  };
  // The nearest surface along the ray in (t_min, inf); nullopt on a miss. `dir` need not be unit:
  // t is then in units of its length.
  std::optional<Hit> IntersectFace(const core::Vec3d& origin, const core::Vec3d& dir,
                                   double t_min = 1e-6) const;
  // Distance along the unit ray to the nearest surface in (t_min, inf); nullopt on a miss.
  std::optional<double> Intersect(const core::Vec3d& origin, const core::Vec3d& dir,
                                  double t_min = 1e-6) const;
  // Whether two faces lie in one plane (parallel normals and the same offset, to a tolerance
  // relative to the mesh's extent): a view of one plane maps to a source image smoothly, which
  // the reconstruction's grid interpolation relies on.
  bool Coplanar(uint32_t a, uint32_t b) const;
  const std::vector<core::Vec3d>& vertices() const { return vertices_; }
  const std::vector<std::array<uint32_t, 3>>& faces() const { return faces_; }
  bool empty() const { return faces_.empty(); }

 private:
  struct BvhNode {
    core::Vec3d lo, hi;
    uint32_t first = 0, count = 0;  // leaf: faces order_[first, first + count)
    int32_t left = -1, right = -1;
  };
  std::vector<core::Vec3d> vertices_;
  std::vector<std::array<uint32_t, 3>> faces_;
  std::vector<uint32_t> order_;
  std::vector<BvhNode> bvh_;
  std::vector<core::Vec3d> normal_;  // unit face normals (zero for a degenerate face)
  double extent_ = 0;                // largest side of the bounding box
};

}  // namespace pw::soi
