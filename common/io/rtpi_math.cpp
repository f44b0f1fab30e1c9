#include "io/rtpi.h"

#include <cmath>

namespace pw::io {

core::Vec3d RtpiToLocal(const RtpiSample& s) {
  double c = std::cos(s.phi);
  return {s.r * c * std::cos(s.theta), s.r * c * std::sin(s.theta), s.r * std::sin(s.phi)};
}

RtpiSample LocalToRtpi(const core::Vec3d& p, float intensity) {
  RtpiSample s;
  double h = std::hypot(p.x, p.y);
  s.r = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
  s.theta = std::atan2(p.y, p.x);
  s.phi = std::atan2(p.z, h);
  s.intensity = intensity;
  return s;
}

static core::Vec3d RotateByPose(double w, double x, double y, double z, const core::Vec3d& v) {
  core::Vec3d u{x, y, z};
  core::Vec3d t = 2.0 * core::Cross(u, v);
  return v + w * t + core::Cross(u, t);
}

core::Vec3d PoseApply(const Pose& pose, const core::Vec3d& local) {
  return RotateByPose(pose.qw, pose.qx, pose.qy, pose.qz, local) + pose.t;
}

core::Vec3d PoseApplyInverse(const Pose& pose, const core::Vec3d& world) {
  return RotateByPose(pose.qw, -pose.qx, -pose.qy, -pose.qz, world - pose.t);
}

size_t RtpiScan::point_count() const {
  size_t n = 0;
  for (const auto& s : strips) n += s.samples.size();
  return n;
}

}  // namespace pw::io
