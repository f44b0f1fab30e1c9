// Pairwise rigid alignment backed by PCL (pcl_icp.cpp: ICP; pcl_features.cpp: FPFH + RANSAC).
// Only Eigen and plain types here. Both clouds are shifted by the target's centroid in double
// before PCL sees them (PCL works in float), and the transforms are returned in the original
// frames: target_point ~ T * source_point.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/result.h"
#include "core/vec.h"

namespace pw::reg {

struct IcpOptions {
  int max_iterations = 50;
  double max_correspondence_distance = 0.05;
  double transformation_epsilon = 1e-8;
  double euclidean_fitness_epsilon = 0;  // 0: off (PCL's default is off as well)
  bool point_to_plane = false;           // point-to-plane: target normals from k neighbours
  int normal_k = 10;
  bool reciprocal = false;
};

struct IcpResult {
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // source -> target
  bool converged = false;
  double fitness = 0;  // PCL's fitness score: mean squared distance of close pairs
  double seconds = 0;
};

core::Result<IcpResult> IcpAlign(const std::vector<core::Vec3d>& source,
                                 const std::vector<core::Vec3d>& target,
                                 const Eigen::Matrix4d& initial, const IcpOptions& options);

struct FeatureAlignOptions {
  double voxel = 0;           // downsampling leaf (0: DefaultVoxel from the point spacing)
  double normal_radius = 0;   // 0: 2 * voxel
  double feature_radius = 0;  // 0: 5 * voxel
  int max_iterations = 50000;
  int samples = 3;
  int correspondence_randomness = 5;
  double similarity_threshold = 0.9;       // edge-length ratio of the prerejective test
  double max_correspondence_distance = 0;  // inlier distance; 0: 1.5 * voxel
  double inlier_fraction = 0.25;
  core::Vec3d source_viewpoint, target_viewpoint;  // normals are flipped towards these
  // Or, where the scans carry oriented normals (pw-prep denoise writes them, facing the scanner),
  // each keypoint's normal takes the side of its nearest input point's normal. One per point.
  const std::vector<core::Vec3d>* source_normals = nullptr;
  const std::vector<core::Vec3d>* target_normals = nullptr;
  unsigned seed = 1;
  // Levelled scans (a terrestrial scanner on a levelled tripod, or one with a tilt compensator):
  // both clouds share the vertical `up`, so the search is over the heading about `up` and a
  // translation only (4 degrees of freedom). A symmetric room can then no longer be matched
  // upside down. Hypotheses come from pairs of FPFH matches (our own RANSAC, not PCL's).
  bool levelled = false;
  core::Vec3d up{0, 0, 1};
  double max_tilt_deg = 0;  // 6-DOF mode: reject results tipping `up` more than this (0: off)
};

struct FeatureAlignResult {
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // source -> target
  bool converged = false;
  size_t inliers = 0;
  size_t source_keypoints = 0, target_keypoints = 0;
  double fitness = 0;
  double seconds = 0;
  size_t hypotheses = 0;  // levelled mode: hypotheses that passed the pair test
  double tilt_deg = 0;    // angle between `up` and the transform's image of it
  double voxel = 0;       // the downsampling leaf used
};

// Coarse alignment from FPFH features with PCL's SampleConsensusPrerejective (RANSAC that
// rejects poor samples by edge-length similarity before scoring them), or, with `levelled`, the
// 4-DOF search described above.
core::Result<FeatureAlignResult> FeatureAlign(const std::vector<core::Vec3d>& source,
                                              const std::vector<core::Vec3d>& target,
                                              const FeatureAlignOptions& options);

}  // namespace pw::reg
