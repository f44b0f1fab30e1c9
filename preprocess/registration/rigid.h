// Absolute orientation (docs/algorithms.md section 1): Horn's unit-quaternion method and the
// Kabsch/Umeyama SVD alternative, in double, centred first, with degenerate and mirrored input
// reported instead of returned as transforms.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

namespace pw::reg {

// b = s * R * a + t.
struct Similarity {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double s = 1.0;
  Eigen::Vector3d Apply(const Eigen::Vector3d& a) const { return s * (R * a) + t; }
};

enum class AlignStatus {
  kOk,          // transform returned
  kMirrored,    // the data look like a reflection; the best proper rotation is returned
  kDegenerate,  // collinear, coincident or otherwise underdetermined: no transform
  kInvalid,     // non-finite values, fewer than 3 weighted pairs, bad weights: no transform
};
const char* ToString(AlignStatus s);

enum class ScaleMode { kNone, kSymmetric, kOneSided };

struct AlignOptions {
  ScaleMode scale = ScaleMode::kNone;
  // Degenerate when sigma2(M) <= tol * sigma1(M) or (lambda1 - lambda2) <= tol * |lambda1|.
  double degenerate_tolerance = 1e-6;
  // Mirrored when det(U V^T) < 0 and sigma3(M) / sigma1(M) > mirrored_tolerance.
  double mirrored_tolerance = 1e-2;
};

struct AlignResult {
  AlignStatus status = AlignStatus::kInvalid;
  std::string message;                                    // why, for degenerate/invalid/mirrored
  std::optional<Similarity> transform;                    // absent for kDegenerate and kInvalid
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  // Horn: q0 >= 0
  Eigen::Vector3d centroid_a = Eigen::Vector3d::Zero();   // weighted centroids (absolute)
  Eigen::Vector3d centroid_b = Eigen::Vector3d::Zero();
  double rms = 0;         // sqrt(sum w |b - (sRa + t)|^2 / sum w), evaluated centred
  double lambda_max = 0;  // Horn: largest eigenvalue of N
  Eigen::Vector3d singular_values = Eigen::Vector3d::Zero();  // of M, descending
  size_t used_pairs = 0;                                      // pairs with w > 0
};

// Horn's closed form. `w` may be empty (all weights 1); otherwise one weight >= 0 per pair.
AlignResult HornAlign(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                      const std::vector<double>& w = {}, const AlignOptions& options = {});
// Kabsch/Umeyama with the sign correction; same statuses and outputs (q from R).
AlignResult UmeyamaAlign(const std::vector<Eigen::Vector3d>& a,
                         const std::vector<Eigen::Vector3d>& b, const std::vector<double>& w = {},
                         const AlignOptions& options = {});

// theta = 2 atan2(|q_v|, q0): accurate for tiny and for 180-degree rotations.
double RotationAngle(const Eigen::Quaterniond& q);
// Shepperd's method (branch on the largest of tr R, R00, R11, R22); q0 >= 0.
Eigen::Quaterniond QuaternionFromMatrix(const Eigen::Matrix3d& R);
// Angle of R_a^T R_b, in radians.
double RotationDistance(const Eigen::Matrix3d& Ra, const Eigen::Matrix3d& Rb);

}  // namespace pw::reg
