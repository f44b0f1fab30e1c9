#include "visibility/cells.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <unordered_map>

namespace pw::visibility {
namespace {

struct KeyHash {
  size_t operator()(const CellKey& k) const {
    uint64_t h = k.level;
    h = h * 0x9E3779B97F4A7C15ull ^ k.x;
    h = h * 0x9E3779B97F4A7C15ull ^ k.y;
    h = h * 0x9E3779B97F4A7C15ull ^ k.z;
    return size_t(h ^ (h >> 29));
  }
};

CellKey ChildKey(const CellKey& k, int octant) {
  return {uint8_t(k.level + 1), 2 * k.x + uint32_t(octant & 1),
          2 * k.y + uint32_t((octant >> 1) & 1), 2 * k.z + uint32_t((octant >> 2) & 1)};
}

CellKey ParentKey(const CellKey& k) { return {uint8_t(k.level - 1), k.x >> 1, k.y >> 1, k.z >> 1}; }

uint32_t Coord(const CellKey& k, int axis) { return axis == 0 ? k.x : (axis == 1 ? k.y : k.z); }

core::Box3d KeyBox(const core::Box3d& root, const CellKey& k) {
  double n = std::ldexp(1.0, k.level);
  core::Vec3d s = root.size() / n;
  core::Vec3d lo{root.min.x + s.x * k.x, root.min.y + s.y * k.y, root.min.z + s.z * k.z};
  core::Vec3d hi{root.min.x + s.x * (k.x + 1), root.min.y + s.y * (k.y + 1),
                 root.min.z + s.z * (k.z + 1)};
  // Exact outer faces of the root, whatever the rounding.
  if (k.x + 1 == uint32_t(n)) hi.x = root.max.x;
  if (k.y + 1 == uint32_t(n)) hi.y = root.max.y;
  if (k.z + 1 == uint32_t(n)) hi.z = root.max.z;
  return {lo, hi};
}

// An entry of the key map: a cell, or an internal node.
struct Entry {
  int32_t cell = -1;
  int32_t node = -1;
};

}  // namespace

core::Result<Cells> Cells::Build(const std::vector<octree::Node>& nodes, const std::string& name) {
  if (nodes.empty()) return core::Fail(name, ": no nodes (the root is missing)");
  const core::Box3d& rb = nodes[0].box;
  if (rb.empty() || !core::IsFinite(rb.min) || !core::IsFinite(rb.max))
    return core::Fail(name, ": node 0: root box is empty or not finite");
  if (nodes[0].parent != -1) return core::Fail(name, ": node 0: the root has a parent");

  Cells out;
  out.nodes_ = &nodes;
  out.root_box_ = rb;
  out.node_cell_.assign(nodes.size(), -1);
  out.child_cell_.assign(nodes.size(), {-1, -1, -1, -1, -1, -1, -1, -1});
  std::vector<CellKey> node_key(nodes.size());
  std::vector<uint8_t> seen(nodes.size(), 0);
  std::unordered_map<CellKey, Entry, KeyHash> map;
  map.reserve(nodes.size() * 2);

  // Depth-first from the root; validates the tree on the way.
  std::vector<int32_t> stack{0};
  seen[0] = 1;
  while (!stack.empty()) {
    int32_t i = stack.back();
    stack.pop_back();
    const octree::Node& nd = nodes[size_t(i)];
    const CellKey key = node_key[size_t(i)];
    if (nd.is_leaf()) {
      for (int32_t c : nd.children)
        if (c != -1)
          return core::Fail(name, ": node ", std::to_string(i),
                            ": child index set but child mask is 0");
      Cell cell;
      cell.key = key;
      cell.box = KeyBox(rb, key);
      cell.node = i;
      cell.parent = nd.parent;
      out.node_cell_[size_t(i)] = int32_t(out.cells_.size());
      map[key] = {int32_t(out.cells_.size()), -1};
      out.cells_.push_back(cell);
      continue;
    }
    if (key.level >= kMaxDepth)
      return core::Fail(name, ": node ", std::to_string(i), ": deeper than ",
                        std::to_string(kMaxDepth), " levels");
    map[key] = {-1, i};
    for (int o = 0; o < 8; ++o) {
      int32_t c = nd.children[size_t(o)];
      bool bit = (nd.child_mask >> o) & 1;
      if (bit != (c != -1))
        return core::Fail(name, ": node ", std::to_string(i), ": child mask disagrees with child ",
                          std::to_string(o));
      CellKey ck = ChildKey(key, o);
      if (c == -1) {
        Cell cell;
        cell.key = ck;
        cell.parent = i;
        cell.box = KeyBox(rb, ck);
        out.child_cell_[size_t(i)][size_t(o)] = int32_t(out.cells_.size());
        map[ck] = {int32_t(out.cells_.size()), -1};
        out.cells_.push_back(cell);
        continue;
      }
      if (c < 0 || size_t(c) >= nodes.size())
        return core::Fail(name, ": node ", std::to_string(i), ": child ", std::to_string(o),
                          " index ", std::to_string(c), " out of range");
      if (seen[size_t(c)])
        return core::Fail(name, ": node ", std::to_string(c), ": reached twice (not a tree)");
      if (nodes[size_t(c)].parent != i)
        return core::Fail(name, ": node ", std::to_string(c), ": parent ",
                          std::to_string(nodes[size_t(c)].parent), " but it is child of ",
                          std::to_string(i));
      seen[size_t(c)] = 1;
      node_key[size_t(c)] = ck;
      stack.push_back(c);
    }
  }
  for (size_t i = 0; i < nodes.size(); ++i)
    if (!seen[i])
      return core::Fail(name, ": node ", std::to_string(i), ": not reachable from the root");
  // Octant table entries for leaf children of internal nodes.
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (nodes[i].is_leaf()) continue;
    for (int o = 0; o < 8; ++o) {
      int32_t c = nodes[i].children[size_t(o)];
      if (c >= 0 && nodes[size_t(c)].is_leaf())
        out.child_cell_[i][size_t(o)] = out.node_cell_[size_t(c)];
    }
  }

  // Chains (root .. leaf) and expected points: a node's points are a uniform subsample of its
  // subtree, so ancestor a contributes a.points * l.points / (points of all leaves below a) to
  // leaf l (the shares of a add up to a's points).
  std::vector<double> leaf_sum(nodes.size(), 0.0);
  for (const Cell& cell : out.cells_)
    if (cell.node >= 0)
      for (int32_t n = nodes[size_t(cell.node)].parent; n >= 0; n = nodes[size_t(n)].parent)
        leaf_sum[size_t(n)] += double(nodes[size_t(cell.node)].point_count);
  out.chain_begin_.assign(out.cells_.size() + 1, 0);
  std::vector<int32_t> tmp;
  auto meets = [&](int32_t n, const core::Box3d& box) {
    const octree::Node& a = nodes[size_t(n)];
    if (a.point_count == 0) return false;
    const core::Box3d& t = a.tight.empty() ? a.box : a.tight;  // no tight bounds: the cube
    return t.intersects(box);
  };
  for (size_t c = 0; c < out.cells_.size(); ++c) {
    out.chain_begin_[c] = out.chains_.size();
    Cell& cell = out.cells_[c];
    tmp.clear();
    if (cell.node >= 0 && meets(cell.node, cell.box)) tmp.push_back(cell.node);
    for (int32_t n = cell.parent; n >= 0; n = nodes[size_t(n)].parent)
      if (meets(n, cell.box)) tmp.push_back(n);
    std::reverse(tmp.begin(), tmp.end());
    out.chains_.insert(out.chains_.end(), tmp.begin(), tmp.end());
    cell.has_points = !tmp.empty();
    if (cell.node < 0) continue;
    const octree::Node& leaf = nodes[size_t(cell.node)];
    double pts = double(leaf.point_count);
    for (int32_t n = cell.parent; n >= 0; n = nodes[size_t(n)].parent) {
      const octree::Node& a = nodes[size_t(n)];
      if (leaf_sum[size_t(n)] > 0)
        pts += double(a.point_count) * double(leaf.point_count) / leaf_sum[size_t(n)];
    }
    cell.points = pts;
    out.max_points_ = std::max(out.max_points_, pts);
  }
  out.chain_begin_[out.cells_.size()] = out.chains_.size();

  // Face adjacency from keys.
  out.adj_begin_.assign(out.cells_.size() + 1, 0);
  std::vector<int32_t> nb;
  std::vector<std::pair<int32_t, int>> todo;  // internal node, depth below the neighbour key
  for (size_t c = 0; c < out.cells_.size(); ++c) {
    out.adj_begin_[c] = out.adjacency_.size();
    const CellKey k = out.cells_[c].key;
    const uint32_t side = k.level >= 32 ? 0 : (1u << k.level);
    nb.clear();
    for (int axis = 0; axis < 3; ++axis) {
      for (int s = -1; s <= 1; s += 2) {
        uint32_t v = Coord(k, axis);
        if ((s < 0 && v == 0) || (s > 0 && v + 1 >= side)) continue;
        CellKey nk = k;
        (axis == 0 ? nk.x : axis == 1 ? nk.y : nk.z) = v + uint32_t(s);
        CellKey q = nk;
        auto it = map.find(q);
        while (it == map.end() && q.level > 0) {
          q = ParentKey(q);
          it = map.find(q);
        }
        if (it == map.end()) continue;
        if (it->second.cell >= 0) {
          nb.push_back(it->second.cell);
          continue;
        }
        if (q.level != nk.level) continue;  // cannot happen in a complete tessellation
        // Descend to the cells of this internal node that touch the shared face: those whose
        // coordinate on `axis` is on the side facing cell c.
        const int want_bit = s > 0 ? 0 : 1;
        std::vector<int32_t> st{it->second.node};
        while (!st.empty()) {
          int32_t n = st.back();
          st.pop_back();
          for (int o = 0; o < 8; ++o) {
            if (((o >> axis) & 1) != want_bit) continue;
            int32_t cc = out.child_cell_[size_t(n)][size_t(o)];
            if (cc >= 0)
              nb.push_back(cc);
            else
              st.push_back(nodes[size_t(n)].children[size_t(o)]);
          }
        }
      }
    }
    std::sort(nb.begin(), nb.end());
    nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
    out.adjacency_.insert(out.adjacency_.end(), nb.begin(), nb.end());
  }
  out.adj_begin_[out.cells_.size()] = out.adjacency_.size();
  return out;
}

int32_t Cells::Locate(const core::Vec3d& p) const {
  if (!root_box_.contains_closed(p)) return -1;
  const auto& nodes = *nodes_;
  int32_t n = 0;
  core::Box3d b = root_box_;
  for (;;) {
    if (nodes[size_t(n)].is_leaf()) return node_cell_[size_t(n)];
    core::Vec3d c = b.center();
    int o = (p.x >= c.x ? 1 : 0) | (p.y >= c.y ? 2 : 0) | (p.z >= c.z ? 4 : 0);
    int32_t cc = child_cell_[size_t(n)][size_t(o)];
    if (cc >= 0) return cc;
    b = {{(o & 1) ? c.x : b.min.x, (o & 2) ? c.y : b.min.y, (o & 4) ? c.z : b.min.z},
         {(o & 1) ? b.max.x : c.x, (o & 2) ? b.max.y : c.y, (o & 4) ? b.max.z : c.z}};
    n = nodes[size_t(n)].children[size_t(o)];
  }
}

}  // namespace pw::visibility
