// Every draw backend against hand-computed pixels, against each other, the ID buffer, the UTM
// offset scene and eye-dome lighting (label gl; the cpu cases need no context).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "render/backend.h"
#include "render_test_util.h"
#include "require.h"

namespace pw::render {
namespace {

using test::Cloud;

class BackendTest : public ::testing::TestWithParam<const char*> {};

uint32_t Px(const image::Image& img, int x, int y_window) {
  const uint8_t* p = img.at(x, img.height - 1 - y_window);
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}
uint32_t Rgba(uint8_t r, uint8_t g, uint8_t b) { return r | g << 8 | b << 16 | 0xFFu << 24; }
uint32_t IdAt(const IdImage& img, int x, int y_window) {
  return img.at(x, img.height - 1 - y_window);
}

// A world point (relative to the eye at the origin) on the pixel centre (px, py) at depth z > 0:
// xw = 100 x / z + 128, yw = 100 y / z + 96 (TestFrame).
core::Vec3f OnPixel(double px, double py, double z) {
  return {float((px + 0.5 - 128) * z / 100), float((py + 0.5 - 96) * z / 100), float(-z)};
}

TEST_P(BackendTest, KnownSceneHitsHandComputedPixels) {
  PW_MAKE_BACKEND(b, GetParam());
  DrawSettings s;
  s.background = {10, 20, 30, 255};
  FrameParams f = test::TestFrame({0, 0, 0}, 256, 192, s);
  // Batch 1: three one-pixel points. Batch 2: a nearer point over pixel (50, 40) and a point with
  // the same depth as batch 1's on (200, 150) (first drawn wins), one behind the eye, one beyond
  // the far plane. Batch 3: a 3-pixel splat centred on (100, 100), a 2-pixel splat at window
  // (20.7, 30.2) -> columns 20..21, rows 29..30.
  std::vector<core::Vec3f> p1 = {OnPixel(50, 40, 2), OnPixel(200, 150, 3), OnPixel(0, 0, 1.5)};
  std::vector<uint32_t> c1 = {Rgba(255, 0, 0), Rgba(0, 255, 0), Rgba(0, 0, 255)};
  std::vector<core::Vec3f> p2 = {
      OnPixel(50, 40, 1.5), OnPixel(200, 150, 3), {0, 0, 1}, OnPixel(60, 60, 150)};
  std::vector<uint32_t> c2 = {Rgba(255, 255, 0), Rgba(255, 0, 255), Rgba(1, 2, 3), Rgba(4, 5, 6)};
  std::vector<core::Vec3f> p3 = {OnPixel(100, 100, 2),
                                 {float((20.7 - 128) / 100), float((30.2 - 96) / 100), -1}};
  std::vector<uint32_t> c3 = {Rgba(7, 8, 9), Rgba(11, 12, 13)};
  ASSERT_TRUE(b->Begin(f).ok());
  DrawBatch b1{.id = 1, .origin = {}, .local = p1, .rgba8 = c1, .count = 3};
  DrawBatch b2{.id = 2, .origin = {}, .local = p2, .rgba8 = c2, .count = 4};
  DrawBatch b3a{.id = 3,
                .origin = {},
                .local = std::span(p3).first(1),
                .rgba8 = std::span(c3).first(1),
                .count = 1,
                .point_size = 3};
  DrawBatch b3b{.id = 4,
                .origin = {},
                .local = std::span(p3).last(1),
                .rgba8 = std::span(c3).last(1),
                .count = 1,
                .point_size = 2};
  for (const DrawBatch* d : {&b1, &b2, &b3a, &b3b}) ASSERT_TRUE(b->Draw(*d).ok());
  auto counters = b->End();
  ASSERT_TRUE(counters.ok()) << counters.error().message;
  EXPECT_EQ(counters->batches, 4u);
  EXPECT_EQ(counters->points, 9u);
  auto img = b->ReadColor();
  auto ids = b->ReadIds();
  auto depth = b->ReadDepth();
  ASSERT_TRUE(img.ok() && ids.ok() && depth.ok());
  EXPECT_EQ(Px(*img, 50, 40), Rgba(255, 255, 0));  // nearer point of batch 2
  EXPECT_EQ(IdAt(*ids, 50, 40), 2u);
  EXPECT_EQ(Px(*img, 200, 150), Rgba(0, 255, 0));  // equal depth: drawn first wins
  EXPECT_EQ(IdAt(*ids, 200, 150), 1u);
  EXPECT_EQ(Px(*img, 0, 0), Rgba(0, 0, 255));
  EXPECT_EQ(Px(*img, 60, 60), Rgba(10, 20, 30));  // beyond the far plane
  EXPECT_EQ(IdAt(*ids, 60, 60), 0u);
  for (int y = 99; y <= 101; ++y)
    for (int x = 99; x <= 101; ++x) {
      EXPECT_EQ(Px(*img, x, y), Rgba(7, 8, 9)) << x << "," << y;
      EXPECT_EQ(IdAt(*ids, x, y), 3u);
    }
  for (int y = 29; y <= 30; ++y)
    for (int x = 20; x <= 21; ++x) EXPECT_EQ(Px(*img, x, y), Rgba(11, 12, 13)) << x << "," << y;
  // Everything else is background.
  size_t fg = 0;
  for (int y = 0; y < 192; ++y)
    for (int x = 0; x < 256; ++x) {
      bool is_bg = Px(*img, x, y) == Rgba(10, 20, 30);
      fg += !is_bg;
      EXPECT_EQ(is_bg, IdAt(*ids, x, y) == 0u);
    }
  EXPECT_EQ(fg, 3u + 9u + 4u);
  // Linear depth of the winning point.
  const image::FloatImage& d = *depth;
  EXPECT_NEAR(d.data[size_t(191 - 40) * 256 + 50], 1.5, 1e-5);
  EXPECT_EQ(d.data[size_t(191 - 60) * 256 + 60], 0.0f);
}

TEST_P(BackendTest, SplatsAcrossTheViewportEdgeKeepTheirInsidePart) {
  PW_MAKE_BACKEND(b, GetParam());
  // A 5-pixel splat centred at window (-0.5, 50.5): columns -3..1, rows 48..52; and a 4-pixel
  // splat centred at (255.8, 191.9): columns 254..257, rows 190..193.
  std::vector<core::Vec3f> p = {{float((-0.5 - 128) / 100), float((50.5 - 96) / 100), -1},
                                {float((255.8 - 128) / 100), float((191.9 - 96) / 100), -1}};
  std::vector<float> sizes = {5, 4};
  ASSERT_TRUE(b->Begin(test::TestFrame({0, 0, 0})).ok());
  for (size_t i = 0; i < 2; ++i)
    ASSERT_TRUE(b->Draw({.id = uint32_t(i + 1),
                         .local = std::span(p).subspan(i, 1),
                         .count = 1,
                         .point_size = sizes[i]})
                    .ok());
  ASSERT_TRUE(b->End().ok());
  IdImage ids = std::move(b->ReadIds()).value();
  // gl-points too: its viewport extends past the framebuffer by the splat margin, so that GL,
  // which drops a point whose centre is outside the viewport, keeps this one.
  for (int y = 0; y < 192; ++y)
    for (int x = 0; x < 256; ++x) {
      uint32_t want = 0;
      if (x <= 1 && y >= 48 && y <= 52) want = 1;
      if (x >= 254 && y >= 190) want = 2;
      EXPECT_EQ(IdAt(ids, x, y), want) << x << "," << y;
    }
}

TEST_P(BackendTest, NonFinitePointsAreNotDrawn) {
  PW_MAKE_BACKEND(b, GetParam());
  const float inf = INFINITY, nan = NAN;
  std::vector<core::Vec3f> p = {{nan, 0, -2},
                                {0, nan, -2},
                                {0, 0, nan},
                                {inf, 0, -2},
                                {0, -inf, -2},
                                {0, 0, -inf},
                                {1e30f, 1e30f, -1e-30f},
                                OnPixel(7, 9, 2)};
  for (float size : {1.0f, 3.0f}) {
    ASSERT_TRUE(b->Begin(test::TestFrame({0, 0, 0})).ok());
    ASSERT_TRUE(b->Draw({.id = 3, .local = p, .count = p.size(), .point_size = size}).ok());
    ASSERT_TRUE(b->End().ok());
    IdImage ids = std::move(b->ReadIds()).value();
    size_t n = 0;
    for (uint32_t id : ids.ids) n += id != 0;
    EXPECT_EQ(n, size_t(size * size)) << "size " << size;  // only the finite point
    EXPECT_EQ(IdAt(ids, 7, 9), 3u);
  }
}

TEST_P(BackendTest, ColorModesFollowTheirRules) {
  PW_MAKE_BACKEND(b, GetParam());
  std::vector<core::Vec3f> p = {OnPixel(10, 10, 2), OnPixel(20, 10, 2), OnPixel(30, 10, 2)};
  std::vector<io::Rgb16> c = {{65535, 0, 257 * 128}, {0, 65535, 0}, {1000, 2000, 3000}};
  std::vector<float> in = {0.0f, 0.5f, 1.0f};
  std::vector<core::Vec3f> nrm = {{0, 0, 1}, {1, 0, 0}, {0, 0.6f, 0.8f}};
  DrawBatch batch{
      .id = 9, .origin = {}, .local = p, .rgb16 = c, .intensity = in, .normal = nrm, .count = 3};
  auto draw = [&](ColorMode m, double zmin, double zmax) {
    DrawSettings s;
    s.color_mode = m;
    s.elevation_min = zmin;
    s.elevation_max = zmax;
    EXPECT_TRUE(b->Begin(test::TestFrame({0, 0, 0}, 256, 192, s)).ok());
    EXPECT_TRUE(b->Draw(batch).ok());
    EXPECT_TRUE(b->End().ok());
    return std::move(b->ReadColor()).value();
  };
  image::Image rgb = draw(ColorMode::kRgb, 0, 1);
  EXPECT_EQ(Px(rgb, 10, 10), Rgba(255, 0, 128));
  EXPECT_EQ(Px(rgb, 30, 10), Rgba(4, 8, 12));  // (v * 255 + 32767) / 65535
  image::Image gray = draw(ColorMode::kIntensity, 0, 1);
  EXPECT_EQ(Px(gray, 10, 10), Rgba(0, 0, 0));
  EXPECT_EQ(Px(gray, 20, 10), Rgba(128, 128, 128));
  EXPECT_EQ(Px(gray, 30, 10), Rgba(255, 255, 255));
  // z = -2 on [-3, -1] is the middle of the ramp (green); on [-2, 0] the bottom (blue).
  image::Image el = draw(ColorMode::kElevation, -3, -1);
  EXPECT_EQ(Px(el, 10, 10), Rgba(2, 255, 0));  // ramp[128]
  image::Image el2 = draw(ColorMode::kElevation, -2, 0);
  EXPECT_EQ(Px(el2, 20, 10), Rgba(0, 0, 255));
  // Headlight along +z (eye looks down -z): |n.l| = 1, 0, 0.8 -> factors 1, 0.25, 0.85.
  image::Image nm = draw(ColorMode::kNormal, 0, 1);
  EXPECT_EQ(Px(nm, 10, 10), Rgba(255, 0, 128));
  EXPECT_EQ(Px(nm, 20, 10), Rgba(0, 64, 0));
  EXPECT_EQ(Px(nm, 30, 10), Rgba(3, 7, 10));
}

TEST_P(BackendTest, IdBufferNamesTheNearestBatch) {
  PW_MAKE_BACKEND(b, GetParam());
  // A wall of batch 5 at z = 2 over the left half, batch 6 at z = 1.5 over a middle band that
  // overlaps it, batch 7 behind everything (hidden where covered).
  std::vector<core::Vec3f> p5, p6, p7;
  for (int y = 0; y < 192; ++y)
    for (int x = 0; x < 256; ++x) {
      if (x < 128) p5.push_back(OnPixel(x, y, 2));
      if (x >= 96 && x < 160) p6.push_back(OnPixel(x, y, 1.5));
      p7.push_back(OnPixel(x, y, 5));
    }
  ASSERT_TRUE(b->Begin(test::TestFrame({0, 0, 0})).ok());
  ASSERT_TRUE(b->Draw({.id = 7, .local = p7, .count = p7.size()}).ok());
  ASSERT_TRUE(b->Draw({.id = 5, .local = p5, .count = p5.size()}).ok());
  ASSERT_TRUE(b->Draw({.id = 6, .local = p6, .count = p6.size()}).ok());
  ASSERT_TRUE(b->End().ok());
  IdImage ids = std::move(b->ReadIds()).value();
  for (int y = 0; y < 192; ++y)
    for (int x = 0; x < 256; ++x) {
      uint32_t want = (x >= 96 && x < 160) ? 6u : (x < 128 ? 5u : 7u);
      ASSERT_EQ(IdAt(ids, x, y), want) << x << "," << y;
    }
}

TEST_P(BackendTest, UtmOffsetRendersLikeTheOrigin) {
  PW_MAKE_BACKEND(b, GetParam());
  const core::Vec3d utm{500000.0, 5000000.0, 250.0};
  Cloud near = test::RandomCloud(20000, 7, {0, 0, 0});
  Cloud far = near;
  far.origin = near.origin + utm;
  DrawSettings s;
  s.color_mode = ColorMode::kElevation;
  s.elevation_min = -3;
  s.elevation_max = -1;
  test::Frame a = test::Render(*b, test::TestFrame({0, 0, 0}, 256, 192, s), near, 4);
  DrawSettings s2 = s;
  s2.elevation_min += utm.z;
  s2.elevation_max += utm.z;
  test::Frame c = test::Render(*b, test::TestFrame(utm, 256, 192, s2), far, 4);
  EXPECT_EQ(a.color.rgba, c.color.rgba);
  EXPECT_EQ(a.ids.ids, c.ids.ids);
  // The same points as global float coordinates (no camera-relative origin) jitter visibly: the
  // scene is sensitive to the precision this test guards.
  Cloud naive = near;
  naive.origin = {0, 0, 0};
  for (size_t i = 0; i < naive.local.size(); ++i) {
    core::Vec3d w = far.origin + core::Vec3d{near.local[i].x, near.local[i].y, near.local[i].z};
    naive.local[i] = {float(w.x), float(w.y), float(w.z)};
  }
  test::Frame n = test::Render(*b, test::TestFrame(utm, 256, 192, s2), naive, 4);
  EXPECT_LT(test::ColorAgreement(a.color, n.color), 0.99);
}

TEST_P(BackendTest, EyeDomeLightingChangesOnlyPixelsNextToPoints) {
  PW_MAKE_BACKEND(b, GetParam());
  Cloud c = test::RandomCloud(3000, 11, {0, 0, 0});
  DrawSettings s;
  s.background = {100, 110, 120, 255};
  s.point_size = 2;
  test::Frame off = test::Render(*b, test::TestFrame({0, 0, 0}, 256, 192, s), c, 3);
  s.eye_dome_lighting = true;
  s.edl_radius = 1.4f;
  s.edl_strength = 1.0f;
  test::Frame on = test::Render(*b, test::TestFrame({0, 0, 0}, 256, 192, s), c, 3);
  EXPECT_EQ(off.ids.ids, on.ids.ids);
  const int w = 256, h = 192;
  size_t changed = 0, changed_fg = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      bool diff = std::memcmp(off.color.at(x, y), on.color.at(x, y), 4) != 0;
      if (!diff) continue;
      ++changed;
      bool fg = off.ids.at(x, y) != 0;
      changed_fg += fg;
      bool near_fg = fg;
      for (int dy = -1; dy <= 1 && !near_fg; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          int qx = x + dx, qy = y + dy;
          if (qx >= 0 && qy >= 0 && qx < w && qy < h && off.ids.at(qx, qy) != 0) near_fg = true;
        }
      EXPECT_TRUE(near_fg) << "pixel " << x << "," << y << " changed far from any point";
      // EDL only darkens.
      for (int k = 0; k < 3; ++k) EXPECT_LE(on.color.at(x, y)[k], off.color.at(x, y)[k]);
    }
  EXPECT_GT(changed, 1000u);    // silhouettes around 3000 splats
  EXPECT_GT(changed_fg, 100u);  // depth edges between points shade points too
}

TEST_P(BackendTest, RejectsBadBatches) {
  PW_MAKE_BACKEND(b, GetParam());
  std::vector<core::Vec3f> p(10);
  std::vector<float> in(5);
  EXPECT_FALSE(b->Draw({.id = 1, .local = p, .count = 10}).ok());  // outside a frame
  ASSERT_TRUE(b->Begin(test::TestFrame({0, 0, 0})).ok());
  auto s = b->Draw({.id = 1, .local = p, .count = 11});
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("exceeds the 10 positions"), std::string::npos)
      << s.error().message;
  s = b->Draw({.id = 1, .local = p, .intensity = in, .count = 10});
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("intensities"), std::string::npos);
  EXPECT_FALSE(b->Draw({.id = 0, .local = p, .count = 10}).ok());
  EXPECT_FALSE(b->Draw({.id = 2, .origin = {NAN, 0, 0}, .local = p, .count = 10}).ok());
  EXPECT_TRUE(b->End().ok());
  FrameParams bad = test::TestFrame({0, 0, 0});
  bad.width = 0;
  EXPECT_FALSE(b->Begin(bad).ok());
}

TEST_P(BackendTest, AdaptiveSplatsAreTheSpacingProjectedPerPoint) {
  PW_MAKE_BACKEND(b, GetParam());
  // The test camera's focal length is 100 px (xw = 100 x / z + 128; near plane 1), so a spacing
  // of 0.5 covers 50 / z pixels at depth z: 1 at z = 50, round(3.125) = 3 at 16, 4 at 12.5,
  // 25 -> 16 (the maximum) at 2, and 0.505 -> 1 at 99. One batch per point, far apart.
  const double z[] = {50, 16, 12.5, 2, 99};
  const int side[] = {1, 3, 4, 16, 1};
  const double px[] = {20, 60, 100, 160, 230};
  for (SplatShape shape : {SplatShape::kSquare, SplatShape::kRound}) {
    for (int max_size : {16, 5}) {
      DrawSettings s;
      s.max_point_size = max_size;
      s.splat_shape = shape;
      s.point_size = 7;  // ignored by batches with a spacing
      FrameParams f = test::TestFrame({0, 0, 0}, 256, 192, s);
      std::vector<core::Vec3f> p;
      for (int i = 0; i < 5; ++i) p.push_back(OnPixel(px[i], 96, z[i]));
      ASSERT_TRUE(b->Begin(f).ok());
      for (int i = 0; i < 5; ++i)
        ASSERT_TRUE(b->Draw({.id = uint32_t(i + 1),
                             .local = std::span(p).subspan(size_t(i), 1),
                             .count = 1,
                             .spacing = 0.5})
                        .ok());
      ASSERT_TRUE(b->End().ok());
      auto ids = b->ReadIds();
      ASSERT_TRUE(ids.ok());
      for (int i = 0; i < 5; ++i) {
        const int n = std::min(side[i], max_size);
        // The pixels of an n-pixel splat (round: pixel centres within n/2 of its centre).
        int want = 0;
        for (int a = 0; a < n; ++a)
          for (int c = 0; c < n; ++c)
            want += shape == SplatShape::kSquare ||
                    (2 * a - n + 1) * (2 * a - n + 1) + (2 * c - n + 1) * (2 * c - n + 1) <= n * n;
        int got = 0, x_lo = 1 << 20, x_hi = -1;
        for (int y = 0; y < 192; ++y)
          for (int x = 0; x < 256; ++x)
            if (IdAt(*ids, x, y) == uint32_t(i + 1)) {
              ++got;
              x_lo = std::min(x_lo, x);
              x_hi = std::max(x_hi, x);
            }
        EXPECT_EQ(got, want) << "point " << i << " max " << max_size << " " << ToString(shape);
        EXPECT_EQ(x_hi - x_lo + 1, n)
            << "point " << i << " max " << max_size << " " << ToString(shape);
      }
      if (shape == SplatShape::kRound) {
        // Hand counts: a 3-pixel disc keeps its corners ((2, 2): 8 <= 9), a 4-pixel one drops
        // them (18 > 16), a 16-pixel one keeps 208 of 256.
        int n16 = 0;
        for (int a = 0; a < 16; ++a)
          for (int c = 0; c < 16; ++c)
            n16 += (2 * a - 15) * (2 * a - 15) + (2 * c - 15) * (2 * c - 15) <= 256;
        EXPECT_EQ(n16, 208);
      }
    }
  }
}

TEST_P(BackendTest, IntensityIsStretchedToTheGivenRange) {
  PW_MAKE_BACKEND(b, GetParam());
  // Intensities of a 12-bit scanner (17 .. 2744 of 65535) over the range [17, 2744] / 65535:
  // grey = round(clamp((i - low) * float(1 / (high - low))) * 255).
  const double lo = 17 / 65535.0, hi = 2744 / 65535.0;
  const float in[] = {float(10 / 65535.0), float(lo), float(1380 / 65535.0), float(hi), 0.5f};
  std::vector<core::Vec3f> p;
  for (int i = 0; i < 5; ++i) p.push_back(OnPixel(30 + 40 * i, 50, 2));
  for (ColorMode m : {ColorMode::kIntensity, ColorMode::kRgb}) {
    DrawSettings s;
    s.color_mode = m;
    s.intensity_low = lo;
    s.intensity_high = hi;
    ASSERT_TRUE(b->Begin(test::TestFrame({0, 0, 0}, 256, 192, s)).ok());
    ASSERT_TRUE(b->Draw({.id = 1, .local = p, .intensity = in, .count = 5}).ok());
    ASSERT_TRUE(b->End().ok());
    auto img = b->ReadColor();
    ASSERT_TRUE(img.ok());
    const float lo_f = float(lo), scale = float(1.0 / (hi - lo));
    for (int i = 0; i < 5; ++i) {
      float t = (in[i] - lo_f) * scale;
      t = t > 0 ? std::min(t, 1.0f) : 0.0f;
      const uint8_t g = uint8_t(t * 255.0f + 0.5f);
      EXPECT_EQ(Px(*img, 30 + 40 * i, 50), Rgba(g, g, g)) << i << " " << ToString(m);
    }
    EXPECT_EQ(Px(*img, 30, 50), Rgba(0, 0, 0));         // below the range
    EXPECT_EQ(Px(*img, 150, 50), Rgba(255, 255, 255));  // its top
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, BackendTest, ::testing::Values("cpu", "gl-points", "gl-compute"),
                         test::BackendTestName);

TEST(BackendAgreement, CpuAndGlComputeMatchExactlyOnRandomClouds) {
  PW_MAKE_BACKEND(cpu, "cpu");
  PW_MAKE_BACKEND(gc, "gl-compute");
  Cloud c = test::RandomCloud(100000, 3, {1.5, -2.25, 0.75});
  for (ColorMode m :
       {ColorMode::kRgb, ColorMode::kIntensity, ColorMode::kElevation, ColorMode::kNormal}) {
    for (float size : {1.0f, 3.0f}) {
      DrawSettings s;
      s.color_mode = m;
      s.point_size = size;
      s.elevation_min = -2.5;
      s.elevation_max = 1.0;
      FrameParams f = test::TestFrame({1.5, -2.25, 0.75}, 256, 192, s);
      test::Frame a = test::Render(*cpu, f, c, 7);
      test::Frame b = test::Render(*gc, f, c, 7);
      EXPECT_EQ(a.color.rgba, b.color.rgba) << ToString(m) << " size " << size;
      EXPECT_EQ(a.ids.ids, b.ids.ids) << ToString(m) << " size " << size;
      EXPECT_EQ(a.depth.data, b.depth.data) << ToString(m) << " size " << size;
    }
  }
}

TEST(BackendAgreement, AdaptiveAndRoundSplatsMatchAcrossBackends) {
  PW_MAKE_BACKEND(cpu, "cpu");
  PW_MAKE_BACKEND(gc, "gl-compute");
  PW_MAKE_BACKEND(gp, "gl-points");
  Cloud c = test::RandomCloud(60000, 13, {0.5, 0.25, -0.5});
  for (SplatShape shape : {SplatShape::kSquare, SplatShape::kRound}) {
    DrawSettings s;
    s.splat_shape = shape;
    s.max_point_size = 9;
    FrameParams f = test::TestFrame({0.5, 0.25, -0.5}, 256, 192, s);
    // Spacings 0.01, 0.02, 0.03: 0.3 to 3 pixels at depths 1 to 3, so sizes 1 to 3 meet.
    test::Frame a = test::Render(*cpu, f, c, 7, 0.01);
    test::Frame g = test::Render(*gc, f, c, 7, 0.01);
    test::Frame p = test::Render(*gp, f, c, 7, 0.01);
    EXPECT_EQ(a.color.rgba, g.color.rgba) << ToString(shape);
    EXPECT_EQ(a.ids.ids, g.ids.ids) << ToString(shape);
    EXPECT_EQ(a.depth.data, g.depth.data) << ToString(shape);
    size_t same_id = 0;
    for (size_t i = 0; i < a.ids.ids.size(); ++i) same_id += a.ids.ids[i] == p.ids.ids[i];
    const double agree = test::ColorAgreement(a.color, p.color);
    std::printf("adaptive %s splats: gl-points vs cpu %.6f of pixels agree in colour, %.6f in id\n",
                ToString(shape), agree, double(same_id) / double(a.ids.ids.size()));
    EXPECT_GE(agree, 0.999) << ToString(shape);
    EXPECT_GE(double(same_id) / double(a.ids.ids.size()), 0.999) << ToString(shape);
  }
}

TEST(BackendAgreement, GlPointsAgreesWithCpuOnAtLeast999Permille) {
  PW_MAKE_BACKEND(cpu, "cpu");
  PW_MAKE_BACKEND(gp, "gl-points");
  Cloud c = test::RandomCloud(100000, 5, {0, 0, 0});
  FrameParams f = test::TestFrame({0, 0, 0});
  test::Frame a = test::Render(*cpu, f, c, 5);
  test::Frame b = test::Render(*gp, f, c, 5);
  double agree = test::ColorAgreement(a.color, b.color);
  EXPECT_GE(agree, 0.999);
  size_t same_id = 0;
  for (size_t i = 0; i < a.ids.ids.size(); ++i) same_id += a.ids.ids[i] == b.ids.ids[i];
  EXPECT_GE(double(same_id) / double(a.ids.ids.size()), 0.999);
  RecordProperty("color_agreement", std::to_string(agree));
  std::printf("gl-points vs cpu: %.6f of pixels agree in colour, %.6f in id\n", agree,
              double(same_id) / double(a.ids.ids.size()));
}

TEST(CpuBackend, ThreadCountDoesNotChangeTheImage) {
  Cloud c = test::RandomCloud(50000, 9, {0, 0, 0});
  FrameParams f = test::TestFrame({0, 0, 0});
  std::vector<test::Frame> frames;
  for (int t : {1, 2, 3}) {
    auto b = CreateCpuBackend({.threads = t});
    ASSERT_TRUE(b.ok());
    frames.push_back(test::Render(**b, f, c, 4));
  }
  EXPECT_EQ(frames[0].color.rgba, frames[1].color.rgba);
  EXPECT_EQ(frames[0].color.rgba, frames[2].color.rgba);
  EXPECT_EQ(frames[0].ids.ids, frames[2].ids.ids);
}

TEST(CpuBackend, NeedsNoContextButCannotDisplayBeforeAFrame) {
  auto b = CreateBackend("cpu", nullptr);
  ASSERT_TRUE(b.ok());
  EXPECT_FALSE((*b)->ReadColor().ok());
  auto unknown = CreateBackend("gl-raytrace", nullptr);
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().message.find("gl-raytrace"), std::string::npos);
}

}  // namespace
}  // namespace pw::render

namespace pw::render {
namespace {

TEST(GlCompute, SplitDispatchesDrawTheSameImage) {
  PW_MAKE_BACKEND(cpu, "cpu");
  std::string why;
  gfx::Context* ctx = test::SharedContext(&why);
  if (!ctx) PW_SKIP_UNLESS_REQUIRED("GL", "no GL context: " << why);
  BackendOptions o;
  o.max_dispatch_groups = 3;  // 384 points per dispatch: a 30000-point batch takes 79
  auto gc = CreateBackend("gl-compute", ctx, o);
  ASSERT_TRUE(gc.ok()) << gc.error().message;
  Cloud c = test::RandomCloud(60000, 21, {0, 0, 0});
  FrameParams f = test::TestFrame({0, 0, 0});
  test::Frame a = test::Render(*cpu, f, c, 2);
  test::Frame b = test::Render(**gc, f, c, 2);
  EXPECT_EQ(a.color.rgba, b.color.rgba);
  EXPECT_EQ(a.ids.ids, b.ids.ids);
}

class GpuCacheTest : public ::testing::TestWithParam<const char*> {};

TEST_P(GpuCacheTest, UploadsOnceEvictsOnRequestAndKeepsToTheBudget) {
  PW_MAKE_BACKEND(b, GetParam());
  Cloud c = test::RandomCloud(40000, 4, {0, 0, 0});
  FrameParams f = test::TestFrame({0, 0, 0});
  auto frame = [&](int batches, size_t count_each) {
    EXPECT_TRUE(b->Begin(f).ok());
    for (int k = 0; k < batches; ++k)
      EXPECT_TRUE(b->Draw(c.Batch(uint32_t(k + 1), size_t(k) * 10000, count_each)).ok());
    auto r = b->End();
    EXPECT_TRUE(r.ok());
    return r.ok() ? r.value() : FrameCounters{};
  };
  FrameCounters f1 = frame(4, 10000);
  EXPECT_EQ(f1.uploads, 4u);
  EXPECT_EQ(f1.cache_hits, 0u);
  EXPECT_GT(f1.upload_bytes, 4u * 10000u * 12u);  // positions, colours, intensities, normals
  EXPECT_EQ(f1.cached_bytes, b->cached_bytes());
  image::Image first = std::move(b->ReadColor()).value();
  FrameCounters f2 = frame(4, 10000);
  EXPECT_EQ(f2.uploads, 0u);
  EXPECT_EQ(f2.cache_hits, 4u);
  EXPECT_EQ(first.rgba, b->ReadColor()->rgba);
  // A smaller prefix of a resident batch needs no upload.
  FrameCounters f3 = frame(4, 5000);
  EXPECT_EQ(f3.uploads, 0u);
  b->Evict(2);
  EXPECT_FALSE(b->IsCached(2));
  EXPECT_TRUE(b->IsCached(1));
  FrameCounters f4 = frame(4, 10000);
  EXPECT_EQ(f4.uploads, 1u);
  EXPECT_EQ(f4.cache_hits, 3u);
  EXPECT_EQ(first.rgba, b->ReadColor()->rgba);
  // Budget for about two batches: after a frame of batch 1 only, older ones are evicted LRU.
  uint64_t per_batch = b->cached_bytes() / 4;
  b->SetCacheBudget(per_batch * 2);
  FrameCounters f5 = frame(1, 10000);
  EXPECT_LE(b->cached_bytes(), per_batch * 2);
  EXPECT_EQ(f5.evictions, 2u);
  EXPECT_TRUE(b->IsCached(1));
  // A frame that needs more than the budget is drawn completely; the budget holds after it,
  // keeping the batches drawn last.
  FrameCounters f6 = frame(4, 10000);
  EXPECT_EQ(f6.batches, 4u);
  EXPECT_EQ(first.rgba, b->ReadColor()->rgba);
  EXPECT_LE(b->cached_bytes(), per_batch * 2);
  EXPECT_FALSE(b->IsCached(1));
  EXPECT_TRUE(b->IsCached(4));
  b->EvictAll();
  EXPECT_EQ(b->cached_bytes(), 0u);
}

INSTANTIATE_TEST_SUITE_P(GlBackends, GpuCacheTest, ::testing::Values("gl-points", "gl-compute"),
                         test::BackendTestName);

}  // namespace
}  // namespace pw::render
