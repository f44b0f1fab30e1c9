// soi::OutputRay for parts of a canvas (wall tiles) and soi::SourcesAtEye, the per-frame choice
// of the images shared by the standalone walkthrough and the wall.
#include <gtest/gtest.h>

#include <cmath>

#include "soi/omni_camera.h"
#include "soi/reconstruct.h"
#include "soi/sources.h"

namespace pw::soi {
namespace {

core::Vec3d Ray(const OutputView& v, int x, int y) {
  core::Vec3d d;
  EXPECT_TRUE(OutputRay(v, x, y, d));
  return d;
}

// Tiles of `canvas` (columns x rows of w x h pixels, gaps of bx, by pixels between them): each
// tile pixel's ray must be the canvas pixel's ray; `exact` asks for the same bits.
void ExpectTilesMatchCanvas(const OutputView& canvas, int columns, int rows, int w, int h, int bx,
                            int by, bool exact) {
  ASSERT_EQ(canvas.width, columns * w + (columns - 1) * bx);
  ASSERT_EQ(canvas.height, rows * h + (rows - 1) * by);
  double worst = 0;
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < columns; ++i) {
      OutputView t = canvas;
      t.width = w;
      t.height = h;
      t.canvas_width = canvas.width;
      t.canvas_height = canvas.height;
      t.canvas_x = i * (w + bx);
      t.canvas_y = j * (h + by);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const core::Vec3d a = Ray(t, x, y), b = Ray(canvas, t.canvas_x + x, t.canvas_y + y);
          worst = std::max(worst, core::Norm(a - b));
          if (exact) {
            ASSERT_TRUE(a == b) << "tile " << i << "," << j << " pixel " << x << "," << y;
          }
        }
    }
  EXPECT_LE(worst, 1e-12);
}

TEST(OutputRay, DefaultsAreTheCentredView) {
  // A 3 x 3 view: the centre pixel looks along the heading, the corner pixels at the field of
  // view's edges less a pixel (closed form: tangent (W/2 - 1/2) / f with f = W/2/tan(hfov/2)).
  OutputView v;
  v.width = 3;
  v.height = 3;
  v.hfov = 1.2;
  v.pose = {{1, 2, 1.5}, 0.4};
  const core::Vec3d c = Ray(v, 1, 1);
  EXPECT_NEAR(c.x, std::cos(0.4), 1e-15);
  EXPECT_NEAR(c.y, std::sin(0.4), 1e-15);
  EXPECT_NEAR(c.z, 0, 1e-15);
  const double f = 1.5 / std::tan(0.6), tan_edge = 1.0 / f;
  const core::Vec3d r = WorldToCamera(0.4, Ray(v, 2, 0));  // right and up
  EXPECT_NEAR(-r.y / r.x, tan_edge, 1e-12);
  EXPECT_NEAR(r.z / r.x, tan_edge, 1e-12);
}

TEST(OutputRay, PlanarTilesAreTheCanvasRaysBitForBit) {
  OutputView canvas;
  canvas.width = 64;
  canvas.height = 48;
  canvas.hfov = 1.4;
  canvas.pose = {{2, 1, 1.6}, -2.5};
  ExpectTilesMatchCanvas(canvas, 2, 2, 32, 24, 0, 0, true);
  // Bezel gaps (the canvas includes them) and an odd grid.
  canvas.width = 3 * 17 + 2 * 5;
  canvas.height = 2 * 13 + 1 * 3;
  ExpectTilesMatchCanvas(canvas, 3, 2, 17, 13, 5, 3, true);
}

TEST(OutputRay, CylindricalTilesAreTheCanvasRaysBitForBit) {
  OutputView canvas;
  canvas.kind = OutputView::Kind::kCylindrical;
  canvas.width = 90;
  canvas.height = 30;
  canvas.hfov = 5.0;
  canvas.pose = {{0, 0, 1.5}, 1.0};
  ExpectTilesMatchCanvas(canvas, 3, 1, 30, 30, 0, 0, true);
}

TEST(OutputRay, OffAxisWindow) {
  // The centred window given as tangents: the same rays as the hfov form within 1e-12.
  OutputView centred;
  centred.width = 40;
  centred.height = 30;
  centred.hfov = 1.1;
  centred.pose = {{0, 0, 1.5}, 0.3};
  OutputView win = centred;
  const double th = std::tan(0.55), tv = th * 30.0 / 40.0;
  win.tan_left = -th;
  win.tan_right = th;
  win.tan_bottom = -tv;
  win.tan_top = tv;
  ASSERT_TRUE(win.off_axis());
  ASSERT_FALSE(centred.off_axis());
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) EXPECT_LE(core::Norm(Ray(win, x, y) - Ray(centred, x, y)), 1e-12);
  // An asymmetric window (a screen seen from off its centre): pixel centres at the linear
  // tangents, and its tiles equal its own pixels.
  OutputView off = win;
  off.tan_left = -0.2;
  off.tan_right = 0.9;
  off.tan_bottom = -0.7;
  off.tan_top = 0.1;
  off.pose.heading = 0;
  const core::Vec3d d = Ray(off, 0, 29);  // bottom-left pixel
  const double tx = -0.2 + 0.5 / 40 * 1.1, ty = 0.1 - 29.5 / 30 * 0.8;
  EXPECT_NEAR(-d.y / d.x, tx, 1e-12);
  EXPECT_NEAR(d.z / d.x, ty, 1e-12);
  ExpectTilesMatchCanvas(off, 2, 2, 20, 15, 0, 0, true);
  // A tile given as its own off-axis window (its part of the canvas's tangents, as the wall's
  // tile frustums are) has the canvas's rays to rounding.
  OutputView tile = off;
  tile.width = 20;
  tile.height = 15;
  tile.tan_left = -0.2 + 20.0 / 40 * 1.1;
  tile.tan_right = 0.9;
  tile.tan_top = 0.1 - 15.0 / 30 * 0.8;
  tile.tan_bottom = -0.7;
  for (int y = 0; y < 15; ++y)
    for (int x = 0; x < 20; ++x)
      EXPECT_LE(core::Norm(Ray(tile, x, y) - Ray(off, 20 + x, 15 + y)), 1e-12);
}

std::vector<CutEntry> Grid() {
  std::vector<CutEntry> cut;
  int node = 10;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) {
      CutEntry e;
      e.node = node++;
      e.pose = {{double(i), double(j), 1.5}, 0};
      cut.push_back(e);
    }
  return cut;
}

TEST(SourcesAtEye, TriangleWeightsAndFingerprint) {
  // At a site: that image alone with weight 1.
  EyeSources at = SourcesAtEye(Grid(), 1, 1);
  ASSERT_GE(at.location.count, 1);
  double wsum = 0;
  int n14 = 0;
  for (int k = 0; k < at.location.count; ++k) {
    wsum += at.sources[size_t(k)].weight;
    if (at.nodes[size_t(k)] == 14) {
      ++n14;
      EXPECT_DOUBLE_EQ(at.sources[size_t(k)].weight, 1.0);
    }
  }
  EXPECT_EQ(n14, 1);
  EXPECT_DOUBLE_EQ(wsum, 1.0);
  // Inside a triangle: three images whose weights reproduce the eye.
  EyeSources in = SourcesAtEye(Grid(), 0.3, 0.6);
  ASSERT_EQ(in.location.count, 3);
  EXPECT_FALSE(in.location.clamped);
  double x = 0, y = 0;
  wsum = 0;
  for (const Source& s : in.sources) {
    x += s.weight * s.pose.position.x;
    y += s.weight * s.pose.position.y;
    wsum += s.weight;
  }
  EXPECT_NEAR(wsum, 1, 1e-12);
  EXPECT_NEAR(x, 0.3, 1e-12);
  EXPECT_NEAR(y, 0.6, 1e-12);
  // Outside the hull: clamped.
  EXPECT_TRUE(SourcesAtEye(Grid(), -1, 0.5).location.clamped);
  // The fingerprint: the same choice gives the same value, another eye another.
  EXPECT_EQ(SourcesAtEye(Grid(), 0.3, 0.6).fingerprint, in.fingerprint);
  EXPECT_NE(SourcesAtEye(Grid(), 0.3, 0.61).fingerprint, in.fingerprint);
  EXPECT_NE(at.fingerprint, in.fingerprint);
  // An empty cut: no sources.
  EXPECT_EQ(SourcesAtEye({}, 0, 0).location.count, 0);
  EXPECT_TRUE(SourcesAtEye({}, 0, 0).sources.empty());
}

TEST(SourcesAtEye, EyePoseAndObserver) {
  core::View v;
  v.position = {1, 2, 1.6};
  v.orientation = core::LookRotation({0, 1, 0}, {0, 0, 1});  // looking along +y, z up
  const Pose p = EyePose(v);
  EXPECT_NEAR(p.heading, M_PI / 2, 1e-12);
  EXPECT_EQ(p.position, v.position);
  // Pitched down: the heading is that of the view direction on the ground.
  v.orientation = core::LookRotation({-1, -1, -1}, {0, 0, 1});
  EXPECT_NEAR(EyePose(v).heading, -0.75 * M_PI, 1e-12);
  const Observer o = PredictObserver({2, 0, 1.5}, {1, 0, 0}, {1, 0, 1.5}, 0.5);
  EXPECT_EQ(o.velocity, (core::Vec3d{2, 0, 0}));
  EXPECT_EQ(o.position, (core::Vec3d{2, 0, 1.5}));
  for (double dt : {0.0, -1.0, std::nan("")})
    EXPECT_EQ(PredictObserver({2, 0, 1.5}, {1, 0, 0}, {1, 0, 1.5}, dt).velocity,
              (core::Vec3d{0, 0, 0}));
}

}  // namespace
}  // namespace pw::soi
