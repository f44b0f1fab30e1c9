// The rasteriser against the simulator's ray caster (preprocess/acquisition/geometry.h): random
// overlapping triangles seen by a rotated camera; coverage and depth of the nearest surface
// agree on at least 99.9% of the pixels (the rest lie on edges, where the two differ by rounding).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "acquisition/geometry.h"
#include "raster/raster.h"

namespace pw::raster {
namespace {

using core::Vec3d;

TEST(RasterVsRayCast, RandomTriangles) {
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> U(-1, 1);
  size_t agree = 0, total = 0, covered = 0;
  for (int scene = 0; scene < 4; ++scene) {
    Camera cam;
    cam.width = 160;
    cam.height = 120;
    cam.fx = 150 + 20 * scene;
    cam.fy = cam.fx * 1.01;
    cam.cx = 79.5 + 3 * U(rng);
    cam.cy = 59.5 + 3 * U(rng);
    // A random rotation from a random axis and angle (Rodrigues).
    Vec3d axis = core::Normalized(Vec3d{U(rng), U(rng), U(rng)});
    const double ang = 0.6 * U(rng), c = std::cos(ang), s = std::sin(ang), C = 1 - c;
    cam.R = {c + axis.x * axis.x * C,          axis.x * axis.y * C - axis.z * s,
             axis.x * axis.z * C + axis.y * s, axis.y * axis.x * C + axis.z * s,
             c + axis.y * axis.y * C,          axis.y * axis.z * C - axis.x * s,
             axis.z * axis.x * C - axis.y * s, axis.z * axis.y * C + axis.x * s,
             c + axis.z * axis.z * C};
    const Vec3d eye{U(rng), U(rng), U(rng)};
    cam.t = -ToCamera(cam, eye);
    ASSERT_TRUE(Validate(cam).ok());
    // Triangles in front of the camera (some crossing the image border).
    std::vector<Vec3d> verts;
    std::vector<std::array<uint32_t, 3>> faces;
    std::vector<prep::sim::Triangle> tris;
    for (int k = 0; k < 40; ++k) {
      const Vec3d centre = BackProject(cam, 80 + 90 * U(rng), 60 + 70 * U(rng), 3 + 2 * U(rng));
      Vec3d p[3];
      for (auto& q : p) q = centre + Vec3d{U(rng), U(rng), U(rng)} * 0.8;
      for (const auto& q : p) verts.push_back(q);
      faces.push_back({uint32_t(3 * k), uint32_t(3 * k + 1), uint32_t(3 * k + 2)});
      tris.push_back({p[0], p[1], p[2]});
    }
    DepthBuffer buf;
    RenderDepth(cam, verts, faces, {}, buf);
    std::vector<prep::sim::Object> objects(1);
    objects[0].type = "mesh";
    objects[0].shape = prep::sim::MakeMesh(tris, {});
    objects[0].bounds = objects[0].shape->Bounds();
    const Vec3d origin = Centre(cam);
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        const Vec3d dc = BackProjectCamera(cam, x, y, 1);  // camera z = 1
        const Vec3d dir = ToWorld(cam, dc) - origin;
        const double len = core::Norm(dir);
        prep::sim::Hit h;
        const bool hit = prep::sim::CastRay(objects, {origin, dir / len}, 1e-9, 1e9, h);
        const double zr = hit ? h.t / len : 0;
        const double zb = buf.depth(x, y);
        const bool hb = std::isfinite(zb);
        ++total;
        covered += hb;
        if (hit == hb && (!hit || std::abs(zr - zb) <= 1e-5 * zr)) ++agree;
      }
  }
  EXPECT_GT(covered, total / 4);  // the scenes are not empty
  EXPECT_GE(double(agree), 0.999 * double(total)) << agree << " of " << total;
}

}  // namespace
}  // namespace pw::raster
