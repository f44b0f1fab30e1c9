// The PLP view cells of a model, built from the octree hierarchy only (no geometry is read).
// Space inside the root cube is tessellated by the octree's leaves plus one empty cell for every
// missing child octant of an internal node, so the front can cross empty space. Face neighbours
// are computed from cell keys (level, x, y, z) that we derive from the tree structure itself
// (root (0,0,0,0); child octant i = x | y << 1 | z << 2 doubles the parent's coordinates).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/box.h"
#include "core/result.h"
#include "octree/model.h"

namespace pw::visibility {

struct CellKey {
  uint8_t level = 0;
  uint32_t x = 0, y = 0, z = 0;
  bool operator==(const CellKey&) const = default;
};

struct Cell {
  CellKey key;
  core::Box3d box;
  int32_t node = -1;        // the leaf node, -1 for a missing octant of an internal node
  int32_t parent = -1;      // the internal node this cell lies in (-1 for a leaf root)
  double points = 0;        // expected points of the leaf inside this cell (solidity)
  bool has_points = false;  // some node's points may lie in this cell (its chain is not empty)
  bool empty() const { return !has_points; }
};

class Cells {
 public:
  // Validates the hierarchy (indices in range, one parent each, child masks that agree, depth
  // at most kMaxDepth) and builds cells and face adjacency. `name` is used in error messages.
  // `nodes` must outlive the Cells (it is referenced, not copied).
  static core::Result<Cells> Build(const std::vector<octree::Node>& nodes,
                                   const std::string& name = "hierarchy");
  static constexpr int kMaxDepth = 30;

  const std::vector<Cell>& cells() const { return cells_; }
  size_t size() const { return cells_.size(); }
  std::span<const int32_t> neighbors(size_t c) const {
    return {adjacency_.data() + adj_begin_[c], adjacency_.data() + adj_begin_[c + 1]};
  }
  // The nodes whose points may lie in the cell, from the root down: the cell's leaf and those
  // of its ancestors (or, for a missing octant, of the internal nodes containing it) with
  // points whose tight bounds meet the cell's box. Internal nodes hold subsamples that can lie
  // in missing octants too, which is why those are not simply empty.
  std::span<const int32_t> chain(size_t c) const {
    return {chains_.data() + chain_begin_[c], chains_.data() + chain_begin_[c + 1]};
  }
  // The cell containing p (half-open boxes, root max faces inclusive), -1 outside the root.
  int32_t Locate(const core::Vec3d& p) const;
  const core::Box3d& root_box() const { return root_box_; }
  double max_points() const { return max_points_; }
  const std::vector<octree::Node>& nodes() const { return *nodes_; }

 private:
  const std::vector<octree::Node>* nodes_ = nullptr;
  std::vector<Cell> cells_;
  std::vector<int32_t> adjacency_;
  std::vector<size_t> adj_begin_;
  std::vector<int32_t> chains_;
  std::vector<size_t> chain_begin_;
  std::vector<int32_t> node_cell_;                  // leaf node -> cell, -1 for internal nodes
  std::vector<std::array<int32_t, 8>> child_cell_;  // internal node -> cell of each octant or -1
  core::Box3d root_box_;
  double max_points_ = 0;
};

}  // namespace pw::visibility
