#include "confidence.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace pw::reg {

namespace {

Eigen::Vector3d E3(const core::Vec3d& v) { return {v.x, v.y, v.z}; }

std::string Fmt(const char* f, double a, double b) {
  char buf[160];
  std::snprintf(buf, sizeof buf, f, a, b);
  return buf;
}

struct OneWay {
  double overlap = 0;
  std::vector<double> residuals;
  Eigen::Matrix<double, 6, 6> info = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  size_t matches = 0;
};

// Samples of `a` (mapped by T into b's frame) against b.
OneWay Measure(const ScanModel& a, const ScanModel& b, const Eigen::Matrix4d& T, double match_d,
               double level, size_t samples) {
  OneWay w;
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = T.topRightCorner<3, 1>();
  const auto idx = RandomSubset(a.points().size(), samples, 7);
  const double cos30 = std::cos(30.0 * M_PI / 180);
  size_t on = 0;
  std::vector<Eigen::Vector3d> ys, ns;
  for (size_t i : idx) {
    const Eigen::Vector3d y = R * E3(a.points()[i]) + t;
    Neighbor nb;
    if (!b.tree().Nearest({y.x(), y.y(), y.z()}, match_d + 3 * b.wide_spacing(), nb)) continue;
    const Eigen::Vector3d& nbn = b.Normal(nb.index);
    if (nbn.squaredNorm() == 0) continue;
    const double gate = match_d + 3 * b.LocalSpacing(nb.index);
    if (nb.sqr_distance > gate * gate) continue;
    const double r = std::abs(nbn.dot(y - E3(b.points()[nb.index])));
    w.residuals.push_back(r);
    const Eigen::Vector3d na = R * a.Normal(i);
    const bool same_side = a.oriented() && b.oriented();
    const double cn = na.dot(nbn);
    const bool agree = na.squaredNorm() == 0 || (same_side ? cn : std::abs(cn)) >= cos30;
    if (r <= level && agree) {
      ++on;
      ys.push_back(y);
      ns.push_back(nbn);
    }
  }
  w.overlap = idx.empty() ? 0 : double(on) / double(idx.size());
  w.matches = ys.size();
  for (const auto& y : ys) w.centre += y;
  if (!ys.empty()) w.centre /= double(ys.size());
  for (size_t k = 0; k < ys.size(); ++k) {
    Eigen::Matrix<double, 6, 1> J;
    J << (ys[k] - w.centre).cross(ns[k]), ns[k];
    w.info += J * J.transpose();
  }
  return w;
}

// A depth map of a scan seen from its origin: the nearest range per angular bin.
class DepthMap {
 public:
  DepthMap(const ScanModel& s, const Eigen::Vector3d& origin) : o_(origin) {
    const auto& p = s.points();
    const auto idx = RandomSubset(p.size(), 2000, 3);
    std::vector<double> ang;
    std::vector<Neighbor> nb;
    for (size_t i : idx) {
      s.tree().KnnSearch(p[i], 2, nb);
      const double r = (E3(p[i]) - o_).norm();
      if (nb.size() == 2 && r > 0 && nb[1].sqr_distance > 0)
        ang.push_back(std::sqrt(nb[1].sqr_distance) / r);
    }
    if (ang.empty()) return;
    std::nth_element(ang.begin(), ang.begin() + long(ang.size() / 2), ang.end());
    // Bins of two angular spacings (at least 0.05 degrees, at most 4 million bins).
    bin_ = std::max({2 * ang[ang.size() / 2], 0.05 * M_PI / 180, std::sqrt(2 * M_PI * M_PI / 4e6)});
    na_ = int(std::ceil(2 * M_PI / bin_));
    ne_ = int(std::ceil(M_PI / bin_));
    range_.assign(size_t(na_) * size_t(ne_), std::numeric_limits<float>::infinity());
    for (const auto& q : p) {
      int a, e;
      double r;
      if (!Bin(E3(q), a, e, r)) continue;
      float& m = range_[size_t(e) * size_t(na_) + size_t(a)];
      m = std::min(m, float(r));
    }
  }
  bool valid() const { return !range_.empty(); }
  // The nearest measured range around the direction of x (3 x 3 bins), infinity where the
  // scanner measured nothing in the centre bin.
  double Nearest(const Eigen::Vector3d& x, double& r) const {
    int a, e;
    if (!Bin(x, a, e, r)) return std::numeric_limits<double>::infinity();
    if (!std::isfinite(range_[size_t(e) * size_t(na_) + size_t(a)]))
      return std::numeric_limits<double>::infinity();
    double m = std::numeric_limits<double>::infinity();
    for (int de = -1; de <= 1; ++de)
      for (int da = -1; da <= 1; ++da) {
        const int ee = e + de;
        if (ee < 0 || ee >= ne_) continue;
        const int aa = (a + da + na_) % na_;
        m = std::min(m, double(range_[size_t(ee) * size_t(na_) + size_t(aa)]));
      }
    return m;
  }

 private:
  bool Bin(const Eigen::Vector3d& x, int& a, int& e, double& r) const {
    const Eigen::Vector3d v = x - o_;
    r = v.norm();
    if (!(r > 0) || !std::isfinite(r)) return false;
    const double az = std::atan2(v.y(), v.x()) + M_PI;
    const double el = std::asin(std::clamp(v.z() / r, -1.0, 1.0)) + M_PI / 2;
    a = std::min(na_ - 1, std::max(0, int(az / bin_)));
    e = std::min(ne_ - 1, std::max(0, int(el / bin_)));
    return true;
  }
  Eigen::Vector3d o_;
  double bin_ = 0;
  int na_ = 0, ne_ = 0;
  std::vector<float> range_;
};

// Fraction of a's samples (mapped into b's frame by T) that lie in front of b's measured
// surface, seen from b's origin, by more than `margin` (+1% of the range).
double FreeSpace(const ScanModel& a, const ScanModel& b, const Eigen::Matrix4d& T,
                 const Eigen::Vector3d& b_origin, double margin, size_t samples) {
  const DepthMap dm(b, b_origin);
  if (!dm.valid()) return 0;
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = T.topRightCorner<3, 1>();
  size_t seen = 0, in_front = 0;
  for (size_t i : RandomSubset(a.points().size(), samples, 11)) {
    const Eigen::Vector3d y = R * E3(a.points()[i]) + t;
    double r = 0;
    const double m = dm.Nearest(y, r);
    if (!std::isfinite(m)) continue;
    ++seen;
    if (r < m - margin - 0.01 * m) ++in_front;
  }
  return seen ? double(in_front) / double(seen) : 0;
}

Eigen::Matrix4d Inverse(const Eigen::Matrix4d& T) {
  Eigen::Matrix4d I = Eigen::Matrix4d::Identity();
  I.topLeftCorner<3, 3>() = T.topLeftCorner<3, 3>().transpose();
  I.topRightCorner<3, 1>() = -(I.topLeftCorner<3, 3>() * T.topRightCorner<3, 1>());
  return I;
}

}  // namespace

PairConfidence AssessPair(const ScanModel& moving, const ScanModel& fixed, const Eigen::Matrix4d& T,
                          const std::optional<Eigen::Vector3d>& moving_origin,
                          const std::optional<Eigen::Vector3d>& fixed_origin,
                          const ConfidenceThresholds& th, size_t samples) {
  PairConfidence c;
  c.noise = std::hypot(moving.noise(), fixed.noise());
  c.spacing = std::max(moving.spacing(), fixed.spacing());
  c.match_distance = 3 * c.noise;  // plus 3 local spacings of the matched point
  c.noise_level = std::max(3 * c.noise, c.spacing / 2);
  const Eigen::Matrix4d Ti = Inverse(T);
  const OneWay mf = Measure(moving, fixed, T, c.match_distance, c.noise_level, samples);
  const OneWay fm = Measure(fixed, moving, Ti, c.match_distance, c.noise_level, samples);
  c.overlap_moving = mf.overlap;
  c.overlap_fixed = fm.overlap;
  std::vector<double> res = mf.residuals;
  res.insert(res.end(), fm.residuals.begin(), fm.residuals.end());
  if (!res.empty()) {
    std::nth_element(res.begin(), res.begin() + long(res.size() / 2), res.end());
    c.residual_median = res[res.size() / 2];
  }
  c.residual_ratio = c.residual_median / std::max({c.noise, c.spacing / 10, 1e-12});
  // Constraint of the moving->fixed matches: translation block eigenvalues per match, rotation
  // block per match and squared lever (half the extent).
  if (mf.matches > 0) {
    const double N = double(mf.matches);
    const double lever = std::max(moving.extent() / 2, 1e-9);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> et(mf.info.bottomRightCorner<3, 3>() / N);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> er(mf.info.topLeftCorner<3, 3>() /
                                                      (N * lever * lever));
    c.constraint = std::max(0.0, std::min(et.eigenvalues()(0), er.eigenvalues()(0)));
  }
  if (moving_origin && fixed_origin) {
    const double margin = std::max(3 * c.noise, 2 * c.spacing);
    const double a = FreeSpace(moving, fixed, T, *fixed_origin, margin, samples);
    const double b = FreeSpace(fixed, moving, Ti, *moving_origin, margin, samples);
    c.free_space = std::max(a, b);
  }
  const double overlap = std::max(c.overlap_moving, c.overlap_fixed);
  if (overlap < th.min_overlap)
    c.reasons.push_back(Fmt("overlap at the noise level %.1f%% is below %.0f%%", 100 * overlap,
                            100 * th.min_overlap));
  if (c.residual_ratio > th.max_residual_ratio)
    c.reasons.push_back(Fmt("median residual is %.2f times the noise (more than %.2f)",
                            c.residual_ratio, th.max_residual_ratio));
  if (c.constraint < th.min_constraint)
    c.reasons.push_back(Fmt("the matched surfaces leave a direction unconstrained (%.4f < %.3f)",
                            c.constraint, th.min_constraint));
  if (c.free_space && *c.free_space > th.max_free_space)
    c.reasons.push_back(
        Fmt("%.1f%% of the points lie in the other scanner's free space (more than "
            "%.0f%%)",
            100 * *c.free_space, 100 * th.max_free_space));
  c.ok = c.reasons.empty();
  return c;
}

}  // namespace pw::reg
