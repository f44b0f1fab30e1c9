#include "robust_icp.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <unordered_set>

namespace pw::reg {

namespace {

Eigen::Vector3d E3(const core::Vec3d& v) { return {v.x, v.y, v.z}; }

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

std::vector<size_t> RandomSubset(size_t n, size_t count, uint64_t seed) {
  std::vector<size_t> idx;
  if (n <= count) {
    idx.resize(n);
    for (size_t i = 0; i < n; ++i) idx[i] = i;
    return idx;
  }
  std::mt19937_64 rng(seed);
  if (count * 4 < n) {
    std::unordered_set<size_t> seen;
    std::uniform_int_distribution<size_t> any(0, n - 1);
    while (idx.size() < count) {
      const size_t k = any(rng);
      if (seen.insert(k).second) idx.push_back(k);
    }
  } else {  // partial Fisher-Yates
    std::vector<size_t> all(n);
    for (size_t i = 0; i < n; ++i) all[i] = i;
    for (size_t i = 0; i < count; ++i) {
      std::uniform_int_distribution<size_t> rest(i, n - 1);
      std::swap(all[i], all[rest(rng)]);
    }
    idx.assign(all.begin(), all.begin() + long(count));
  }
  std::sort(idx.begin(), idx.end());
  return idx;
}

double DefaultVoxel(const std::vector<core::Vec3d>& a, const std::vector<core::Vec3d>& b,
                    double spacing, size_t max_voxels) {
  if (!(spacing > 0)) return 0;
  auto count = [](const std::vector<core::Vec3d>& p, double v) {
    std::unordered_set<uint64_t> cells;
    for (const auto& q : p) {
      const auto k = [&](double x) { return uint64_t(int64_t(std::floor(x / v)) & 0x1fffff); };
      cells.insert(k(q.x) | (k(q.y) << 21) | (k(q.z) << 42));
    }
    return cells.size();
  };
  double v = 4 * spacing;
  for (int i = 0; i < 60 && std::max(count(a, v), count(b, v)) > max_voxels; ++i) v *= 1.25;
  return v;
}

ScanModel::ScanModel(std::vector<core::Vec3d> points, uint64_t seed) : tree_(std::move(points)) {
  const auto& p = tree_.points();
  normal_.assign(p.size(), Eigen::Vector3d::Zero());
  scatter_.assign(p.size(), 0.f);
  local_.assign(p.size(), 0.f);
  done_.assign(p.size(), 0);
  if (p.empty()) return;
  const auto sample = RandomSubset(p.size(), 1000, seed);
  std::vector<double> nn, sc, xs, ys, zs, ls;
  std::vector<Neighbor> nb;
  for (size_t i : sample) {
    tree_.KnnSearch(p[i], 2, nb);
    if (nb.size() == 2 && nb[1].sqr_distance > 0) nn.push_back(std::sqrt(nb[1].sqr_distance));
    if (Normal(i).squaredNorm() > 0) sc.push_back(Scatter(i));
    ls.push_back(LocalSpacing(i));
    xs.push_back(p[i].x);
    ys.push_back(p[i].y);
    zs.push_back(p[i].z);
  }
  spacing_ = Median(nn);
  std::sort(ls.begin(), ls.end());
  wide_spacing_ = ls.empty() ? 0 : ls[std::min(ls.size() - 1, ls.size() * 9 / 10)];
  noise_ = Median(sc);
  centre_ = {Median(xs), Median(ys), Median(zs)};
  std::vector<double> r;
  for (size_t i : sample) r.push_back((E3(p[i]) - centre_).norm());
  std::sort(r.begin(), r.end());
  extent_ = 2 * r[std::min(r.size() - 1, r.size() * 9 / 10)];
}

void ScanModel::Compute(size_t i) const {
  done_[i] = 1;
  const auto& p = tree_.points();
  std::vector<Neighbor> nb;
  tree_.KnnSearch(p[i], 10, nb);
  if (nb.size() < 5) return;
  local_[i] = float(std::sqrt(nb.back().sqr_distance) / 1.8);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& q : nb) c += E3(p[q.index]) - E3(p[i]);
  c /= double(nb.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& q : nb) {
    const Eigen::Vector3d e = E3(p[q.index]) - E3(p[i]) - c;
    C += e * e.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  const auto ev = es.eigenvalues();
  if (!(ev(2) > 0) || ev(1) <= 1e-12 * ev(2)) return;
  normal_[i] = es.eigenvectors().col(0);
  if (origin_) {
    if (normal_[i].dot(*origin_ - E3(p[i])) < 0) normal_[i] = -normal_[i];
  } else if (given_) {
    if (normal_[i].dot(E3((*given_)[i])) < 0) normal_[i] = -normal_[i];
  }
  scatter_[i] = float(std::sqrt(std::max(0.0, ev(0)) / double(nb.size())));
}

void ScanModel::Orient(const std::optional<Eigen::Vector3d>& origin,
                       const std::vector<core::Vec3d>* normals) {
  origin_ = origin;
  given_ = normals && normals->size() == points().size() ? normals : nullptr;
  std::fill(done_.begin(), done_.end(), 0);
}

const Eigen::Vector3d& ScanModel::Normal(size_t i) const {
  if (!done_[i]) Compute(i);
  return normal_[i];
}

double ScanModel::LocalSpacing(size_t i) const {
  if (!done_[i]) Compute(i);
  return double(local_[i]);
}

double ScanModel::Scatter(size_t i) const {
  if (!done_[i]) Compute(i);
  return double(scatter_[i]);
}

core::Result<Eigen::Vector3d> DominantUp(const ScanModel& scan, const Eigen::Vector3d& approx,
                                         double window_deg) {
  if (!(approx.norm() > 0) || !approx.allFinite())
    return core::Fail("vertical from the data: the approximate up vector is zero or not finite");
  const auto idx = RandomSubset(scan.points().size(), 2000, 5);
  Eigen::Vector3d up = approx.normalized();
  size_t used = 0;
  for (int pass = 0; pass < 3; ++pass) {
    const double c = std::cos((pass == 0 ? window_deg : 5.0) * M_PI / 180);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    used = 0;
    for (size_t i : idx) {
      const Eigen::Vector3d& n = scan.Normal(i);
      if (n.squaredNorm() == 0) continue;
      const double d = n.dot(up);
      if (std::abs(d) < c) continue;
      sum += d < 0 ? Eigen::Vector3d(-n) : n;
      ++used;
    }
    if (used == 0 || double(used) < 0.05 * double(idx.size()))
      return core::Fail("vertical from the data: only ", std::to_string(used), " of ",
                        std::to_string(idx.size()), " sampled normals lie within ",
                        std::to_string(pass == 0 ? window_deg : 5.0),
                        " degrees of the vertical (no floor or ceiling); give --up");
    up = sum.normalized();
  }
  return up;
}

core::Result<RobustIcpResult> RobustIcp(const ScanModel& moving_model, const ScanModel& fixed,
                                        const Eigen::Matrix4d& initial, const RobustIcpOptions& o) {
  const std::vector<core::Vec3d>& moving = moving_model.points();
  const bool same_side = moving_model.oriented() && fixed.oriented();
  const double cos30 = std::cos(30.0 * M_PI / 180);
  if (moving.size() < 10 || fixed.points().size() < 10)
    return core::Fail("icp: need at least 10 points in each scan (moving ",
                      std::to_string(moving.size()), ", fixed ",
                      std::to_string(fixed.points().size()), ")");
  if (!initial.allFinite()) return core::Fail("icp: the start transform is not finite");
  if (!(o.start_distance > 0) || !std::isfinite(o.start_distance))
    return core::Fail("icp: the start correspondence distance must be positive");
  const auto t0 = std::chrono::steady_clock::now();
  RobustIcpResult res;
  const double d_end = o.final_distance > 0 ? o.final_distance : 3 * fixed.spacing();
  for (double d = o.start_distance;; d *= 0.5) {
    res.schedule.push_back(std::max(d, d_end));
    if (res.schedule.back() <= d_end || res.schedule.size() >= 40) break;
  }
  const auto idx = RandomSubset(moving.size(), std::max<size_t>(o.samples, 10), o.seed);
  Eigen::Matrix3d R = initial.topLeftCorner<3, 3>();
  Eigen::Vector3d t = initial.topRightCorner<3, 1>();
  std::vector<Eigen::Vector3d> y, q, n;
  std::vector<double> w;
  const double floor_c =
      std::max(3 * std::hypot(fixed.noise(), moving_model.noise()), 0.5 * fixed.spacing());
  for (double d : res.schedule) {
    // Nearest points within the larger of d and 3 wide spacings; a match counts when it lies
    // within max(d, 3 local spacings of the fixed point) and its plane residual within d.
    const double radius = std::max(d, 3 * fixed.wide_spacing());
    for (int it = 0; it < o.iterations; ++it) {
      ++res.iterations;
      y.clear(), q.clear(), n.clear(), w.clear();
      for (size_t i : idx) {
        const Eigen::Vector3d yi = R * E3(moving[i]) + t;
        Neighbor nb;
        if (!fixed.tree().Nearest({yi.x(), yi.y(), yi.z()}, radius, nb)) continue;
        const Eigen::Vector3d& ni = fixed.Normal(nb.index);
        if (ni.squaredNorm() == 0) continue;
        const double gate = std::max(d, 3 * fixed.LocalSpacing(nb.index));
        if (nb.sqr_distance > gate * gate) continue;
        const Eigen::Vector3d& mn = moving_model.Normal(i);
        if (mn.squaredNorm() > 0) {
          const double c = (R * mn).dot(ni);
          if ((same_side ? c : std::abs(c)) < cos30) continue;
        }
        const Eigen::Vector3d qi = E3(fixed.points()[nb.index]);
        const double r = ni.dot(yi - qi);
        if (std::abs(r) >= d) continue;
        y.push_back(yi);
        q.push_back(qi);
        n.push_back(ni);
        w.push_back(r);
      }
      // Tukey's biweight, scale d while the distance shrinks (a wide basin); at the last
      // distance the scale comes from the residuals themselves (4.685 robust sigmas from the
      // median absolute residual, at least the noise floor), so that near the solution the
      // wrong matches get no weight.
      {
        const bool last = d == res.schedule.back();
        std::vector<double> a(w.size());
        for (size_t k = 0; k < w.size(); ++k) a[k] = std::abs(w[k]);
        const double c = last ? std::min(d, std::max(floor_c, 4.685 * 1.4826 * Median(a))) : d;
        for (auto& x : w) {
          const double u = std::abs(x) < c ? 1 - (x / c) * (x / c) : 0;
          x = u * u;
        }
      }
      res.matches = y.size();
      if (y.size() < 6)
        return core::Fail("icp: only ", std::to_string(y.size()), " correspondences within ",
                          std::to_string(d), " m: the scans do not overlap from this start");
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      for (const auto& v : y) c += v;
      c /= double(y.size());
      // Unknowns x = (omega, v) with y' = y + omega x (y - c) + v.
      Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
      for (size_t k = 0; k < y.size(); ++k) {
        const Eigen::Vector3d yc = y[k] - c;
        Eigen::Matrix<double, 6, 1> J;
        J << yc.cross(n[k]), n[k];
        const double r = n[k].dot(y[k] - q[k]);
        A += w[k] * J * J.transpose();
        b -= w[k] * J * r;
        if (o.point_weight > 0) {
          // Point-to-point rows: e + [-[yc]x  I] x.
          const Eigen::Vector3d e = y[k] - q[k];
          Eigen::Matrix<double, 3, 6> Jp;
          Jp.leftCols<3>() << 0, yc.z(), -yc.y(), -yc.z(), 0, yc.x(), yc.y(), -yc.x(), 0;
          Jp.rightCols<3>() = Eigen::Matrix3d::Identity();
          A += o.point_weight * w[k] * Jp.transpose() * Jp;
          b -= o.point_weight * w[k] * Jp.transpose() * e;
        }
      }
      // A little damping keeps a direction the surfaces do not constrain (a corridor's axis)
      // where it is instead of letting noise move it.
      const double damp = 1e-6 * A.trace() / 6;
      for (int k = 0; k < 6; ++k) A(k, k) += damp;
      const Eigen::Matrix<double, 6, 1> x = A.ldlt().solve(b);
      if (!x.allFinite()) return core::Fail("icp: the normal equations are singular");
      const Eigen::Vector3d omega = x.head<3>(), v = x.tail<3>();
      const double angle = omega.norm();
      const Eigen::Matrix3d dR = angle > 0
                                     ? Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix()
                                     : Eigen::Matrix3d::Identity();
      // y' = c + dR (y - c) + v.
      R = dR * R;
      t = dR * (t - c) + c + v;
      const Eigen::Quaterniond qn(R);
      R = qn.normalized().toRotationMatrix();
      const double lever = std::max(fixed.extent() / 2, 1e-9);
      if (angle * lever + v.norm() < 1e-3 * std::max(fixed.spacing(), 1e-9)) break;
    }
  }
  res.transform.topLeftCorner<3, 3>() = R;
  res.transform.topRightCorner<3, 1>() = t;
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace pw::reg
