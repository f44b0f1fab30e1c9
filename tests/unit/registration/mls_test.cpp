// docs/algorithms.md section 3: the six MLS cases.
#include "registration/mls.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

namespace pw::reg {
namespace {

using core::Vec3d;

constexpr double kA = 0.0127, kH = 4 * kA;  // accuracy and Gaussian width (metres)

// A 1 cm grid on the plane z = z0 over [-half, half]^2, seen from a scanner at (0, 0, z0 + 1).
std::vector<Vec3d> Grid(double half, double step, double z0) {
  std::vector<Vec3d> p;
  const int n = int(std::round(2 * half / step));
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) p.push_back({-half + i * step, -half + j * step, z0});
  return p;
}

// 1. Noise-free plane: displacement < 1e-9 h.
TEST(Mls, NoiseFreePlane) {
  auto p = Grid(0.25, 0.01, -1.0);
  MlsOptions o;
  o.h = kH;
  auto r = MlsProject(p, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  double worst = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    ASSERT_EQ(r->status[i], MlsStatus::kDegree2);
    worst = std::max(worst, core::Norm(r->position[i] - p[i]));
  }
  EXPECT_LT(worst, 1e-9 * kH);
}

// 2. Noisy plane: sigma = a, R_s = 3h: residual RMS < 0.3 sigma (degree 1 and 2).
TEST(Mls, NoisyPlaneSmoothing) {
  auto truth = Grid(0.5, 0.01, -2.0);
  std::mt19937 rng(11);
  std::normal_distribution<double> nd(0, kA);
  auto p = truth;
  for (auto& x : p) x.z += nd(rng);
  for (int degree : {1, 2}) {
    MlsOptions o;
    o.h = kH;
    o.support_radius = 3 * kH;
    o.degree = degree;
    auto r = MlsProject(p, o);
    ASSERT_TRUE(r.ok());
    double e2 = 0, n2 = 0;
    size_t n = 0;
    for (size_t i = 0; i < p.size(); ++i) {
      // Interior only (boundary neighbourhoods are one-sided).
      if (std::abs(truth[i].x) > 0.5 - 3 * kH || std::abs(truth[i].y) > 0.5 - 3 * kH) continue;
      const double d = r->position[i].z - (-2.0);
      e2 += d * d;
      n2 += (p[i].z + 2.0) * (p[i].z + 2.0);
      ++n;
    }
    const double rms = std::sqrt(e2 / double(n)), input = std::sqrt(n2 / double(n));
    std::printf(
        "mls degree %d: %zu points, %.0f neighbours on average, %.0f points/s; residual "
        "%.3f sigma\n",
        degree, p.size(),
        [&] {
          double s = 0;
          for (auto v : r->neighbors) s += v;
          return s / double(p.size());
        }(),
        double(p.size()) / r->seconds, rms / kA);
    EXPECT_NEAR(input, kA, 0.05 * kA);
    EXPECT_LT(rms, 0.3 * kA) << "degree " << degree;
    EXPECT_GT(rms, 0.02 * kA) << "degree " << degree;  // smoothing, not a copy of the truth
  }
}

// 3. Noise-free sphere R = 50 cm: radial bias < 0.01 cm for degree 2, ~h^2/2R for degree 1.
TEST(Mls, SphereBias) {
  const double R = 0.5;
  std::vector<Vec3d> p;
  // A cap around the north pole sampled every ~1 cm (Fibonacci-like spiral in the cap).
  const double cap = 0.7;  // radians
  const int n = int(2 * M_PI * R * R * (1 - std::cos(cap)) / 1e-4);
  const double golden = M_PI * (3 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1 - (1 - std::cos(cap)) * (i + 0.5) / n;
    const double rr = std::sqrt(1 - z * z);
    p.push_back({R * rr * std::cos(golden * i), R * rr * std::sin(golden * i), R * z});
  }
  // Project only near the pole: the test runs MLS on all points, then inspects the inner ones.
  for (int degree : {1, 2}) {
    MlsOptions o;
    o.h = kH;
    o.degree = degree;
    // The scanner sits outside the sphere above the pole.
    auto r = MlsProject(p, o, {Vec3d{0, 0, 2.0}});
    ASSERT_TRUE(r.ok());
    double worst = 0, mean = 0;
    size_t k = 0;
    for (size_t i = 0; i < p.size(); ++i) {
      if (p[i].z < R * std::cos(cap - 0.35)) continue;  // 0.35 rad = 17.5 cm from the edge
      const double bias = core::Norm(r->position[i]) - R;
      worst = std::max(worst, std::abs(bias));
      mean += bias;
      ++k;
    }
    ASSERT_GT(k, 100u);
    mean /= double(k);
    if (degree == 2) {
      EXPECT_LT(worst, 1e-4);  // 0.01 cm
    } else {
      EXPECT_NEAR(std::abs(mean), kH * kH / (2 * R), 0.5 * kH * kH / (2 * R));
    }
  }
}

// 4. Five coincident points: invalid, unchanged, no NaN.
TEST(Mls, CoincidentPoints) {
  std::vector<Vec3d> p(5, Vec3d{1, 2, 3});
  MlsOptions o;
  o.h = kH;
  auto r = MlsProject(p, o);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->position.size(), 5u);
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(r->status[i], MlsStatus::kInvalid);
    EXPECT_EQ(r->position[i], p[i]);
    EXPECT_TRUE(core::IsFinite(r->normal[i]));
  }
  EXPECT_EQ(r->count[int(MlsStatus::kInvalid)], 5u);
}

// 5. An isolated point keeps its slot, flagged unsmoothed.
TEST(Mls, IsolatedPointKeepsSlot) {
  auto p = Grid(0.1, 0.01, -1.0);
  const size_t lonely = p.size() / 2;
  p.insert(p.begin() + long(lonely), Vec3d{5, 5, 5});
  MlsOptions o;
  o.h = kH;
  auto r = MlsProject(p, o);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->position.size(), p.size());
  EXPECT_EQ(r->status[lonely], MlsStatus::kUnsmoothed);
  EXPECT_EQ(r->position[lonely], p[lonely]);
  EXPECT_EQ(r->count[int(MlsStatus::kUnsmoothed)], 1u);
  EXPECT_EQ(r->count[int(MlsStatus::kDegree2)], p.size() - 1);
}

// 6. Every normal faces its scanner: (p - o).n < 0; several viewpoints.
TEST(Mls, NormalsFaceTheScanner) {
  std::mt19937 rng(5);
  std::normal_distribution<double> nd(0, kA);
  // A box corner seen from two scanners: floor z = 0 and wall x = 1.
  std::vector<Vec3d> p;
  std::vector<uint16_t> view;
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) {
      p.push_back({i * 0.01, j * 0.01, nd(rng)});
      view.push_back(uint16_t((i + j) % 2));
      p.push_back({1.0 + nd(rng), j * 0.01, 0.05 + i * 0.01});
      view.push_back(uint16_t((i + j) % 2));
    }
  const std::vector<Vec3d> views = {{0.2, 0.3, 1.5}, {0.1, 0.5, 0.8}};
  MlsOptions o;
  o.h = kH;
  auto r = MlsProject(p, o, views, view);
  ASSERT_TRUE(r.ok());
  for (size_t i = 0; i < p.size(); ++i) {
    ASSERT_LE(int(r->status[i]), int(MlsStatus::kPlane)) << i;
    const Vec3d d = r->position[i] - views[view[i]];
    EXPECT_LT(core::Dot(d, r->normal[i]), 0) << i;
    EXPECT_NEAR(core::Norm(r->normal[i]), 1.0, 1e-12);
  }
}

TEST(Mls, RejectsBadInput) {
  MlsOptions o;
  o.h = -1;
  EXPECT_FALSE(MlsProject({{0, 0, 0}}, o).ok());
  o.h = kH;
  EXPECT_FALSE(MlsProject({{0, NAN, 0}}, o).ok());
  EXPECT_FALSE(MlsProject({{0, 0, 0}}, o, {{0, 0, 1}}, {3}).ok());
}

TEST(Mls, LargeCoordinates) {
  // The noise-free plane at UTM offsets keeps its accuracy (centred on the query).
  auto p = Grid(0.15, 0.01, 0);
  for (auto& x : p) x += Vec3d{500000, 5000000, 100};
  MlsOptions o;
  o.h = kH;
  auto r = MlsProject(p, o, {Vec3d{500000, 5000000, 105}});
  ASSERT_TRUE(r.ok());
  double worst = 0;
  for (size_t i = 0; i < p.size(); ++i) worst = std::max(worst, std::abs(r->position[i].z - 100));
  EXPECT_LT(worst, 1e-8);
}

}  // namespace
}  // namespace pw::reg
