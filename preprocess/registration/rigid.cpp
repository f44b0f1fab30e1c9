#include "rigid.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cmath>

namespace pw::reg {

const char* ToString(AlignStatus s) {
  switch (s) {
    case AlignStatus::kOk:
      return "ok";
    case AlignStatus::kMirrored:
      return "mirrored";
    case AlignStatus::kDegenerate:
      return "degenerate";
    case AlignStatus::kInvalid:
      return "invalid";
  }
  return "invalid";
}

double RotationAngle(const Eigen::Quaterniond& q) {
  const double v = q.vec().norm();
  return 2.0 * std::atan2(v, std::abs(q.w()));
}

Eigen::Quaterniond QuaternionFromMatrix(const Eigen::Matrix3d& R) {
  const double tr = R.trace();
  double w, x, y, z;
  if (tr >= R(0, 0) && tr >= R(1, 1) && tr >= R(2, 2)) {
    const double s = 2.0 * std::sqrt(1.0 + tr);
    w = 0.25 * s;
    x = (R(2, 1) - R(1, 2)) / s;
    y = (R(0, 2) - R(2, 0)) / s;
    z = (R(1, 0) - R(0, 1)) / s;
  } else if (R(0, 0) >= R(1, 1) && R(0, 0) >= R(2, 2)) {
    const double s = 2.0 * std::sqrt(1.0 + R(0, 0) - R(1, 1) - R(2, 2));
    w = (R(2, 1) - R(1, 2)) / s;
    x = 0.25 * s;
    y = (R(0, 1) + R(1, 0)) / s;
    z = (R(0, 2) + R(2, 0)) / s;
  } else if (R(1, 1) >= R(2, 2)) {
    const double s = 2.0 * std::sqrt(1.0 - R(0, 0) + R(1, 1) - R(2, 2));
    w = (R(0, 2) - R(2, 0)) / s;
    x = (R(0, 1) + R(1, 0)) / s;
    y = 0.25 * s;
    z = (R(1, 2) + R(2, 1)) / s;
  } else {
    const double s = 2.0 * std::sqrt(1.0 - R(0, 0) - R(1, 1) + R(2, 2));
    w = (R(1, 0) - R(0, 1)) / s;
    x = (R(0, 2) + R(2, 0)) / s;
    y = (R(1, 2) + R(2, 1)) / s;
    z = 0.25 * s;
  }
  Eigen::Quaterniond q(w, x, y, z);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return q;
}

double RotationDistance(const Eigen::Matrix3d& Ra, const Eigen::Matrix3d& Rb) {
  return RotationAngle(QuaternionFromMatrix(Ra.transpose() * Rb));
}

namespace {

struct Centred {
  std::vector<Eigen::Vector3d> a, b;  // centred at the weighted centroids
  std::vector<double> w;
  double wsum = 0;
  Eigen::Vector3d ca, cb;                       // absolute centroids
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();  // sum w a' b'^T
  double saa = 0, sbb = 0;                      // sum w |a'|^2, sum w |b'|^2
};

// Steps 1-3: checks, reference offsets, two-pass weighted centroids, M. Returns false (and fills
// the result's status) on bad input.
bool Prepare(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
             const std::vector<double>& w, Centred& c, AlignResult& r) {
  auto invalid = [&](std::string m) {
    r.status = AlignStatus::kInvalid;
    r.message = std::move(m);
    return false;
  };
  if (a.size() != b.size()) return invalid("point sets differ in size");
  if (!w.empty() && w.size() != a.size()) return invalid("weights differ in size from points");
  const size_t n = a.size();
  size_t first = n, used = 0;
  for (size_t i = 0; i < n; ++i) {
    const double wi = w.empty() ? 1.0 : w[i];
    if (!std::isfinite(wi) || wi < 0) return invalid("pair " + std::to_string(i) + ": bad weight");
    if (!a[i].allFinite() || !b[i].allFinite())
      return invalid("pair " + std::to_string(i) + ": non-finite coordinate");
    if (wi > 0) {
      if (first == n) first = i;
      ++used;
    }
  }
  r.used_pairs = used;
  if (used < 3) return invalid("fewer than 3 pairs with positive weight");
  // Reference offsets: the first weighted pair (so a zero-weight pair changes nothing).
  const Eigen::Vector3d oa = a[first], ob = b[first];
  c.w.resize(n);
  c.a.resize(n);
  c.b.resize(n);
  Eigen::Vector3d sa = Eigen::Vector3d::Zero(), sb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    c.w[i] = w.empty() ? 1.0 : w[i];
    c.a[i] = a[i] - oa;
    c.b[i] = b[i] - ob;
    if (c.w[i] > 0) {
      sa += c.w[i] * c.a[i];
      sb += c.w[i] * c.b[i];
      c.wsum += c.w[i];
    }
  }
  const Eigen::Vector3d ma = sa / c.wsum, mb = sb / c.wsum;
  for (size_t i = 0; i < n; ++i) {
    c.a[i] -= ma;
    c.b[i] -= mb;
    if (c.w[i] > 0) {
      c.M += c.w[i] * c.a[i] * c.b[i].transpose();
      c.saa += c.w[i] * c.a[i].squaredNorm();
      c.sbb += c.w[i] * c.b[i].squaredNorm();
    }
  }
  c.ca = ma + oa;
  c.cb = mb + ob;
  r.centroid_a = c.ca;
  r.centroid_b = c.cb;
  return true;
}

double Rms(const Centred& c, const Eigen::Matrix3d& R, double s) {
  double e = 0;
  for (size_t i = 0; i < c.a.size(); ++i)
    if (c.w[i] > 0) e += c.w[i] * (c.b[i] - s * (R * c.a[i])).squaredNorm();
  return std::sqrt(e / c.wsum);
}

// Degeneracy and mirror checks from the SVD of M. Returns false when degenerate.
bool CheckM(const Centred& c, const AlignOptions& o, AlignResult& r, bool& mirrored) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(c.M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  r.singular_values = sv;
  if (!(sv(0) > 0) || sv(1) <= o.degenerate_tolerance * sv(0)) {
    r.status = AlignStatus::kDegenerate;
    r.message = sv(0) > 0 ? "points are collinear: rotation about their line is undetermined"
                          : "all points coincide";
    return false;
  }
  const double d = (svd.matrixU() * svd.matrixV().transpose()).determinant();
  mirrored = d < 0 && sv(2) > o.mirrored_tolerance * sv(0);
  return true;
}

void Finish(const Centred& c, const AlignOptions& o, const Eigen::Matrix3d& R, double one_sided_s,
            bool mirrored, AlignResult& r) {
  double s = 1.0;
  if (o.scale == ScaleMode::kSymmetric) s = std::sqrt(c.sbb / c.saa);
  if (o.scale == ScaleMode::kOneSided) s = one_sided_s;
  Similarity T;
  T.R = R;
  T.s = s;
  T.t = c.cb - s * (R * c.ca);
  r.transform = T;
  r.rms = Rms(c, R, s);
  r.status = mirrored ? AlignStatus::kMirrored : AlignStatus::kOk;
  if (mirrored)
    r.message = "data look mirrored (handedness mismatch?): best proper rotation returned";
}

}  // namespace

AlignResult HornAlign(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                      const std::vector<double>& w, const AlignOptions& o) {
  AlignResult r;
  Centred c;
  if (!Prepare(a, b, w, c, r)) return r;
  bool mirrored = false;
  if (!CheckM(c, o, r, mirrored)) return r;
  const Eigen::Matrix3d& M = c.M;
  const double Sxx = M(0, 0), Sxy = M(0, 1), Sxz = M(0, 2);
  const double Syx = M(1, 0), Syy = M(1, 1), Syz = M(1, 2);
  const double Szx = M(2, 0), Szy = M(2, 1), Szz = M(2, 2);
  Eigen::Matrix4d N;
  N << Sxx + Syy + Szz, Syz - Szy, Szx - Sxz, Sxy - Syx, Syz - Szy, Sxx - Syy - Szz, Sxy + Syx,
      Szx + Sxz, Szx - Sxz, Sxy + Syx, -Sxx + Syy - Szz, Syz + Szy, Sxy - Syx, Szx + Sxz, Syz + Szy,
      -Sxx - Syy + Szz;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es;
  es.compute(N);
  if (es.info() != Eigen::Success) {
    r.status = AlignStatus::kDegenerate;
    r.message = "eigen solver did not converge";
    return r;
  }
  const Eigen::Vector4d ev = es.eigenvalues();  // ascending: the last is algebraically largest
  const double l1 = ev(3), l2 = ev(2);
  if (!(l1 > 0) || (l1 - l2) <= o.degenerate_tolerance * std::abs(l1)) {
    r.status = AlignStatus::kDegenerate;
    r.message = "largest eigenvalue of N is not simple: rotation undetermined";
    return r;
  }
  Eigen::Vector4d qv = es.eigenvectors().col(3);
  qv.normalize();
  // Canonical sign: q0 > 0; for q0 ~ 0 (180 degrees) the first significant component positive.
  int lead = 0;
  if (std::abs(qv(0)) < 1e-12)
    for (int i = 1; i < 4; ++i)
      if (std::abs(qv(i)) > 1e-12) {
        lead = i;
        break;
      }
  if (qv(lead) < 0) qv = -qv;
  const Eigen::Quaterniond q(qv(0), qv(1), qv(2), qv(3));
  r.q = q;
  r.lambda_max = l1;
  const double q0 = qv(0), qx = qv(1), qy = qv(2), qz = qv(3);
  Eigen::Matrix3d R;
  R << q0 * q0 + qx * qx - qy * qy - qz * qz, 2 * (qx * qy - q0 * qz), 2 * (qx * qz + q0 * qy),
      2 * (qy * qx + q0 * qz), q0 * q0 - qx * qx + qy * qy - qz * qz, 2 * (qy * qz - q0 * qx),
      2 * (qz * qx - q0 * qy), 2 * (qz * qy + q0 * qx), q0 * q0 - qx * qx - qy * qy + qz * qz;
  Finish(c, o, R, l1 / c.saa, mirrored, r);
  return r;
}

AlignResult UmeyamaAlign(const std::vector<Eigen::Vector3d>& a,
                         const std::vector<Eigen::Vector3d>& b, const std::vector<double>& w,
                         const AlignOptions& o) {
  AlignResult r;
  Centred c;
  if (!Prepare(a, b, w, c, r)) return r;
  bool mirrored = false;
  if (!CheckM(c, o, r, mirrored)) return r;
  // Sigma = (1/W) sum w b' a'^T = M^T / W.
  const Eigen::Matrix3d Sigma = c.M.transpose() / c.wsum;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(Sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  Eigen::Vector3d S(1, 1, (U.determinant() * V.determinant()) < 0 ? -1 : 1);
  const Eigen::Matrix3d R = U * S.asDiagonal() * V.transpose();
  const double sigma_a2 = c.saa / c.wsum;
  const double scale = svd.singularValues().dot(S) / sigma_a2;
  r.q = QuaternionFromMatrix(R);
  Finish(c, o, R, scale, mirrored, r);
  return r;
}

}  // namespace pw::reg
