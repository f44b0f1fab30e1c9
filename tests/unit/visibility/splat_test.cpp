// cPLP's depth of the visible set (visibility::SplatPoints with a Splat) covers the pixels that
// the cpu draw backend covers with the same splat rule (render/batch.h): fixed, adaptive and
// clamped sizes, square and round, points near the image border included. This is what lets a
// closed surface occlude in cPLP exactly where it does in the frame.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "render/backend.h"
#include "render/node_batch.h"
#include "visibility/raster.h"

namespace pw::visibility {
namespace {

struct Case {
  const char* name;
  Splat splat;
};

TEST(SplatPoints, CoverTheBackendsPixels) {
  core::View v;
  v.position = {1.5, -2.0, 0.7};
  v.orientation = core::LookRotation({0.3, 1.0, -0.1}, {0, 0, 1});
  v.fov_y = 1.0;
  v.aspect = 4.0 / 3.0;
  v.near_plane = 0.05;
  v.far_plane = 100;
  const int w = 160, h = 120;
  // Points in front of the eye at 0.5-20 m, some projecting off the image's borders.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1), dist(0.5, 20);
  octree::NodePoints pts;
  pts.origin = {1.0, 2.0, 0.5};
  const core::Mat4d rot = core::ViewRotationOnly(v);
  for (int i = 0; i < 3000; ++i) {
    const double d = dist(rng);
    const core::Vec3d cam{u(rng) * 0.75 * d * std::tan(0.5) * v.aspect,
                          u(rng) * 0.75 * d * std::tan(0.5), -d};
    // camera -> world: the transpose of the rotation.
    const core::Vec3d wld{rot[0] * cam.x + rot[1] * cam.y + rot[2] * cam.z,
                          rot[4] * cam.x + rot[5] * cam.y + rot[6] * cam.z,
                          rot[8] * cam.x + rot[9] * cam.y + rot[10] * cam.z};
    const core::Vec3d p = v.position + wld - pts.origin;
    pts.local.push_back({float(p.x), float(p.y), float(p.z)});
  }
  std::vector<Case> cases;
  cases.push_back({"one pixel", {}});
  Splat fixed3;
  fixed3.size = 3;
  cases.push_back({"fixed 3", fixed3});
  Splat fixed4 = fixed3;
  fixed4.size = 4;
  fixed4.round = true;
  cases.push_back({"fixed 4 round", fixed4});
  Splat adaptive;
  adaptive.spacing = 0.05;  // 1-10 px over these depths
  adaptive.max_size = 16;
  cases.push_back({"adaptive", adaptive});
  Splat clamped = adaptive;
  clamped.spacing = 0.4;
  clamped.max_size = 7;
  clamped.round = true;
  cases.push_back({"adaptive clamped round", clamped});
  auto be = render::CreateCpuBackend({});
  ASSERT_TRUE(be.ok()) << be.error().message;
  for (const Case& c : cases) {
    render::DrawSettings ds;
    ds.point_size = float(c.splat.size);
    ds.max_point_size = c.splat.max_size;
    ds.splat_shape = c.splat.round ? render::SplatShape::kRound : render::SplatShape::kSquare;
    const render::FrameParams fp = render::MakeFrameParams(v, v.frustum(), w, h, ds);
    render::DrawBatch b = render::BatchFromNode(pts, 1, pts.local.size());
    b.spacing = c.splat.spacing;
    ASSERT_TRUE((*be)->Begin(fp).ok());
    ASSERT_TRUE((*be)->Draw(b).ok());
    ASSERT_TRUE((*be)->End().ok());
    auto ids = (*be)->ReadIds();
    auto depth = (*be)->ReadDepth();
    ASSERT_TRUE(ids.ok() && depth.ok());
    Projector proj(v, v.frustum(), w, h);
    DepthIdBuffer mine(w, h);
    SplatPoints(proj, pts, pts.local.size(), 1, mine, c.splat);
    size_t covered = 0, differ = 0, depth_off = 0;
    for (size_t i = 0; i < mine.id.size(); ++i) {
      covered += ids->ids[i] != 0;
      differ += (ids->ids[i] != 0) != (mine.id[i] != 0);
      if (ids->ids[i] && mine.id[i])
        depth_off += std::fabs(depth->data[i] - mine.depth[i]) > 1e-4f * mine.depth[i];
    }
    EXPECT_GT(covered, 1000u) << c.name;
    EXPECT_EQ(differ, 0u) << c.name << ": of " << covered << " covered pixels";
    EXPECT_EQ(depth_off, 0u) << c.name;
  }
}

}  // namespace
}  // namespace pw::visibility
