// Wall tiles and splats wider than a pixel: a tile culls with its frustum grown by the splat
// radius towards its neighbours, so that the splat of a point just across a tile border is
// drawn on both sides, and two tiles stitch into the whole canvas's render pixel for pixel.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <random>

#include "octree/builder.h"
#include "octree/input.h"
#include "scene.h"
#include "viewer/frame_renderer.h"

namespace pw::viewer {
namespace {

TEST(TileCulling, WideSplatsAcrossATileBorderStitchExactly) {
  // A wall facing the eye, split at x = 0. The root cube is centred on x = 0 (explicit grid), so
  // no node crosses x = 0, and the right half stands 10 cm nearer. The eye stands 2 cm left of
  // x = 0, so the tiles meet on the plane x = -0.02: every node of the right half lies wholly
  // outside the left tile's frustum, yet its points within the first pixel right of the border
  // throw 3-pixel splats onto the left tile's last column, where they win in the whole render.
  io::PointChunk c;
  c.attributes = io::kColor;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> ux(-4, 4), uz(-3, 3);
  for (int i = 0; i < 200000; ++i) {
    const double x = ux(rng), z = uz(rng);
    if (std::abs(x) < 0.002) continue;
    const bool right = x > 0;
    c.position.push_back({x, right ? 4.9 : 5.0, z});
    c.color.push_back(right ? io::Rgb16{60000, 5000, 5000} : io::Rgb16{5000, 5000, 60000});
  }
  const std::string dir = test::TempDir("tilecull");
  octree::BuildOptions o;
  o.capacity = 200;
  o.overwrite = true;
  o.threads = 2;
  o.resolution = 1e-4;
  octree::GridSpec g;
  g.origin = {0, 0, 0};
  g.cube_log2 = 18;  // 2^18 * 0.1 mm = 26.2 m
  g.cube_min = {-(int64_t(1) << 17), -(int64_t(1) << 17), -(int64_t(1) << 17)};
  o.grid = g;
  auto built = octree::BuildModel({octree::ChunkInput("wall", std::move(c))}, dir + "/model", o);
  ASSERT_TRUE(built.ok()) << built.error().message;

  const int W = 320, H = 240;
  core::View v;
  v.position = {-0.02, -5, 0.3};
  v.orientation = core::LookRotation({0, 1, 0}, {0, 0, 1});
  v.fov_y = 1.0;
  v.aspect = double(W) / H;
  v.near_plane = 0.1;
  v.far_plane = 100;
  RenderSettings s;
  s.backend = "cpu";
  s.visibility = "frustum";
  s.complete = true;
  s.point_size = 3;
  s.lod = 1;
  s.width = W;
  s.height = H;
  auto whole = CreateFrameRenderer(dir + "/model", s);
  ASSERT_TRUE(whole.ok()) << whole.error().message;
  ASSERT_TRUE((*whole)->Render(v, v.frustum()).ok());
  auto ref = (*whole)->ReadColor();
  ASSERT_TRUE(ref.ok());

  const core::Frustum gf = v.frustum();
  const double mid = 0.5 * (gf.l + gf.r);
  int diff = 0, border_red = 0;
  for (int k = 0; k < 2; ++k) {
    RenderSettings ts = s;
    ts.width = W / 2;
    auto tile = CreateFrameRenderer(dir + "/model", ts);
    ASSERT_TRUE(tile.ok()) << tile.error().message;
    CanvasPlacement cp;
    cp.global = gf;
    cp.width = W;
    cp.height = H;
    cp.x = k * W / 2;
    cp.y = 0;
    (*tile)->SetCanvas(cp);
    core::Frustum tf = gf;
    (k == 0 ? tf.r : tf.l) = mid;
    ASSERT_TRUE((*tile)->Render(v, tf).ok());
    auto img = (*tile)->ReadColor();
    ASSERT_TRUE(img.ok());
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W / 2; ++x) {
        const uint8_t* a = ref->at(k * W / 2 + x, y);
        diff += std::memcmp(a, img->at(x, y), 4) != 0;
        if (k == 0 && x == W / 2 - 1) border_red += a[0] > 128 && a[2] < 128;
      }
  }
  // The case is real: in the whole render the right half's splats cover the left tile's last
  // column in many rows.
  EXPECT_GT(border_red, H / 4);
  EXPECT_EQ(diff, 0) << diff << " pixels differ between the stitched tiles and the whole render";
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace pw::viewer
