#include "kdtree.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace pw::reg {

KdTree::KdTree(std::vector<core::Vec3d> points, int leaf_size)
    : points_(std::move(points)), leaf_size_(std::max(1, leaf_size)) {
  order_.resize(points_.size());
  std::iota(order_.begin(), order_.end(), 0u);
  if (!points_.empty()) {
    nodes_.reserve(2 * points_.size() / size_t(leaf_size_) + 2);
    Build(0, uint32_t(points_.size()), 0);
  }
}

int32_t KdTree::Build(uint32_t begin, uint32_t end, int depth) {
  const int32_t id = int32_t(nodes_.size());
  nodes_.push_back({});
  nodes_[id].begin = begin;
  nodes_[id].end = end;
  if (end - begin <= uint32_t(leaf_size_)) return id;
  // Split the widest dimension at the median.
  core::Vec3d lo = points_[order_[begin]], hi = lo;
  for (uint32_t i = begin; i < end; ++i) {
    const auto& p = points_[order_[i]];
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], p[a]);
      hi[a] = std::max(hi[a], p[a]);
    }
  }
  int axis = 0;
  for (int a = 1; a < 3; ++a)
    if (hi[a] - lo[a] > hi[axis] - lo[axis]) axis = a;
  if (hi[axis] - lo[axis] <= 0) return id;  // all coincident: stay a leaf
  const uint32_t mid = begin + (end - begin) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                   [&](uint32_t a, uint32_t b) { return points_[a][axis] < points_[b][axis]; });
  const double split = points_[order_[mid]][axis];
  const int32_t left = Build(begin, mid, depth + 1);
  const int32_t right = Build(mid, end, depth + 1);
  nodes_[id].left = left;
  nodes_[id].right = right;
  nodes_[id].axis = axis;
  nodes_[id].split = split;
  return id;
}

void KdTree::RadiusSearch(const core::Vec3d& q, double radius, std::vector<Neighbor>& out) const {
  out.clear();
  if (nodes_.empty() || !(radius >= 0)) return;
  const double r2 = radius * radius;
  int32_t stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& n = nodes_[stack[--top]];
    if (n.left < 0) {
      for (uint32_t i = n.begin; i < n.end; ++i) {
        const uint32_t idx = order_[i];
        const core::Vec3d d = points_[idx] - q;
        const double d2 = core::Dot(d, d);
        if (d2 <= r2) out.push_back({idx, d2});
      }
      continue;
    }
    const double diff = q[n.axis] - n.split;
    // Left holds values <= split, right values >= split (ties may be on both sides).
    if (diff <= radius) stack[top++] = n.left;
    if (diff >= -radius) stack[top++] = n.right;
  }
}

void KdTree::KnnSearch(const core::Vec3d& q, size_t k, std::vector<Neighbor>& out) const {
  out.clear();
  if (nodes_.empty() || k == 0) return;
  // Max-heap of the best k by distance.
  auto cmp = [](const Neighbor& a, const Neighbor& b) { return a.sqr_distance < b.sqr_distance; };
  struct Item {
    int32_t node;
    double min_d2;
  };
  Item stack[128];
  int top = 0;
  stack[top++] = {0, 0.0};
  while (top > 0) {
    const Item it = stack[--top];
    if (out.size() == k && it.min_d2 > out.front().sqr_distance) continue;
    const Node& n = nodes_[it.node];
    if (n.left < 0) {
      for (uint32_t i = n.begin; i < n.end; ++i) {
        const uint32_t idx = order_[i];
        const core::Vec3d d = points_[idx] - q;
        const double d2 = core::Dot(d, d);
        if (out.size() < k) {
          out.push_back({idx, d2});
          std::push_heap(out.begin(), out.end(), cmp);
        } else if (d2 < out.front().sqr_distance) {
          std::pop_heap(out.begin(), out.end(), cmp);
          out.back() = {idx, d2};
          std::push_heap(out.begin(), out.end(), cmp);
        }
      }
      continue;
    }
    const double diff = q[n.axis] - n.split;
    const int32_t near_child = diff <= 0 ? n.left : n.right;
    const int32_t far_child = diff <= 0 ? n.right : n.left;
    const double far_d2 = std::max(it.min_d2, diff * diff);
    stack[top++] = {far_child, far_d2};  // visited after the near side
    stack[top++] = {near_child, it.min_d2};
  }
  std::sort_heap(out.begin(), out.end(), cmp);
}

bool KdTree::Nearest(const core::Vec3d& q, double max_distance, Neighbor& out) const {
  thread_local std::vector<Neighbor> tmp;
  KnnSearch(q, 1, tmp);
  if (tmp.empty() || tmp[0].sqr_distance > max_distance * max_distance) return false;
  out = tmp[0];
  return true;
}

}  // namespace pw::reg
