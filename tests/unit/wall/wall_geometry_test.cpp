#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "wall/geometry.h"
#include "wall/point_renderer.h"
#include "wall/wall_config.h"

namespace pw::wall {
namespace {

core::View TestView() {
  core::View v;
  v.position = {0.3, 0.2, 2.6};
  v.orientation = core::LookRotation(core::Vec3d{-0.1, -0.05, -1}, {0, 1, 0});
  v.fov_y = 0.9;
  v.near_plane = 0.1;
  v.far_plane = 100;
  return v;
}

TEST(TileFrustum, OneByOneEqualsTheGlobalFrustum) {
  WallGeometry g{1, 1, 1024, 768, 0, 0};
  core::Frustum gl = GlobalFrustumFromFov(g, 1.0, 0.1, 100);
  EXPECT_EQ(TileFrustum(gl, g, 0, 0), gl);
  EXPECT_EQ(TileCropTopDown(g, 0, 0).x, 0);
  EXPECT_EQ(TileCropTopDown(g, 0, 0).y, 0);
  auto pts = TestScene(1, 5000);
  core::View v = TestView();
  image::Image a = RenderPoints(pts, v, gl, 1024, 768, 1);
  image::Image b = RenderPoints(pts, v, TileFrustum(gl, g, 0, 0), 1024, 768, 1);
  EXPECT_EQ(a.rgba, b.rgba);
}

TEST(TileFrustum, FourByFourWithoutBezelsSharesEdgesExactly) {
  WallGeometry g{4, 4, 1024, 768, 0, 0};
  core::Frustum gl{-0.4, 0.8, -0.3, 0.6, 0.1, 100};  // off-axis on purpose
  core::Frustum t1 = TileFrustum(gl, g, 1, 0);
  EXPECT_DOUBLE_EQ(t1.l, gl.l + (gl.r - gl.l) / 4);
  EXPECT_DOUBLE_EQ(t1.r, gl.l + (gl.r - gl.l) / 2);
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i) {
      core::Frustum t = TileFrustum(gl, g, i, j);
      EXPECT_EQ(t.n, gl.n);
      EXPECT_EQ(t.f, gl.f);
      if (i + 1 < 4) {
        EXPECT_EQ(t.r, TileFrustum(gl, g, i + 1, j).l) << i << "," << j;
      }
      if (j + 1 < 4) {
        EXPECT_EQ(t.t, TileFrustum(gl, g, i, j + 1).b) << i << "," << j;
      }
      if (i == 0) {
        EXPECT_EQ(t.l, gl.l);
      }
      if (i == 3) {
        EXPECT_EQ(t.r, gl.r);
      }
      if (j == 0) {
        EXPECT_EQ(t.b, gl.b);
      }
      if (j == 3) {
        EXPECT_EQ(t.t, gl.t);
      }
    }
}

TEST(TileFrustum, BezelsOf40And30PixelsGiveA4216x3162Canvas) {
  WallGeometry g{4, 4, 1024, 768, 40, 30};
  EXPECT_EQ(g.total_width(), 4216);
  EXPECT_EQ(g.total_height(), 3162);
  EXPECT_DOUBLE_EQ(g.aspect(), 4.0 / 3.0);
  core::Frustum gl = GlobalFrustumFromFov(g, 0.8, 0.1, 100);
  EXPECT_NEAR((gl.r - gl.l) / (gl.t - gl.b), 4216.0 / 3162.0, 1e-12);
  // The gap between neighbours is exactly the bezel's share of the frustum.
  for (int i = 0; i + 1 < 4; ++i) {
    double gap = TileFrustum(gl, g, i + 1, 0).l - TileFrustum(gl, g, i, 0).r;
    EXPECT_NEAR(gap, (gl.r - gl.l) * 40 / 4216, 1e-15);
  }
  // Tile i's x0 + w + m_x is tile i+1's x0.
  for (int i = 0; i + 1 < 4; ++i)
    EXPECT_EQ(TileOriginBottomUp(g, i, 0).x0 + 1024 + 40, TileOriginBottomUp(g, i + 1, 0).x0);
  // About 5.61% of uniformly spread on-canvas points fall under bezels.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> ux(0, 4216), uy(0, 3162);
  int under = 0, total = 200000;
  for (int k = 0; k < total; ++k) {
    double x = ux(rng), y = uy(rng);
    bool in_x = std::fmod(x, 1064.0) < 1024.0, in_y = std::fmod(y, 798.0) < 768.0;
    under += !(in_x && in_y);
  }
  double expected = 1.0 - (4096.0 * 3072.0) / (4216.0 * 3162.0);
  EXPECT_NEAR(expected, 0.0561, 5e-5);
  EXPECT_NEAR(double(under) / total, expected, 0.002);
}

TEST(TileFrustum, ClipTransformEqualsTileProjection) {
  for (WallGeometry g :
       {WallGeometry{4, 4, 1024, 768, 40, 30}, WallGeometry{3, 2, 1024, 768, -64, -48}}) {
    core::Frustum gl{-0.5, 0.7, -0.35, 0.45, 0.2, 50};
    for (int j = 0; j < g.rows; ++j)
      for (int i = 0; i < g.columns; ++i) {
        core::Mat4d a = core::ProjectionMatrix(TileFrustum(gl, g, i, j));
        core::Mat4d b = core::Mul(TileClipTransform(g, i, j), core::ProjectionMatrix(gl));
        for (int k = 0; k < 16; ++k) EXPECT_NEAR(a[k], b[k], 1e-12 * (1 + std::abs(a[k])));
      }
  }
}

// docs/algorithms.md section 6, check 1: project random points both ways; the tile pixel is the
// global pixel minus (x0, y0).
TEST(TileFrustum, AnalyticProjectionBothWays) {
  for (WallGeometry g : {WallGeometry{4, 4, 1024, 768, 40, 30}, WallGeometry{4, 4, 1024, 768, 0, 0},
                         WallGeometry{3, 2, 1024, 768, -64, -48}}) {
    core::View v = TestView();
    core::Frustum gl = GlobalFrustumFromFov(g, v.fov_y, v.near_plane, v.far_plane);
    core::Mat4d vm = core::ViewMatrix(v);
    const double W = g.total_width(), H = g.total_height();
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-3, 3);
    double max_dev = 0;
    int in_tiles = 0, mismatches = 0;
    for (int k = 0; k < 200000; ++k) {
      core::Vec3d p{u(rng), u(rng), u(rng) - 2};
      core::Vec3d ndc = core::TransformPoint(core::Mul(core::ProjectionMatrix(gl), vm), p);
      core::Vec3d e = core::TransformPoint(vm, p);
      if (-e.z < gl.n || std::abs(ndc.x) > 1 || std::abs(ndc.y) > 1) continue;
      double gx = (ndc.x + 1) / 2 * W, gy = (ndc.y + 1) / 2 * H;
      for (int j = 0; j < g.rows; ++j)
        for (int i = 0; i < g.columns; ++i) {
          TileOrigin o = TileOriginBottomUp(g, i, j);
          double lx = gx - o.x0, ly = gy - o.y0;
          if (lx < 0 || lx >= g.tile_width || ly < 0 || ly >= g.tile_height) continue;
          ++in_tiles;
          core::Vec3d t = core::TransformPoint(
              core::Mul(core::ProjectionMatrix(TileFrustum(gl, g, i, j)), vm), p);
          double tx = (t.x + 1) / 2 * g.tile_width, ty = (t.y + 1) / 2 * g.tile_height;
          max_dev = std::max({max_dev, std::abs(tx - lx), std::abs(ty - ly)});
          mismatches += std::floor(tx) != std::floor(lx) || std::floor(ty) != std::floor(ly);
        }
    }
    EXPECT_GT(in_tiles, 20000);
    EXPECT_LT(max_dev, 1e-8);
    EXPECT_EQ(mismatches, 0);
  }
}

// Check 2 with a point renderer that snaps to pixel centres: every tile equals its crop of the
// whole-canvas render exactly (bezel gaps skipped, overlaps shared).
TEST(TileFrustum, PointRendererCropsArePixelExact) {
  auto pts = TestScene(3, 60000);
  for (WallGeometry g : {WallGeometry{2, 2, 160, 120, 0, 0}, WallGeometry{3, 2, 128, 96, 12, 9},
                         WallGeometry{3, 3, 100, 80, -10, -7}}) {
    core::View v = TestView();
    core::Frustum gl = GlobalFrustumFromFov(g, v.fov_y, v.near_plane, v.far_plane);
    image::Image whole = RenderPoints(pts, v, gl, g.total_width(), g.total_height(), 1);
    for (int j = 0; j < g.rows; ++j)
      for (int i = 0; i < g.columns; ++i) {
        image::Image tile =
            RenderPoints(pts, v, TileFrustum(gl, g, i, j), g.tile_width, g.tile_height, 1);
        CropRect c = TileCropTopDown(g, i, j);
        int differing = 0, lit = 0;
        for (int y = 0; y < c.height; ++y)
          for (int x = 0; x < c.width; ++x) {
            const uint8_t* a = tile.at(x, y);
            const uint8_t* b = whole.at(c.x + x, c.y + y);
            differing += std::memcmp(a, b, 4) != 0;
            lit += a[0] | a[1] | a[2] ? 1 : 0;
          }
        EXPECT_EQ(differing, 0) << "tile " << i << "," << j;
        EXPECT_GT(lit, c.width * c.height / 50) << "tile " << i << "," << j << " is nearly empty";
      }
  }
}

// The row order pitfall: tile (i, j=0) is the BOTTOM of the canvas, which is the bottom of the
// top-down image; config row 0 is the top row.
TEST(TileFrustum, RowOrderTopDownVersusBottomUp) {
  WallGeometry g{2, 2, 100, 50, 10, 6};
  EXPECT_EQ(TileCropTopDown(g, 0, 0).y, 56);  // bottom row starts below the top row and bezel
  EXPECT_EQ(TileCropTopDown(g, 0, 1).y, 0);
  TileConfig top{};
  top.row = 0;
  EXPECT_EQ(top.j(2), 1);
}

TEST(ScreenFrustum, CentredEyeGivesASymmetricFrustum) {
  auto s = FrustumFromScreen({-2, -1, 0}, {2, -1, 0}, {-2, 1, 0}, {0, 0, 4}, 0.5, 10);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_NEAR(s->frustum.l, -0.25, 1e-12);
  EXPECT_NEAR(s->frustum.r, 0.25, 1e-12);
  EXPECT_NEAR(s->frustum.b, -0.125, 1e-12);
  EXPECT_NEAR(s->frustum.t, 0.125, 1e-12);
  EXPECT_NEAR(s->screen_to_frame.w, 1, 1e-12);
  EXPECT_FALSE(FrustumFromScreen({-2, -1, 0}, {2, -1, 0}, {-2, 1, 0}, {0, 0, -4}, 0.5, 10).ok());
  EXPECT_FALSE(FrustumFromScreen({0, 0, 0}, {2, 0, 0}, {1, 1, 0}, {0, 0, 4}, 0.5, 10).ok());
}

// A point drawn on the physical screen appears at its own place on the canvas, whatever the
// screen's orientation in the wall frame and the eye's position.
TEST(ScreenFrustum, PointsOnTheScreenLandWhereTheyAre) {
  WallConfig c;
  c.source = "test";
  c.geometry = {3, 2, 200, 150, -20, -15};  // 560 x 285
  c.view.mode = ViewConfig::Mode::kScreen;
  // A screen in the plane x = 1, facing -x, 5.6 m x 2.85 m.
  c.view.lower_left = {1, 0, 3};
  c.view.lower_right = {1, 0, -2.6};
  c.view.upper_left = {1, 2.85, 3};
  c.view.eye = {4, 1.1, 0.7};
  for (int r = 0; r < 6; ++r) {
    TileConfig t;
    t.rank = r;
    t.column = r % 3;
    t.row = r / 3;
    c.tiles.push_back(t);
  }
  core::View client;
  client.position = {10, 20, 30};
  client.orientation = core::FromAxisAngle({0, 1, 0}, 0.3);
  for (auto [u, w] : {std::pair{0.25, 0.5}, {0.9, 0.1}, {0.5, 0.95}}) {
    core::Vec3d on_screen = c.view.lower_left + (c.view.lower_right - c.view.lower_left) * u +
                            (c.view.upper_left - c.view.lower_left) * w;
    core::Vec3d world = client.position + core::Rotate(client.orientation, on_screen);
    auto tv = ResolveTileView(c, client, 0);
    ASSERT_TRUE(tv.ok()) << tv.error().message;
    core::Vec3d ndc = core::TransformPoint(
        core::Mul(core::ProjectionMatrix(tv->global), core::ViewMatrix(tv->view)), world);
    EXPECT_NEAR((ndc.x + 1) / 2, u, 1e-9);
    EXPECT_NEAR((ndc.y + 1) / 2, w, 1e-9);
  }
}

}  // namespace
}  // namespace pw::wall
