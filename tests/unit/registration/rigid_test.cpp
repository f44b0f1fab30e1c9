// docs/algorithms.md section 1: the nine Horn / SVD cases.
#include "registration/rigid.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

namespace pw::reg {
namespace {

std::vector<Eigen::Vector3d> RandomPoints(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0, 1);
  std::vector<Eigen::Vector3d> p(n);
  for (auto& x : p) x = {nd(rng), nd(rng), nd(rng)};
  return p;
}

std::vector<Eigen::Vector3d> Apply(const std::vector<Eigen::Vector3d>& a, const Eigen::Matrix3d& R,
                                   const Eigen::Vector3d& t, double s = 1) {
  std::vector<Eigen::Vector3d> b;
  for (const auto& x : a) b.push_back(s * (R * x) + t);
  return b;
}

double MaxAbs(const Eigen::Matrix3d& m) { return m.cwiseAbs().maxCoeff(); }

using Solver = AlignResult (*)(const std::vector<Eigen::Vector3d>&,
                               const std::vector<Eigen::Vector3d>&, const std::vector<double>&,
                               const AlignOptions&);

class BothSolvers : public ::testing::TestWithParam<Solver> {};

// 1. Exact recovery.
TEST_P(BothSolvers, ExactRecovery) {
  const auto a = RandomPoints(10, 1);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(0.3, -1.2, 2.5);
  const auto r = GetParam()(a, Apply(a, R, t), {}, {});
  ASSERT_EQ(r.status, AlignStatus::kOk) << r.message;
  EXPECT_LT(MaxAbs(r.transform->R - R), 1e-12);
  EXPECT_LT(r.rms, 1e-12);
  EXPECT_LT((r.transform->t - t).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(r.transform->R.determinant(), 1.0, 1e-12);
}

// 2. Three points exactly; collinear and coincident input is degenerate without NaN.
TEST_P(BothSolvers, ThreePointsAndDegenerate) {
  const std::vector<Eigen::Vector3d> a = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0.5}};
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.2, -1, 0.4).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(5, 6, -7);
  const auto r = GetParam()(a, Apply(a, R, t), {}, {});
  ASSERT_EQ(r.status, AlignStatus::kOk) << r.message;
  EXPECT_LT(MaxAbs(r.transform->R - R), 1e-12);
  EXPECT_LT(r.rms, 1e-12);

  std::vector<Eigen::Vector3d> line;
  for (int i = 0; i < 6; ++i)
    line.push_back(Eigen::Vector3d(1, 2, 3) * i + Eigen::Vector3d(1, 1, 1));
  const auto c = GetParam()(line, Apply(line, R, t), {}, {});
  EXPECT_EQ(c.status, AlignStatus::kDegenerate);
  EXPECT_FALSE(c.transform.has_value());
  EXPECT_TRUE(std::isfinite(c.rms));

  const std::vector<Eigen::Vector3d> same(5, Eigen::Vector3d(3, 3, 3));
  const auto d = GetParam()(same, same, {}, {});
  EXPECT_EQ(d.status, AlignStatus::kDegenerate);
  EXPECT_FALSE(d.transform.has_value());

  const auto two = GetParam()({a[0], a[1]}, {a[0], a[1]}, {}, {});
  EXPECT_EQ(two.status, AlignStatus::kInvalid);
  auto bad = a;
  bad[1].x() = NAN;
  EXPECT_EQ(GetParam()(bad, a, {}, {}).status, AlignStatus::kInvalid);
}

// 3. 180 degrees about (1,1,0)/sqrt2.
TEST_P(BothSolvers, HalfTurn) {
  const auto a = RandomPoints(10, 1);
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 1, 0).normalized();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(M_PI, axis).toRotationMatrix();
  const auto r = GetParam()(a, Apply(a, R, {0.1, 0.2, 0.3}), {}, {});
  ASSERT_EQ(r.status, AlignStatus::kOk);
  EXPECT_LT(MaxAbs(r.transform->R - R), 1e-12);
  EXPECT_NEAR(std::abs(r.q.w()), 0, 1e-12);
  EXPECT_NEAR(r.q.x(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(r.q.y(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(r.q.z(), 0, 1e-12);
}

// 4. 1e-9 rad about z: the angle via atan2 is exact to 1e-15.
TEST_P(BothSolvers, TinyRotation) {
  const auto a = RandomPoints(10, 1);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(1e-9, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const auto r = GetParam()(a, Apply(a, R, Eigen::Vector3d::Zero()), {}, {});
  ASSERT_EQ(r.status, AlignStatus::kOk);
  EXPECT_NEAR(RotationAngle(r.q), 1e-9, 1e-15);
  EXPECT_NEAR(RotationAngle(QuaternionFromMatrix(r.transform->R)), 1e-9, 1e-15);
  // The acos formulas the notes warn about lose it entirely.
  EXPECT_LT(std::acos(std::min(1.0, (R.trace() - 1) / 2)), 1e-9 / 2);
}

// 5. Mirrored data: proper rotation, positive RMS, status mirrored.
TEST_P(BothSolvers, Mirrored) {
  const auto a = RandomPoints(10, 1);
  const Eigen::Matrix3d M = Eigen::Vector3d(1, 1, -1).asDiagonal();
  const auto r = GetParam()(a, Apply(a, M, Eigen::Vector3d::Zero()), {}, {});
  EXPECT_EQ(r.status, AlignStatus::kMirrored);
  ASSERT_TRUE(r.transform.has_value());
  EXPECT_NEAR(r.transform->R.determinant(), 1.0, 1e-12);
  EXPECT_GT(r.rms, 0.1);
  // Horn and SVD agree on the best proper rotation.
  const auto h = HornAlign(a, Apply(a, M, Eigen::Vector3d::Zero()));
  const auto u = UmeyamaAlign(a, Apply(a, M, Eigen::Vector3d::Zero()));
  EXPECT_LT(MaxAbs(h.transform->R - u.transform->R), 1e-9);
  EXPECT_NEAR(h.rms, u.rms, 1e-12);
}

// 6. Coplanar points mirrored x -> -x are a rotation by 180 degrees about y.
TEST_P(BothSolvers, CoplanarMirror) {
  auto a = RandomPoints(10, 1);
  for (auto& x : a) x.z() = 0;
  const Eigen::Matrix3d M = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  const auto r = GetParam()(a, Apply(a, M, Eigen::Vector3d::Zero()), {}, {});
  ASSERT_EQ(r.status, AlignStatus::kOk) << r.message;
  const Eigen::Matrix3d roty = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_LT(MaxAbs(r.transform->R - roty), 1e-12);
  EXPECT_NEAR(r.transform->R.determinant(), 1.0, 1e-12);
  EXPECT_LT(r.rms, 1e-12);
}

// 7. Unit cube at UTM coordinates, 30 degrees about z around the site point.
TEST_P(BothSolvers, UtmCube) {
  const Eigen::Vector3d site(500000, 5000000, 100);
  std::vector<Eigen::Vector3d> a;
  for (int i = 0; i < 8; ++i)
    a.push_back(site + Eigen::Vector3d(i & 1, (i >> 1) & 1, (i >> 2) & 1));
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(M_PI / 6, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::vector<Eigen::Vector3d> b;
  for (const auto& x : a) b.push_back(site + R * (x - site) + Eigen::Vector3d(10, -20, 0.5));
  const auto r = GetParam()(a, b, {}, {});
  ASSERT_EQ(r.status, AlignStatus::kOk);
  EXPECT_LT(RotationDistance(r.transform->R, R), 1e-9);
  EXPECT_LT(r.rms, 1e-8);
  // Residual at the data (absolute t carries ~1e-4 m, so it is not asserted).
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i)
    worst = std::max(worst, (r.transform->Apply(a[i]) - b[i]).norm());
  EXPECT_LT(worst, 1e-8);
}

// 8. Scale.
TEST_P(BothSolvers, Scale) {
  const auto a = RandomPoints(10, 1);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix();
  AlignOptions o;
  o.scale = ScaleMode::kSymmetric;
  const auto r = GetParam()(a, Apply(a, R, {1, 2, 3}, 2.5), {}, o);
  ASSERT_EQ(r.status, AlignStatus::kOk);
  EXPECT_NEAR(r.transform->s, 2.5, 1e-12);
  o.scale = ScaleMode::kOneSided;
  EXPECT_NEAR(GetParam()(a, Apply(a, R, {1, 2, 3}, 2.5), {}, o).transform->s, 2.5, 1e-12);
}

TEST(Rigid, ScaleSymmetry) {
  auto a = RandomPoints(10, 1);
  std::mt19937 rng(7);
  std::normal_distribution<double> nd(0, 0.05);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix();
  auto b = Apply(a, R, {1, 2, 3}, 2.5);
  for (auto& x : b) x += Eigen::Vector3d(nd(rng), nd(rng), nd(rng));
  AlignOptions o;
  o.scale = ScaleMode::kSymmetric;
  const double sab = HornAlign(a, b, {}, o).transform->s, sba = HornAlign(b, a, {}, o).transform->s;
  EXPECT_NEAR(sab * sba, 1.0, 1e-14);
  o.scale = ScaleMode::kOneSided;
  const double oab = HornAlign(a, b, {}, o).transform->s, oba = HornAlign(b, a, {}, o).transform->s;
  EXPECT_GT(std::abs(oab * oba - 1.0), 1e-5);  // the one-sided estimate is not symmetric
  EXPECT_LT(oab * oba, 1.0);
}

// 9. Weight 0 equals deletion, exactly.
TEST_P(BothSolvers, ZeroWeightIsDeletion) {
  auto a = RandomPoints(10, 1);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.9, Eigen::Vector3d(3, -1, 2).normalized()).toRotationMatrix();
  auto b = Apply(a, R, {0.5, 0.5, -2});
  std::mt19937 rng(3);
  std::normal_distribution<double> nd(0, 0.01);
  for (auto& x : b) x += Eigen::Vector3d(nd(rng), nd(rng), nd(rng));
  for (size_t drop : {size_t(0), size_t(4)}) {
    std::vector<double> w(10, 1.0);
    w[drop] = 0;
    auto a2 = a, b2 = b;
    a2.erase(a2.begin() + long(drop));
    b2.erase(b2.begin() + long(drop));
    const auto rw = GetParam()(a, b, w, {});
    const auto rd = GetParam()(a2, b2, {}, {});
    ASSERT_EQ(rw.status, AlignStatus::kOk);
    EXPECT_EQ(rw.transform->R, rd.transform->R) << "drop " << drop;
    EXPECT_EQ(rw.transform->t, rd.transform->t) << "drop " << drop;
    EXPECT_EQ(rw.rms, rd.rms);
  }
}

std::string SolverName(const ::testing::TestParamInfo<Solver>& p) {
  return p.index == 0 ? "Horn" : "Umeyama";
}
INSTANTIATE_TEST_SUITE_P(Rigid, BothSolvers, ::testing::Values(&HornAlign, &UmeyamaAlign),
                         SolverName);

TEST(Rigid, HornResidualIdentity) {
  // Section 1, step 9: sum w |b' - R a'|^2 = sum|a'|^2 + sum|b'|^2 - 2 lambda_max.
  auto a = RandomPoints(10, 2);
  auto b = RandomPoints(10, 3);
  const auto r = HornAlign(a, b);
  ASSERT_TRUE(r.transform.has_value());
  double saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    saa += (a[i] - r.centroid_a).squaredNorm();
    sbb += (b[i] - r.centroid_b).squaredNorm();
  }
  EXPECT_NEAR(r.rms * r.rms * 10, saa + sbb - 2 * r.lambda_max, 1e-9);
}

}  // namespace
}  // namespace pw::reg
