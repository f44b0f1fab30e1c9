// Scan statistics that set registration's defaults (robust point spacing, noise, extent), and
// the pairwise refinement: point-to-plane ICP with Tukey weights over a coarse-to-fine schedule of
// correspondence distances, from the start's uncertainty down to a few point spacings. Plain
// Eigen and our kd-tree; no PCL.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "core/result.h"
#include "core/vec.h"
#include "kdtree.h"

namespace pw::reg {

// `count` indices of [0, n) drawn without replacement by a seeded generator, sorted (all of
// them when n <= count). Random, so that a stride can never alias with the rows of a scan.
std::vector<size_t> RandomSubset(size_t n, size_t count, uint64_t seed);

// The FPFH downsampling leaf: four point spacings, grown by 25% steps until the larger of the
// clouds has at most `max_voxels` occupied voxels.
double DefaultVoxel(const std::vector<core::Vec3d>& a, const std::vector<core::Vec3d>& b,
                    double spacing, size_t max_voxels = 15000);

// One scan as registration sees it: a kd-tree, PCA normals computed on demand (10 neighbours),
// and the statistics the defaults come from. Not thread-safe for the lazy normals.
class ScanModel {
 public:
  explicit ScanModel(std::vector<core::Vec3d> points, uint64_t seed = 1);
  // Orients the normals: towards the scanner `origin` (the scan's own frame), or to the side of
  // the given per-point normals (files with oriented normals, e.g. from denoise). Oriented
  // normals tell the two faces of a wall or a cabinet apart, which the two scanners of a pair
  // often see from opposite sides.
  void Orient(const std::optional<Eigen::Vector3d>& origin,
              const std::vector<core::Vec3d>* normals = nullptr);
  bool oriented() const { return origin_.has_value() || given_ != nullptr; }

  const std::vector<core::Vec3d>& points() const { return tree_.points(); }
  const KdTree& tree() const { return tree_; }
  // Unit normal of point i, or zero where the neighbourhood is degenerate.
  const Eigen::Vector3d& Normal(size_t i) const;
  // The local plane-fit scatter (RMS distance of the 10 neighbours to their plane) at point i.
  double Scatter(size_t i) const;
  // The local point spacing at point i: the distance to its 10th neighbour / 1.8 (10 points of
  // a regular grid of spacing s fill a disc of radius 1.8 s). Terrestrial scans thin out with
  // range, so gates that must admit the true neighbour scale with this, not with spacing().
  double LocalSpacing(size_t i) const;
  // 90th percentile of LocalSpacing over the sample: the radius of nearest-point queries.
  double wide_spacing() const { return wide_spacing_; }

  // Median nearest-neighbour distance over a random sample of 1000 points: a few far range
  // returns do not move it (unlike the bounding box).
  double spacing() const { return spacing_; }
  // Median of the local plane-fit scatter over the same sample: the noise level of the scan.
  double noise() const { return noise_; }
  // Robust extent: twice the 90th percentile of the distance from the median point.
  double extent() const { return extent_; }
  Eigen::Vector3d centre() const { return centre_; }

 private:
  void Compute(size_t i) const;
  KdTree tree_;
  mutable std::vector<Eigen::Vector3d> normal_;
  mutable std::vector<float> scatter_, local_;
  mutable std::vector<uint8_t> done_;
  double spacing_ = 0, noise_ = 0, extent_ = 0, wide_spacing_ = 0;
  std::optional<Eigen::Vector3d> origin_;
  const std::vector<core::Vec3d>* given_ = nullptr;
  Eigen::Vector3d centre_ = Eigen::Vector3d::Zero();
};

// The vertical of a levelled scan from its data: the dominant normal direction near `approx`.
// The unit normals of a random sample (2000 points) within `window_deg` of +-approx are averaged
// (each on approx's side), then twice more within 5 degrees of that mean; floors, ceilings and
// table tops are horizontal, so their normals give the vertical to a fraction of a degree.
// An error when fewer than 5% of the sample's normals lie within the window (no horizontal
// surface to go by).
core::Result<Eigen::Vector3d> DominantUp(const ScanModel& scan, const Eigen::Vector3d& approx,
                                         double window_deg = 20);

struct RobustIcpOptions {
  double start_distance = 0;  // first correspondence distance (m); required > 0
  double final_distance = 0;  // last one (m); 0: 3 spacings of the fixed scan
  size_t samples = 8000;      // moving points used (random, seeded)
  int iterations = 30;        // per distance at most
  // Weight of a point-to-point term. 0 (pure point-to-plane) by default: with the densities of
  // terrestrial scans, which fall with range, nearest points pull towards the denser scanner.
  double point_weight = 0;
  uint64_t seed = 1;
};

struct RobustIcpResult {
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // moving -> fixed
  std::vector<double> schedule;                             // distances used, coarse to fine
  int iterations = 0;                                       // over all distances
  size_t matches = 0;                                       // at the last distance
  double seconds = 0;
};

// Aligns `moving` (points in their own frame) onto `fixed`, starting from `initial`. Each
// distance d of the schedule (d0, d0/2, ... down to final_distance) iterates: nearest fixed
// point within d of every sample, residual r = n.(T p - q) along the fixed normal, Tukey weight
// (1 - (r/d)^2)^2, one Gauss-Newton step of the 6 pose parameters about the matches' centroid.
// Matches also need normals within 30 degrees (the same side where both scans are oriented).
core::Result<RobustIcpResult> RobustIcp(const ScanModel& moving, const ScanModel& fixed,
                                        const Eigen::Matrix4d& initial,
                                        const RobustIcpOptions& options);

}  // namespace pw::reg
