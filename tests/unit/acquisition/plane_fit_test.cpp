// docs/algorithms.md section 2, plane-fit test cases 1 (UTM offset) and 2 (collinear).
#include "acquisition/plane_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "acquisition/rng.h"

namespace pw::prep {
namespace {

constexpr double kPi = 3.14159265358979323846;

double AngleDeg(core::Vec3d a, core::Vec3d b) {
  double c = std::abs(core::Dot(core::Normalized(a), core::Normalized(b)));
  return std::acos(std::min(1.0, c)) * 180 / kPi;
}

// z = 0.3x - 0.2y + 7 over 2 x 2 m, 1 mm noise (along the normal), offset (500000, 5000000, 0).
std::vector<core::Vec3d> UtmPlane(int n, double noise, uint64_t seed) {
  sim::Rng rng(seed);
  core::Vec3d normal = core::Normalized({0.3, -0.2, -1.0});
  std::vector<core::Vec3d> p;
  for (int i = 0; i < n; ++i) {
    double x = 2 * rng.Uniform() - 1, y = 2 * rng.Uniform() - 1;
    core::Vec3d q{x, y, 0.3 * x - 0.2 * y + 7};
    q += normal * (noise * rng.Gauss());
    p.push_back(q + core::Vec3d{500000, 5000000, 0});
  }
  return p;
}

TEST(PlaneFit, UtmOffsetTwoPassDouble) {
  auto pts = UtmPlane(10000, 0.001, 11);
  PlaneFit f = FitPlane(pts);
  ASSERT_TRUE(f.ok()) << ToString(f.status);
  double err = AngleDeg(f.normal, {0.3, -0.2, -1.0});
  EXPECT_LT(err, 0.01) << "normal error " << err << " deg";
  EXPECT_NEAR(f.rms, 0.001, 0.0001) << "rms " << f.rms;
  EXPECT_GE(f.lambda[1], f.lambda[0]);
  EXPECT_GE(f.lambda[2], f.lambda[1]);
  // Centred distances keep their digits: the mean distance of the data is ~0.
  double mean = 0;
  for (const auto& p : pts) mean += f.SignedDistance(p);
  EXPECT_LT(std::abs(mean / pts.size()), 1e-6);
}

TEST(PlaneFit, RobustTrimsOutliers) {
  auto pts = UtmPlane(5000, 0.001, 12);
  // 5 % gross outliers 5 cm off the plane (on one side) tilt a plain fit.
  core::Vec3d normal = core::Normalized({0.3, -0.2, -1.0});
  for (int i = 0; i < 250; ++i) pts[size_t(i) * 20] += normal * 0.05;
  PlaneFit plain = FitPlane(pts);
  std::vector<size_t> kept;
  PlaneFit robust = FitPlaneRobust(pts, {}, &kept);
  ASSERT_TRUE(robust.ok());
  EXPECT_NEAR(robust.rms, 0.001, 0.0001);
  EXPECT_GT(plain.rms, 0.008);
  EXPECT_LE(kept.size(), pts.size() - 250);
  EXPECT_GE(kept.size(), pts.size() - 250 - 50);  // ~0.3 % of the inliers lie beyond 3 sigma
}

TEST(PlaneFit, CollinearIsDegenerate) {
  sim::Rng rng(5);
  std::vector<core::Vec3d> p;
  for (int i = 0; i < 100; ++i) {
    double t = i / 99.0;
    p.push_back({1 + 2 * t + 1e-6 * rng.Gauss(), -1 + 3 * t + 1e-6 * rng.Gauss(),
                 0.5 * t + 1e-6 * rng.Gauss()});
  }
  PlaneFit f = FitPlane(p);
  EXPECT_EQ(f.status, PlaneFitStatus::kDegenerate);
  EXPECT_LT(f.lambda[1] / f.lambda[2], 1e-10);
  EXPECT_TRUE(std::isfinite(f.normal.x) && std::isfinite(f.normal.y) && std::isfinite(f.normal.z));
  EXPECT_FALSE(FitPlaneRobust(p).ok());
}

TEST(PlaneFit, TooFewAndCoincidentPoints) {
  std::vector<core::Vec3d> two = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_EQ(FitPlane(two).status, PlaneFitStatus::kTooFewPoints);
  std::vector<core::Vec3d> same(10, core::Vec3d{3, 4, 5});
  EXPECT_EQ(FitPlane(same).status, PlaneFitStatus::kDegenerate);
}

}  // namespace
}  // namespace pw::prep
