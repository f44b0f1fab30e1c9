// The CPU rasteriser (common/raster): exact depth on planes (1/z interpolation), the top-left
// fill rule on shared edges, near-plane clipping, degenerate input, border triangles, textures.
#include "raster/raster.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace pw::raster {
namespace {

using core::Vec3d;

Camera MakeCamera(int w, int h, double f, double cx, double cy) {
  Camera c;
  c.width = w;
  c.height = h;
  c.fx = c.fy = f;
  c.cx = cx;
  c.cy = cy;
  return c;
}

// A camera at `eye` looking along +z rotated by `yaw` about the y axis.
Camera YawCamera(int w, int h, double f, double yaw, Vec3d eye) {
  Camera c = MakeCamera(w, h, f, (w - 1) / 2.0, (h - 1) / 2.0);
  const double cs = std::cos(yaw), sn = std::sin(yaw);
  // Camera axes in world: x = (cs, 0, -sn), y = (0, 1, 0), z = (sn, 0, cs); R rows are them.
  c.R = {cs, 0, -sn, 0, 1, 0, sn, 0, cs};
  const Vec3d t = ToCamera(c, eye);
  c.t = -t;
  return c;
}

// The point of camera space at image coordinates (u, v) and depth z, in world coordinates.
Vec3d At(const Camera& c, double u, double v, double z) { return BackProject(c, u, v, z); }

std::vector<int> Coverage(const Camera& cam, const std::vector<std::array<Vec3d, 3>>& tris) {
  std::vector<int> count(size_t(cam.width) * cam.height, 0);
  for (const auto& t : tris)
    RasterizeTriangle(cam, t[0], t[1], t[2], {},
                      [&](const Fragment& f) { ++count[size_t(f.y) * cam.width + f.x]; });
  return count;
}

// Case 1: a fronto-parallel triangle at z = 2 holds exactly 2 in every covered pixel, and the
// barycentrics reproduce the pixel's point.
TEST(Raster, FrontoParallelDepthIsExact) {
  const Camera cam = MakeCamera(64, 48, 50, 31.5, 23.5);
  const Vec3d a = At(cam, 3.2, 4.1, 2), b = At(cam, 60.3, 10.7, 2), c = At(cam, 20.9, 45.2, 2);
  size_t n = 0;
  const Outcome o = RasterizeTriangle(cam, a, b, c, {}, [&](const Fragment& f) {
    ++n;
    EXPECT_EQ(f.z, 2.0) << f.x << "," << f.y;
    EXPECT_NEAR(f.b[0] + f.b[1] + f.b[2], 1.0, 1e-12);
    const Vec3d p = a * f.b[0] + b * f.b[1] + c * f.b[2];
    const Vec3d q = BackProject(cam, f.x, f.y, f.z);
    EXPECT_NEAR(core::Norm(p - q), 0, 1e-12);
  });
  EXPECT_EQ(o, Outcome::kDrawn);
  // About the analytic area (pixel centres inside), which ProjectedArea gives.
  const double area = ProjectedArea(cam, a, b, c);
  const double exact = std::abs((60.3 - 3.2) * (45.2 - 4.1) - (20.9 - 3.2) * (10.7 - 4.1)) / 2;
  EXPECT_NEAR(area, exact, 1e-9);
  EXPECT_NEAR(double(n), exact, 0.1 * exact);
}

// Case 2: a tilted plane has the analytic depth of the plane along every pixel ray, and the
// screen midpoint of an edge from z = 1 to z = 3 reads 1.5 (harmonic), not 2.
TEST(Raster, TiltedPlaneDepthIsAnalytic) {
  const Camera cam = YawCamera(80, 60, 70, 0.3, {0.2, -0.1, -1});
  const Vec3d a{-1, -1, 2}, b{1.5, -0.8, 4}, c{0.1, 1.2, 2.5};
  const Vec3d n = core::Cross(b - a, c - a);
  const Vec3d eye = Centre(cam);
  size_t count = 0;
  RasterizeTriangle(cam, a, b, c, {}, [&](const Fragment& f) {
    ++count;
    const Vec3d dir = BackProject(cam, f.x, f.y, 1) - eye;  // camera z = 1 along this ray
    const double s = core::Dot(n, a - eye) / core::Dot(n, dir);
    EXPECT_NEAR(f.z, s, 1e-12 * s);
  });
  EXPECT_GT(count, 500u);

  const Camera k = MakeCamera(64, 64, 32, 32, 32);
  // A (z = 1) projects to (16, 32), B (z = 3) to (48, 32); C above and D below close two
  // triangles over the shared edge AB, whose screen midpoint is the pixel centre (32, 32).
  const Vec3d A = At(k, 16, 32, 1), B = At(k, 48, 32, 3), C = At(k, 32, 0, 1), D = At(k, 32, 63, 1);
  DepthBuffer buf;
  const Stats st = RenderDepth(k, {A, B, C, D}, {{0, 1, 2}, {1, 0, 3}}, {}, buf);
  EXPECT_EQ(st.drawn, 2u);
  EXPECT_NEAR(buf.depth(32, 32), 1.5, 1e-12);
}

// Case 3: overlapping triangles, the nearer depth wins whatever the drawing order.
TEST(Raster, NearerWins) {
  const Camera cam = MakeCamera(32, 32, 30, 15.5, 15.5);
  const Vec3d n0 = At(cam, 0, 0, 2), n1 = At(cam, 31, 0, 2), n2 = At(cam, 0, 31, 2);
  const Vec3d f0 = At(cam, 0, 0, 3), f1 = At(cam, 31, 0, 3), f2 = At(cam, 0, 31, 3);
  for (int order = 0; order < 2; ++order) {
    DepthBuffer buf;
    std::vector<std::array<uint32_t, 3>> faces = {{0, 1, 2}, {3, 4, 5}};
    if (order) std::swap(faces[0], faces[1]);
    RenderDepth(cam, {n0, n1, n2, f0, f1, f2}, faces, {}, buf);
    const int32_t near_id = order ? 1 : 0;
    EXPECT_EQ(buf.depth(5, 5), 2.0);
    EXPECT_EQ(buf.id[buf.index(5, 5)], near_id);
    EXPECT_EQ(buf.id[buf.index(31, 31)], -1);
    EXPECT_EQ(buf.depth(31, 31), std::numeric_limits<double>::infinity());
  }
}

// The fill rule: a fan whose edges pass through many pixel centres (vertices at integer image
// coordinates, the centre on a pixel centre) covers every pixel inside exactly once.
TEST(Raster, FanCoversEachPixelOnce) {
  const Camera cam = MakeCamera(64, 64, 1, 0, 0);  // at z = 1: world x, y = image u, v
  const Vec3d o{32, 32, 1};
  const int rim[][2] = {{12, 0}, {9, 9}, {0, 12}, {-6, 10}, {-12, 0}, {-9, -9}, {0, -12}, {8, -8}};
  std::vector<std::array<Vec3d, 3>> tris;
  const int n = int(std::size(rim));
  for (int i = 0; i < n; ++i) {
    const auto& p = rim[i];
    const auto& q = rim[(i + 1) % n];
    tris.push_back({o, Vec3d{32.0 + p[0], 32.0 + p[1], 1}, Vec3d{32.0 + q[0], 32.0 + q[1], 1}});
  }
  const std::vector<int> count = Coverage(cam, tris);
  int twice = 0, holes = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const int c = count[size_t(y) * 64 + x];
      if (c > 1) ++twice;
      // Strictly inside the rim polygon (convex): a hole if not covered.
      bool inside = true;
      for (int i = 0; i < n; ++i) {
        const double ax = 32 + rim[i][0], ay = 32 + rim[i][1];
        const double bx = 32 + rim[(i + 1) % n][0], by = 32 + rim[(i + 1) % n][1];
        if ((bx - ax) * (y - ay) - (by - ay) * (x - ax) <= 0) inside = false;
      }
      if (inside && c != 1) ++holes;
    }
  EXPECT_EQ(twice, 0);
  EXPECT_EQ(holes, 0);
  EXPECT_EQ(count[32 * 64 + 32], 1);  // the shared vertex itself
}

// A grid of quads split into triangles (both diagonals) covers the half-open rectangle
// [x0, x1) x [y0, y1) of pixel centres exactly: no double coverage, no crack. Then the same with
// jittered (non-representable) vertices and perspective depth: no pixel twice, none missing.
TEST(Raster, GridHasNoCracksOrDoubleCoverage) {
  const Camera cam = MakeCamera(64, 64, 1, 0, 0);
  std::vector<std::array<Vec3d, 3>> tris;
  auto P = [](int i, int j) { return Vec3d{4.0 + 4 * i, 6.0 + 4 * j, 1}; };
  for (int j = 0; j < 12; ++j)
    for (int i = 0; i < 13; ++i) {
      const Vec3d a = P(i, j), b = P(i + 1, j), c = P(i + 1, j + 1), d = P(i, j + 1);
      if ((i + j) % 2)
        tris.push_back({a, b, c}), tris.push_back({a, c, d});
      else
        tris.push_back({a, b, d}), tris.push_back({b, c, d});
    }
  std::vector<int> count = Coverage(cam, tris);
  size_t total = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const int c = count[size_t(y) * 64 + x];
      EXPECT_LE(c, 1);
      total += size_t(c);
      const bool inside = x >= 4 && x < 4 + 52 && y >= 6 && y < 6 + 48;
      EXPECT_EQ(c, inside ? 1 : 0) << x << "," << y;
    }
  EXPECT_EQ(total, size_t(52 * 48));

  // Jittered screen positions lifted to random depths.
  const Camera k = MakeCamera(64, 64, 40, 31.5, 31.5);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jit(-1.3, 1.3), dep(1.5, 4);
  std::vector<std::vector<Vec3d>> g(14, std::vector<Vec3d>(14));
  for (int j = 0; j < 14; ++j)
    for (int i = 0; i < 14; ++i) {
      const bool border = i == 0 || j == 0 || i == 13 || j == 13;
      const double u = -2 + 5.0 * i + (border ? 0 : jit(rng));
      const double v = -2 + 5.0 * j + (border ? 0 : jit(rng));
      g[j][i] = At(k, u, v, dep(rng));
    }
  tris.clear();
  for (int j = 0; j < 13; ++j)
    for (int i = 0; i < 13; ++i) {
      tris.push_back({g[j][i], g[j][i + 1], g[j + 1][i + 1]});
      tris.push_back({g[j][i], g[j + 1][i + 1], g[j + 1][i]});
    }
  count = Coverage(k, tris);
  for (int y = 0; y < 63; ++y)
    for (int x = 0; x < 63; ++x) EXPECT_EQ(count[size_t(y) * 64 + x], 1) << x << "," << y;
}

// Near-plane clipping: a triangle reaching behind the camera draws its part in front, with
// depths >= near on the plane; a triangle entirely behind draws nothing.
TEST(Raster, NearPlaneClipping) {
  Camera cam = MakeCamera(64, 48, 40, 31.5, 23.5);
  cam.near_plane = 0.1;
  const Vec3d a{-1, 0.5, 2}, b{1, 0.5, 2}, c{0, 0.2, -1};  // c behind the camera
  const Vec3d n = core::Cross(b - a, c - a);
  size_t count = 0;
  const Outcome o = RasterizeTriangle(cam, a, b, c, {}, [&](const Fragment& f) {
    ++count;
    EXPECT_GE(f.z, cam.near_plane * (1 - 1e-12));
    const Vec3d dir = BackProject(cam, f.x, f.y, 1);
    EXPECT_NEAR(f.z, core::Dot(n, a) / core::Dot(n, dir), 1e-9 * f.z);
    for (double bi : f.b) EXPECT_GE(bi, -1e-9);
    const Vec3d p = a * f.b[0] + b * f.b[1] + c * f.b[2];
    EXPECT_NEAR(core::Norm(p - BackProject(cam, f.x, f.y, f.z)), 0, 1e-9);
  });
  EXPECT_EQ(o, Outcome::kDrawn);
  EXPECT_GT(count, 100u);
  EXPECT_EQ(RasterizeTriangle(cam, {-1, 0, -1}, {1, 0, -1}, {0, 1, -2}, {}, [](const Fragment&) {}),
            Outcome::kBehind);
  // Two triangles sharing an edge that crosses the near plane: still no pixel twice.
  const Vec3d e = a - (b - a) + (c - a) * 0.3;  // coplanar, across the edge (a, c)
  const std::vector<int> cov = Coverage(cam, {{a, b, c}, {a, c, e}});
  for (int v : cov) EXPECT_LE(v, 1);
}

// Degenerate input is skipped and counted: zero area, edge-on, NaN, an index out of range.
TEST(Raster, DegenerateTrianglesAreCounted) {
  const Camera cam = MakeCamera(32, 32, 30, 15.5, 15.5);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Vec3d> v = {{-1, -1, 2}, {1, -1, 2}, {0, 1, 2},    // a good one
                                {0, 0, 2},   {1, 1, 2},  {2, 2, 2},    // collinear
                                {0, -1, 1},  {0, 1, 3},  {0, 0.5, 4},  // in a plane through the eye
                                {nan, 0, 2}, {1, 0, 2},  {0, 1, 2}};
  DepthBuffer buf;
  const Stats st = RenderDepth(
      cam, v, {{0, 1, 2}, {3, 4, 5}, {6, 7, 8}, {9, 10, 11}, {0, 1, 99}, {4, 4, 5}}, {}, buf);
  EXPECT_EQ(st.triangles, 6u);
  EXPECT_EQ(st.drawn, 1u);
  EXPECT_EQ(st.degenerate, 3u);  // collinear, edge-on, repeated vertex
  EXPECT_EQ(st.non_finite, 1u);
  EXPECT_EQ(st.bad_index, 1u);
  EXPECT_EQ(buf.id[buf.index(15, 15)], 0);
  EXPECT_EQ(ProjectedArea(cam, v[3], v[4], v[5]), 0);
  EXPECT_EQ(ProjectedArea(cam, v[9], v[10], v[11]), 0);
}

// Case 3 (border): with the paper's rule a triangle with a vertex outside the image is skipped
// and stops occluding; clipped (the default) it still hides the surface behind it.
TEST(Raster, BorderTriangles) {
  const Camera cam = MakeCamera(32, 32, 30, 15.5, 15.5);
  const Vec3d a = At(cam, -20, 5, 2), b = At(cam, 20, 5, 2), c = At(cam, 10, 25, 2);
  const Vec3d p = At(cam, 5, 10, 3), q = At(cam, 30, 10, 3), r = At(cam, 5, 30, 3);
  DepthBuffer clip, skip;
  const std::vector<Vec3d> v = {a, b, c, p, q, r};
  const Stats s1 = RenderDepth(cam, v, {{0, 1, 2}, {3, 4, 5}}, {}, clip);
  Options o;
  o.skip_border = true;
  const Stats s2 = RenderDepth(cam, v, {{0, 1, 2}, {3, 4, 5}}, o, skip);
  EXPECT_EQ(s1.drawn, 2u);
  EXPECT_EQ(s2.drawn, 1u);
  EXPECT_EQ(s2.border_skipped, 1u);
  EXPECT_EQ(clip.id[clip.index(6, 12)], 0);  // the border triangle occludes
  EXPECT_EQ(clip.depth(6, 12), 2.0);
  EXPECT_EQ(skip.id[skip.index(6, 12)], 1);  // skipped: the surface behind shows
  // The clipped border triangle covers about its area inside the image.
  size_t inside = 0;
  for (int32_t id : clip.id) inside += id == 0;
  const double area = ProjectedArea(cam, a, b, c);
  EXPECT_LT(area, 0.5 * std::abs((20.0 + 20) * (25 - 5)));
  EXPECT_NEAR(double(inside), area, 0.15 * area);
}

// A sub-pixel triangle between pixel centres covers nothing but has a positive analytic area.
TEST(Raster, SubPixelTriangle) {
  const Camera cam = MakeCamera(16, 16, 20, 7.5, 7.5);
  const Vec3d a = At(cam, 3.1, 3.1, 2), b = At(cam, 3.6, 3.2, 2), c = At(cam, 3.3, 3.7, 2);
  EXPECT_EQ(RasterizeTriangle(cam, a, b, c, {}, [](const Fragment&) {}), Outcome::kNoPixels);
  EXPECT_NEAR(ProjectedArea(cam, a, b, c), 0.5 * std::abs(0.5 * 0.6 - 0.2 * 0.1), 1e-9);
  const Vec3d o1 = At(cam, -30, 3, 2), o2 = At(cam, -20, 3, 2), o3 = At(cam, -25, 8, 2);
  EXPECT_EQ(RasterizeTriangle(cam, o1, o2, o3, {}, [](const Fragment&) {}), Outcome::kOutside);
  EXPECT_EQ(ProjectedArea(cam, o1, o2, o3), 0);
}

// Case 8: the centre pixel at depth z back-projects to (0, 0, z); projection inverts it.
TEST(Raster, BackProjection) {
  const Camera cam = YawCamera(64, 48, 55, -0.4, {1, 2, 3});
  const Vec3d pc = BackProjectCamera(cam, cam.cx, cam.cy, 2.5);
  EXPECT_EQ(pc.x, 0);
  EXPECT_EQ(pc.y, 0);
  EXPECT_EQ(pc.z, 2.5);
  const Vec3d w = BackProject(cam, 10.25, 40.5, 3.75);
  double u, v, z;
  ASSERT_TRUE(Project(cam, w, u, v, z));
  EXPECT_NEAR(u, 10.25, 1e-12);
  EXPECT_NEAR(v, 40.5, 1e-12);
  EXPECT_NEAR(z, 3.75, 1e-12);
  EXPECT_NEAR(core::Norm(Centre(cam) - Vec3d{1, 2, 3}), 0, 1e-12);
  EXPECT_TRUE(Validate(cam).ok());
  Camera bad = cam;
  bad.t.x = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(Validate(bad).ok());
  bad = cam;
  bad.R[0] = 2;
  EXPECT_FALSE(Validate(bad).ok());
}

// Textures: nearest and bilinear lookups, and the alpha cut-out lets the surface behind show.
TEST(Raster, TexturedQuadWithCutOut) {
  // 2x1 texture: left texel transparent green, right texel opaque red.
  const std::vector<uint8_t> px = {0, 255, 0, 0, 255, 0, 0, 255};
  Texture tex{2, 1, px.data(), Texture::Filter::kNearest, 128};
  double c[4];
  SampleTexture(tex, 0.2, 0.5, c);
  EXPECT_EQ(c[1], 255);
  EXPECT_EQ(c[3], 0);
  SampleTexture(tex, 0.8, 0.5, c);
  EXPECT_EQ(c[0], 255);
  tex.filter = Texture::Filter::kBilinear;
  SampleTexture(tex, 0.5, 0.5, c);  // half-way between the texel centres
  EXPECT_DOUBLE_EQ(c[0], 127.5);
  EXPECT_DOUBLE_EQ(c[3], 127.5);
  SampleTexture(tex, 0.0, 0.0, c);  // clamped to the edge texel
  EXPECT_EQ(c[1], 255);
  tex.filter = Texture::Filter::kNearest;
  const std::vector<uint8_t> blue = {0, 0, 255, 255};
  const Texture back{1, 1, blue.data(), Texture::Filter::kNearest, 128};

  const Camera cam = MakeCamera(40, 20, 20, 19.5, 9.5);
  auto quad = [&](double z, int texture, std::vector<TexturedTriangle>& out) {
    const Vec3d a = At(cam, -0.5, -0.5, z), b = At(cam, 39.5, -0.5, z);
    const Vec3d cc = At(cam, 39.5, 19.5, z), d = At(cam, -0.5, 19.5, z);
    out.push_back({{a, b, cc}, {{0, 0}, {1, 0}, {1, 1}}, texture});
    out.push_back({{a, cc, d}, {{0, 0}, {1, 1}, {0, 1}}, texture});
  };
  std::vector<TexturedTriangle> tris;
  quad(2, 0, tris);
  quad(3, 1, tris);
  DepthBuffer buf;
  const Stats st = RenderTextured(cam, tris, {tex, back}, {}, buf);
  EXPECT_EQ(st.drawn, 4u);
  EXPECT_EQ(st.cut_out, 20u * 20u);  // the left half of the front quad
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 40; ++x) {
      const size_t i = buf.index(x, y);
      if (x < 20) {
        EXPECT_EQ(buf.z[i], 3.0);
        EXPECT_EQ(buf.rgba[i * 4 + 2], 255);
        EXPECT_GE(buf.id[i], 2);
      } else {
        EXPECT_EQ(buf.z[i], 2.0);
        EXPECT_EQ(buf.rgba[i * 4 + 0], 255);
        EXPECT_LE(buf.id[i], 1);
      }
    }
  tris[0].texture = 5;
  EXPECT_EQ(RenderTextured(cam, tris, {tex, back}, {}, buf).bad_index, 1u);
}

}  // namespace
}  // namespace pw::raster
