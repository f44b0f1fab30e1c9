// Vertex clustering of a node's points on a res^3 grid of its cube (docs/algorithms.md
// section 7): one point per occupied cell, the weighted mean of the points in it.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/box.h"
#include "core/vec.h"

namespace pw::planes {

// Points with mean colours (RGB in [0, 255]) and weights (how many input points each stands
// for). Clustering the weighted means of a finer aligned grid gives the same means as
// clustering the raw points, so a parent may cluster its children's clustered points.
struct PointSet {
  std::vector<core::Vec3d> position;
  std::vector<core::Vec3d> color;
  std::vector<uint64_t> weight;
  // Optional integer model coordinates (docs/formats/model.md), one per point: for a clustered
  // point, those of its cell's first input point. Empty when unused.
  std::vector<std::array<int64_t, 3>> q;
  size_t size() const { return position.size(); }
  void Add(const core::Vec3d& p, const core::Vec3d& rgb, uint64_t w) {
    position.push_back(p);
    color.push_back(rgb);
    weight.push_back(w);
  }
  void Append(const PointSet& o);
};

// Cell of p on the res^3 grid of `cube`, per axis floor((p - min) / (size / res)) clamped to
// [0, res - 1]: a point exactly on an inner cell face belongs to the cell above it, a point on
// the cube's max face to the last cell, a point outside the cube to the nearest cell.
std::array<uint32_t, 3> CellOf(const core::Vec3d& p, const core::Box3d& cube, uint32_t res);

// One point per occupied cell (weighted mean position and colour, summed weight), in cell
// order (x fastest), with the cells given per point (each < res). Keeps `q` when `in` has it.
PointSet ClusterCells(const PointSet& in, const std::vector<std::array<uint32_t, 3>>& cells,
                      uint32_t res);
// ClusterCells with CellOf. Non-finite points are dropped and counted in `dropped`.
PointSet Cluster(const PointSet& in, const core::Box3d& cube, uint32_t res,
                 uint64_t* dropped = nullptr);

}  // namespace pw::planes
