#include "soi/tree.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <queue>
#include <string>
#include <tuple>

#include "soi/delaunay.h"

namespace pw::soi {
namespace {

struct Candidate {
  double priority;
  int a, b;  // current top nodes (ids in the triangulation)
  bool operator>(const Candidate& o) const {
    return std::tie(priority, a, b) > std::tie(o.priority, o.a, o.b);
  }
};

std::string N(int i) { return std::to_string(i); }

}  // namespace

core::Result<Tree> BuildTree(const std::vector<Point2>& pts, const TreeOptions& options) {
  if (pts.empty()) return core::Fail("image tree: no viewpoints");
  if (options.levels < 1) return core::Fail("image tree: levels must be >= 1");
  if (options.priority == Priority::kEnergy && !options.energy)
    return core::Fail("image tree: energy priority without an energy function");
  for (size_t i = 0; i < pts.size(); ++i)
    if (!std::isfinite(pts[i].x) || !std::isfinite(pts[i].y))
      return core::Fail("image tree: viewpoint ", N(int(i)), " is not finite");

  Tree tree;
  tree.levels = options.levels;
  tree.duplicate_of.assign(pts.size(), -1);
  // Deduplicate on a grid of the duplicate distance (neighbouring cells checked too).
  const double cell = std::max(options.duplicate_distance, 1e-300);
  std::map<std::pair<long long, long long>, std::vector<int>> grid;
  for (size_t i = 0; i < pts.size(); ++i) {
    const long long gx = (long long)std::floor(pts[i].x / cell);
    const long long gy = (long long)std::floor(pts[i].y / cell);
    int found = -1;
    for (long long dx = -1; dx <= 1 && found < 0; ++dx)
      for (long long dy = -1; dy <= 1 && found < 0; ++dy) {
        auto it = grid.find({gx + dx, gy + dy});
        if (it == grid.end()) continue;
        for (int j : it->second)
          if (std::hypot(pts[j].x - pts[i].x, pts[j].y - pts[i].y) <= options.duplicate_distance) {
            found = j;
            break;
          }
      }
    if (found >= 0) {
      tree.duplicate_of[i] = found;
      continue;
    }
    tree.duplicate_of[i] = int(i);
    grid[{gx, gy}].push_back(int(i));
    tree.distinct.push_back(int(i));
  }

  const int n = int(tree.distinct.size());
  tree.nodes.resize(size_t(n));
  std::vector<int> leaves(size_t(2 * n - 1), 0);
  Delaunay dt;
  for (int i = 0; i < n; ++i) {
    tree.nodes[size_t(i)].view = tree.distinct[size_t(i)];
    leaves[size_t(i)] = 1;
    const Point2& p = pts[size_t(tree.distinct[size_t(i)])];
    if (!dt.Insert(p.x, p.y, i))
      return core::Fail("image tree: viewpoint ", N(tree.distinct[size_t(i)]),
                        " coincides with another one after deduplication");
  }
  auto priority = [&](int a, int b) {
    const int va = tree.nodes[size_t(a)].view, vb = tree.nodes[size_t(b)].view;
    if (options.priority == Priority::kEnergy) return options.energy(va, vb);
    return std::hypot(pts[size_t(va)].x - pts[size_t(vb)].x, pts[size_t(va)].y - pts[size_t(vb)].y);
  };
  std::priority_queue<Candidate, std::vector<Candidate>, std::greater<Candidate>> heap;
  auto push_edges_of = [&](int a) {
    for (int b : dt.Neighbours(a))
      heap.push({priority(std::min(a, b), std::max(a, b)), std::min(a, b), std::max(a, b)});
  };
  for (const auto& [a, b] : dt.Edges()) heap.push({priority(a, b), a, b});

  std::vector<bool> top(size_t(n), true);
  while (dt.size() > 1) {
    if (heap.empty()) return core::Fail("image tree: the triangulation fell apart");
    const Candidate c = heap.top();
    heap.pop();
    if (!dt.Contains(c.a) || !dt.Contains(c.b)) continue;
    const auto nb = dt.Neighbours(c.a);
    if (!std::binary_search(nb.begin(), nb.end(), c.b)) continue;
    // u keeps its viewpoint: the side with more leaves below (then the lower view index).
    int u = c.a, v = c.b;
    if (leaves[size_t(v)] > leaves[size_t(u)] ||
        (leaves[size_t(v)] == leaves[size_t(u)] &&
         tree.nodes[size_t(v)].view < tree.nodes[size_t(u)].view))
      std::swap(u, v);
    TreeNode parent;
    parent.child[0] = u;
    parent.child[1] = v;
    parent.view = tree.nodes[size_t(u)].view;
    const int p = int(tree.nodes.size());
    tree.nodes.push_back(parent);
    tree.nodes[size_t(u)].parent = p;
    tree.nodes[size_t(v)].parent = p;
    leaves[size_t(p)] = leaves[size_t(u)] + leaves[size_t(v)];
    const auto v_neighbours = dt.Neighbours(v);
    dt.Remove(v);
    dt.Remove(u);
    const Point2& up = pts[size_t(parent.view)];
    dt.Insert(up.x, up.y, p);
    push_edges_of(p);
    for (int w : v_neighbours)
      if (w != u && dt.Contains(w)) push_edges_of(w);
  }
  tree.root = int(tree.nodes.size()) - 1;
  AssignFrames(tree, options.levels);
  return tree;
}

void AssignFrames(Tree& tree, int levels) {
  tree.levels = levels;
  auto& nodes = tree.nodes;
  if (nodes.empty() || tree.root < 0) return;
  // Depths (parents are created after their children, so walk from the root down by index).
  std::vector<int> order;  // pre-order
  order.reserve(nodes.size());
  std::vector<int> stack{tree.root};
  nodes[size_t(tree.root)].depth = 0;
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    order.push_back(i);
    for (int k = 1; k >= 0; --k) {
      const int c = nodes[size_t(i)].child[k];
      if (c < 0) continue;
      nodes[size_t(c)].depth = nodes[size_t(i)].depth + 1;
      stack.push_back(c);
    }
  }
  // Owners: the root and every v-child. The owner of a node's image:
  std::vector<int> owner(nodes.size(), -1);
  for (int i : order) {
    const int p = nodes[size_t(i)].parent;
    owner[size_t(i)] = (p >= 0 && nodes[size_t(p)].child[0] == i) ? owner[size_t(p)] : i;
  }
  // A chain node c at depth kL is referenced by the P-coded owners m below it with depth in
  // (kL, kL + L]; m is P-coded unless a node of its own chain is referenced. Deepest first.
  std::vector<bool> referenced(nodes.size(), false), intra(nodes.size(), false);
  std::vector<int> by_depth(order.rbegin(), order.rend());
  std::stable_sort(by_depth.begin(), by_depth.end(),
                   [&](int a, int b) { return nodes[size_t(a)].depth > nodes[size_t(b)].depth; });
  for (int c : by_depth) {
    const int d = nodes[size_t(c)].depth;
    if (d % levels != 0) continue;
    std::vector<int> st{nodes[size_t(c)].child[0], nodes[size_t(c)].child[1]};
    while (!st.empty() && !referenced[size_t(c)]) {
      const int m = st.back();
      st.pop_back();
      if (m < 0 || nodes[size_t(m)].depth > d + levels) continue;
      if (owner[size_t(m)] == m && !intra[size_t(m)]) referenced[size_t(c)] = true;
      st.push_back(nodes[size_t(m)].child[0]);
      st.push_back(nodes[size_t(m)].child[1]);
    }
    if (referenced[size_t(c)]) intra[size_t(owner[size_t(c)])] = true;
  }
  intra[size_t(tree.root)] = true;
  for (int i : order) {
    TreeNode& node = nodes[size_t(i)];
    node.reference = -1;
    if (owner[size_t(i)] != i) {
      node.kind = FrameKind::kReference;
    } else if (intra[size_t(i)]) {
      node.kind = FrameKind::kIntra;
    } else {
      node.kind = FrameKind::kPredicted;
      const int target = levels * ((node.depth - 1) / levels);
      int a = node.parent;
      while (nodes[size_t(a)].depth > target) a = nodes[size_t(a)].parent;
      node.reference = a;
    }
  }
}

core::Status CheckTree(const Tree& tree) {
  const auto& nodes = tree.nodes;
  const size_t leaves = tree.distinct.size();
  if (nodes.size() != 2 * leaves - 1)
    return core::Fail("tree: ", N(int(nodes.size())), " nodes for ", N(int(leaves)),
                      " viewpoints (expected 2N - 1)");
  if (tree.root < 0 || size_t(tree.root) >= nodes.size() || nodes[size_t(tree.root)].parent != -1)
    return core::Fail("tree: bad root");
  const int count = int(nodes.size());
  for (int i = 0; i < count; ++i) {
    const TreeNode& n = nodes[size_t(i)];
    if (i != tree.root && (n.parent < 0 || n.parent >= count))
      return core::Fail("tree: node ", N(i), ": bad parent");
    if (n.parent >= 0 && nodes[size_t(n.parent)].child[0] != i &&
        nodes[size_t(n.parent)].child[1] != i)
      return core::Fail("tree: node ", N(i), ": its parent does not list it");
    if ((n.child[0] < 0) != (n.child[1] < 0)) return core::Fail("tree: node ", N(i), ": one child");
    if (n.leaf() != (size_t(i) < leaves))
      return core::Fail("tree: node ", N(i), ": leaves must come first");
    for (int c : n.child)
      if (c >= count || (c >= 0 && nodes[size_t(c)].parent != i))
        return core::Fail("tree: node ", N(i), ": bad child");
    if (!n.leaf() && nodes[size_t(n.child[0])].view != n.view)
      return core::Fail("tree: node ", N(i), ": its first child holds another image");
    if (n.parent >= 0 && n.depth != nodes[size_t(n.parent)].depth + 1)
      return core::Fail("tree: node ", N(i), ": bad depth");
    const bool owner = n.parent < 0 || nodes[size_t(n.parent)].child[1] == i;
    if (owner == (n.kind == FrameKind::kReference))
      return core::Fail("tree: node ", N(i), ": frame kind does not match its place");
    if (n.kind == FrameKind::kPredicted) {
      int a = n.parent;
      while (a >= 0 && a != n.reference) a = nodes[size_t(a)].parent;
      if (a < 0 || nodes[size_t(a)].depth % tree.levels != 0)
        return core::Fail("tree: node ", N(i), ": reference is not an ancestor at a depth kL");
    }
  }
  // Every image the reference nodes hold must be an I-frame.
  for (int i = 0; i < count; ++i) {
    if (nodes[size_t(i)].kind != FrameKind::kPredicted) continue;
    int a = nodes[size_t(i)].reference;
    while (nodes[size_t(a)].kind == FrameKind::kReference) a = nodes[size_t(a)].parent;
    if (nodes[size_t(a)].kind != FrameKind::kIntra)
      return core::Fail("tree: node ", N(i), ": predicts from an image that is not an I-frame");
  }
  return core::Ok();
}

}  // namespace pw::soi
