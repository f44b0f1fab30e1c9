#include "planes/cluster.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace pw::planes {

void PointSet::Append(const PointSet& o) {
  position.insert(position.end(), o.position.begin(), o.position.end());
  color.insert(color.end(), o.color.begin(), o.color.end());
  weight.insert(weight.end(), o.weight.begin(), o.weight.end());
  q.insert(q.end(), o.q.begin(), o.q.end());
}

std::array<uint32_t, 3> CellOf(const core::Vec3d& p, const core::Box3d& cube, uint32_t res) {
  const double cell = (cube.max.x - cube.min.x) / double(res);
  std::array<uint32_t, 3> c{};
  for (int a = 0; a < 3; ++a) {
    const double t = std::floor((p[a] - cube.min[a]) / cell);
    c[size_t(a)] = t >= 0 ? uint32_t(std::min(t, double(res - 1))) : 0u;
  }
  return c;
}

PointSet ClusterCells(const PointSet& in, const std::vector<std::array<uint32_t, 3>>& cells,
                      uint32_t res) {
  const size_t n = in.size();
  std::vector<uint64_t> id(n);
  std::vector<uint32_t> order(n);
  for (size_t i = 0; i < n; ++i) {
    const auto& c = cells[i];
    id[i] = (uint64_t(c[2]) * res + c[1]) * res + c[0];
    order[i] = uint32_t(i);
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](uint32_t a, uint32_t b) { return id[a] < id[b]; });
  const bool keep_q = in.q.size() == n && n > 0;
  PointSet out;
  for (size_t s = 0; s < order.size();) {
    size_t e = s;
    core::Vec3d p, rgb;
    uint64_t w = 0;
    // Positions relative to the first point of the cell keep their digits far from the origin.
    const core::Vec3d ref = in.position[order[s]];
    for (; e < order.size() && id[order[e]] == id[order[s]]; ++e) {
      const uint32_t i = order[e];
      const double wi = double(in.weight[i]);
      p += (in.position[i] - ref) * wi;
      rgb += in.color[i] * wi;
      w += in.weight[i];
    }
    const double wd = w > 0 ? double(w) : 1.0;
    out.Add(ref + p / wd, rgb / wd, w);
    if (keep_q) out.q.push_back(in.q[order[s]]);
    s = e;
  }
  return out;
}

PointSet Cluster(const PointSet& in, const core::Box3d& cube, uint32_t res, uint64_t* dropped) {
  PointSet fin;
  std::vector<std::array<uint32_t, 3>> cells;
  uint64_t bad = 0;
  const bool has_q = in.q.size() == in.size();
  for (size_t i = 0; i < in.size(); ++i) {
    if (!core::IsFinite(in.position[i])) {
      ++bad;
      continue;
    }
    fin.Add(in.position[i], in.color[i], in.weight[i]);
    if (has_q) fin.q.push_back(in.q[i]);
    cells.push_back(CellOf(in.position[i], cube, res));
  }
  if (dropped) *dropped = bad;
  return ClusterCells(fin, cells, res);
}

}  // namespace pw::planes
