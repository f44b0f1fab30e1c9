// How much to trust a registered pair: overlap at the noise level (both ways), the residual
// against the noise and point spacing, how well the matched surfaces constrain all six pose
// parameters, and, where the scanner origins are known, the free-space test (points of one scan
// in the space the other scanner saw through). A fixed, documented set of thresholds turns them
// into a verdict (docs/tools/rtpi-register.md, "Confidence and verdict").
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "robust_icp.h"

namespace pw::reg {

struct ConfidenceThresholds {
  double min_overlap = 0.2;         // the larger of the two overlaps at the noise level
  double max_residual_ratio = 3.0;  // median residual / noise scale
  double min_constraint = 0.003;    // weakest direction's share of the matches
  double max_free_space = 0.05;     // fraction of points in the other scanner's free space
};

struct PairConfidence {
  double noise = 0;            // combined noise of the two scans (m)
  double spacing = 0;          // the larger of the two point spacings (m)
  double match_distance = 0;   // matches: nearest point within this + 3 of its local spacings (m)
  double noise_level = 0;      // |point-to-plane residual| within this counts as overlap (m)
  double overlap_moving = 0;   // fraction of moving samples on the fixed surface
  double overlap_fixed = 0;    // fraction of fixed samples on the moving surface
  double residual_median = 0;  // median |point-to-plane| residual of the matches (m)
  double residual_ratio = 0;   // residual_median / max(noise, spacing / 10)
  double constraint = 0;       // weakest pose direction: smallest normalised eigenvalue
  std::optional<double> free_space;  // worse of the two ways; known origins only
  bool ok = false;
  std::vector<std::string> reasons;  // why not ok, one clause each
  std::string verdict() const { return ok ? "ok" : "doubtful"; }
};

// `T` maps moving points (their own frame) into the fixed frame. Origins are the scanner
// positions in each scan's own frame, where known.
PairConfidence AssessPair(const ScanModel& moving, const ScanModel& fixed, const Eigen::Matrix4d& T,
                          const std::optional<Eigen::Vector3d>& moving_origin,
                          const std::optional<Eigen::Vector3d>& fixed_origin,
                          const ConfidenceThresholds& thresholds = {}, size_t samples = 5000);

}  // namespace pw::reg
