#include "visibility/lod.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace pw::visibility {

double SnapLod(double lod) {
  if (!std::isfinite(lod) || lod <= 0 || lod >= 1) return 1.0;
  double k = std::round(-std::log2(lod));
  return std::max(kMinLod, std::ldexp(1.0, -int(k)));
}

uint64_t LodPoints(uint64_t n, double lod) {
  if (n == 0) return 0;
  if (!(lod < 1)) return n;
  if (!(lod > 0)) return 1;
  double m = std::ceil(lod * double(n));
  return std::clamp<uint64_t>(uint64_t(m), 1, n);
}

double LodSplatScale(double lod) {
  if (!(lod > 0) || lod >= 1) return 1.0;
  return 1.0 / std::sqrt(lod);
}

double AdaptiveLod(double user_lod, double speed, const AdaptiveLodOptions& opt) {
  double lod = SnapLod(user_lod);
  if (!(speed > 0) || !(opt.reference_speed > 0) || !std::isfinite(speed)) return lod;
  int halvings = int(std::floor(std::log2(1.0 + speed / opt.reference_speed)));
  halvings = std::clamp(halvings, 0, 30);
  return std::max(std::min(opt.min_lod, lod), std::ldexp(lod, -halvings));
}

namespace {
double OwnSpacing(const octree::Node& n, uint64_t count) {
  if (n.point_count == 0 || count == 0) return n.spacing;
  return n.spacing / std::sqrt(double(std::min(count, n.point_count)) / double(n.point_count));
}
}  // namespace

std::vector<double> SubtreeSpacing(const std::vector<octree::Node>& nodes, double lod) {
  std::vector<double> out(nodes.size(), 0.0);
  std::vector<size_t> order(nodes.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return nodes[a].key.level > nodes[b].key.level; });
  for (size_t i : order) {
    const octree::Node& n = nodes[i];
    const double own = OwnSpacing(n, LodPoints(n.point_count, lod));
    double sum = 0, weight = 0;
    for (int32_t c : n.children) {
      if (c < 0 || size_t(c) >= nodes.size()) continue;
      const double w = double(nodes[size_t(c)].subtree_points);
      if (w > 0) {
        sum += out[size_t(c)] * w;
        weight += w;
      }
    }
    if (weight == 0)
      out[i] = own;  // a leaf
    else if (n.point_count == 0)
      out[i] = sum / weight;  // an empty node (a grown root)
    else
      out[i] = std::min(own, sum / weight);
  }
  return out;
}

std::vector<double> DrawSpacing(const std::vector<octree::Node>& nodes,
                                const std::vector<double>& subtree_spacing,
                                const std::vector<DrawnNode>& drawn, bool partial,
                                const FrustumCuller& culler) {
  std::vector<double> out(drawn.size(), 0.0);
  // The drawn nodes, sorted (O(drawn log drawn) per frame, not O(all nodes)).
  std::vector<int32_t> is_drawn;
  if (partial) {
    is_drawn.reserve(drawn.size());
    for (const DrawnNode& d : drawn)
      if (d.node >= 0 && size_t(d.node) < nodes.size() && d.count > 0) is_drawn.push_back(d.node);
    std::sort(is_drawn.begin(), is_drawn.end());
  }
  for (size_t k = 0; k < drawn.size(); ++k) {
    const int32_t i = drawn[k].node;
    if (i < 0 || size_t(i) >= nodes.size()) continue;
    const octree::Node& n = nodes[size_t(i)];
    bool gap = false;
    if (partial)
      for (int32_t c : n.children)
        if (c >= 0 && !std::binary_search(is_drawn.begin(), is_drawn.end(), c) &&
            nodes[size_t(c)].point_count > 0 && culler.Visible(nodes[size_t(c)].box))
          gap = true;
    out[k] = gap || size_t(i) >= subtree_spacing.size() ? OwnSpacing(n, drawn[k].count)
                                                        : subtree_spacing[size_t(i)];
  }
  return out;
}

}  // namespace pw::visibility
