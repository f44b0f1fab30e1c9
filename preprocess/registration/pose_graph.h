// Global alignment of many scans (the multi-view step the paper lists as future work).
// Each edge of the pose graph is the result of one pairwise alignment, stored as point pairs
// (p in scan i's frame, q in scan j's frame) that the pairwise ICP found to coincide (Pulli's
// "multiview registration" idea). All poses X_k (scan frame -> world) are then solved at once by
// Gauss-Newton on the tangent space:
//   minimise  sum_edges w_e sum_pairs (n.(X_i p - X_j q))^2 + lambda | X_i p - X_j q |^2
// (point-to-plane where the edge carries normals, else point-to-point only)
// with X_k <- (Exp(omega_k), v_k) applied about a common centre c (so large coordinates stay
// well conditioned), one scan held fixed, and the dense 6N x 6N normal equations solved with
// Eigen's LDLT. See docs/tools/rtpi-register.md.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/result.h"

namespace pw::reg {

struct RigidPose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const { return R * p + t; }
};

struct PoseGraphEdge {
  size_t i = 0, j = 0;
  std::vector<Eigen::Vector3d> p;  // in scan i's frame
  std::vector<Eigen::Vector3d> q;  // in scan j's frame, pair by pair
  // Optional unit normals at q (scan j's frame). With them each pair adds the point-to-plane
  // residual n.(X_i p - X_j q) plus point_weight times the point-to-point residual (which keeps
  // sliding along planes determined); without them only the point-to-point residual.
  std::vector<Eigen::Vector3d> nq;
  // Optional per-pair weights (robust weights from the caller), same count as p; empty: all 1.
  std::vector<double> w;
  double point_weight = 0.05;
  double weight = 1;  // multiplies every pair of the edge
};

struct PoseGraphOptions {
  size_t fixed = 0;                // this scan keeps its initial pose
  std::vector<std::string> names;  // scan names for messages (else "scan K")
  int max_iterations = 30;
  double tolerance = 1e-12;  // stop when the largest update (rad, or m / scene size) is below
};

struct PoseGraphResult {
  std::vector<RigidPose> poses;
  int iterations = 0;
  double rms_before = 0, rms_after = 0;  // over all pairs of all edges
  std::vector<double> edge_rms;          // after, per edge
};

core::Result<PoseGraphResult> SolvePoseGraph(const std::vector<RigidPose>& initial,
                                             const std::vector<PoseGraphEdge>& edges,
                                             const PoseGraphOptions& options = {});

}  // namespace pw::reg
