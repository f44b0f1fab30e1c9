#include "soi/omni_camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace pw::soi {
namespace {

constexpr double kPi = 3.14159265358979323846;

OmniCamera Equi() { return {OmniModel::kEquirectangular, 512, 256}; }
OmniCamera Cata() { return {OmniModel::kCatadioptric, 256, 256, 100.0 * kPi / 180.0}; }

TEST(OmniCamera, EquirectangularAxes) {
  const OmniCamera c = Equi();
  auto fwd = Project(c, {1, 0, 0});
  ASSERT_TRUE(fwd);
  EXPECT_DOUBLE_EQ(fwd->u, 256.0);
  EXPECT_DOUBLE_EQ(fwd->v, 128.0);
  auto left = Project(c, {0, 1, 0});  // +y is left: a quarter image to the left of centre
  ASSERT_TRUE(left);
  EXPECT_NEAR(left->u, 128.0, 1e-12);
  auto up = Project(c, {0, 0, 1});
  ASSERT_TRUE(up);
  EXPECT_NEAR(up->v, 0.0, 1e-12);
}

TEST(OmniCamera, CatadioptricAxesAndRim) {
  const OmniCamera c = Cata();
  auto zen = Project(c, {0, 0, 1});
  ASSERT_TRUE(zen);
  EXPECT_DOUBLE_EQ(zen->u, 128.0);
  EXPECT_DOUBLE_EQ(zen->v, 128.0);
  // Horizon straight ahead lies on the image's vertical through the centre, above it.
  auto fwd = Project(c, {1, 0, 0});
  ASSERT_TRUE(fwd);
  EXPECT_NEAR(fwd->u, 128.0, 1e-12);
  EXPECT_LT(fwd->v, 128.0);
  // Left lies left of the centre.
  auto left = Project(c, {0, 1, 0});
  ASSERT_TRUE(left);
  EXPECT_LT(left->u, 128.0);
  EXPECT_NEAR(left->v, 128.0, 1e-12);
  // The rim is max_zenith; beyond it (and straight down) the camera sees nothing.
  const double t = c.max_zenith;
  auto rim = Project(c, {std::sin(t), 0, std::cos(t)});
  ASSERT_TRUE(rim);
  EXPECT_NEAR(128.0 - rim->v, 128.0, 1e-9);
  EXPECT_FALSE(Project(c, {std::sin(t + 0.01), 0, std::cos(t + 0.01)}));
  EXPECT_FALSE(Project(c, {0, 0, -1}));
  EXPECT_FALSE(Unproject(c, {0.5, 0.5}));  // a corner is outside the disc
}

TEST(OmniCamera, RoundTripEveryPixelCentre) {
  for (const OmniCamera& c : {Equi(), Cata()}) {
    double worst = 0;
    for (int j = 0; j < c.height; ++j) {
      for (int i = 0; i < c.width; ++i) {
        const Pixel p{i + 0.5, j + 0.5};
        auto d = Unproject(c, p);
        if (!d) continue;
        EXPECT_NEAR(core::Norm(*d), 1.0, 1e-12);
        auto q = Project(c, *d);
        ASSERT_TRUE(q) << i << "," << j;
        double du = std::abs(q->u - p.u);
        if (c.model == OmniModel::kEquirectangular) du = std::min(du, c.width - du);  // seam
        worst = std::max({worst, du, std::abs(q->v - p.v)});
      }
    }
    EXPECT_LT(worst, 1e-9) << ModelName(c.model);
  }
}

TEST(OmniCamera, DegenerateInputIsRejectedNotNaN) {
  for (const OmniCamera& c : {Equi(), Cata()}) {
    EXPECT_FALSE(Project(c, {0, 0, 0}));
    EXPECT_FALSE(Project(c, {NAN, 0, 1}));
    EXPECT_FALSE(Unproject(c, {NAN, 1}));
    EXPECT_FALSE(Unproject(c, {-1, 1}));
  }
  // The zenith pixel of the disc is exactly +z.
  auto z = Unproject(Cata(), {128, 128});
  ASSERT_TRUE(z);
  EXPECT_DOUBLE_EQ(z->z, 1.0);
}

TEST(OmniCamera, HeadingRotatesAboutUp) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = 0; k < 100; ++k) {
    const core::Vec3d d{u(rng), u(rng), u(rng)};
    const double h = 4 * u(rng);
    const core::Vec3d w = CameraToWorld(h, d);
    EXPECT_NEAR(w.z, d.z, 1e-15);
    const core::Vec3d back = WorldToCamera(h, w);
    EXPECT_NEAR(core::Norm(back - d), 0.0, 1e-12);
  }
  const core::Vec3d w = CameraToWorld(kPi / 2, {1, 0, 0});
  EXPECT_NEAR(w.x, 0.0, 1e-15);
  EXPECT_NEAR(w.y, 1.0, 1e-15);
}

TEST(OmniCamera, Validate) {
  EXPECT_TRUE(Validate(Equi()));
  EXPECT_FALSE(Validate({OmniModel::kEquirectangular, 1, 256}));
  EXPECT_FALSE(Validate({OmniModel::kCatadioptric, 256, 256, 3.1}));
  EXPECT_FALSE(ParseModel("fisheye"));
}

}  // namespace
}  // namespace pw::soi
