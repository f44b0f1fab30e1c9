// End to end: a wall and an occluding panel with known colour at every surface point, photographed
// by the simulator's ray caster (preprocess/acquisition/geometry.h) from four views; mesh-color
// must give every sample its true colour (small error), and leave samples no view sees uncoloured.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "acquisition/geometry.h"
#include "mesh_color/mesh_color.h"
#include "mesh_color_test_util.h"

namespace pw::mesh_color {
namespace {

using core::Vec3d;

constexpr double kPanelZ = 0.6;

// The true colour of the surface at p (the panel is the plane z = kPanelZ).
std::array<double, 3> TrueColor(const Vec3d& p) {
  if (std::abs(p.z - kPanelZ) < 1e-6) return {230, 40 + 120 * (p.x + 0.25), 50};
  return {128 + 90 * std::sin(2.5 * p.x + 0.3), 128 + 90 * std::cos(2 * p.y),
          128 + 60 * std::sin(1.7 * (p.x + p.y))};
}

struct Scene {
  io::Mesh mesh;
  std::vector<prep::sim::Object> objects;
};

Scene MakeScene() {
  Scene s;
  auto add_grid = [&](Vec3d o, Vec3d u, Vec3d v, int n) {
    const uint32_t base = uint32_t(s.mesh.vertices.size());
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i)
        s.mesh.vertices.push_back(o + u * (double(i) / n) + v * (double(j) / n));
    std::vector<prep::sim::Triangle> tris;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const uint32_t a = base + uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n + 1) + 1,
                       d = a + uint32_t(n + 1);
        for (const auto& f : {std::array<uint32_t, 3>{a, b, c}, std::array<uint32_t, 3>{a, c, d}}) {
          s.mesh.faces.push_back(f);
          tris.push_back({s.mesh.vertices[f[0]], s.mesh.vertices[f[1]], s.mesh.vertices[f[2]]});
        }
      }
    prep::sim::Object obj;
    obj.type = "mesh";
    obj.shape = prep::sim::MakeMesh(tris, {});
    obj.bounds = obj.shape->Bounds();
    s.objects.push_back(std::move(obj));
  };
  add_grid({-1, -1, 0}, {2, 0, 0}, {0, 2, 0}, 6);                  // the wall
  add_grid({-0.25, -0.25, kPanelZ}, {0.5, 0, 0}, {0, 0.5, 0}, 1);  // the panel in front
  return s;
}

image::Image Photograph(const Scene& s, const View& v) {
  const raster::Camera cam = ToRasterCamera(v);
  const Vec3d eye = raster::Centre(cam);
  image::Image img(cam.width, cam.height);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const Vec3d dir = core::Normalized(raster::BackProject(cam, x, y, 1) - eye);
      prep::sim::Hit h;
      uint8_t* p = img.at(x, y);
      p[3] = 255;
      if (!prep::sim::CastRay(s.objects, {eye, dir}, 1e-9, 1e9, h)) continue;
      const auto c = TrueColor(eye + dir * h.t);
      for (int k = 0; k < 3; ++k) p[k] = uint8_t(std::lround(std::clamp(c[k], 0.0, 255.0)));
    }
  return img;
}

struct Errors {
  double mean = 0, p95 = 0;
  size_t n = 0;
};

Errors ColorErrors(const Output& out) {
  std::vector<double> e;
  for (size_t i = 0; i < out.points.size(); ++i) {
    if (!out.colored[i]) continue;
    const auto t = TrueColor(out.points.position[i]);
    const auto& c = out.points.color[i];
    const double got[3] = {c.r / 257.0, c.g / 257.0, c.b / 257.0};
    double d = 0;
    for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(got[k] - t[k]));
    e.push_back(d);
  }
  Errors r;
  r.n = e.size();
  if (e.empty()) return r;
  for (double x : e) r.mean += x;
  r.mean /= double(e.size());
  std::sort(e.begin(), e.end());
  r.p95 = e[size_t(0.95 * double(e.size() - 1))];
  return r;
}

TEST(MeshColorE2E, FourViewsGiveTrueColours) {
  const Scene s = MakeScene();
  const std::vector<View> views = {
      test::LookAt("front", {0, 0, 3}, {0, 0, 0}, 160, 120, 150),
      test::LookAt("right", {1.2, 0.3, 2.8}, {0, 0, 0}, 160, 120, 150),
      test::LookAt("left", {-1.1, -0.2, 2.9}, {0, 0, 0}, 160, 120, 150),
      test::LookAt("top", {0.2, 1.1, 2.7}, {0, 0, 0}, 160, 120, 150)};
  std::vector<image::Image> imgs;
  for (const auto& v : views) imgs.push_back(Photograph(s, v));
  auto r = ColorMesh(s.mesh, views, imgs, {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  const Report& rep = r->report;
  EXPECT_GT(rep.max_r, 3);  // upsampled
  EXPECT_GT(rep.face_samples, rep.vertices);
  const Errors e = ColorErrors(*r);
  std::printf("adaptive K=1: %zu points, mean error %.3f, p95 %.3f, PUR %.4f PRR %.4f\n",
              r->points.size(), e.mean, e.p95, rep.overall.pur(), rep.overall.prr());
  EXPECT_GT(e.n, 0.97 * double(r->points.size()));  // nearly everything is seen by some view
  EXPECT_LT(e.mean, 1.5) << "p95 " << e.p95;
  EXPECT_LT(e.p95, 4.0) << "mean " << e.mean;
  // Upsampling keeps the photos' detail: most depth pixels receive a sample (paper 003's PUR).
  EXPECT_GT(rep.overall.pur(), 0.3);
  EXPECT_LT(rep.overall.prr(), 3);

  // Without upsampling far fewer pixels are used.
  Options vo;
  vo.upsample = false;
  auto vr = ColorMesh(s.mesh, views, imgs, vo);
  ASSERT_TRUE(vr.ok());
  EXPECT_LT(vr->report.overall.pur(), 0.2 * rep.overall.pur());

  // The paper's plain bilinear samples let the background and the panel bleed into the samples
  // at silhouettes: the depth-aware samples must do better.
  Options po;
  po.depth_aware_sampling = false;
  auto pr = ColorMesh(s.mesh, views, imgs, po);
  ASSERT_TRUE(pr.ok());
  const Errors pe = ColorErrors(*pr);
  std::printf("plain bilinear: mean error %.3f, p95 %.3f\n", pe.mean, pe.p95);
  EXPECT_LT(e.mean, pe.mean);
}

// One view: the wall behind the panel is hidden (uncoloured), never given the panel's colour;
// with visibility switched off (an enormous tolerance) the same samples take the panel's red.
TEST(MeshColorE2E, OccludedSamplesStayUncoloured) {
  const Scene s = MakeScene();
  const std::vector<View> views = {test::LookAt("front", {0, 0, 3}, {0, 0, 0}, 160, 120, 150)};
  const std::vector<image::Image> imgs = {Photograph(s, views[0])};
  for (double tol : {0.01, 1e9}) {
    Options o;
    o.depth_tolerance = tol;
    auto r = ColorMesh(s.mesh, views, imgs, o);
    ASSERT_TRUE(r.ok());
    size_t hidden = 0, hidden_colored = 0, open = 0, open_ok = 0;
    for (size_t i = 0; i < r->points.size(); ++i) {
      const Vec3d& p = r->points.position[i];
      if (p.z != 0) continue;  // wall only
      // The panel (half-size 0.25 at distance 2.4) shades |x|, |y| < 0.3125 of the wall.
      const double m = std::max(std::abs(p.x), std::abs(p.y));
      if (m < 0.29) {
        ++hidden;
        hidden_colored += r->colored[i];
      } else if (m > 0.34 && std::abs(p.x) < 0.95 && std::abs(p.y) < 0.75) {
        ++open;
        const auto t = TrueColor(p);
        const auto& c = r->points.color[i];
        open_ok += r->colored[i] && std::abs(c.r / 257.0 - t[0]) < 6 &&
                   std::abs(c.g / 257.0 - t[1]) < 6 && std::abs(c.b / 257.0 - t[2]) < 6;
      }
    }
    ASSERT_GT(hidden, 20u);
    ASSERT_GT(open, 100u);
    if (tol < 1) {
      EXPECT_EQ(hidden_colored, 0u);
      EXPECT_GE(double(open_ok), 0.99 * double(open));
    } else {
      EXPECT_EQ(hidden_colored, hidden);  // the test would see a visibility failure
    }
  }
}

}  // namespace
}  // namespace pw::mesh_color
