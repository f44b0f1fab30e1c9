// FPFH features + SampleConsensusPrerejective behind pcl_align.h (one of the two files that
// include PCL).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <pcl/features/fpfh.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/sample_consensus_prerejective.h>
#include <pcl/search/kdtree.h>

#include "pcl_align.h"

namespace pw::reg {

namespace {

using PointT = pcl::PointNormal;
using Cloud = pcl::PointCloud<PointT>;
using Features = pcl::PointCloud<pcl::FPFHSignature33>;

struct Prepared {
  Cloud::Ptr cloud;
  Features::Ptr features;
};

core::Result<Prepared> Prepare(const std::vector<core::Vec3d>& p, const Eigen::Vector3d& offset,
                               const core::Vec3d& viewpoint, double voxel, double normal_radius,
                               double feature_radius, const char* which) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr raw(new pcl::PointCloud<pcl::PointXYZ>);
  raw->resize(p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    (*raw)[i].x = float(p[i].x - offset.x());
    (*raw)[i].y = float(p[i].y - offset.y());
    (*raw)[i].z = float(p[i].z - offset.z());
  }
  pcl::PointCloud<pcl::PointXYZ> down;
  pcl::VoxelGrid<pcl::PointXYZ> vg;
  vg.setInputCloud(raw);
  vg.setLeafSize(float(voxel), float(voxel), float(voxel));
  vg.filter(down);
  Prepared out;
  out.cloud.reset(new Cloud);
  out.cloud->resize(down.size());
  for (size_t i = 0; i < down.size(); ++i) {
    (*out.cloud)[i].x = down[i].x;
    (*out.cloud)[i].y = down[i].y;
    (*out.cloud)[i].z = down[i].z;
  }
  if (out.cloud->size() < 10)
    return core::Fail("feature alignment: ", which, " has only ", std::to_string(down.size()),
                      " points after voxel downsampling (leaf ", std::to_string(voxel), ")");
  pcl::search::KdTree<PointT>::Ptr tree(new pcl::search::KdTree<PointT>);
  pcl::NormalEstimation<PointT, PointT> ne;
  ne.setInputCloud(out.cloud);
  ne.setSearchMethod(tree);
  ne.setRadiusSearch(normal_radius);
  ne.setViewPoint(float(viewpoint.x - offset.x()), float(viewpoint.y - offset.y()),
                  float(viewpoint.z - offset.z()));
  ne.compute(*out.cloud);
  // Points without a normal (too few neighbours) are dropped.
  Cloud::Ptr ok(new Cloud);
  for (const auto& q : *out.cloud)
    if (std::isfinite(q.normal_x) && std::isfinite(q.normal_y) && std::isfinite(q.normal_z))
      ok->push_back(q);
  out.cloud = ok;
  if (out.cloud->size() < 10)
    return core::Fail("feature alignment: ", which, ": too few points with normals");
  pcl::FPFHEstimation<PointT, PointT, pcl::FPFHSignature33> fe;
  fe.setInputCloud(out.cloud);
  fe.setInputNormals(out.cloud);
  fe.setSearchMethod(tree);
  fe.setRadiusSearch(feature_radius);
  out.features.reset(new Features);
  fe.compute(*out.features);
  return out;
}

}  // namespace

core::Result<FeatureAlignResult> FeatureAlign(const std::vector<core::Vec3d>& source,
                                              const std::vector<core::Vec3d>& target,
                                              const FeatureAlignOptions& o) {
  if (source.size() < 10 || target.size() < 10)
    return core::Fail("feature alignment: need at least 10 points per cloud");
  const auto t0 = std::chrono::steady_clock::now();
  auto bbox_diag = [](const std::vector<core::Vec3d>& p) {
    core::Vec3d lo = p[0], hi = p[0];
    for (const auto& q : p)
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], q[a]);
        hi[a] = std::max(hi[a], q[a]);
      }
    return core::Norm(hi - lo);
  };
  const double voxel = o.voxel > 0 ? o.voxel : std::max(bbox_diag(source), bbox_diag(target)) / 100;
  if (!(voxel > 0) || !std::isfinite(voxel)) return core::Fail("feature alignment: bad voxel size");
  const double nr = o.normal_radius > 0 ? o.normal_radius : 2 * voxel;
  const double fr = o.feature_radius > 0 ? o.feature_radius : 5 * voxel;
  const double md = o.max_correspondence_distance > 0 ? o.max_correspondence_distance : 1.5 * voxel;
  // One common offset (the target's first point) keeps float coordinates small.
  const Eigen::Vector3d offset(target[0].x, target[0].y, target[0].z);
  PW_TRY_ASSIGN(Prepared src, Prepare(source, offset, o.source_viewpoint, voxel, nr, fr, "source"));
  PW_TRY_ASSIGN(Prepared tgt, Prepare(target, offset, o.target_viewpoint, voxel, nr, fr, "target"));
  std::srand(o.seed);  // SampleConsensusPrerejective draws with rand()
  pcl::SampleConsensusPrerejective<PointT, PointT, pcl::FPFHSignature33> sac;
  sac.setInputSource(src.cloud);
  sac.setSourceFeatures(src.features);
  sac.setInputTarget(tgt.cloud);
  sac.setTargetFeatures(tgt.features);
  sac.setMaximumIterations(o.max_iterations);
  sac.setNumberOfSamples(o.samples);
  sac.setCorrespondenceRandomness(o.correspondence_randomness);
  sac.setSimilarityThreshold(float(o.similarity_threshold));
  sac.setMaxCorrespondenceDistance(md);
  sac.setInlierFraction(float(o.inlier_fraction));
  Cloud aligned;
  sac.align(aligned);
  FeatureAlignResult r;
  r.converged = sac.hasConverged();
  r.inliers = sac.getInliers().size();
  r.source_keypoints = src.cloud->size();
  r.target_keypoints = tgt.cloud->size();
  r.fitness = sac.getFitnessScore(md);
  const Eigen::Matrix4d local = sac.getFinalTransformation().cast<double>();
  // Back to the original frames: T = Tr(offset) * local * Tr(-offset).
  Eigen::Matrix4d A = Eigen::Matrix4d::Identity(), B = Eigen::Matrix4d::Identity();
  A.topRightCorner<3, 1>() = offset;
  B.topRightCorner<3, 1>() = -offset;
  r.transform = A * local * B;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!r.transform.allFinite()) return core::Fail("feature alignment: non-finite transform");
  return r;
}

}  // namespace pw::reg
