// Paper 003's mesh colouring (docs/algorithms.md section 9): mesh-colours resolution and sample
// counts, shared edge samples, blending through color_blend.h (including the all-rejected
// fallback), border triangles, visibility, PUR/PRR, and bad input.
#include "mesh_color/mesh_color.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <tuple>

#include "mesh_color_test_util.h"

namespace pw::mesh_color {
namespace {

using core::Vec3d;
using test::Constant;
using test::LookAt;

io::Mesh OneTriangle(Vec3d a, Vec3d b, Vec3d c) {
  io::Mesh m;
  m.vertices = {a, b, c};
  m.faces = {{0, 1, 2}};
  return m;
}

size_t Distinct(const std::vector<Vec3d>& p) {
  std::set<std::tuple<double, double, double>> s;
  for (const auto& q : p) s.insert({q.x, q.y, q.z});
  return s.size();
}

// Case 4: alpha 10 -> R 4 (15 samples), 0.3 -> 1, 100 -> 10; counts per R = 1..5.
TEST(MeshColor, ResolutionAndSampleCounts) {
  EXPECT_EQ(Resolution(10, 1, 64), 4);
  EXPECT_EQ(Resolution(0.3, 1, 64), 1);
  EXPECT_EQ(Resolution(100, 1, 64), 10);
  EXPECT_EQ(Resolution(0, 1, 64), 1);
  EXPECT_EQ(Resolution(10, 2, 64), 5);  // K = 2: ceil(sqrt(20))
  EXPECT_EQ(Resolution(1e9, 1, 64), 64);
  const uint64_t expect[] = {3, 6, 10, 15, 21};
  for (int r = 1; r <= 5; ++r) EXPECT_EQ(SamplesPerTriangle(r), expect[r - 1]);
  // Area per sub-triangle at alpha = 10: 10 / 16 = 0.625 px.
  EXPECT_DOUBLE_EQ(10.0 / (Resolution(10, 1, 64) * Resolution(10, 1, 64)), 0.625);
  const std::vector<Vec3d> v = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  for (auto [alpha, n] : {std::pair{10.0, 15u}, {0.3, 3u}, {100.0, 66u}}) {
    const Samples s = Upsample(v, {{0, 1, 2}}, {Resolution(alpha, 1, 64)});
    EXPECT_EQ(s.position.size(), n) << alpha;
    EXPECT_EQ(Distinct(s.position), n);
    for (const auto& p : s.position) {
      EXPECT_GE(p.x, -1e-15);
      EXPECT_GE(p.y, -1e-15);
      EXPECT_LE(p.x + p.y, 1 + 1e-12);
      EXPECT_EQ(p.z, 0);
    }
  }
  // R = 4: the interior points are (i/4, j/4, (4 - i - j)/4) for i, j >= 1, i + j <= 3.
  const Samples s = Upsample(v, {{0, 1, 2}}, {4});
  EXPECT_EQ(s.vertices, 3u);
  EXPECT_EQ(s.edge_samples, 9u);
  EXPECT_EQ(s.face_samples, 3u);
}

// Neighbouring faces share their edge samples (the edge takes the larger R) and vertices.
TEST(MeshColor, SharedEdgeSamplesCountedOnce) {
  const std::vector<Vec3d> v = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  const std::vector<std::array<uint32_t, 3>> f = {{0, 1, 2}, {1, 3, 2}};
  Samples s = Upsample(v, f, {4, 4});
  EXPECT_EQ(s.position.size(), 4u + 5 * 3 + 2 * 3);  // 25, not 2 x 15
  EXPECT_EQ(Distinct(s.position), s.position.size());
  s = Upsample(v, f, {2, 4});
  // Shared edge at R 4 (3), face 0's own edges at R 2 (1 each), face 1's at R 4 (3 each).
  EXPECT_EQ(s.edge_samples, 3u + 2 * 1 + 2 * 3);
  EXPECT_EQ(s.face_samples, 0u + 3);
  EXPECT_EQ(Distinct(s.position), s.position.size());
  // Opposite winding of the neighbour: the same samples.
  EXPECT_EQ(Upsample(v, {{0, 1, 2}, {1, 2, 3}}, {4, 4}).position.size(), 25u);
  // Unit normals, consistent up to sign.
  for (const auto& n : s.normal) EXPECT_NEAR(std::abs(n.z), 1, 1e-12);
}

// Cases 5-7 with the options mesh-color uses (the blending core is registration's).
TEST(MeshColor, BlendingCases) {
  const Options o;
  EXPECT_EQ(o.blend.reject_threshold, 50);
  auto S = [](double r, double g, double b, double c = 1, double d = 1) {
    reg::ColorSample s;
    s.rgb[0] = r, s.rgb[1] = g, s.rgb[2] = b, s.cos_theta = c, s.distance = d;
    return s;
  };
  reg::BlendResult r = reg::BlendColors(
      {S(100, 100, 100), S(110, 90, 105), S(250, 20, 30), S(105, 95, 100)}, o.blend);
  EXPECT_EQ(r.rejected, 1u);
  EXPECT_DOUBLE_EQ(r.median[0], 107.5);
  r = reg::BlendColors({S(0, 0, 255), S(0, 255, 0), S(255, 0, 0)}, o.blend);
  EXPECT_TRUE(r.fallback);
  for (double c : r.rgb) EXPECT_TRUE(std::isfinite(c));
  r = reg::BlendColors({S(100, 0, 0, 1, 1), S(200, 0, 0, -0.5, 2)}, o.blend);  // |cos|: weight 0.25
  EXPECT_NEAR(r.rgb[0], (100 + 0.25 * 200) / 1.25, 1e-12);
}

// Three views of one triangle in three primary colours: every sample falls back to a sample
// (no NaN, no black), and the report counts the fallbacks.
TEST(MeshColor, AllRejectedFallsBackPerPoint) {
  const io::Mesh m = OneTriangle({-1, -1, 0}, {1, -1, 0}, {0, 1, 0});
  std::vector<View> views = {LookAt("a", {0, 0, 3}, {0, 0, 0}, 40, 30, 40),
                             LookAt("b", {0.5, 0, 3}, {0, 0, 0}, 40, 30, 40),
                             LookAt("c", {-0.5, 0, 3}, {0, 0, 0}, 40, 30, 40)};
  const std::vector<image::Image> imgs = {Constant(40, 30, 0, 0, 255), Constant(40, 30, 0, 255, 0),
                                          Constant(40, 30, 255, 0, 0)};
  auto r = ColorMesh(m, views, imgs, {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_GT(r->points.size(), 3u);
  EXPECT_EQ(r->report.colored, r->points.size());
  EXPECT_EQ(r->report.fallback, r->points.size());
  for (const auto& c : r->points.color) {
    const int on = (c.r == 65535) + (c.g == 65535) + (c.b == 65535);
    const int off = (c.r == 0) + (c.g == 0) + (c.b == 0);
    EXPECT_EQ(on, 1);
    EXPECT_EQ(off, 2);
  }
}

// A nearer triangle hides a farther one: with one view the hidden samples stay uncoloured; a
// border triangle (a vertex outside the image) hides it too unless the paper's skip rule is on.
TEST(MeshColor, VisibilityAndBorderTriangles) {
  io::Mesh m;
  // Far small triangle at z = 0, a big near triangle at z = 1 reaching outside the image.
  m.vertices = {{-0.2, -0.2, 0}, {0.2, -0.2, 0}, {0, 0.2, 0}, {-5, -1, 1}, {1, -1, 1}, {1, 1, 1}};
  m.faces = {{0, 1, 2}, {3, 4, 5}};
  const View v = LookAt("v", {0, 0, 3}, {0, 0, 0}, 64, 48, 60);
  const std::vector<image::Image> img = {Constant(64, 48, 50, 60, 70)};
  Options o;
  o.upsample = false;
  auto clip = ColorMesh(m, {v}, img, o);
  ASSERT_TRUE(clip.ok()) << clip.error().message;
  // Vertices 0..2 (the far triangle) come first: hidden, uncoloured.
  for (int i = 0; i < 3; ++i) EXPECT_EQ(clip->colored[size_t(i)], 0) << i;
  EXPECT_EQ(clip->report.views[0].raster.border_skipped, 0u);
  o.skip_border = true;
  auto skip = ColorMesh(m, {v}, img, o);
  ASSERT_TRUE(skip.ok());
  EXPECT_EQ(skip->report.views[0].raster.border_skipped, 1u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(skip->colored[size_t(i)], 1) << i;  // falsely seen through the skipped triangle
    EXPECT_EQ(skip->points.color[size_t(i)], (io::Rgb16{50 * 257, 60 * 257, 70 * 257}));
  }
}

// Case 9: 4 visible pixels, points landing on p1, p1, p2: PUR = 0.5, PRR = 1.5.
TEST(MeshColor, PurPrrFourPixels) {
  PixelMetrics m = CountPixels({1, 1, 1, 1}, {2, 1, 0, 0});
  EXPECT_EQ(m.pur(), 0.5);
  EXPECT_EQ(m.prr(), 1.5);
  // A hit on a pixel without depth counts for PRR but not for PUR.
  m = CountPixels({1, 1, 1, 1, 0}, {2, 1, 0, 0, 3});
  EXPECT_EQ(m.pur(), 0.5);
  EXPECT_EQ(m.prr(), 6.0 / 3);
  // Overall: sums over the views, not a mean of the rates.
  PixelMetrics all = CountPixels({1, 1, 1, 1}, {2, 1, 0, 0});
  all.Add(CountPixels({1, 1}, {1, 1}));
  EXPECT_DOUBLE_EQ(all.pur(), 4.0 / 6);
  EXPECT_DOUBLE_EQ(all.prr(), 5.0 / 4);
  EXPECT_EQ(PixelMetrics{}.pur(), 0);
}

// Case 8 through a view's camera: the centre pixel at depth z is (0, 0, z) in the camera and
// the point z metres along the optical axis in the world.
TEST(MeshColor, CentrePixelBackProjects) {
  const View v = LookAt("v", {1, 2, 3}, {1, 2, 0}, 64, 48, 50);
  const raster::Camera c = ToRasterCamera(v);
  const Vec3d pc = raster::BackProjectCamera(c, c.cx, c.cy, 2);
  EXPECT_EQ(pc, (Vec3d{0, 0, 2}));
  EXPECT_NEAR(core::Norm(raster::BackProject(c, c.cx, c.cy, 2) - Vec3d{1, 2, 1}), 0, 1e-12);
}

// Upsampling follows the projected area: a triangle covering ~ A pixels gets R = ceil(sqrt(A)).
TEST(MeshColor, AdaptiveResolutionFromProjectedArea) {
  const View v = LookAt("v", {0, 0, 2}, {0, 0, 0}, 100, 100, 100);
  const io::Mesh m = OneTriangle({-0.5, -0.5, 0}, {0.5, -0.5, 0}, {-0.5, 0.5, 0});
  const std::vector<image::Image> img = {Constant(100, 100, 1, 2, 3)};
  // Projected legs: 0.5 * 100 / 2 * 2 = 50 px -> area 1250 px -> R = 36 (K = 1), 50 (K = 2).
  auto r = ColorMesh(m, {v}, img, {});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->report.max_r, 36);
  EXPECT_EQ(r->points.size(), SamplesPerTriangle(36));
  Options o;
  o.density = 2;
  EXPECT_EQ(ColorMesh(m, {v}, img, o)->report.max_r, 50);
  o.upsample = false;
  EXPECT_EQ(ColorMesh(m, {v}, img, o)->points.size(), 3u);
  o.upsample = true;
  o.uniform_resolution = 3;
  EXPECT_EQ(ColorMesh(m, {v}, img, o)->points.size(), 10u);
  o.uniform_resolution = 0;
  o.max_resolution = 8;
  auto capped = ColorMesh(m, {v}, img, o);
  EXPECT_EQ(capped->report.max_r, 8);
  EXPECT_EQ(capped->report.capped_faces, 1u);
}

// Bad input: degenerate faces are counted skips; out-of-range faces, a wrong image size and a
// NaN pose are one-line errors.
TEST(MeshColor, BadInput) {
  const View v = LookAt("v", {0, 0, 3}, {0, 0, 0}, 32, 24, 30);
  const std::vector<image::Image> img = {Constant(32, 24, 9, 9, 9)};
  io::Mesh m = OneTriangle({-1, -1, 0}, {1, -1, 0}, {0, 1, 0});
  m.vertices.push_back({2, 2, 0});
  m.faces.push_back({0, 3, 3});  // repeated index: zero area
  m.vertices.push_back({4, 4, 0});
  m.faces.push_back({0, 3, 4});  // collinear
  auto r = ColorMesh(m, {v}, img, {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->report.degenerate_faces, 2u);
  EXPECT_EQ(r->report.faces, 1u);
  EXPECT_EQ(r->report.vertices, 3u);  // vertices of skipped faces only are left out

  io::Mesh bad = m;
  bad.faces.push_back({0, 1, 7});
  auto e = ColorMesh(bad, {v}, img, {});
  ASSERT_FALSE(e.ok());
  EXPECT_EQ(e.error().message, "mesh-color: face 3: vertex index 7 out of range (5 vertices)");

  auto sz = ColorMesh(m, {v}, {Constant(31, 24, 0, 0, 0)}, {});
  ASSERT_FALSE(sz.ok());
  EXPECT_EQ(sz.error().message,
            "view 0 (\"v\"): image v.png is 31x24 but the intrinsics say 32x24");

  View nan = v;
  nan.pose.t(1) = std::numeric_limits<double>::quiet_NaN();
  auto pe = ColorMesh(m, {nan}, img, {});
  ASSERT_FALSE(pe.ok());
  EXPECT_EQ(pe.error().message, "view 0 (\"v\"): camera: translation not finite");

  io::Mesh flat = OneTriangle({0, 0, 0}, {1, 1, 1}, {2, 2, 2});
  auto fe = ColorMesh(flat, {v}, img, {});
  ASSERT_FALSE(fe.ok());
  EXPECT_EQ(fe.error().message, "mesh-color: the mesh has no face with a positive area");
  Options o;
  o.density = 0;
  EXPECT_FALSE(ColorMesh(m, {v}, img, o).ok());
  EXPECT_FALSE(ColorMesh(m, {v}, {}, {}).ok());
}

}  // namespace
}  // namespace pw::mesh_color
