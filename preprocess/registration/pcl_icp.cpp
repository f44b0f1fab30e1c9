// PCL's IterativeClosestPoint behind pcl_align.h (one of the two files that include PCL).
#include <pcl/features/normal_3d.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation_point_to_plane_lls.h>
#include <pcl/search/kdtree.h>
#include <chrono>
#include <cmath>

#include "pcl_align.h"

namespace pw::reg {

namespace {

Eigen::Vector3d Centroid(const std::vector<core::Vec3d>& p) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  if (p.empty()) return c;
  const Eigen::Vector3d o(p[0].x, p[0].y, p[0].z);
  for (const auto& x : p) c += Eigen::Vector3d(x.x, x.y, x.z) - o;
  return c / double(p.size()) + o;
}

template <class PointT>
typename pcl::PointCloud<PointT>::Ptr ToCloud(const std::vector<core::Vec3d>& p,
                                              const Eigen::Matrix4d& T) {
  typename pcl::PointCloud<PointT>::Ptr c(new pcl::PointCloud<PointT>);
  c->resize(p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    const Eigen::Vector3d q = T.topLeftCorner<3, 3>() * Eigen::Vector3d(p[i].x, p[i].y, p[i].z) +
                              T.topRightCorner<3, 1>();
    (*c)[i].x = float(q.x());
    (*c)[i].y = float(q.y());
    (*c)[i].z = float(q.z());
  }
  return c;
}

Eigen::Matrix4d Translation(const Eigen::Vector3d& t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topRightCorner<3, 1>() = t;
  return m;
}

}  // namespace

core::Result<IcpResult> IcpAlign(const std::vector<core::Vec3d>& source,
                                 const std::vector<core::Vec3d>& target,
                                 const Eigen::Matrix4d& initial, const IcpOptions& o) {
  if (source.size() < 3 || target.size() < 3)
    return core::Fail("icp: need at least 3 points in each cloud (source ",
                      std::to_string(source.size()), ", target ", std::to_string(target.size()),
                      ")");
  if (!initial.allFinite()) return core::Fail("icp: initial transform is not finite");
  if (!(o.max_correspondence_distance > 0)) return core::Fail("icp: max distance must be > 0");
  const auto t0 = std::chrono::steady_clock::now();
  // Work in a frame centred on the target: local = world - c.
  const Eigen::Vector3d c = Centroid(target);
  const Eigen::Matrix4d to_local = Translation(-c), from_local = Translation(c);
  // Source is given to PCL already moved by the initial guess (PCL's own guess path is float).
  const Eigen::Matrix4d src_T = to_local * initial;
  IcpResult res;
  Eigen::Matrix4d delta = Eigen::Matrix4d::Identity();  // in the local frame
  if (!o.point_to_plane) {
    auto src = ToCloud<pcl::PointXYZ>(source, src_T);
    auto tgt = ToCloud<pcl::PointXYZ>(target, to_local);
    pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ, double> icp;
    icp.setInputSource(src);
    icp.setInputTarget(tgt);
    icp.setMaximumIterations(o.max_iterations);
    icp.setTransformationEpsilon(o.transformation_epsilon);
    icp.setMaxCorrespondenceDistance(o.max_correspondence_distance);
    if (o.euclidean_fitness_epsilon > 0)
      icp.setEuclideanFitnessEpsilon(o.euclidean_fitness_epsilon);
    icp.setUseReciprocalCorrespondences(o.reciprocal);
    pcl::PointCloud<pcl::PointXYZ> out;
    icp.align(out);
    res.converged = icp.hasConverged();
    delta = icp.getFinalTransformation();
    res.fitness = icp.getFitnessScore(o.max_correspondence_distance);
  } else {
    using PointT = pcl::PointNormal;
    auto src = ToCloud<PointT>(source, src_T);
    auto tgt = ToCloud<PointT>(target, to_local);
    pcl::NormalEstimation<PointT, PointT> ne;
    ne.setSearchMethod(pcl::search::KdTree<PointT>::Ptr(new pcl::search::KdTree<PointT>));
    ne.setKSearch(std::max(3, o.normal_k));
    for (auto* cloud : {&src, &tgt}) {
      ne.setInputCloud(*cloud);
      pcl::PointCloud<PointT> with_normals = **cloud;
      ne.compute(with_normals);
      for (size_t i = 0; i < with_normals.size(); ++i) {
        (**cloud)[i].normal_x = with_normals[i].normal_x;
        (**cloud)[i].normal_y = with_normals[i].normal_y;
        (**cloud)[i].normal_z = with_normals[i].normal_z;
      }
    }
    // Drop target points whose normal could not be estimated (NaN).
    pcl::PointCloud<PointT>::Ptr tgt_ok(new pcl::PointCloud<PointT>);
    for (const auto& p : *tgt)
      if (std::isfinite(p.normal_x) && std::isfinite(p.normal_y) && std::isfinite(p.normal_z))
        tgt_ok->push_back(p);
    if (tgt_ok->size() < 3) return core::Fail("icp: too few target normals for point-to-plane");
    pcl::IterativeClosestPoint<PointT, PointT, double> icp;
    icp.setTransformationEstimation(
        pcl::registration::TransformationEstimationPointToPlaneLLS<PointT, PointT, double>::Ptr(
            new pcl::registration::TransformationEstimationPointToPlaneLLS<PointT, PointT,
                                                                           double>));
    icp.setInputSource(src);
    icp.setInputTarget(tgt_ok);
    icp.setMaximumIterations(o.max_iterations);
    icp.setTransformationEpsilon(o.transformation_epsilon);
    icp.setMaxCorrespondenceDistance(o.max_correspondence_distance);
    if (o.euclidean_fitness_epsilon > 0)
      icp.setEuclideanFitnessEpsilon(o.euclidean_fitness_epsilon);
    pcl::PointCloud<PointT> out;
    icp.align(out);
    res.converged = icp.hasConverged();
    delta = icp.getFinalTransformation();
    res.fitness = icp.getFitnessScore(o.max_correspondence_distance);
  }
  if (!delta.allFinite()) return core::Fail("icp: PCL returned a non-finite transform");
  res.transform = from_local * delta * src_T;
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace pw::reg
