#include "soi/proxy.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace pw::soi {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

core::Vec3d Min(const core::Vec3d& a, const core::Vec3d& b) {
  return {std::min(a.x, b.x), std::min(a.y, b.y), std::min(a.z, b.z)};
}
core::Vec3d Max(const core::Vec3d& a, const core::Vec3d& b) {
  return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)};
}

// Slab test; the entry distance or +inf.
double HitBox(const core::Vec3d& lo, const core::Vec3d& hi, const core::Vec3d& o,
              const core::Vec3d& inv, double t_max) {
  double t0 = 0, t1 = t_max;
  for (int k = 0; k < 3; ++k) {
    double a = (lo[k] - o[k]) * inv[k], b = (hi[k] - o[k]) * inv[k];
    if (a > b) std::swap(a, b);
    if (std::isnan(a)) a = -kInf;  // ray parallel to and on a slab plane
    if (std::isnan(b)) b = kInf;
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return kInf;
  }
  return t0;
}

}  // namespace

core::Result<Proxy> Proxy::Build(std::vector<core::Vec3d> vertices,
                                 std::vector<std::array<uint32_t, 3>> faces) {
  Proxy p;
  for (size_t i = 0; i < vertices.size(); ++i)
    if (!core::IsFinite(vertices[i]))
      return core::Fail("proxy: vertex ", std::to_string(i), " is not finite");
  for (size_t i = 0; i < faces.size(); ++i)
    for (uint32_t v : faces[i])
      if (v >= vertices.size())
        return core::Fail("proxy: face ", std::to_string(i), " uses vertex ", std::to_string(v),
                          " of ", std::to_string(vertices.size()));
  p.vertices_ = std::move(vertices);
  p.faces_ = std::move(faces);
  const size_t n = p.faces_.size();
  p.normal_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const auto& f = p.faces_[i];
    const core::Vec3d c =
        core::Cross(p.vertices_[f[1]] - p.vertices_[f[0]], p.vertices_[f[2]] - p.vertices_[f[0]]);
    const double len = core::Norm(c);
    p.normal_[i] = len > 0 ? c / len : core::Vec3d{0, 0, 0};
  }
  p.order_.resize(n);
  for (size_t i = 0; i < n; ++i) p.order_[i] = uint32_t(i);
  if (n == 0) return p;
  std::vector<core::Vec3d> centre(n);
  for (size_t i = 0; i < n; ++i) {
    const auto& f = p.faces_[i];
    centre[i] = (p.vertices_[f[0]] + p.vertices_[f[1]] + p.vertices_[f[2]]) / 3.0;
  }
  struct Job {
    int node;
    uint32_t first, count;
  };
  p.bvh_.push_back({});
  std::vector<Job> jobs{{0, 0, uint32_t(n)}};
  while (!jobs.empty()) {
    const Job j = jobs.back();
    jobs.pop_back();
    core::Vec3d lo{kInf, kInf, kInf}, hi{-kInf, -kInf, -kInf};
    core::Vec3d clo = lo, chi = hi;
    for (uint32_t k = j.first; k < j.first + j.count; ++k) {
      const auto& f = p.faces_[p.order_[k]];
      for (uint32_t v : f) {
        lo = Min(lo, p.vertices_[v]);
        hi = Max(hi, p.vertices_[v]);
      }
      clo = Min(clo, centre[p.order_[k]]);
      chi = Max(chi, centre[p.order_[k]]);
    }
    BvhNode& node = p.bvh_[size_t(j.node)];
    node.lo = lo;
    node.hi = hi;
    if (j.node == 0) p.extent_ = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
    if (j.count <= 4) {
      node.first = j.first;
      node.count = j.count;
      continue;
    }
    const core::Vec3d ext = chi - clo;
    const int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : (ext.y >= ext.z ? 1 : 2);
    const uint32_t mid = j.first + j.count / 2;
    std::nth_element(p.order_.begin() + j.first, p.order_.begin() + mid,
                     p.order_.begin() + j.first + j.count,
                     [&](uint32_t a, uint32_t b) { return centre[a][axis] < centre[b][axis]; });
    const int left = int(p.bvh_.size());
    p.bvh_.push_back({});
    p.bvh_.push_back({});
    p.bvh_[size_t(j.node)].left = left;
    p.bvh_[size_t(j.node)].right = left + 1;
    jobs.push_back({left, j.first, mid - j.first});
    jobs.push_back({left + 1, mid, j.first + j.count - mid});
  }
  return p;
}

std::optional<double> Proxy::Intersect(const core::Vec3d& o, const core::Vec3d& d,
                                       double t_min) const {
  const auto hit = IntersectFace(o, d, t_min);
  if (!hit) return std::nullopt;
  return hit->t;
}

bool Proxy::Coplanar(uint32_t a, uint32_t b) const {
  if (a == b) return true;
  if (a >= faces_.size() || b >= faces_.size()) return false;
  const core::Vec3d& na = normal_[a];
  const core::Vec3d& nb = normal_[b];
  if (core::Dot(na, na) == 0 || core::Dot(nb, nb) == 0) return false;
  if (std::abs(core::Dot(na, nb)) < 1 - 1e-9) return false;
  // All three of b's vertices on a's plane.
  const double tol = 1e-9 * std::max(extent_, 1.0);
  const core::Vec3d& pa = vertices_[faces_[a][0]];
  for (uint32_t v : faces_[b])
    if (std::abs(core::Dot(na, vertices_[v] - pa)) > tol) return false;
  return true;
}

std::optional<Proxy::Hit> Proxy::IntersectFace(const core::Vec3d& o, const core::Vec3d& d,
                                               double t_min) const {
  if (bvh_.empty()) return std::nullopt;
  const core::Vec3d inv{1.0 / d.x, 1.0 / d.y, 1.0 / d.z};
  double best = kInf;
  uint32_t best_face = 0;
  int stack[64];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const BvhNode& node = bvh_[size_t(stack[--top])];
    if (HitBox(node.lo, node.hi, o, inv, best) == kInf) continue;
    if (node.left < 0) {
      for (uint32_t k = node.first; k < node.first + node.count; ++k) {
        // Moller-Trumbore, two-sided.
        const auto& f = faces_[order_[k]];
        const core::Vec3d& a = vertices_[f[0]];
        const core::Vec3d e1 = vertices_[f[1]] - a, e2 = vertices_[f[2]] - a;
        const core::Vec3d pv = core::Cross(d, e2);
        const double det = core::Dot(e1, pv);
        if (std::abs(det) < 1e-18) continue;
        const double inv_det = 1.0 / det;
        const core::Vec3d tv = o - a;
        const double u = core::Dot(tv, pv) * inv_det;
        if (u < -1e-12 || u > 1 + 1e-12) continue;
        const core::Vec3d qv = core::Cross(tv, e1);
        const double v = core::Dot(d, qv) * inv_det;
        if (v < -1e-12 || u + v > 1 + 1e-12) continue;
        const double t = core::Dot(e2, qv) * inv_det;
        if (t > t_min && t < best) {
          best = t;
          best_face = order_[k];
        }
      }
      continue;
    }
    if (top + 2 <= 64) {
      stack[top++] = node.left;
      stack[top++] = node.right;
    }
  }
  if (best == kInf) return std::nullopt;
  return Hit{best, best_face};
}

}  // namespace pw::soi
