// The registration pipeline behind rtpi-register: pairwise alignment (picked pairs with Horn,
// or FPFH + RANSAC when nothing is picked, refined by ICP) and the global alignment of many
// scans (multiview ICP: matches of every scan against every other whose normals agree, edges only
// for real surface overlaps, Huber-weighted point-to-plane pose-graph solves, correspondence
// distance coarse to fine down to about the point spacing).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/result.h"
#include "core/vec.h"
#include "pcl_align.h"
#include "pose_graph.h"
#include "rigid.h"

namespace pw::reg {

Eigen::Matrix4d ToMatrix(const RigidPose& p);
RigidPose FromMatrix(const Eigen::Matrix4d& m);
std::vector<core::Vec3d> TransformPoints(const std::vector<core::Vec3d>& p, const RigidPose& T);
// Every k-th point so that at most `max_points` remain (deterministic).
std::vector<core::Vec3d> Subsample(const std::vector<core::Vec3d>& p, size_t max_points);

struct OverlapStats {
  double overlap = 0;   // fraction of source sample points with a target point within distance
  double rms = 0;       // RMS distance of those close points
  double median = 0;    // median distance of those close points
  size_t samples = 0, close = 0;
};
// Nearest-neighbour statistics of (a subsample of) `source` against `target`, both in one frame.
OverlapStats EstimateOverlap(const std::vector<core::Vec3d>& source,
                             const std::vector<core::Vec3d>& target, double distance,
                             size_t max_samples = 5000);

struct PairOptions {
  bool use_icp = true;
  IcpOptions icp;
  FeatureAlignOptions features;
  AlignOptions horn;
  double overlap_distance = 0;  // 0: icp.max_correspondence_distance
};

struct PairReport {
  std::string coarse;              // "picks", "features" or "initial"
  AlignResult picks;               // when coarse == "picks"
  FeatureAlignResult features;     // when coarse == "features"
  IcpResult icp;                   // when ICP ran
  bool icp_ran = false;
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // moving -> fixed
  OverlapStats overlap;            // after the final transform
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
  IcpOptions icp;                  // its max_correspondence_distance is the first round's
  int rounds = 3;                  // each round halves the distance (more until ~3 spacings)
  double min_overlap = 0.05;       // fraction of samples with a compatible match; below: no edge
  size_t icp_source_points = 8000; // sample points per scan matched against every other scan
  size_t edge_pairs = 1500;        // point pairs kept per (ordered) edge
  size_t fixed = 0;
  bool point_to_plane_graph = true;  // pose-graph pairs carry PCA normals of the target scan
  PoseGraphOptions graph;
};

struct GlobalEdgeReport {
  size_t i = 0, j = 0;
  double overlap = 0, rms = 0, median = 0;
  size_t pairs = 0;
};

struct GlobalReport {
  std::vector<RigidPose> poses;    // scan frame -> world
  std::vector<GlobalEdgeReport> edges;  // of the last round, measured after the final solve
  double rms_before = 0, rms_after = 0;  // pose-graph RMS of the last round
  double seconds = 0;
  double spacing = 0;      // median point spacing of the scans
  size_t rounds = 0;       // correspondence distances used (coarse to fine)
  size_t iterations = 0;   // match + solve steps over all rounds
};

core::Result<GlobalReport> RegisterGlobal(const std::vector<std::vector<core::Vec3d>>& scans,
                                          const std::vector<RigidPose>& initial,
                                          const GlobalOptions& options,
                                          const core::ProgressFn& progress = {});

}  // namespace pw::reg
