// The only file of pointwall that includes OpenCV.
#include "camera_cv.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace pw::reg {

const char* ToString(PnpMethod m) {
  switch (m) {
    case PnpMethod::kAuto:
      return "auto";
    case PnpMethod::kIterative:
      return "iterative";
    case PnpMethod::kEpnp:
      return "epnp";
    case PnpMethod::kSqpnp:
      return "sqpnp";
    case PnpMethod::kIppe:
      return "ippe";
  }
  return "auto";
}

const char* ToString(PnpStatus s) {
  switch (s) {
    case PnpStatus::kOk:
      return "ok";
    case PnpStatus::kRejected:
      return "rejected";
    case PnpStatus::kDegenerate:
      return "degenerate";
    case PnpStatus::kInvalid:
      return "invalid";
  }
  return "invalid";
}

namespace {

cv::Mat CameraMatrix(const Intrinsics& k) {
  return (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
}
cv::Mat DistCoeffs(const Intrinsics& k) {
  return (cv::Mat_<double>(1, 5) << k.k1, k.k2, k.p1, k.p2, k.k3);
}

int CvFlag(PnpMethod m) {
  switch (m) {
    case PnpMethod::kIterative:
      return cv::SOLVEPNP_ITERATIVE;
    case PnpMethod::kEpnp:
      return cv::SOLVEPNP_EPNP;
    case PnpMethod::kSqpnp:
      return cv::SOLVEPNP_SQPNP;
    case PnpMethod::kIppe:
      return cv::SOLVEPNP_IPPE;
    case PnpMethod::kAuto:
      break;
  }
  return cv::SOLVEPNP_SQPNP;
}

// Singular values of the centred 3-D point spread, descending (sqrt of covariance eigenvalues).
Eigen::Vector3d Spread(const std::vector<Eigen::Vector3d>& p) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& x : p) c += x - p[0];
  c = c / double(p.size()) + p[0];
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& x : p) C += (x - c) * (x - c).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C / double(p.size()));
  Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return {ev(2), ev(1), ev(0)};
}

CameraPose PoseFrom(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  CameraPose p;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) p.R(i, j) = R.at<double>(i, j);
    p.t(i) = tvec.at<double>(i);
  }
  return p;
}

double PixelError(const Intrinsics& k, const CameraPose& pose, const Eigen::Vector3d& X,
                  const Eigen::Vector2d& px) {
  const auto proj = ProjectToPixel(k, pose.R * X + pose.t);
  if (!proj) return INFINITY;
  return (*proj - px).norm();
}

}  // namespace

std::vector<Eigen::Vector2d> UndistortPixels(const std::vector<Eigen::Vector2d>& pixels,
                                             const Intrinsics& k) {
  if (pixels.empty()) return {};
  std::vector<cv::Point2d> in(pixels.size()), out;
  for (size_t i = 0; i < pixels.size(); ++i) in[i] = {pixels[i].x(), pixels[i].y()};
  const cv::Mat K = CameraMatrix(k);
  // Many iterations: the default 5 leave ~1e-3 px for strong distortion.
  cv::undistortPoints(
      in, out, K, DistCoeffs(k), cv::noArray(), K,
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-15));
  std::vector<Eigen::Vector2d> r(out.size());
  for (size_t i = 0; i < out.size(); ++i) r[i] = {out[i].x, out[i].y};
  return r;
}

PnpResult SolvePnp(const std::vector<Eigen::Vector3d>& object,
                   const std::vector<Eigen::Vector2d>& pixels, const Intrinsics& intr,
                   const PnpOptions& o) {
  PnpResult r;
  const size_t n = object.size();
  if (n != pixels.size()) {
    r.message = "3-D and 2-D point counts differ";
    return r;
  }
  for (size_t i = 0; i < n; ++i)
    if (!object[i].allFinite() || !pixels[i].allFinite()) {
      r.message = "pair " + std::to_string(i) + ": non-finite coordinate";
      return r;
    }
  if (n < 4) {
    r.status = PnpStatus::kDegenerate;
    r.message = "need at least 4 point pairs, got " + std::to_string(n);
    return r;
  }
  const Eigen::Vector3d sv = Spread(object);
  const bool coplanar = sv(2) <= 1e-9 * sv(0);
  if (o.check_geometry && (!(sv(0) > 0) || sv(1) <= o.collinear_tolerance * sv(0))) {
    r.status = PnpStatus::kDegenerate;
    r.message = "3-D points are (nearly) collinear: the pose is undetermined";
    return r;
  }
  PnpMethod method = o.method;
  if (method == PnpMethod::kAuto) method = coplanar ? PnpMethod::kIppe : PnpMethod::kSqpnp;
  r.method_used = method;

  std::vector<cv::Point3d> obj(n);
  std::vector<cv::Point2d> img(n);
  for (size_t i = 0; i < n; ++i) obj[i] = {object[i].x(), object[i].y(), object[i].z()};
  Intrinsics solve_k = intr;  // the model the solver sees
  if (o.undistort_first && intr.has_distortion()) {
    const auto und = UndistortPixels(pixels, intr);
    for (size_t i = 0; i < n; ++i) img[i] = {und[i].x(), und[i].y()};
    solve_k.k1 = solve_k.k2 = solve_k.p1 = solve_k.p2 = solve_k.k3 = 0;
  } else {
    for (size_t i = 0; i < n; ++i) img[i] = {pixels[i].x(), pixels[i].y()};
  }
  const cv::Mat K = CameraMatrix(solve_k), D = DistCoeffs(solve_k);
  cv::Mat rvec, tvec;
  try {
    if (o.ransac) {
      std::vector<int> inl;
      const bool ok = cv::solvePnPRansac(obj, img, K, D, rvec, tvec, false, o.ransac_iterations,
                                         float(o.ransac_threshold_px), 0.99, inl, CvFlag(method));
      if (!ok || inl.size() < 4) {
        r.status = PnpStatus::kDegenerate;
        r.message = "RANSAC found no pose with at least 4 inliers";
        return r;
      }
      r.inliers = inl;
    } else {
      std::vector<cv::Mat> rvecs, tvecs;
      std::vector<double> errs;
      cv::solvePnPGeneric(obj, img, K, D, rvecs, tvecs, false, cv::SolvePnPMethod(CvFlag(method)),
                          cv::noArray(), cv::noArray(), errs);
      if (rvecs.empty()) {
        r.status = PnpStatus::kDegenerate;
        r.message = std::string("solvePnP (") + ToString(method) + ") found no solution";
        return r;
      }
      size_t best = 0;
      for (size_t i = 1; i < errs.size(); ++i)
        if (errs[i] < errs[best]) best = i;
      rvec = rvecs[best].clone();
      tvec = tvecs[best].clone();
      for (size_t i = 0; i < errs.size(); ++i)
        if (i != best) r.second_rms_px = errs[i];
      r.inliers.resize(n);
      for (size_t i = 0; i < n; ++i) r.inliers[i] = int(i);
    }
    rvec.convertTo(rvec, CV_64F);
    tvec.convertTo(tvec, CV_64F);
    if (o.refine) {
      std::vector<cv::Point3d> oi;
      std::vector<cv::Point2d> ii;
      for (int i : r.inliers) {
        oi.push_back(obj[size_t(i)]);
        ii.push_back(img[size_t(i)]);
      }
      cv::solvePnPRefineLM(
          oi, ii, K, D, rvec, tvec,
          cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-15));
    }
  } catch (const cv::Exception& e) {
    r.status = PnpStatus::kDegenerate;
    r.message = std::string("OpenCV rejected the points (") + ToString(method) + "): " + e.err;
    return r;
  }
  r.pose = PoseFrom(rvec, tvec);
  r.rvec = {rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)};
  // Errors against the original pixels and the full model.
  r.errors_px.resize(n);
  for (size_t i = 0; i < n; ++i) r.errors_px[i] = PixelError(intr, r.pose, object[i], pixels[i]);
  double e2 = 0;
  for (int i : r.inliers) e2 += r.errors_px[size_t(i)] * r.errors_px[size_t(i)];
  r.rms_px = std::sqrt(e2 / double(r.inliers.size()));
  // Accept criteria.
  for (int i : r.inliers)
    if (!((r.pose.R * object[size_t(i)] + r.pose.t).z() > 0)) {
      r.status = PnpStatus::kRejected;
      r.message = "point " + std::to_string(i) + " lies behind the camera";
      return r;
    }
  if (!(r.rms_px <= o.max_rms_px)) {
    r.status = PnpStatus::kRejected;
    r.message = "reprojection RMS " + std::to_string(r.rms_px) + " px exceeds " +
                std::to_string(o.max_rms_px) + " px";
    return r;
  }
  if (r.inliers.size() >= 6) {
    try {
      for (int leave : r.inliers) {
        std::vector<cv::Point3d> oi;
        std::vector<cv::Point2d> ii;
        for (int i : r.inliers)
          if (i != leave) {
            oi.push_back(obj[size_t(i)]);
            ii.push_back(img[size_t(i)]);
          }
        cv::Mat rv = rvec.clone(), tv = tvec.clone();
        cv::solvePnPRefineLM(oi, ii, K, D, rv, tv);
        r.loo_errors_px.push_back(
            PixelError(intr, PoseFrom(rv, tv), object[size_t(leave)], pixels[size_t(leave)]));
      }
    } catch (const cv::Exception& e) {
      r.status = PnpStatus::kRejected;
      r.message = std::string("leave-one-out refinement failed: ") + e.err;
      return r;
    }
    std::vector<double> s = r.loo_errors_px;
    std::sort(s.begin(), s.end());
    const double med = s[s.size() / 2];
    if (s.back() > o.loo_factor * std::max(med, o.loo_floor_px)) {
      r.status = PnpStatus::kRejected;
      r.message = "leave-one-out errors disagree (max " + std::to_string(s.back()) +
                  " px, median " + std::to_string(med) + " px): a pick is likely wrong";
      return r;
    }
  }
  r.status = PnpStatus::kOk;
  return r;
}

core::Result<Intrinsics> CalibrateFromCorners(
    const std::vector<std::vector<Eigen::Vector3d>>& object,
    const std::vector<std::vector<Eigen::Vector2d>>& pixels, int width, int height,
    const CheckerboardOptions& o) {
  if (object.size() != pixels.size() || object.size() < 3)
    return core::Fail("calibration: need at least 3 views with matching corner lists");
  std::vector<std::vector<cv::Point3f>> obj(object.size());
  std::vector<std::vector<cv::Point2f>> img(object.size());
  for (size_t v = 0; v < object.size(); ++v) {
    if (object[v].size() != pixels[v].size() || object[v].size() < 4)
      return core::Fail("calibration: view ", std::to_string(v), ": bad corner list");
    for (size_t i = 0; i < object[v].size(); ++i) {
      obj[v].emplace_back(float(object[v][i].x()), float(object[v][i].y()),
                          float(object[v][i].z()));
      img[v].emplace_back(float(pixels[v][i].x()), float(pixels[v][i].y()));
    }
  }
  int flags = 0;
  if (o.fix_k3) flags |= cv::CALIB_FIX_K3;
  if (o.zero_tangent) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  if (o.fix_aspect) flags |= cv::CALIB_FIX_ASPECT_RATIO;
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F), D = cv::Mat::zeros(1, 5, CV_64F);
  std::vector<cv::Mat> rv, tv;
  Intrinsics k;
  try {
    k.rms = cv::calibrateCamera(obj, img, cv::Size(width, height), K, D, rv, tv, flags);
  } catch (const cv::Exception& e) {
    return core::Fail("calibration: OpenCV: ", e.err);
  }
  k.width = width;
  k.height = height;
  k.fx = K.at<double>(0, 0);
  k.fy = K.at<double>(1, 1);
  k.cx = K.at<double>(0, 2);
  k.cy = K.at<double>(1, 2);
  k.k1 = D.at<double>(0);
  k.k2 = D.at<double>(1);
  k.p1 = D.at<double>(2);
  k.p2 = D.at<double>(3);
  k.k3 = D.at<double>(4);
  if (!std::isfinite(k.fx) || !std::isfinite(k.rms))
    return core::Fail("calibration: OpenCV returned non-finite intrinsics");
  return k;
}

core::Result<CalibrationReport> CalibrateFromCheckerboards(const std::vector<image::Image>& photos,
                                                           const CheckerboardOptions& o) {
  if (photos.empty()) return core::Fail("calibration: no photos");
  if (o.inner_cols < 2 || o.inner_rows < 2 || !(o.square > 0))
    return core::Fail("calibration: bad board description");
  CalibrationReport rep;
  std::vector<std::vector<Eigen::Vector3d>> object;
  std::vector<std::vector<Eigen::Vector2d>> pixels;
  const int w = photos[0].width, h = photos[0].height;
  for (size_t v = 0; v < photos.size(); ++v) {
    const auto& ph = photos[v];
    if (ph.width != w || ph.height != h)
      return core::Fail("calibration: photo ", std::to_string(v), " is ", std::to_string(ph.width),
                        "x", std::to_string(ph.height), ", the first is ", std::to_string(w), "x",
                        std::to_string(h));
    cv::Mat rgba(h, w, CV_8UC4, const_cast<uint8_t*>(ph.rgba.data())), gray;
    cv::cvtColor(rgba, gray, cv::COLOR_RGBA2GRAY);
    std::vector<cv::Point2f> corners;
    bool found = false;
    try {
      found =
          cv::findChessboardCorners(gray, cv::Size(o.inner_cols, o.inner_rows), corners,
                                    cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
      if (found)
        cv::cornerSubPix(
            gray, corners, cv::Size(5, 5), cv::Size(-1, -1),
            cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-4));
    } catch (const cv::Exception&) {
      found = false;
    }
    rep.board_found.push_back(found);
    if (!found) continue;
    std::vector<Eigen::Vector3d> ob;
    std::vector<Eigen::Vector2d> px;
    for (int r = 0; r < o.inner_rows; ++r)
      for (int c = 0; c < o.inner_cols; ++c) ob.emplace_back(c * o.square, r * o.square, 0.0);
    for (const auto& p : corners) px.emplace_back(p.x, p.y);
    object.push_back(std::move(ob));
    pixels.push_back(std::move(px));
  }
  rep.views_used = object.size();
  if (object.size() < 3)
    return core::Fail("calibration: the board was found in ", std::to_string(object.size()), " of ",
                      std::to_string(photos.size()), " photos; at least 3 are needed");
  PW_TRY_ASSIGN(rep.intrinsics, CalibrateFromCorners(object, pixels, w, h, o));
  return rep;
}

core::Result<image::Image> UndistortImage(const image::Image& photo, const Intrinsics& k,
                                          double alpha, Intrinsics& out_k) {
  if (photo.width <= 0 || photo.height <= 0) return core::Fail("undistort: empty photo");
  const cv::Size size(photo.width, photo.height);
  cv::Mat K = CameraMatrix(k), D = DistCoeffs(k);
  image::Image out(photo.width, photo.height);
  try {
    cv::Mat newK = cv::getOptimalNewCameraMatrix(K, D, size, std::clamp(alpha, 0.0, 1.0), size);
    cv::Mat m1, m2;
    cv::initUndistortRectifyMap(K, D, cv::Mat(), newK, size, CV_32FC1, m1, m2);
    cv::Mat src(photo.height, photo.width, CV_8UC4, const_cast<uint8_t*>(photo.rgba.data()));
    cv::Mat dst(photo.height, photo.width, CV_8UC4, out.rgba.data());
    cv::remap(src, dst, m1, m2, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0, 0, 0, 0));
    out_k = k;
    out_k.fx = newK.at<double>(0, 0);
    out_k.fy = newK.at<double>(1, 1);
    out_k.cx = newK.at<double>(0, 2);
    out_k.cy = newK.at<double>(1, 2);
    out_k.k1 = out_k.k2 = out_k.p1 = out_k.p2 = out_k.k3 = 0;
  } catch (const cv::Exception& e) {
    return core::Fail("undistort: OpenCV: ", e.err);
  }
  return out;
}

}  // namespace pw::reg
