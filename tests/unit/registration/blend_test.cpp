// docs/algorithms.md section 9, colour cases 5-7, and the visibility/splat helpers of colorize.
#include "registration/color_blend.h"

#include <gtest/gtest.h>

#include <cmath>

#include "registration/colorize.h"

namespace pw::reg {
namespace {

ColorSample S(double r, double g, double b, double cos_theta = 1, double d = 1) {
  ColorSample s;
  s.rgb[0] = r;
  s.rgb[1] = g;
  s.rgb[2] = b;
  s.cos_theta = cos_theta;
  s.distance = d;
  return s;
}

// 5. Median (107.5, 92.5, 100); d_C = 7.5, 5, 142.5, 2.5; only the third is rejected.
TEST(Blend, MedianRejection) {
  const std::vector<ColorSample> s = {S(100, 100, 100), S(110, 90, 105), S(250, 20, 30),
                                      S(105, 95, 100)};
  const BlendResult r = BlendColors(s);
  ASSERT_TRUE(r.valid);
  EXPECT_DOUBLE_EQ(r.median[0], 107.5);
  EXPECT_DOUBLE_EQ(r.median[1], 92.5);
  EXPECT_DOUBLE_EQ(r.median[2], 100);
  EXPECT_EQ(r.rejected, 1u);
  EXPECT_EQ(r.used, 3u);
  EXPECT_FALSE(r.fallback);
  // Equal weights: the mean of the three survivors.
  EXPECT_NEAR(r.rgb[0], (100 + 110 + 105) / 3.0, 1e-12);
  EXPECT_NEAR(r.rgb[1], (100 + 90 + 95) / 3.0, 1e-12);
  EXPECT_NEAR(r.rgb[2], (100 + 105 + 100) / 3.0, 1e-12);
  // The threshold is strict: d_C = 50 survives, just above it does not.
  BlendOptions o;
  o.reject_threshold = 142.5;
  EXPECT_EQ(BlendColors(s, o).rejected, 0u);
  o.reject_threshold = 142.4;
  EXPECT_EQ(BlendColors(s, o).rejected, 1u);
}

// 6. Three primaries: median (0,0,0), every d_C = 255, fallback, no NaN.
TEST(Blend, AllRejectedFallsBack) {
  const std::vector<ColorSample> s = {S(0, 0, 255), S(0, 255, 0), S(255, 0, 0)};
  const BlendResult r = BlendColors(s);
  ASSERT_TRUE(r.valid);
  EXPECT_TRUE(r.fallback);
  EXPECT_EQ(r.rejected, 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(r.median[k], 0);
    EXPECT_TRUE(std::isfinite(r.rgb[k]));
  }
  // Ties: the first sample nearest the median.
  EXPECT_EQ(r.rgb[2], 255);
}

// 7. Weights cos/d: (1, 1) and (0.5, 2) give 1 and 0.25.
TEST(Blend, CosOverDistanceWeights) {
  const std::vector<ColorSample> s = {S(100, 120, 140, 1.0, 1.0), S(140, 100, 120, 0.5, 2.0)};
  const BlendResult r = BlendColors(s);
  ASSERT_TRUE(r.valid);
  EXPECT_EQ(r.used, 2u);
  EXPECT_NEAR(r.rgb[0], (100 + 0.25 * 140) / 1.25, 1e-12);
  EXPECT_NEAR(r.rgb[1], (120 + 0.25 * 100) / 1.25, 1e-12);
  EXPECT_NEAR(r.rgb[2], (140 + 0.25 * 120) / 1.25, 1e-12);
}

TEST(Blend, NegativeCosine) {
  const std::vector<ColorSample> s = {S(100, 100, 100, 1.0, 1.0), S(120, 120, 120, -0.9, 1.0)};
  // Clamped: the back-facing sample weighs nothing (a negative weight would give -80 here).
  EXPECT_NEAR(BlendColors(s).rgb[0], 100, 1e-12);
  BlendOptions o;
  o.negative_cos = BlendOptions::NegativeCos::kOrient;  // unsigned (PCA) normals
  EXPECT_NEAR(BlendColors(s, o).rgb[0], (100 + 0.9 * 120) / 1.9, 1e-12);
}

// The single-rule baselines the blend is measured against: no rejection, ties to the first.
TEST(Blend, BaselineMethods) {
  // An outlier that is the nearest and the most frontal sample: the baselines take it, the
  // blend rejects it.
  const std::vector<ColorSample> s = {S(100, 100, 100, 0.5, 2.0), S(250, 20, 30, 0.9, 1.0),
                                      S(110, 90, 105, 0.9, 3.0), S(104, 96, 101, 0.2, 1.5)};
  BlendOptions o;
  o.method = BlendOptions::Method::kClosest;
  BlendResult r = BlendColors(s, o);
  EXPECT_EQ(r.rgb[0], 250);
  EXPECT_EQ(r.used, 1u);
  o.method = BlendOptions::Method::kSmallestAngle;  // 0.9 twice: the first
  EXPECT_EQ(BlendColors(s, o).rgb[0], 250);
  o.method = BlendOptions::Method::kMean;
  r = BlendColors(s, o);
  EXPECT_NEAR(r.rgb[0], (100 + 250 + 110 + 104) / 4.0, 1e-12);
  EXPECT_NEAR(r.rgb[1], (100 + 20 + 90 + 96) / 4.0, 1e-12);
  EXPECT_EQ(r.used, 4u);
  EXPECT_EQ(r.rejected, 0u);
  o.method = BlendOptions::Method::kBlend;
  r = BlendColors(s, o);
  EXPECT_EQ(r.rejected, 1u);
  EXPECT_LT(r.rgb[0], 111);
  // The angle rule follows negative_cos: clamped, -0.95 is 0; oriented, it is the largest.
  const std::vector<ColorSample> back = {S(10, 10, 10, 0.5), S(20, 20, 20, -0.95)};
  o.method = BlendOptions::Method::kSmallestAngle;
  EXPECT_EQ(BlendColors(back, o).rgb[0], 10);
  o.negative_cos = BlendOptions::NegativeCos::kOrient;
  EXPECT_EQ(BlendColors(back, o).rgb[0], 20);
  EXPECT_EQ(ParseBlendMethod("angle"), BlendOptions::Method::kSmallestAngle);
  EXPECT_EQ(ParseBlendMethod("blend"), BlendOptions::Method::kBlend);
  EXPECT_FALSE(ParseBlendMethod("median").has_value());
}

TEST(Blend, EmptyAndBadSamples) {
  EXPECT_FALSE(BlendColors({}).valid);
  EXPECT_FALSE(BlendColors({S(NAN, 0, 0), S(1, 2, 3, 1, 0)}).valid);
}

TEST(Colorize, DepthSplatAndVisibility) {
  // A wall of points at z = 4 in front of a small point at z = 8 behind it.
  Intrinsics k;
  k.width = 64;
  k.height = 48;
  k.fx = k.fy = 50;
  k.cx = 31.5;
  k.cy = 23.5;
  std::vector<core::Vec3d> pts;
  // 0.2 m apart at z = 4: 2.5 px apart, so without splats there are gaps between them.
  for (int i = -10; i <= 10; ++i)
    for (int j = -10; j <= 10; ++j) pts.push_back({i * 0.2, j * 0.2, 4.0});
  const size_t wall = pts.size();
  pts.push_back({0.2, 0.2, 8.0});  // hidden behind the wall, in a gap (pixel (33, 25))
  pts.push_back({5.0, 0.0, 8.0});  // beside the wall, visible (projects at u = 62.75)
  image::Image img(64, 48);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      uint8_t* p = img.at(x, y);
      p[0] = uint8_t(x * 4);
      p[1] = uint8_t(y * 5);
      p[2] = 77;
      p[3] = 255;
    }
  Photo ph{"test", &img, k, CameraPose{}};
  ColorizeOptions o;
  const auto d = RenderDepth(pts, PointSpacing(pts, o.spacing_k), k, ph.pose, o);
  EXPECT_FLOAT_EQ(d.at(32, 24), 4.0f);
  auto r = ColorizePoints(pts, {}, {ph}, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->colored[wall], 0);
  EXPECT_EQ(r->colored[wall + 1], 1);
  size_t wall_coloured = 0;
  for (size_t i = 0; i < wall; ++i) wall_coloured += r->colored[i];
  EXPECT_GT(wall_coloured, wall * 9 / 10);
  // Colour comes from the projected pixel: centre point (0, 0, 4) -> pixel (31.5, 23.5).
  const size_t centre = 10 * 21 + 10;
  EXPECT_NEAR(r->rgb[3 * centre + 0], 31.5 * 4, 1.0);
  EXPECT_NEAR(r->rgb[3 * centre + 1], 23.5 * 5, 1.0);
  EXPECT_EQ(r->rgb[3 * centre + 2], 77);
  // Without splats (scale 0) the hidden point leaks through the gaps between wall points.
  o.splat_scale = 0;
  auto leak = ColorizePoints(pts, {}, {ph}, o);
  ASSERT_TRUE(leak.ok());
  EXPECT_EQ(leak->colored[wall], 1);
}

TEST(Colorize, SizeMismatchIsAnError) {
  Intrinsics k;
  k.width = 10;
  k.height = 10;
  image::Image img(8, 8);
  Photo ph{"p", &img, k, CameraPose{}};
  EXPECT_FALSE(ColorizePoints({{0, 0, 1}}, {}, {ph}, {}).ok());
}

}  // namespace
}  // namespace pw::reg
