// Camera calibration, PnP and undistortion (docs/algorithms.md section 10), backed by OpenCV's
// calib3d in camera_cv.cpp only. Plain and Eigen types here; OpenCV exceptions never escape.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "camera_model.h"
#include "core/result.h"
#include "image/image.h"

namespace pw::reg {

struct CheckerboardOptions {
  int inner_cols = 9, inner_rows = 6;  // inner corners per row and per column
  double square = 0.025;               // square size in metres
  bool fix_k3 = true;                  // k3 is poorly determined from few views
  bool zero_tangent = false;
  bool fix_aspect = false;
};

struct CalibrationReport {
  Intrinsics intrinsics;
  std::vector<bool> board_found;  // per photo
  size_t views_used = 0;
};

// Finds the board in each photo (findChessboardCorners + cornerSubPix), then calibrateCamera.
// Needs at least 3 photos with the board found; every photo must have the same size.
core::Result<CalibrationReport> CalibrateFromCheckerboards(const std::vector<image::Image>& photos,
                                                           const CheckerboardOptions& options);
// The same from corner lists (object points on the board plane z = 0, pixels per view).
core::Result<Intrinsics> CalibrateFromCorners(
    const std::vector<std::vector<Eigen::Vector3d>>& object,
    const std::vector<std::vector<Eigen::Vector2d>>& pixels, int width, int height,
    const CheckerboardOptions& options);

enum class PnpMethod { kAuto, kIterative, kEpnp, kSqpnp, kIppe };
const char* ToString(PnpMethod m);

struct PnpOptions {
  PnpMethod method = PnpMethod::kAuto;  // auto: IPPE for coplanar points, else SQPNP
  bool ransac = true;
  double ransac_threshold_px = 3;
  int ransac_iterations = 1000;
  bool refine = true;                 // solvePnPRefineLM on the inliers
  bool undistort_first = false;       // undistortPoints(P = K), then solve without distortion
  bool check_geometry = true;         // report collinear 3-D points before calling OpenCV
  double collinear_tolerance = 1e-3;  // sigma2/sigma1 of the 3-D point spread
  // Accept criteria: every point in front, RMS <= max_rms_px, leave-one-out errors similar.
  double max_rms_px = 2.0;
  double loo_factor = 4.0;  // reject if max LOO error > loo_factor * max(median LOO, loo_floor)
  double loo_floor_px = 1.0;
};

enum class PnpStatus { kOk, kRejected, kDegenerate, kInvalid };
const char* ToString(PnpStatus s);

struct PnpResult {
  PnpStatus status = PnpStatus::kInvalid;
  std::string message;
  CameraPose pose;  // valid for kOk and kRejected (kRejected says why not to use it)
  Eigen::Vector3d rvec = Eigen::Vector3d::Zero();
  PnpMethod method_used = PnpMethod::kAuto;
  std::vector<int> inliers;           // indices into the input
  std::vector<double> errors_px;      // reprojection error per input point
  std::vector<double> loo_errors_px;  // leave-one-out error per inlier (when >= 6 inliers)
  double rms_px = 0;                  // over the inliers
  double second_rms_px = -1;          // IPPE's second solution (coplanar), -1 when none
};

PnpResult SolvePnp(const std::vector<Eigen::Vector3d>& object,
                   const std::vector<Eigen::Vector2d>& pixels, const Intrinsics& intrinsics,
                   const PnpOptions& options = {});

// Distorted pixels -> pixels of the same K without distortion (undistortPoints with P = K).
std::vector<Eigen::Vector2d> UndistortPixels(const std::vector<Eigen::Vector2d>& pixels,
                                             const Intrinsics& intrinsics);

// Whole-photo undistortion (initUndistortRectifyMap + remap). alpha in [0, 1] as in
// getOptimalNewCameraMatrix; the returned intrinsics (new K, zero distortion) go with the image.
core::Result<image::Image> UndistortImage(const image::Image& photo, const Intrinsics& intrinsics,
                                          double alpha, Intrinsics& undistorted);

}  // namespace pw::reg
