// docs/algorithms.md section 10: the six PnP / distortion cases (OpenCV 4.6), plus calibration from
// synthetic corners and the intrinsics/pose files.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>

#include "image/image.h"
#include "registration/camera_cv.h"
#include "registration/camera_model.h"
#include "registration/correspondences.h"

namespace pw::reg {
namespace {

Intrinsics K800() {
  Intrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = k.fy = 800;
  k.cx = 320;
  k.cy = 240;
  return k;
}

CameraPose TruePose() {
  const Eigen::Vector3d rv(0.1, -0.4, 0.05);
  CameraPose p;
  p.R = Eigen::AngleAxisd(rv.norm(), rv.normalized()).toRotationMatrix();
  p.t = {0.2, -0.1, 4};
  return p;
}

std::vector<Eigen::Vector3d> Points(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector3d> p(n);
  for (auto& x : p) x = {u(rng), u(rng), u(rng)};
  return p;
}

std::vector<Eigen::Vector2d> Project(const Intrinsics& k, const CameraPose& pose,
                                     const std::vector<Eigen::Vector3d>& X) {
  std::vector<Eigen::Vector2d> px;
  for (const auto& x : X) px.push_back(*ProjectToPixel(k, pose.R * x + pose.t));
  return px;
}

double PoseError(const CameraPose& a, const CameraPose& b) {
  return std::max((a.R - b.R).cwiseAbs().maxCoeff(), (a.t - b.t).cwiseAbs().maxCoeff());
}

// 1. Noise-free: ITERATIVE, EPNP and SQPNP below 1e-13 (errors in R entries and t).
TEST(Pnp, NoiseFreeAllMethods) {
  const auto X = Points(8, 1);
  const auto px = Project(K800(), TruePose(), X);
  for (PnpMethod m : {PnpMethod::kIterative, PnpMethod::kEpnp, PnpMethod::kSqpnp}) {
    PnpOptions o;
    o.method = m;
    o.ransac = false;
    o.refine = false;
    const PnpResult r = SolvePnp(X, px, K800(), o);
    ASSERT_EQ(r.status, PnpStatus::kOk) << ToString(m) << ": " << r.message;
    EXPECT_LT(PoseError(r.pose, TruePose()), 1e-13) << ToString(m);
  }
}

// 2. Noise and one 72 px outlier: plain SQPNP is pulled away, RANSAC drops exactly the outlier,
//    LM refinement recovers t to a few mm with an RMS near the noise.
TEST(Pnp, RansacRejectsOutlier) {
  const auto X = Points(8, 2);
  auto px = Project(K800(), TruePose(), X);
  std::mt19937 rng(4);
  std::normal_distribution<double> nd(0, 0.5);
  for (auto& p : px) p += Eigen::Vector2d(nd(rng), nd(rng));
  px[2] += Eigen::Vector2d(72 / std::sqrt(2.0), 72 / std::sqrt(2.0));
  PnpOptions plain;
  plain.method = PnpMethod::kSqpnp;
  plain.ransac = false;
  plain.refine = false;
  plain.max_rms_px = 1e9;
  const PnpResult p = SolvePnp(X, px, K800(), plain);
  const double plain_t = (p.pose.t - TruePose().t).norm();
  PnpOptions o;
  o.ransac_threshold_px = 3;
  const PnpResult r = SolvePnp(X, px, K800(), o);
  ASSERT_EQ(r.status, PnpStatus::kOk) << r.message;
  EXPECT_EQ(r.inliers, (std::vector<int>{0, 1, 3, 4, 5, 6, 7}));
  const double t_err = (r.pose.t - TruePose().t).norm();
  EXPECT_LT(t_err, 0.02);
  EXPECT_LT(t_err, plain_t / 3);
  EXPECT_GT(r.rms_px, 0.2);
  EXPECT_LT(r.rms_px, 1.2);
  EXPECT_GT(r.errors_px[2], 50);
}

// 3. Coplanar points: IPPE exact; its second solution reprojects worse.
TEST(Pnp, CoplanarIppe) {
  auto X = Points(8, 3);
  for (auto& x : X) x.z() = 0;
  const auto px = Project(K800(), TruePose(), X);
  PnpOptions o;
  o.ransac = false;
  o.refine = false;
  const PnpResult r = SolvePnp(X, px, K800(), o);
  ASSERT_EQ(r.status, PnpStatus::kOk) << r.message;
  EXPECT_EQ(r.method_used, PnpMethod::kIppe);
  EXPECT_LT(PoseError(r.pose, TruePose()), 1e-12);
  EXPECT_GT(r.second_rms_px, 1.0);
}

// 4. Collinear points: degenerate, caught both before OpenCV and from OpenCV's own assertion.
TEST(Pnp, CollinearIsDegenerate) {
  std::vector<Eigen::Vector3d> X;
  for (int i = 0; i < 8; ++i)
    X.push_back(Eigen::Vector3d(-1, 0.5, 0.2) + i * Eigen::Vector3d(0.3, -0.1, 0.2));
  const auto px = Project(K800(), TruePose(), X);
  PnpOptions o;
  const PnpResult r = SolvePnp(X, px, K800(), o);
  EXPECT_EQ(r.status, PnpStatus::kDegenerate);
  EXPECT_FALSE(r.message.empty());
  o.check_geometry = false;
  o.ransac = false;
  o.method = PnpMethod::kSqpnp;
  const PnpResult raw = SolvePnp(X, px, K800(), o);
  EXPECT_NE(raw.status, PnpStatus::kOk) << "collinear input must never be accepted";
  EXPECT_TRUE(raw.pose.R.allFinite());
}

// 5. Distortion (-0.2, 0.05): ignoring it is costly; passing it or undistorting first is exact.
TEST(Pnp, Distortion) {
  Intrinsics kd = K800();
  kd.k1 = -0.2;
  kd.k2 = 0.05;
  const auto X = Points(8, 1);
  const auto px = Project(kd, TruePose(), X);
  PnpOptions o;
  o.ransac = false;
  o.max_rms_px = 1e9;
  const PnpResult ignore = SolvePnp(X, px, K800(), o);
  EXPECT_GT((ignore.pose.t - TruePose().t).norm(), 0.01);
  o.max_rms_px = 2;
  const PnpResult pass = SolvePnp(X, px, kd, o);
  ASSERT_EQ(pass.status, PnpStatus::kOk) << pass.message;
  EXPECT_LT((pass.pose.t - TruePose().t).norm(), 1e-8);
  o.undistort_first = true;
  const PnpResult und = SolvePnp(X, px, kd, o);
  ASSERT_EQ(und.status, PnpStatus::kOk) << und.message;
  EXPECT_LT((und.pose.t - TruePose().t).norm(), 1e-8);
}

// 6. Tsai round trip inside R_d < sqrt(-1/(3 kappa1)); failure outside.
TEST(Tsai, RoundTripAndRange) {
  const double kappa = -0.08;
  const double rd_max = std::sqrt(-1 / (3 * kappa));
  for (double rd : {0.0, 0.1, 0.5, 1.0, 1.5, 0.999 * rd_max}) {
    for (double ang : {0.0, 0.7, 2.5}) {
      const Eigen::Vector2d xd(rd * std::cos(ang), rd * std::sin(ang));
      const auto xu = TsaiUndistort(kappa, xd);
      ASSERT_TRUE(xu.ok());
      const auto back = TsaiDistort(kappa, *xu);
      ASSERT_TRUE(back.ok()) << back.error().message;
      // 1e-9 px at f = 800 px per unit.
      EXPECT_LT((*back - xd).norm() * 800, 1e-9) << rd;
      const auto again = TsaiUndistort(kappa, *back);
      EXPECT_LT((*again - *xu).norm() * 800, 1e-9);
    }
  }
  EXPECT_FALSE(TsaiUndistort(kappa, {1.01 * rd_max, 0}).ok());
  EXPECT_FALSE(TsaiDistort(kappa, {0.67 * rd_max, 0}).ok());  // beyond R_u max = 2/3 R_d max
  EXPECT_TRUE(TsaiDistort(0.05, {3.0, 1.0}).ok());            // kappa1 > 0: always invertible
  EXPECT_FALSE(TsaiDistort(kappa, {NAN, 0}).ok());
}

TEST(Pnp, RejectsBehindCameraAndBadInput) {
  const auto X = Points(8, 1);
  auto px = Project(K800(), TruePose(), X);
  EXPECT_EQ(SolvePnp(X, {px.begin(), px.begin() + 5}, K800()).status, PnpStatus::kInvalid);
  EXPECT_EQ(SolvePnp({X.begin(), X.begin() + 3}, {px.begin(), px.begin() + 3}, K800()).status,
            PnpStatus::kDegenerate);
  // One gross pick without RANSAC: the accept criteria say no.
  px[4] += Eigen::Vector2d(30, -25);
  PnpOptions o;
  o.ransac = false;
  const PnpResult r = SolvePnp(X, px, K800(), o);
  EXPECT_EQ(r.status, PnpStatus::kRejected) << r.message;
}

TEST(Calibration, FromSyntheticCorners) {
  Intrinsics truth = K800();
  truth.k1 = -0.12;
  truth.k2 = 0.03;
  std::vector<std::vector<Eigen::Vector3d>> obj;
  std::vector<std::vector<Eigen::Vector2d>> pix;
  for (int v = 0; v < 6; ++v) {
    CameraPose p;
    const Eigen::Vector3d axis = Eigen::Vector3d(std::cos(v), std::sin(v), 0.3).normalized();
    p.R = Eigen::AngleAxisd(0.35 + 0.05 * v, axis).toRotationMatrix();
    p.t = {-0.1 + 0.02 * v, -0.08, 0.6 + 0.05 * v};
    std::vector<Eigen::Vector3d> o;
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 9; ++c) o.emplace_back(c * 0.025, r * 0.025, 0);
    obj.push_back(o);
    pix.push_back(Project(truth, p, o));
  }
  CheckerboardOptions co;
  auto k = CalibrateFromCorners(obj, pix, 640, 480, co);
  ASSERT_TRUE(k.ok()) << k.error().message;
  EXPECT_NEAR(k->fx, 800, 0.5);
  EXPECT_NEAR(k->fy, 800, 0.5);
  EXPECT_NEAR(k->cx, 320, 0.5);
  EXPECT_NEAR(k->cy, 240, 0.5);
  EXPECT_NEAR(k->k1, -0.12, 5e-3);
  EXPECT_LT(k->rms, 1e-3);
}

// Rendered checkerboard photos (3x3 supersampled) through the whole chain: corner detection,
// sub-pixel refinement, calibrateCamera.
image::Image RenderBoard(const Intrinsics& k, const CameraPose& pose, double sq) {
  image::Image img(k.width, k.height);
  const Eigen::Vector3d n = pose.R.col(2);
  for (int y = 0; y < k.height; ++y)
    for (int x = 0; x < k.width; ++x) {
      double acc = 0;
      for (int sy = 0; sy < 3; ++sy)
        for (int sx = 0; sx < 3; ++sx) {
          const Eigen::Vector3d d((x + (sx - 1) / 3.0 - k.cx) / k.fx,
                                  (y + (sy - 1) / 3.0 - k.cy) / k.fy, 1);
          const double s = n.dot(pose.t) / n.dot(d);
          const Eigen::Vector3d b = pose.R.transpose() * (s * d - pose.t);
          const int i = int(std::floor(b.x() / sq)), j = int(std::floor(b.y() / sq));
          double v = 180;                                        // background
          if (i >= -2 && i <= 10 && j >= -2 && j <= 7) v = 255;  // white margin
          if (i >= -1 && i <= 8 && j >= -1 && j <= 5) v = ((i + j) & 1) ? 20 : 235;
          acc += v;
        }
      uint8_t* p = img.at(x, y);
      p[0] = p[1] = p[2] = uint8_t(acc / 9);
      p[3] = 255;
    }
  return img;
}

TEST(Calibration, FromRenderedCheckerboards) {
  const Intrinsics truth = K800();
  std::vector<image::Image> photos;
  for (int v = 0; v < 5; ++v) {
    CameraPose p;
    const Eigen::Vector3d axis =
        Eigen::Vector3d(std::cos(1.3 * v), std::sin(1.3 * v), 0.2).normalized();
    p.R = Eigen::AngleAxisd(0.45, axis).toRotationMatrix();
    // Board centre (4 sq, 2.5 sq) in front of the camera at ~0.55 m.
    const Eigen::Vector3d centre(4 * 0.025, 2.5 * 0.025, 0);
    p.t = Eigen::Vector3d(0.01 * v - 0.02, 0.005 * v, 0.55) - p.R * centre;
    photos.push_back(RenderBoard(truth, p, 0.025));
  }
  photos.push_back(image::Image(640, 480));  // a black photo: board not found
  CheckerboardOptions co;
  co.zero_tangent = true;
  auto r = CalibrateFromCheckerboards(photos, co);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->views_used, 5u);
  EXPECT_FALSE(r->board_found.back());
  EXPECT_NEAR(r->intrinsics.fx, 800, 8);
  EXPECT_NEAR(r->intrinsics.fy, 800, 8);
  EXPECT_NEAR(r->intrinsics.cx, 320, 8);
  EXPECT_NEAR(r->intrinsics.cy, 240, 8);
  EXPECT_LT(std::abs(r->intrinsics.k1), 0.05);
  EXPECT_LT(r->intrinsics.rms, 0.5);
  // Too few usable photos is an error, not a guess.
  EXPECT_FALSE(CalibrateFromCheckerboards({photos[0], photos[5]}, co).ok());
}

TEST(CameraFiles, RoundTrip) {
  Intrinsics k = K800();
  k.k1 = -0.2;
  k.p2 = 1e-4;
  k.rms = 0.31;
  const std::string path = std::string(PW_BINARY_DIR) + "/tests/registration_intrinsics.json";
  ASSERT_TRUE(WriteIntrinsics(path, k).ok());
  auto r = ReadIntrinsics(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->fx, k.fx);
  EXPECT_EQ(r->k1, k.k1);
  EXPECT_EQ(r->p2, k.p2);
  EXPECT_EQ(r->width, 640);
  const std::string pose_path = std::string(PW_BINARY_DIR) + "/tests/registration_pose.json";
  ASSERT_TRUE(WriteCameraPose(pose_path, TruePose()).ok());
  auto p = ReadCameraPose(pose_path);
  ASSERT_TRUE(p.ok()) << p.error().message;
  EXPECT_EQ(p->R, TruePose().R);
  EXPECT_EQ(p->t, TruePose().t);
  // Wrong format name and bad rotation are errors naming the file.
  FILE* f = std::fopen(pose_path.c_str(), "w");
  std::fputs(
      "{\"format\": \"pw-camera-pose\", \"version\": 1, \"R\": [1,0,0,0,2,0,0,0,1], \"t\": "
      "[0,0,0]}",
      f);
  std::fclose(f);
  auto bad = ReadCameraPose(pose_path);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find(pose_path), std::string::npos);
  f = std::fopen(path.c_str(), "w");
  std::fputs("{\"format\": \"other\", \"version\": 1}", f);
  std::fclose(f);
  EXPECT_FALSE(ReadIntrinsics(path).ok());
}

// A "format" of another JSON type is an error naming the file, not an uncaught exception (found
// by fuzz_text_camera_files and fuzz_text_correspondences).
TEST(CameraFiles, AFormatFieldOfAnotherTypeIsAnError) {
  const std::string path = std::string(PW_BINARY_DIR) + "/tests/registration_badformat.json";
  for (const char* text : {"{\"format\": 5, \"version\": 1}", "{\"format\": [], \"version\": 1}"}) {
    FILE* f = std::fopen(path.c_str(), "w");
    std::fputs(text, f);
    std::fclose(f);
    auto k = ReadIntrinsics(path);
    ASSERT_FALSE(k.ok()) << text;
    EXPECT_NE(k.error().message.find(path), std::string::npos) << k.error().message;
    EXPECT_FALSE(ReadCameraPose(path).ok()) << text;
    auto picks = ParseImagePairs(std::string(text) + "\n", "picks.json");
    ASSERT_FALSE(picks.ok()) << text;
    EXPECT_NE(picks.error().message.find("picks.json"), std::string::npos) << picks.error().message;
    EXPECT_FALSE(ParsePointPairs(text, "pairs.json").ok()) << text;
  }
  std::remove(path.c_str());
}

}  // namespace
}  // namespace pw::reg
