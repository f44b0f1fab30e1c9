#include "acquisition/plane_fit.h"

#include <Eigen/Dense>

#include <cmath>
#include <numeric>

namespace pw::prep {

const char* ToString(PlaneFitStatus s) {
  switch (s) {
    case PlaneFitStatus::kOk:
      return "ok";
    case PlaneFitStatus::kTooFewPoints:
      return "too few points";
    case PlaneFitStatus::kDegenerate:
      return "degenerate";
  }
  return "?";
}

namespace {

template <class Get>
PlaneFit FitImpl(size_t n, Get get, const PlaneFitOptions& opt) {
  PlaneFit f;
  f.count = n;
  f.normal = {0, 0, 1};
  if (n < 3) return f;
  // Pass 1: centroid, itself accumulated relative to the first point so that large offsets
  // (UTM) do not cost digits.
  const core::Vec3d ref = get(0);
  core::Vec3d acc;
  for (size_t i = 0; i < n; ++i) acc += get(i) - ref;
  const core::Vec3d mean_rel = acc / double(n);
  f.centroid = ref + mean_rel;
  // Pass 2: covariance of centred points.
  double c[6] = {0, 0, 0, 0, 0, 0};
  for (size_t i = 0; i < n; ++i) {
    core::Vec3d q = (get(i) - ref) - mean_rel;
    c[0] += q.x * q.x;
    c[1] += q.x * q.y;
    c[2] += q.x * q.z;
    c[3] += q.y * q.y;
    c[4] += q.y * q.z;
    c[5] += q.z * q.z;
  }
  Eigen::Matrix3d cov;
  cov << c[0], c[1], c[2], c[1], c[3], c[4], c[2], c[4], c[5];
  cov /= double(n);
  // Iterative (tridiagonal QL) solver, not computeDirect: it stays accurate when two
  // eigenvalues nearly coincide, which is the near-collinear case we must detect.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  if (es.info() != Eigen::Success) {
    f.status = PlaneFitStatus::kDegenerate;
    return f;
  }
  const Eigen::Vector3d ev = es.eigenvalues();
  for (int k = 0; k < 3; ++k) f.lambda[k] = std::max(0.0, ev[k]);
  const double sum = f.lambda[0] + f.lambda[1] + f.lambda[2];
  f.rms = std::sqrt(f.lambda[0]);
  f.surface_variation = sum > 0 ? f.lambda[0] / sum : 0;
  if (!(f.lambda[2] > 0) || f.lambda[1] / f.lambda[2] < opt.degenerate_ratio) {
    f.status = PlaneFitStatus::kDegenerate;
    return f;
  }
  Eigen::Vector3d nv = es.eigenvectors().col(0).normalized();
  f.normal = {nv[0], nv[1], nv[2]};
  f.d = core::Dot(f.normal, f.centroid);
  f.status = PlaneFitStatus::kOk;
  return f;
}

}  // namespace

PlaneFit FitPlane(std::span<const core::Vec3d> points, const PlaneFitOptions& opt) {
  return FitImpl(
      points.size(), [&](size_t i) { return points[i]; }, opt);
}

PlaneFit FitPlane(std::span<const core::Vec3d> points, std::span<const size_t> indices,
                  const PlaneFitOptions& opt) {
  return FitImpl(
      indices.size(), [&](size_t i) { return points[indices[i]]; }, opt);
}

PlaneFit FitPlaneRobust(std::span<const core::Vec3d> points, const RobustPlaneOptions& opt,
                        std::vector<size_t>* kept) {
  std::vector<size_t> idx(points.size());
  std::iota(idx.begin(), idx.end(), size_t{0});
  PlaneFit f = FitPlane(points, idx, opt.fit);
  for (int it = 0; it < opt.iterations && f.ok(); ++it) {
    const double lim = opt.sigma_k * f.rms;
    std::vector<size_t> next;
    next.reserve(idx.size());
    // Distances relative to the centroid (centred, so UTM offsets do not cancel digits).
    for (size_t i : idx)
      if (std::abs(core::Dot(f.normal, points[i] - f.centroid)) <= lim) next.push_back(i);
    if (next.size() == idx.size()) break;
    if (next.size() < 3) break;
    PlaneFit g = FitPlane(points, next, opt.fit);
    if (!g.ok()) break;
    f = g;
    idx.swap(next);
  }
  if (kept) *kept = std::move(idx);
  return f;
}

}  // namespace pw::prep
