// Wall tiles through every draw backend: the tiles of a 2x2 wall with bezels, each rendered with
// its own off-axis frustum and the canvas fields of FrameParams (as pw-server's ranks do) and
// stitched, against one render of the whole canvas. cpu and gl-compute must be identical,
// gl-points equal on at least 99.9% of the pixels; without the canvas fields (each tile's own
// float projection) the same tiles differ, which shows that the comparison can fail.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "render/backend.h"
#include "render_test_util.h"
#include "wall/geometry.h"

namespace pw::render {
namespace {

using test::Cloud;

// 2x2 tiles of 120x90 with bezels of 7 and 5 pixels: a 247x185 canvas.
wall::WallGeometry Wall() {
  wall::WallGeometry g;
  g.columns = 2;
  g.rows = 2;
  g.tile_width = 120;
  g.tile_height = 90;
  g.bezel_x = 7;
  g.bezel_y = 5;
  return g;
}

const core::Vec3d kEye{1.5, -2.25, 0.75};

core::View WallView() {
  core::View v;
  v.position = kEye;  // identity orientation: looking down -z at test::RandomCloud
  return v;
}
core::Frustum GlobalFrustum(const wall::WallGeometry& g) {
  return wall::GlobalFrustumFromFov(g, 1.2, 0.5, 100.0);
}

// test::RandomCloud plus `n` points whose canvas window coordinates are (in double) whole
// numbers, i.e. on pixel edges: there the float roundings of two projections pick different
// pixels, which random points alone hit too rarely to show.
Cloud WallCloud(const wall::WallGeometry& g, size_t random, size_t n, uint32_t seed) {
  Cloud c = test::RandomCloud(random, seed, kEye);
  const core::Frustum fr = GlobalFrustum(g);
  const int W = g.total_width(), H = g.total_height();
  std::mt19937 rng(seed + 1);
  std::uniform_int_distribution<int> px(1, W - 1), py(1, H - 1), c16(0, 65535);
  std::uniform_real_distribution<double> uz(1.2, 2.8), u01(0.0, 1.0);
  const core::Vec3d off = kEye - c.origin;
  for (size_t k = 0; k < n; ++k) {
    const double z = uz(rng);
    const double xn = double(px(rng)) / W * 2 - 1, yn = double(py(rng)) / H * 2 - 1;
    const double xe = (xn * (fr.r - fr.l) / 2 + (fr.r + fr.l) / 2) * z / fr.n;
    const double ye = (yn * (fr.t - fr.b) / 2 + (fr.t + fr.b) / 2) * z / fr.n;
    c.local.push_back({float(xe + off.x), float(ye + off.y), float(-z + off.z)});
    c.rgb16.push_back({uint16_t(c16(rng)), uint16_t(c16(rng)), uint16_t(c16(rng))});
    c.intensity.push_back(float(u01(rng)));
    c.normal.push_back({0, 0, 1});
  }
  return c;
}

FrameParams WholeFrame(const wall::WallGeometry& g, const DrawSettings& s) {
  return MakeFrameParams(WallView(), GlobalFrustum(g), g.total_width(), g.total_height(), s);
}

// Tile (i, j), j from the bottom, as wall_server.cpp sets it up; `canvas` false gives the tile's
// own projection only (what a backend ignoring the canvas fields would draw).
FrameParams TileFrame(const wall::WallGeometry& g, int i, int j, const DrawSettings& s,
                      bool canvas) {
  const core::Frustum global = GlobalFrustum(g);
  FrameParams f = MakeFrameParams(WallView(), wall::TileFrustum(global, g, i, j), g.tile_width,
                                  g.tile_height, s);
  if (canvas) {
    const wall::TileOrigin o = wall::TileOriginBottomUp(g, i, j);
    f.canvas_projection = core::ProjectionMatrix(global);
    f.canvas_width = g.total_width();
    f.canvas_height = g.total_height();
    f.canvas_x = o.x0;
    f.canvas_y = o.y0;
  }
  return f;
}

// Pixels of the stitched tiles against the whole render (bezel gaps skipped).
struct Compare {
  size_t pixels = 0, color_diff = 0, id_diff = 0, depth_diff = 0;
  size_t interior = 0, interior_color_diff = 0;  // farther than `band` from a tile edge
  double color_agreement() const { return 1.0 - double(color_diff) / double(pixels); }
  double id_agreement() const { return 1.0 - double(id_diff) / double(pixels); }
};

// `band`: pixels this close to a tile edge are left out of the interior counts (eye-dome
// lighting there sees neighbours in another tile, or in a bezel gap).
Compare StitchedAgainstWhole(Backend& b, const wall::WallGeometry& g, const DrawSettings& s,
                             const Cloud& cloud, int batches, bool canvas, int band = 0) {
  test::Frame whole = test::Render(b, WholeFrame(g, s), cloud, batches);
  Compare c;
  const int W = g.total_width();
  for (int j = 0; j < g.rows; ++j)
    for (int i = 0; i < g.columns; ++i) {
      test::Frame tile = test::Render(b, TileFrame(g, i, j, s, canvas), cloud, batches);
      EXPECT_EQ(tile.color.width, g.tile_width);
      EXPECT_EQ(tile.color.height, g.tile_height);
      if (tile.color.width != g.tile_width || tile.color.height != g.tile_height) return c;
      const wall::CropRect r = wall::TileCropTopDown(g, i, j);
      for (int y = 0; y < r.height; ++y)
        for (int x = 0; x < r.width; ++x) {
          const size_t t = size_t(y) * size_t(r.width) + size_t(x);
          const size_t w = size_t(r.y + y) * size_t(W) + size_t(r.x + x);
          const bool color = std::memcmp(tile.color.at(x, y), whole.color.at(r.x + x, r.y + y), 4);
          ++c.pixels;
          c.color_diff += color;
          c.id_diff += tile.ids.ids[t] != whole.ids.ids[w];
          c.depth_diff += tile.depth.data[t] != whole.depth.data[w];
          if (x >= band && y >= band && x < r.width - band && y < r.height - band) {
            ++c.interior;
            c.interior_color_diff += color;
          }
        }
    }
  return c;
}

void Report(const char* what, const Compare& c) {
  std::printf("%s: %zu pixels, colour %.6f (%zu differ), id %.6f (%zu), depth %zu differ\n", what,
              c.pixels, c.color_agreement(), c.color_diff, c.id_agreement(), c.id_diff,
              c.depth_diff);
}

class WallTilesTest : public ::testing::TestWithParam<const char*> {};

TEST_P(WallTilesTest, StitchedTilesEqualTheWholeCanvas) {
  PW_MAKE_BACKEND(b, GetParam());
  const bool exact = std::string(GetParam()) != "gl-points";
  const wall::WallGeometry g = Wall();
  Cloud cloud = WallCloud(g, 100000, 20000, 17);
  for (float size : {1.0f, 3.0f}) {
    SCOPED_TRACE(std::string(GetParam()) + ", point size " + std::to_string(int(size)));
    DrawSettings s;
    s.point_size = size;
    s.background = {10, 20, 30, 255};
    const Compare c = StitchedAgainstWhole(*b, g, s, cloud, 5, true);
    ASSERT_EQ(c.pixels, size_t(4 * 120 * 90));
    Report((std::string(GetParam()) + " tiles, size " + std::to_string(int(size))).c_str(), c);
    if (exact) {
      EXPECT_EQ(c.color_diff, 0u);
      EXPECT_EQ(c.id_diff, 0u);
      EXPECT_EQ(c.depth_diff, 0u);
    } else {
      EXPECT_GE(c.color_agreement(), 0.999);
      EXPECT_GE(c.id_agreement(), 0.999);
    }
    // Each tile's own projection rounds differently in float: the same comparison sees it.
    const Compare own = StitchedAgainstWhole(*b, g, s, cloud, 5, false);
    Report(
        (std::string(GetParam()) + " tiles without the canvas, size " + std::to_string(int(size)))
            .c_str(),
        own);
    EXPECT_GT(own.color_diff, 0u);
    EXPECT_GT(own.id_diff, 0u);
  }
}

TEST_P(WallTilesTest, EyeDomeLightingOnTilesDiffersOnlyAtTileEdges) {
  PW_MAKE_BACKEND(b, GetParam());
  const wall::WallGeometry g = Wall();
  Cloud cloud = test::RandomCloud(20000, 23, kEye);
  DrawSettings s;
  s.point_size = 2;
  s.eye_dome_lighting = true;
  s.edl_radius = 1.4f;  // neighbours one pixel away
  const Compare c = StitchedAgainstWhole(*b, g, s, cloud, 3, true, 1);
  Report((std::string(GetParam()) + " tiles with eye-dome lighting").c_str(), c);
  // The points themselves (ids, depth) are those of the whole render; the shading differs only
  // in the outermost pixel ring of a tile, whose neighbours lie in the next tile or a bezel.
  if (std::string(GetParam()) != "gl-points") {
    EXPECT_EQ(c.id_diff, 0u);
    EXPECT_EQ(c.interior_color_diff, 0u);
  } else {
    EXPECT_GE(c.id_agreement(), 0.999);
    EXPECT_LE(double(c.interior_color_diff), 0.001 * double(c.interior));
  }
  EXPECT_GT(c.color_diff, c.interior_color_diff);  // the edge ring does differ: EDL is on
}

INSTANTIATE_TEST_SUITE_P(Backends, WallTilesTest,
                         ::testing::Values("cpu", "gl-points", "gl-compute"),
                         test::BackendTestName);

// The stitched gl-points and gl-compute tiles against the cpu backend's whole canvas.
TEST(WallTilesAgreement, GlTilesAgainstTheCpuCanvas) {
  PW_MAKE_BACKEND(cpu, "cpu");
  PW_MAKE_BACKEND(gp, "gl-points");
  PW_MAKE_BACKEND(gc, "gl-compute");
  const wall::WallGeometry g = Wall();
  Cloud cloud = WallCloud(g, 100000, 20000, 29);
  for (float size : {1.0f, 3.0f}) {
    SCOPED_TRACE("point size " + std::to_string(int(size)));
    DrawSettings s;
    s.point_size = size;
    test::Frame ref = test::Render(*cpu, WholeFrame(g, s), cloud, 4);
    for (Backend* b : {gp.get(), gc.get()}) {
      size_t n = 0, same_color = 0, same_id = 0;
      for (int j = 0; j < g.rows; ++j)
        for (int i = 0; i < g.columns; ++i) {
          test::Frame tile = test::Render(*b, TileFrame(g, i, j, s, true), cloud, 4);
          const wall::CropRect r = wall::TileCropTopDown(g, i, j);
          for (int y = 0; y < r.height; ++y)
            for (int x = 0; x < r.width; ++x) {
              ++n;
              same_color += !std::memcmp(tile.color.at(x, y), ref.color.at(r.x + x, r.y + y), 4);
              same_id += tile.ids.ids[size_t(y) * size_t(r.width) + size_t(x)] ==
                         ref.ids.ids[size_t(r.y + y) * size_t(g.total_width()) + size_t(r.x + x)];
            }
        }
      const double agree = double(same_color) / double(n), agree_id = double(same_id) / double(n);
      std::printf("%s tiles vs the cpu canvas, size %d: colour %.6f, id %.6f\n", b->name(),
                  int(size), agree, agree_id);
      if (std::string(b->name()) == "gl-compute") {
        EXPECT_EQ(same_color, n);
        EXPECT_EQ(same_id, n);
      } else {
        EXPECT_GE(agree, 0.999);
        EXPECT_GE(agree_id, 0.999);
      }
    }
  }
}

// A splat centred in a bezel gap, in the next tile or left of the canvas draws its part inside a
// tile, as it does in the whole canvas (gl-points: GL would drop it if the viewport ended at the
// tile).
TEST(WallTilesAgreement, SplatsCentredOutsideATileDrawTheirInsidePart) {
  const wall::WallGeometry g = Wall();
  // 17-pixel splats (columns floor(xw) - 8 .. floor(xw) + 8) at window positions on the canvas
  // (x right, y up; tiles cover columns 0..119 and 127..246, rows 0..89 and 95..184):
  const std::vector<std::pair<double, double>> at = {
      {123.5, 150.5},  // in the vertical gap: 5 columns in each top tile
      {127.5, 40.5},   // on tile (1, 0)'s first column: 1 column in tile (0, 0), 9 in (1, 0)
      {60.5, 92.5},    // in the horizontal gap: 6 rows in each left tile
      {-1.5, 30.5}};   // left of the canvas: 7 columns in tile (0, 0)
  const size_t want_pixels = 10 * 17 + 10 * 17 + 12 * 17 + 7 * 17;
  const core::Frustum global = GlobalFrustum(g);
  const double W = g.total_width(), H = g.total_height(), z = 2.0;
  std::vector<core::Vec3f> p;
  for (auto [xw, yw] : at) {
    // Inverse of the canvas projection at depth z (eye-relative, identity orientation).
    double xn = xw / W * 2 - 1, yn = yw / H * 2 - 1;
    double xe = (xn * (global.r - global.l) / 2 + (global.r + global.l) / 2) * z / global.n;
    double ye = (yn * (global.t - global.b) / 2 + (global.t + global.b) / 2) * z / global.n;
    p.push_back({float(xe), float(ye), float(-z)});
  }
  for (const char* name : {"cpu", "gl-points", "gl-compute"}) {
    SCOPED_TRACE(name);
    PW_MAKE_BACKEND(b, name);
    DrawSettings s;
    s.point_size = 17;
    auto draw = [&](const FrameParams& f) {
      EXPECT_TRUE(b->Begin(f).ok());
      for (size_t k = 0; k < p.size(); ++k)
        EXPECT_TRUE(b->Draw({.id = uint32_t(k + 1),
                             .origin = kEye,
                             .local = std::span(p).subspan(k, 1),
                             .count = 1})
                        .ok());
      EXPECT_TRUE(b->End().ok());
      return std::move(b->ReadIds()).value();
    };
    IdImage whole = draw(WholeFrame(g, s));
    size_t drawn_in_tiles = 0;
    for (int j = 0; j < g.rows; ++j)
      for (int i = 0; i < g.columns; ++i) {
        IdImage tile = draw(TileFrame(g, i, j, s, true));
        const wall::CropRect r = wall::TileCropTopDown(g, i, j);
        for (int y = 0; y < r.height; ++y)
          for (int x = 0; x < r.width; ++x) {
            uint32_t want = whole.at(r.x + x, r.y + y), got = tile.at(x, y);
            ASSERT_EQ(got, want) << "tile " << i << "," << j << " pixel " << x << "," << y;
            drawn_in_tiles += got != 0;
          }
      }
    EXPECT_EQ(drawn_in_tiles, want_pixels);
  }
}

TEST(WallTiles, GlPointsRejectsACanvasBeyondFloatPrecision) {
  PW_MAKE_BACKEND(b, "gl-points");
  FrameParams f = test::TestFrame({0, 0, 0});
  f.canvas_projection = f.projection;
  f.canvas_width = 1 << 23;
  f.canvas_height = 192;
  auto st = b->Begin(f);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("canvas 8388608x192"), std::string::npos) << st.error().message;
}

// The viewport is the framebuffer plus a margin for splats: at the widest framebuffer (16384 on
// llvmpipe, where GL_MAX_VIEWPORT_DIMS is 16384 too) a splat's margin exceeds the limit, which
// is an error naming it, not a silently clipped frame.
TEST(WallTiles, GlPointsNamesTheViewportLimit) {
  PW_MAKE_BACKEND(b, "gl-points");
  FrameParams f = test::TestFrame({0, 0, 0}, 16384, 1);
  if (auto st = b->Begin(f); !st.ok()) {
    ASSERT_NE(st.error().message.find("outside 1.."), std::string::npos) << st.error().message;
    GTEST_SKIP() << "no 16384-pixel framebuffer here: " << st.error().message;
  }
  std::vector<core::Vec3f> p = {{0, 0, -2}};
  auto st = b->Draw({.id = 1, .local = p, .count = 1, .point_size = 3});
  if (st.ok()) {
    EXPECT_TRUE(b->End().ok());
    std::printf("GL_MAX_VIEWPORT_DIMS exceeds 16388: the splat margin fits\n");
    return;
  }
  EXPECT_NE(st.error().message.find("GL_MAX_VIEWPORT_DIMS"), std::string::npos)
      << st.error().message;
  EXPECT_NE(st.error().message.find("16388x5"), std::string::npos) << st.error().message;
  EXPECT_TRUE(b->End().ok());
}

}  // namespace
}  // namespace pw::render
