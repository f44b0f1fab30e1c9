// Synthetic octree hierarchies with in-memory points, built like a real model (each node keeps a
// uniform subsample of its subtree's points, the rest goes to the children; empty octants have
// no node), for visibility and cache tests that must not depend on the model reader.
#pragma once

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "core/box.h"
#include "octree/model.h"

namespace pw::test {

struct SyntheticModel {
  std::vector<octree::Node> nodes;
  std::vector<octree::NodePoints> points;  // per node, origin = node box min
};

// Points in `cube`, split to `depth` levels; an internal node keeps `internal_share` of the
// points reaching it. Points must lie inside the cube (closed).
inline SyntheticModel BuildSyntheticModel(const core::Box3d& cube, std::vector<core::Vec3d> pts,
                                          int depth, double internal_share, uint32_t seed = 1) {
  SyntheticModel m;
  std::mt19937_64 rng(seed);
  std::shuffle(pts.begin(), pts.end(), rng);
  struct Work {
    int32_t node;
    std::vector<core::Vec3d> pts;
  };
  auto make_node = [&](const core::Box3d& box, uint8_t level, uint32_t x, uint32_t y, uint32_t z,
                       int32_t parent) {
    octree::Node n;
    n.key = {level, x, y, z};
    n.box = box;
    n.parent = parent;
    m.nodes.push_back(n);
    m.points.emplace_back();
    return int32_t(m.nodes.size() - 1);
  };
  std::vector<Work> stack;
  stack.push_back({make_node(cube, 0, 0, 0, 0, -1), std::move(pts)});
  while (!stack.empty()) {
    Work w = std::move(stack.back());
    stack.pop_back();
    octree::Node& nd = m.nodes[size_t(w.node)];
    const core::Box3d box = nd.box;
    nd.subtree_points = w.pts.size();
    size_t keep = w.pts.size();
    if (nd.key.level < depth) keep = size_t(std::floor(internal_share * double(w.pts.size())));
    octree::NodePoints& np = m.points[size_t(w.node)];
    np.origin = box.min;
    nd.tight = core::Box3d();
    for (size_t i = 0; i < keep; ++i) {
      const core::Vec3d& p = w.pts[i];
      np.local.push_back({float(p.x - box.min.x), float(p.y - box.min.y), float(p.z - box.min.z)});
      nd.tight.extend(p);
    }
    nd.point_count = keep;
    if (nd.key.level >= depth || keep == w.pts.size()) continue;
    std::vector<core::Vec3d> child_pts[8];
    core::Vec3d c = box.center();
    for (size_t i = keep; i < w.pts.size(); ++i) {
      const core::Vec3d& p = w.pts[i];
      int o = (p.x >= c.x ? 1 : 0) | (p.y >= c.y ? 2 : 0) | (p.z >= c.z ? 4 : 0);
      child_pts[o].push_back(p);
    }
    const auto key = nd.key;
    for (int o = 0; o < 8; ++o) {
      if (child_pts[o].empty()) continue;
      core::Box3d cb{
          {(o & 1) ? c.x : box.min.x, (o & 2) ? c.y : box.min.y, (o & 4) ? c.z : box.min.z},
          {(o & 1) ? box.max.x : c.x, (o & 2) ? box.max.y : c.y, (o & 4) ? box.max.z : c.z}};
      int32_t ci =
          make_node(cb, uint8_t(key.level + 1), 2 * key.x + uint32_t(o & 1),
                    2 * key.y + uint32_t((o >> 1) & 1), 2 * key.z + uint32_t((o >> 2) & 1), w.node);
      m.nodes[size_t(w.node)].children[size_t(o)] = ci;
      m.nodes[size_t(w.node)].child_mask |= uint8_t(1u << o);
      stack.push_back({ci, std::move(child_pts[o])});
    }
  }
  return m;
}

// Uniform random points in a box.
inline void AddRandomPoints(std::vector<core::Vec3d>& out, const core::Box3d& b, size_t n,
                            std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  core::Vec3d s = b.size();
  for (size_t i = 0; i < n; ++i)
    out.push_back({b.min.x + s.x * u(rng), b.min.y + s.y * u(rng), b.min.z + s.z * u(rng)});
}

}  // namespace pw::test
