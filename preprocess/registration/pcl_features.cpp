// FPFH features + SampleConsensusPrerejective behind pcl_align.h (one of the two files that
// include PCL).
#include <pcl/features/fpfh.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/sample_consensus_prerejective.h>
#include <pcl/search/kdtree.h>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "pcl_align.h"
#include "robust_icp.h"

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
                               const core::Vec3d& viewpoint,
                               const std::vector<core::Vec3d>* oriented, double voxel,
                               double normal_radius, double feature_radius, const char* which) {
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
  if (oriented && oriented->size() == p.size()) {
    pcl::KdTreeFLANN<pcl::PointXYZ> near;
    near.setInputCloud(raw);
    std::vector<int> i1(1);
    std::vector<float> d1(1);
    for (auto& q : *out.cloud) {
      pcl::PointXYZ x;
      x.x = q.x;
      x.y = q.y;
      x.z = q.z;
      if (near.nearestKSearch(x, 1, i1, d1) != 1) continue;
      const core::Vec3d& n = (*oriented)[size_t(i1[0])];
      if (q.normal_x * n.x + q.normal_y * n.y + q.normal_z * n.z < 0) {
        q.normal_x = -q.normal_x;
        q.normal_y = -q.normal_y;
        q.normal_z = -q.normal_z;
      }
    }
  }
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

bool Finite(const pcl::FPFHSignature33& f) {
  for (float v : f.histogram)
    if (!std::isfinite(v)) return false;
  return true;
}

// The 4-DOF search for levelled scans, in the shared offset frame. Returns the transform in
// that frame (source -> target) and fills the statistics of `r`.
core::Result<Eigen::Matrix4d> LevelledSearch(const Prepared& src, const Prepared& tgt, double md,
                                             double voxel, const FeatureAlignOptions& o,
                                             FeatureAlignResult& r) {
  Eigen::Vector3d up(o.up.x, o.up.y, o.up.z);
  if (!(up.norm() > 0) || !up.allFinite()) return core::Fail("feature alignment: bad up vector");
  up.normalize();
  // U turns `up` onto +z; the search runs in that frame.
  const Eigen::Matrix3d U =
      Eigen::Quaterniond::FromTwoVectors(up, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  auto lift = [&](const Cloud& c) {
    std::vector<Eigen::Vector3d> v(c.size());
    for (size_t i = 0; i < c.size(); ++i) v[i] = U * Eigen::Vector3d(c[i].x, c[i].y, c[i].z);
    return v;
  };
  const std::vector<Eigen::Vector3d> ps = lift(*src.cloud), pt = lift(*tgt.cloud);
  // Feature matches: each source keypoint with its k nearest target features.
  const int k = std::max(1, o.correspondence_randomness);
  pcl::KdTreeFLANN<pcl::FPFHSignature33> ftree;
  ftree.setInputCloud(tgt.features);
  std::vector<std::pair<uint32_t, uint32_t>> matches;
  std::vector<int> idx(static_cast<size_t>(k));
  std::vector<float> d2(static_cast<size_t>(k));
  for (size_t i = 0; i < src.features->size(); ++i) {
    if (!Finite((*src.features)[i])) continue;
    const int n = ftree.nearestKSearch((*src.features)[i], k, idx, d2);
    for (int j = 0; j < n; ++j) matches.emplace_back(uint32_t(i), uint32_t(idx[size_t(j)]));
  }
  if (matches.size() < 2) return core::Fail("feature alignment: fewer than 2 feature matches");
  std::mt19937_64 rng(o.seed);
  // A fixed random subset of the matches scores the hypotheses (the inlier count estimate).
  std::vector<uint32_t> probe(std::min<size_t>(matches.size(), 3000));
  {
    std::uniform_int_distribution<size_t> any(0, matches.size() - 1);
    for (auto& q : probe) q = uint32_t(any(rng));
  }
  struct Hyp {
    double c = 1, s = 0;
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    size_t votes = 0;
  };
  auto apply = [](const Hyp& h, const Eigen::Vector3d& p) {
    return Eigen::Vector3d(h.c * p.x() - h.s * p.y() + h.t.x(), h.s * p.x() + h.c * p.y() + h.t.y(),
                           p.z() + h.t.z());
  };
  const double md2 = md * md;
  auto votes = [&](const Hyp& h) {
    size_t v = 0;
    for (uint32_t m : probe)
      v += (apply(h, ps[matches[m].first]) - pt[matches[m].second]).squaredNorm() < md2;
    return v;
  };
  const double min_sep = 10 * voxel;  // closer pairs give a poorly determined heading
  constexpr size_t kKeep = 8;
  std::vector<Hyp> top;
  std::uniform_int_distribution<size_t> pick(0, matches.size() - 1);
  for (int it = 0; it < o.max_iterations; ++it) {
    const auto& a = matches[pick(rng)];
    const auto& b = matches[pick(rng)];
    const Eigen::Vector3d dp = ps[b.first] - ps[a.first], dq = pt[b.second] - pt[a.second];
    const double lp = std::hypot(dp.x(), dp.y()), lq = std::hypot(dq.x(), dq.y());
    if (lp < min_sep || std::abs(lp - lq) > md || std::abs(dp.z() - dq.z()) > md) continue;
    ++r.hypotheses;
    Hyp h;
    const double yaw = std::atan2(dq.y(), dq.x()) - std::atan2(dp.y(), dp.x());
    h.c = std::cos(yaw);
    h.s = std::sin(yaw);
    const Eigen::Vector3d mp = 0.5 * (ps[a.first] + ps[b.first]);
    const Eigen::Vector3d mq = 0.5 * (pt[a.second] + pt[b.second]);
    h.t = mq - apply(Hyp{h.c, h.s, Eigen::Vector3d::Zero(), 0}, mp);
    h.votes = votes(h);
    if (top.size() < kKeep || h.votes > top.back().votes) {
      top.push_back(h);
      std::sort(top.begin(), top.end(),
                [](const Hyp& x, const Hyp& y) { return x.votes > y.votes; });
      if (top.size() > kKeep) top.pop_back();
    }
  }
  if (top.empty())
    return core::Fail("feature alignment: no pair of feature matches agreed in length");
  // Refine each kept hypothesis by least squares over its inlier matches (heading from the
  // centred horizontal components, then the translation), then keep the one that puts the most
  // source keypoints next to a target keypoint: the geometric overlap decides, not the votes.
  pcl::KdTreeFLANN<PointT> gtree;
  gtree.setInputCloud(tgt.cloud);
  const size_t step = std::max<size_t>(1, ps.size() / 3000);
  struct Overlap {
    size_t samples = 0, close = 0;
    double sum2 = 0;  // squared distances of the close ones
    double fraction() const { return samples ? double(close) / double(samples) : 0.0; }
  };
  auto overlap = [&](const Hyp& h) {
    Overlap ov;
    std::vector<int> i1(1);
    std::vector<float> e1(1);
    for (size_t i = 0; i < ps.size(); i += step, ++ov.samples) {
      const Eigen::Vector3d q = U.transpose() * apply(h, ps[i]);
      PointT p;
      p.x = float(q.x());
      p.y = float(q.y());
      p.z = float(q.z());
      if (gtree.nearestKSearch(p, 1, i1, e1) == 1 && double(e1[0]) < md2) {
        ++ov.close;
        ov.sum2 += double(e1[0]);
      }
    }
    return ov;
  };
  Overlap best_ov;
  bool any = false;
  Hyp best;
  size_t best_inliers = 0;
  for (Hyp h : top) {
    size_t inl = 0;
    for (int pass = 0; pass < 3; ++pass) {
      Eigen::Vector3d cp = Eigen::Vector3d::Zero(), cq = Eigen::Vector3d::Zero();
      std::vector<uint32_t> in;
      for (uint32_t m = 0; m < matches.size(); ++m)
        if ((apply(h, ps[matches[m].first]) - pt[matches[m].second]).squaredNorm() < md2)
          in.push_back(m);
      if (in.size() < 2) break;
      for (uint32_t m : in) cp += ps[matches[m].first], cq += pt[matches[m].second];
      cp /= double(in.size());
      cq /= double(in.size());
      double sc = 0, ss = 0;
      for (uint32_t m : in) {
        const Eigen::Vector3d a = ps[matches[m].first] - cp, b = pt[matches[m].second] - cq;
        sc += a.x() * b.x() + a.y() * b.y();
        ss += a.x() * b.y() - a.y() * b.x();
      }
      const double yaw = std::atan2(ss, sc);
      h.c = std::cos(yaw);
      h.s = std::sin(yaw);
      h.t = cq - apply(Hyp{h.c, h.s, Eigen::Vector3d::Zero(), 0}, cp);
      inl = in.size();
    }
    const Overlap ov = overlap(h);
    if (!any || ov.fraction() > best_ov.fraction()) {
      any = true;
      best_ov = ov;
      best = h;
      best_inliers = inl;
    }
  }
  r.inliers = best_inliers;
  r.fitness = best_ov.close ? best_ov.sum2 / double(best_ov.close) : 0;
  r.converged = best_ov.fraction() >= o.inlier_fraction;
  Eigen::Matrix3d Rz;
  Rz << best.c, -best.s, 0, best.s, best.c, 0, 0, 0, 1;
  Eigen::Matrix4d local = Eigen::Matrix4d::Identity();
  local.topLeftCorner<3, 3>() = U.transpose() * Rz * U;
  local.topRightCorner<3, 1>() = U.transpose() * best.t;
  return local;
}

}  // namespace

core::Result<FeatureAlignResult> FeatureAlign(const std::vector<core::Vec3d>& source,
                                              const std::vector<core::Vec3d>& target,
                                              const FeatureAlignOptions& o) {
  if (source.size() < 10 || target.size() < 10)
    return core::Fail("feature alignment: need at least 10 points per cloud");
  const auto t0 = std::chrono::steady_clock::now();
  double voxel = o.voxel;
  if (!(voxel > 0)) {
    const ScanModel ms(source), mt(target);
    voxel = DefaultVoxel(source, target, std::max(ms.spacing(), mt.spacing()));
  }
  if (!(voxel > 0) || !std::isfinite(voxel)) return core::Fail("feature alignment: bad voxel size");
  const double nr = o.normal_radius > 0 ? o.normal_radius : 2 * voxel;
  const double fr = o.feature_radius > 0 ? o.feature_radius : 5 * voxel;
  const double md = o.max_correspondence_distance > 0 ? o.max_correspondence_distance : 1.5 * voxel;
  // One common offset (the target's first point) keeps float coordinates small.
  const Eigen::Vector3d offset(target[0].x, target[0].y, target[0].z);
  PW_TRY_ASSIGN(Prepared src, Prepare(source, offset, o.source_viewpoint, o.source_normals, voxel,
                                      nr, fr, "source"));
  PW_TRY_ASSIGN(Prepared tgt, Prepare(target, offset, o.target_viewpoint, o.target_normals, voxel,
                                      nr, fr, "target"));
  FeatureAlignResult r;
  r.voxel = voxel;
  r.source_keypoints = src.cloud->size();
  r.target_keypoints = tgt.cloud->size();
  Eigen::Matrix4d local;
  if (o.levelled) {
    PW_TRY_ASSIGN(local, LevelledSearch(src, tgt, md, voxel, o, r));
  } else {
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
    r.converged = sac.hasConverged();
    r.inliers = sac.getInliers().size();
    r.fitness = sac.getFitnessScore(md);
    local = sac.getFinalTransformation().cast<double>();
  }
  {
    Eigen::Vector3d up(o.up.x, o.up.y, o.up.z);
    if (up.norm() > 0) {
      up.normalize();
      const double c = std::clamp((local.topLeftCorner<3, 3>() * up).dot(up), -1.0, 1.0);
      r.tilt_deg = std::acos(c) * 180 / M_PI;
      if (!o.levelled && o.max_tilt_deg > 0 && r.tilt_deg > o.max_tilt_deg) r.converged = false;
    }
  }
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
