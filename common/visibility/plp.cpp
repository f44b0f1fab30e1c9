#include "visibility/plp.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "visibility/lod.h"

namespace pw::visibility {

int32_t StartCell(const Cells& cells, const FrustumCuller& culler) {
  int32_t c = cells.Locate(culler.eye());
  if (c >= 0 && culler.Visible(cells.cells()[size_t(c)].box)) return c;
  int32_t best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < cells.size(); ++i) {
    const Cell& cell = cells.cells()[i];
    if (!culler.Visible(cell.box)) continue;
    double d = DistanceToBox(culler.eye(), cell.box);
    if (d < best_d) {
      best_d = d;
      best = int32_t(i);
    }
  }
  return best;
}

std::vector<int32_t> StartCells(const Cells& cells, const FrustumCuller& culler) {
  const core::Vec3d& e = culler.eye();
  int32_t c = cells.Locate(e);
  if (c >= 0 && culler.Visible(cells.cells()[size_t(c)].box)) return {c};
  // The eye is outside the root: rays enter the root through its faces towards the eye, so
  // every cell on those faces inside the frustum borders the (empty, projected) outside.
  const core::Box3d& r = cells.root_box();
  std::vector<std::pair<double, int32_t>> seeds;
  for (size_t i = 0; i < cells.size(); ++i) {
    const core::Box3d& b = cells.cells()[i].box;
    bool facing = false;
    for (int a = 0; a < 3 && !facing; ++a)
      facing =
          (e[a] < r.min[a] && b.min[a] == r.min[a]) || (e[a] > r.max[a] && b.max[a] == r.max[a]);
    if (facing && culler.Visible(b)) seeds.push_back({DistanceToBox(e, b), int32_t(i)});
  }
  std::stable_sort(seeds.begin(), seeds.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<int32_t> out;
  for (const auto& s : seeds) out.push_back(s.second);
  if (out.empty() && (c = StartCell(cells, culler)) >= 0) out.push_back(c);
  return out;
}

std::vector<int32_t> FrustumCells(const Cells& cells, const FrustumCuller& culler) {
  std::vector<int32_t> out;
  for (size_t i = 0; i < cells.size(); ++i)
    if (!cells.cells()[i].empty() && culler.Visible(cells.cells()[i].box))
      out.push_back(int32_t(i));
  return out;
}

std::vector<int32_t> NodesOfCells(const Cells& cells, const std::vector<int32_t>& cell_list) {
  std::vector<uint8_t> mark(cells.nodes().size(), 0);
  std::vector<int32_t> out;
  for (int32_t c : cell_list)
    for (int32_t n : cells.chain(size_t(c)))
      if (!mark[size_t(n)]) {
        mark[size_t(n)] = 1;
        out.push_back(n);
      }
  return out;
}

Plp::Plp(const Cells& cells)
    : cells_(cells),
      state_(cells.size(), kClean),
      layer_(cells.size(), 0),
      acc_(cells.size(), 0),
      node_mark_(cells.nodes().size(), 0) {}

void Plp::Run(const core::View& view, const core::Frustum& frustum, const PlpOptions& opt) {
  culler_ = FrustumCuller(view, frustum);
  opt_ = opt;
  heap_ = {};
  // Per-frame work is bounded by what the frame visits: only the cells the last frame touched
  // are reset (layer_ and acc_ are written before they are read).
  for (int32_t c : touched_) state_[size_t(c)] = kClean;
  touched_.clear();
  if (++epoch_ == 0) {
    std::fill(node_mark_.begin(), node_mark_.end(), 0u);
    epoch_ = 1;
  }
  stamp_ = cost_ = 0;
  projected_.clear();
  visible_.clear();
  draw_nodes_.clear();
  depth_drawn_ = 0;

  for (int32_t c : StartCells(cells_, culler_)) {
    state_[size_t(c)] = kFront;
    touched_.push_back(c);
    layer_[size_t(c)] = 0;
    acc_[size_t(c)] = 0.0;
    heap_.push({0.0, stamp_++, c});
  }
  while (!heap_.empty()) {
    Item it = heap_.top();
    heap_.pop();
    if (state_[size_t(it.cell)] != kFront) continue;
    Project(it.cell);
    PushNeighbours(it.cell);
    if (cost_ >= opt_.budget) break;  // after the neighbours: the front stays complete
  }
}

void Plp::Project(int32_t c) {
  state_[size_t(c)] = kProjected;
  projected_.push_back(c);
  const Cell& cell = cells_.cells()[size_t(c)];
  if (cell.empty()) return;
  visible_.push_back(c);
  const auto& nodes = cells_.nodes();
  for (int32_t n : cells_.chain(size_t(c))) {
    if (node_mark_[size_t(n)] == epoch_) continue;
    node_mark_[size_t(n)] = epoch_;
    draw_nodes_.push_back(n);
    cost_ += LodPoints(nodes[size_t(n)].point_count, opt_.lod);
  }
}

void Plp::PushNeighbours(int32_t c) {
  const Cell& from = cells_.cells()[size_t(c)];
  const double solidity = cells_.max_points() > 0 ? from.points / cells_.max_points() : 0.0;
  const core::Vec3d fc = from.box.center();
  for (int32_t n : cells_.neighbors(size_t(c))) {
    if (state_[size_t(n)] != kClean) continue;
    const Cell& to = cells_.cells()[size_t(n)];
    touched_.push_back(n);
    if (!culler_.Visible(to.box)) {
      state_[size_t(n)] = kUnseen;
      continue;
    }
    layer_[size_t(n)] = layer_[size_t(c)] + 1;
    double pri;
    if (opt_.priority == Priority::kLayer) {
      pri = layer_[size_t(n)];
    } else {
      // Solidity passed through on the way from the eye, weighted by how squarely the view
      // ray crosses the shared face ([ours]; see docs/architecture-viewer.md).
      core::Vec3d step = to.box.center() - fc;
      core::Vec3d ray = to.box.center() - culler_.eye();
      double nr = core::Norm(ray), ns = core::Norm(step);
      double w = (nr > 0 && ns > 0) ? std::abs(core::Dot(ray, step)) / (nr * ns) : 1.0;
      pri = acc_[size_t(c)] + solidity * w;
    }
    acc_[size_t(n)] = pri;
    state_[size_t(n)] = kFront;
    heap_.push({pri, stamp_++, n});
  }
}

std::vector<int32_t> Plp::front() const {
  auto copy = heap_;
  std::vector<int32_t> out;
  while (!copy.empty()) {
    if (state_[size_t(copy.top().cell)] == kFront) out.push_back(copy.top().cell);
    copy.pop();
  }
  return out;
}

CplpStats Plp::Conservative(const Projector& proj, int margin, DepthIdBuffer& depth,
                            const DrawNodeFn& draw_node, CplpMethod method) {
  CplpStats st;
  depth.Resize(proj.width(), proj.height());  // cleared: starts from this frame's visible set
  std::vector<int32_t> front_cells = front();
  if (front_cells.empty()) return st;  // PLP finished the frustum: nothing to query, no depth
  auto draw_new_depth = [&] {
    for (; depth_drawn_ < draw_nodes_.size(); ++depth_drawn_)
      draw_node(draw_nodes_[depth_drawn_], depth);
  };
  draw_new_depth();
  heap_ = {};
  // One pass over the front: the cells that show go to `shown`, the others to `rest`, both in
  // front order.
  DepthMax dmax;
  auto query_pass = [&](std::vector<int32_t>& shown, std::vector<int32_t>& rest) {
    dmax.Build(depth);
    for (int32_t c : front_cells)
      (dmax.RectVisible(proj.BoxRect(cells_.cells()[size_t(c)].box, margin)) ? shown : rest)
          .push_back(c);
  };
  TileMask tiles(proj.width(), proj.height());
  image::Image ids(proj.width(), proj.height());
  std::vector<core::Box3d> boxes;
  auto id_pass = [&](std::vector<int32_t>& shown, std::vector<int32_t>& rest) {
    boxes.clear();
    for (int32_t c : front_cells) boxes.push_back(cells_.cells()[size_t(c)].box);
    // More front cells than IDs: draw in slices (each slice is a complete ID pass); a tile
    // stays active when any slice shows an ID in it.
    std::vector<uint8_t> hit(front_cells.size(), 0);
    const TileMask before = tiles;
    std::fill(tiles.active.begin(), tiles.active.end(), uint8_t(0));
    for (size_t base = 0; base < boxes.size(); base += kMaxId) {
      size_t cnt = std::min<size_t>(kMaxId, boxes.size() - base);
      TileMask slice = before;
      DrawBoxIds(proj, std::span<const core::Box3d>(boxes.data() + base, cnt), margin, depth, slice,
                 ids);
      for (uint32_t id : ReadBackIds(ids, slice)) hit[base + id - 1] = 1;
      for (size_t t = 0; t < tiles.active.size(); ++t) tiles.active[t] |= slice.active[t];
    }
    for (size_t j = 0; j < front_cells.size(); ++j)
      (hit[j] ? shown : rest).push_back(front_cells[j]);
  };
  std::vector<int32_t> shown, next;
  while (!front_cells.empty() && (method == CplpMethod::kQueries || tiles.active_count() > 0)) {
    shown.clear();
    next.clear();
    if (method == CplpMethod::kQueries)
      query_pass(shown, next);
    else
      id_pass(shown, next);
    ++st.passes;
    st.boxes_drawn += front_cells.size();
    if (shown.empty()) break;
    for (int32_t c : shown) {
      Project(c);
      ++st.added;
    }
    for (int32_t c : shown) {
      PushNeighbours(c);
      while (!heap_.empty()) {
        next.push_back(heap_.top().cell);
        heap_.pop();
      }
    }
    draw_new_depth();
    front_cells.swap(next);
  }
  // Leave the remaining front in the queue so front() still reports it.
  for (int32_t c : front_cells) heap_.push({acc_[size_t(c)], stamp_++, c});
  return st;
}

}  // namespace pw::visibility
