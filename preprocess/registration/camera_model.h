// Pinhole camera with OpenCV's distortion model (k1, k2, p1, p2, k3), and Tsai's radial model
// (docs/algorithms.md section 10). Camera frame: x right, y down, z forward (OpenCV); pixel centres
// at integer coordinates.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>

#include "core/result.h"

namespace pw::reg {

struct Intrinsics {
  int width = 0, height = 0;
  double fx = 1, fy = 1, cx = 0, cy = 0;
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  double rms = 0;  // calibration reprojection RMS in pixels (0 when not calibrated)
  Eigen::Matrix3d K() const;
  bool has_distortion() const { return k1 != 0 || k2 != 0 || p1 != 0 || p2 != 0 || k3 != 0; }
};

// World -> camera: x_cam = R * X + t.
struct CameraPose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d Center() const { return -R.transpose() * t; }
};

// Normalised undistorted (x, y) -> distorted normalised coordinates (OpenCV forward model).
Eigen::Vector2d Distort(const Intrinsics& k, const Eigen::Vector2d& xu);
// Camera-frame point -> pixel (with distortion); nullopt when z <= 0.
std::optional<Eigen::Vector2d> ProjectToPixel(const Intrinsics& k, const Eigen::Vector3d& xc);

// Intrinsics as a small JSON file (docs/tools/colorize.md).
core::Status WriteIntrinsics(const std::string& path, const Intrinsics& k);
core::Result<Intrinsics> ReadIntrinsics(const std::string& path);
// Extrinsics as JSON: {"format": "pw-camera-pose", "version": 1, "R": [9, row-major], "t": [3]}.
core::Status WriteCameraPose(const std::string& path, const CameraPose& pose);
core::Result<CameraPose> ReadCameraPose(const std::string& path);

// Tsai's radial model on sensor coordinates: X_u = X_d (1 + kappa1 r_d^2).
// Undistort is direct; distort solves the cubic R_u = R_d (1 + kappa1 R_d^2). For kappa1 < 0 the
// model is invertible only for R_d < sqrt(-1/(3 kappa1)); outside it both calls fail.
core::Result<Eigen::Vector2d> TsaiUndistort(double kappa1, const Eigen::Vector2d& xd);
core::Result<Eigen::Vector2d> TsaiDistort(double kappa1, const Eigen::Vector2d& xu);

}  // namespace pw::reg
