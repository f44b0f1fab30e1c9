// The registration pipeline behind rtpi-register: pairwise alignment (picked pairs with Horn,
// or FPFH + RANSAC when nothing is picked, refined by ICP) and the global alignment of many
// scans (multiview ICP: matches of every scan against every other whose normals agree, edges only
// for real surface overlaps, Huber-weighted point-to-plane pose-graph solves, correspondence
// distance coarse to fine down to about the point spacing).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "confidence.h"
#include "core/progress.h"
#include "core/result.h"
#include "core/vec.h"
#include "pcl_align.h"
#include "pose_graph.h"
#include "rigid.h"
#include "robust_icp.h"

namespace pw::reg {

Eigen::Matrix4d ToMatrix(const RigidPose& p);
RigidPose FromMatrix(const Eigen::Matrix4d& m);
std::vector<core::Vec3d> TransformPoints(const std::vector<core::Vec3d>& p, const RigidPose& T);
// At most `max_points` points drawn at random (seeded, so deterministic; in input order).
std::vector<core::Vec3d> Subsample(const std::vector<core::Vec3d>& p, size_t max_points,
                                   uint64_t seed = 1);
struct OverlapStats {
  double overlap = 0;  // fraction of source sample points with a target point within distance
  double rms = 0;      // RMS distance of those close points
  double median = 0;   // median distance of those close points
  size_t samples = 0, close = 0;
};
// Nearest-neighbour statistics of (a subsample of) `source` against `target`, both in one frame.
OverlapStats EstimateOverlap(const std::vector<core::Vec3d>& source,
                             const std::vector<core::Vec3d>& target, double distance,
                             size_t max_samples = 5000);

struct PairOptions {
  bool use_icp = true;
  // Refinement (robust ICP). start_distance 0: from the start's uncertainty (picks: 3 x their
  // RMS, features: 3 x the larger of their residual and the voxel, a given start:
  // initial_error); final_distance 0: 3 spacings.
  RobustIcpOptions refine;
  double initial_error = 0;      // uncertainty of a given start (m); 0: min(0.5 m, extent / 4)
  FeatureAlignOptions features;  // voxel 0: DefaultVoxel
  AlignOptions horn;
  double overlap_distance = 0;  // 0: the last correspondence distance
  // Scanner origins in the frames of the points given to AlignPair (the free-space test).
  std::optional<Eigen::Vector3d> moving_origin, fixed_origin;
  // Or oriented normals of the points (one per point), where the files carry them.
  const std::vector<core::Vec3d>* moving_normals = nullptr;
  const std::vector<core::Vec3d>* fixed_normals = nullptr;
  ConfidenceThresholds thresholds;
};

struct PairReport {
  std::string coarse;           // "picks", "features" or "initial"
  AlignResult picks;            // when coarse == "picks"
  FeatureAlignResult features;  // when coarse == "features"
  RobustIcpResult icp;          // when ICP ran
  bool icp_ran = false;
  double start_distance = 0;                                // first ICP correspondence distance
  std::string start_from;                                   // what set it
  PairConfidence confidence;                                // of the final transform
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // moving -> fixed
  OverlapStats overlap;                                     // after the final transform
};

// Aligns `moving` onto `fixed`. With picks (a in moving, b in fixed) Horn gives the coarse
// transform (a degenerate or invalid pick set is an error, a mirrored one too); without picks
// FPFH + RANSAC does, unless `initial_only` (then `initial` is the start).
core::Result<PairReport> AlignPair(const std::vector<core::Vec3d>& moving,
                                   const std::vector<core::Vec3d>& fixed,
                                   const std::vector<Eigen::Vector3d>* picks_a,
                                   const std::vector<Eigen::Vector3d>* picks_b,
                                   const std::vector<double>* picks_w, bool initial_only,
                                   const Eigen::Matrix4d& initial, const PairOptions& options);

struct GlobalOptions {
  IcpOptions icp;                   // its max_correspondence_distance is the first round's
  int rounds = 3;                   // each round halves the distance (more until ~3 spacings)
  double min_overlap = 0.05;        // fraction of samples with a compatible match; below: no edge
  size_t icp_source_points = 8000;  // sample points per scan matched against every other scan
  size_t edge_pairs = 1500;         // point pairs kept per (ordered) edge
  size_t fixed = 0;
  bool point_to_plane_graph = true;  // pose-graph pairs carry PCA normals of the target scan
  PoseGraphOptions graph;
  std::vector<std::string> names;  // scan names for messages and reports (else "scan K")
  // A scan whose residual against the others (see GlobalReport::score_*) the joint solve
  // raises by more than this fraction keeps its start pose.
  double keep_start_tolerance = 0.02;
};

struct GlobalEdgeReport {
  size_t i = 0, j = 0;
  double overlap = 0, rms = 0, median = 0;
  size_t pairs = 0;
};

struct GlobalReport {
  std::vector<RigidPose> poses;          // scan frame -> world
  std::vector<GlobalEdgeReport> edges;   // of the last round, measured after the final solve
  double rms_before = 0, rms_after = 0;  // pose-graph RMS of the last round
  double seconds = 0;
  double spacing = 0;     // median point spacing of the scans
  size_t rounds = 0;      // correspondence distances used (coarse to fine)
  size_t iterations = 0;  // match + solve steps over all rounds
  double lever = 0;  // rotation is counted at this arm (half the scans' extent) to test convergence
  // Per scan, at the last distance d: mean over its samples of min(|point-to-plane residual|,
  // d) against the nearest other scan (d where nothing matches), under the start poses and under
  // the solved ones.
  std::vector<double> score_start, score_solved;
  std::vector<bool> kept_start;  // true: the solve raised the score, the start pose was kept
};

core::Result<GlobalReport> RegisterGlobal(const std::vector<std::vector<core::Vec3d>>& scans,
                                          const std::vector<RigidPose>& initial,
                                          const GlobalOptions& options,
                                          const core::ProgressFn& progress = {});

}  // namespace pw::reg
