// PLP (prioritized-layered projection) and cPLP over the cells of an octree hierarchy
// (docs/algorithms.md section 4). PLP reads no geometry: solidity comes from the cells' expected
// point counts. The budget counts points x level of detail of the nodes that the projected cells
// need (a cell's whole chain root..leaf, each node once per frame), and is checked after a cell's
// neighbours have been pushed, so the front is complete when PLP stops and cPLP can finish it.
#pragma once

#include <cstdint>
#include <functional>
#include <queue>
#include <vector>

#include "core/camera.h"
#include "visibility/cells.h"
#include "visibility/culling.h"
#include "visibility/raster.h"

namespace pw::visibility {

enum class Priority {
  kLayer,     // breadth-first in face-graph distance from the start cell (PM_LAYER)
  kSolidity,  // accumulated solidity along the path from the eye (default)
};

struct PlpOptions {
  uint64_t budget = 10000;  // points x lod per frame
  double lod = 1.0;
  Priority priority = Priority::kSolidity;
};

// How cPLP finds the front cells that show. kQueries: an occlusion query per front cell (does
// any pixel of its rectangle pass the depth test of the visible set's depth?), answered from a
// depth-maximum pyramid; every unoccluded cell is added in the same pass. kIdBuffer: the cells'
// rectangles drawn in ID colours (nearest wins at each pixel) and read back, as with the item
// buffer of the paper; only cells that are the nearest somewhere are added per pass.
enum class CplpMethod { kQueries, kIdBuffer };

struct CplpStats {
  int passes = 0;      // query or ID passes run
  uint64_t added = 0;  // cells projected by cPLP
  uint64_t boxes_drawn = 0;
};

class Plp {
 public:
  explicit Plp(const Cells& cells);

  // PLP for this view, from scratch.
  void Run(const core::View& view, const core::Frustum& frustum, const PlpOptions& opt);

  // Draws a node's geometry (its first LodPoints(point_count, lod) points) into the depth
  // buffer; a node whose data is not available may be skipped (cPLP then stays conservative
  // and simply projects more cells).
  using DrawNodeFn = std::function<void(int32_t node, DepthIdBuffer& depth)>;
  // cPLP after Run: draws the depth of the visible set, then ID passes over the front until
  // no front cell shows (nothing, when PLP left no front). `depth` is cleared first. `margin` grows
  // box rectangles (>= the splat radius in pixels + 1).
  CplpStats Conservative(const Projector& proj, int margin, DepthIdBuffer& depth,
                         const DrawNodeFn& draw_node, CplpMethod method = CplpMethod::kQueries);

  const std::vector<int32_t>& projected() const { return projected_; }    // all, in order
  const std::vector<int32_t>& visible() const { return visible_; }        // non-empty ones
  const std::vector<int32_t>& draw_nodes() const { return draw_nodes_; }  // ancestors first
  std::vector<int32_t> front() const;  // cells waiting in the front
  uint64_t cost() const { return cost_; }
  int layer(int32_t cell) const { return layer_[size_t(cell)]; }
  const Cells& cells() const { return cells_; }

 private:
  enum State : uint8_t { kClean = 0, kFront, kProjected, kUnseen };
  struct Item {
    double priority;
    uint64_t stamp;
    int32_t cell;
    bool operator>(const Item& o) const {
      return priority > o.priority || (priority == o.priority && stamp > o.stamp);
    }
  };
  void Project(int32_t c);
  void PushNeighbours(int32_t c);

  const Cells& cells_;
  FrustumCuller culler_;
  PlpOptions opt_;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap_;
  std::vector<uint8_t> state_;    // kClean except for the cells in touched_
  std::vector<int32_t> touched_;  // cells whose state this frame set (reset by the next Run)
  std::vector<int> layer_;        // valid where state_ is not kClean
  std::vector<double> acc_;       // valid where state_ is not kClean
  std::vector<uint32_t> node_mark_;
  uint32_t epoch_ = 0;
  uint64_t stamp_ = 0, cost_ = 0;
  std::vector<int32_t> projected_, visible_, draw_nodes_;
  size_t depth_drawn_ = 0;  // draw_nodes_[0, depth_drawn_) are in the cPLP depth buffer
};

// The start cell: the cell containing the eye, or when the eye is outside the root (or its
// cell is culled) the cell nearest the eye among those inside the frustum; -1 if none.
int32_t StartCell(const Cells& cells, const FrustumCuller& culler);

// The cells PLP starts from: the start cell when the eye is inside the root; otherwise every
// cell on the root's faces towards the eye inside the frustum, nearest first (StartCell first),
// so that the front separates the outside from unprojected space, as cPLP needs.
std::vector<int32_t> StartCells(const Cells& cells, const FrustumCuller& culler);

// Brute force: every non-empty cell whose box meets the frustum, in cell order.
std::vector<int32_t> FrustumCells(const Cells& cells, const FrustumCuller& culler);
// The nodes needed by a set of cells (each chain root..leaf), each once, ancestors first.
std::vector<int32_t> NodesOfCells(const Cells& cells, const std::vector<int32_t>& cell_list);

}  // namespace pw::visibility
