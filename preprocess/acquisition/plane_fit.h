// Orthogonal least-squares plane fit (PCA) in double, centred two-pass covariance and an
// iterative symmetric eigen solver (docs/algorithms.md section 2). Usable by any preprocess step.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

#include "core/result.h"
#include "core/vec.h"

namespace pw::prep {

enum class PlaneFitStatus {
  kOk,
  kTooFewPoints,  // fewer than 3 points
  kDegenerate,    // lambda1 / lambda2 < tau: nearly collinear (or coincident) points, no normal
};

const char* ToString(PlaneFitStatus s);

struct PlaneFit {
  PlaneFitStatus status = PlaneFitStatus::kTooFewPoints;
  core::Vec3d normal;  // unit; n . x = d on the plane
  double d = 0;
  core::Vec3d centroid;          // mean of the points
  double lambda[3] = {0, 0, 0};  // covariance eigenvalues, ascending
  double rms = 0;                // sqrt(lambda0): RMS orthogonal distance to the plane
  double surface_variation = 0;  // lambda0 / (lambda0 + lambda1 + lambda2)
  size_t count = 0;
  bool ok() const { return status == PlaneFitStatus::kOk; }
  // n . (p - centroid): centred, so it keeps its digits at UTM offsets (n . p - d would not).
  double SignedDistance(const core::Vec3d& p) const { return core::Dot(normal, p - centroid); }
};

struct PlaneFitOptions {
  double degenerate_ratio = 1e-8;  // tau for lambda1 / lambda2
};

// Fits a plane to `points` (optionally a subset given by `indices`). Never returns NaN: a fit
// that cannot define a normal reports kDegenerate or kTooFewPoints (normal then (0, 0, 1)).
PlaneFit FitPlane(std::span<const core::Vec3d> points, const PlaneFitOptions& opt = {});
PlaneFit FitPlane(std::span<const core::Vec3d> points, std::span<const size_t> indices,
                  const PlaneFitOptions& opt = {});

// Robust version: fit, drop points with |h| > k * rms, refit, `iterations` times.
// `kept` (if given) receives the indices used by the final fit.
struct RobustPlaneOptions {
  PlaneFitOptions fit;
  int iterations = 3;
  double sigma_k = 3.0;
};
PlaneFit FitPlaneRobust(std::span<const core::Vec3d> points, const RobustPlaneOptions& opt = {},
                        std::vector<size_t>* kept = nullptr);

}  // namespace pw::prep
