// preprocess/planes: candidate counts, the compactness score, plane detection on hard cases,
// cell rules, the 42- and 448-bit encodings, atlas packing, the layer file and a whole run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "image/image.h"
#include "octree/builder.h"
#include "octree/input.h"
#include "octree/model.h"
#include "planes/atlas.h"
#include "planes/cluster.h"
#include "planes/encoding.h"
#include "planes/hybrid.h"
#include "planes/layer.h"
#include "planes/ransac.h"
#include "temp_dir.h"

namespace pw::planes {
namespace {

using core::Vec3d;
namespace fs = std::filesystem;

using ::pw::test::TempDir;

const core::Box3d kUnit{{0, 0, 0}, {1, 1, 1}};

PointSet MakeSet(const std::vector<Vec3d>& p) {
  PointSet s;
  for (const auto& x : p) s.Add(x, {100, 150, 200}, 1);
  return s;
}

// Points on the rectangle centre + [-w/2, w/2] a + [-h/2, h/2] b at spacing `step`, each moved
// along the normal by a uniform offset in [-noise, noise].
std::vector<Vec3d> Rectangle(Vec3d centre, Vec3d a, Vec3d b, double w, double h, double step,
                             double noise, uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-noise, noise);
  const Vec3d n = core::Normalized(core::Cross(a, b));
  std::vector<Vec3d> p;
  for (double s = -w / 2; s <= w / 2 + 1e-12; s += step)
    for (double t = -h / 2; t <= h / 2 + 1e-12; t += step)
      p.push_back(centre + a * s + b * t + n * u(rng));
  return p;
}

TEST(Planes, CandidateCountIsComputedFromTheFailureProbability) {
  for (int k : {1, 2, 5, 10})
    for (double pf : {1e-6, 1e-3, 0.01}) {
      const double l = std::log(1.0 / pf) * k * k;
      EXPECT_EQ(CandidateCount(pf, k), int(std::ceil(l))) << "k " << k << " pf " << pf;
    }
  // The approximation against the exact count: l = ln(p_f) / ln(1 - p_s) with the equal-support
  // p_s for n points, which tends to ln(1/p_f) / -ln(1 - 1/k^2) for large n.
  for (int k : {2, 5}) {
    for (double n : {100.0, 1000.0, 1e9}) {
      const double ps = (n - k) * (n - 2 * k) / (double(k) * k * (n - 1) * (n - 2));
      EXPECT_NEAR(CandidateCountExact(1e-6, k, n), std::log(1e-6) / std::log(1 - ps), 1e-9);
    }
    const double limit = std::log(1e6) / -std::log(1 - 1.0 / (k * k));
    EXPECT_NEAR(CandidateCountExact(1e-6, k, 1e12), limit, 1e-3);
    EXPECT_LT(CandidateCountExact(1e-6, k, 1e12), CandidateCount(1e-6, k));
  }
  EXPECT_TRUE(std::isinf(CandidateCountExact(1e-6, 5, 10)));  // n = 2k: no triple on one plane
  // DetectPlanes uses the computed count unless --candidates overrides it.
  std::vector<Vec3d> pts = Rectangle({0.5, 0.5, 0.5}, {1, 0, 0}, {0, 1, 0}, 0.3, 0.3, 0.01, 0, 1);
  RansacOptions o;
  EXPECT_EQ(DetectPlanes(pts, 1.0 / 64, 1, o).candidates, CandidateCount(1e-6, 5));
  o.failure_prob = 1e-3;
  o.planes = 3;
  EXPECT_EQ(DetectPlanes(pts, 1.0 / 64, 1, o).candidates, CandidateCount(1e-3, 3));
  o.candidates = 17;
  EXPECT_EQ(DetectPlanes(pts, 1.0 / 64, 1, o).candidates, 17);
}

TEST(Planes, CompactnessEdgeCases) {
  // t < phi (v - 4): for v = 5 and phi = 8 the threshold is 8.
  EXPECT_TRUE(IsCompact(7, 5, 8));
  EXPECT_FALSE(IsCompact(8, 5, 8));  // exactly at the threshold: not compact
  EXPECT_EQ(Score(7, 5, 8), 5u);
  EXPECT_EQ(Score(8, 5, 8), 0u);
  EXPECT_TRUE(IsCompact(79, 14, 8));
  EXPECT_FALSE(IsCompact(80, 14, 8));
  // v <= 4 never: phi (v - 4) <= 0 while t >= 1, whatever phi.
  for (uint64_t v = 0; v <= 4; ++v) {
    EXPECT_FALSE(IsCompact(1, v, 8)) << v;
    EXPECT_FALSE(IsCompact(1, v, 1e9)) << v;
    EXPECT_EQ(Score(1, v, 1e9), 0u);
  }
  const double eps = 1.0 / 64;
  // v = 5 inside 2 x 2 texels is accepted as a plane, v = 5 spread over 3 x 3 texels is not.
  // (The points are elongated along x so that their PCA axes are x and y.)
  const std::vector<Vec3d> small = {{0.5, 0.5, 0.5},
                                    {0.5 + 1.9 * eps, 0.5, 0.5},
                                    {0.5, 0.5 + 1.2 * eps, 0.5},
                                    {0.5 + 1.9 * eps, 0.5 + 1.2 * eps, 0.5},
                                    {0.5 + 0.95 * eps, 0.5 + 0.6 * eps, 0.5}};
  const Detection d1 = DetectPlanes(small, eps, 1, RansacOptions{});
  ASSERT_EQ(d1.planes.size(), 1u);
  EXPECT_EQ(d1.planes[0].quad.width, 2u);
  EXPECT_EQ(d1.planes[0].quad.height, 2u);
  EXPECT_TRUE(d1.remaining.empty());
  std::vector<Vec3d> spread = small;
  for (auto& p : spread) p = Vec3d{0.5 + (p.x - 0.5) * 1.3, 0.5 + (p.y - 0.5) * 2.0, 0.5};
  const Detection d2 = DetectPlanes(spread, eps, 1, RansacOptions{});
  EXPECT_TRUE(d2.planes.empty());
  EXPECT_EQ(d2.remaining.size(), 5u);
  EXPECT_EQ(FitQuad(spread, {0, 1, 2, 3, 4}, {0, 0, 1}, 0.5, eps).texels(), 9u);
  // Collinear points give no candidate at all.
  std::vector<Vec3d> line;
  for (int i = 0; i < 40; ++i) line.push_back({0.1 + i * eps, 0.3, 0.7});
  EXPECT_TRUE(DetectPlanes(line, eps, 1, RansacOptions{}).planes.empty());
}

TEST(Planes, OneTiltedPlaneIsOneQuadHoldingEveryPoint) {
  const double eps = 1.0 / 64;
  const Vec3d n = core::Normalized({1, 2, 3});
  const Vec3d a = core::Normalized(core::Cross(n, {0, 0, 1})), b = core::Cross(n, a);
  const Vec3d c{0.5, 0.5, 0.5};
  const double w = 0.5, h = 0.3;
  const PointSet raw = MakeSet(Rectangle(c, a, b, w, h, eps / 3, eps / 4, 7));
  const PointSet s = Cluster(raw, kUnit, 64);
  ASSERT_GT(s.size(), 500u);
  const Detection d = DetectPlanes(s.position, eps, 1, RansacOptions{});
  ASSERT_EQ(d.planes.size(), 1u);
  EXPECT_TRUE(d.remaining.empty());
  EXPECT_EQ(d.planes[0].inliers.size(), s.size());
  const Quad& q = d.planes[0].quad;
  EXPECT_GT(std::fabs(core::Dot(q.normal, n)), std::cos(0.2 * M_PI / 180));
  const std::array<Vec3d, 4> truth = {c - a * (w / 2) - b * (h / 2), c + a * (w / 2) - b * (h / 2),
                                      c + a * (w / 2) + b * (h / 2), c - a * (w / 2) + b * (h / 2)};
  const auto corners = q.corner();
  for (const auto& t : truth) {
    double best = 1e9;
    for (const auto& k : corners) best = std::min(best, core::Norm(k - t));
    EXPECT_LE(best, eps) << "true corner " << t.x << " " << t.y << " " << t.z;
  }
  // Whole texels of pitch eps, every inlier within eps of the quad's plane.
  EXPECT_NEAR(core::Norm(corners[1] - corners[0]), q.width * eps, 1e-12);
  EXPECT_NEAR(core::Norm(corners[3] - corners[0]), q.height * eps, 1e-12);
  for (uint32_t i : d.planes[0].inliers)
    EXPECT_LE(std::fabs(core::Dot(q.normal, s.position[i] - q.origin)), eps);
  // The texture: opaque where points landed with their colour, transparent elsewhere.
  const image::Image tex = SplatTexture(q, s, d.planes[0].inliers);
  ASSERT_EQ(tex.width, int(q.width));
  ASSERT_EQ(tex.height, int(q.height));
  size_t opaque = 0;
  for (int y = 0; y < tex.height; ++y)
    for (int x = 0; x < tex.width; ++x) {
      const uint8_t* p = tex.at(x, y);
      if (p[3] == 255) {
        ++opaque;
        EXPECT_EQ(p[0], 100);
        EXPECT_EQ(p[2], 200);
      } else {
        EXPECT_EQ(p[3], 0);
      }
    }
  EXPECT_GT(opaque, size_t(0.9 * double(q.texels())));
}

TEST(Planes, TextureGapsOfOneTexelCloseAndTheOutlineStays) {
  // 5 x 3: an opaque ring around the transparent centre (2, 1), a two-texel gap in the top row
  // and a transparent right column.
  image::Image t(5, 3);
  auto set = [&](int x, int y, uint8_t r) {
    uint8_t* p = t.at(x, y);
    p[0] = r;
    p[1] = 10;
    p[2] = 20;
    p[3] = 255;
  };
  set(0, 0, 0);  // top row: O T T O T
  set(3, 0, 30);
  for (int x = 0; x < 4; ++x) set(x, 2, uint8_t(10 * x));  // bottom row: O O O O T
  set(0, 1, 40);                                           // middle row: O O T O T
  set(1, 1, 50);
  set(3, 1, 60);
  FillTextureGaps(t, 1);
  // (2, 1): opposite neighbours (1, 1) and (3, 1) are opaque; the rounded mean of its 6 opaque
  // 8-neighbours (3, 0), (1, 1), (3, 1), (1, 2), (2, 2), (3, 2).
  const uint8_t* c = t.at(2, 1);
  EXPECT_EQ(c[3], 255);
  EXPECT_EQ(c[0], (10 + 20 + 30 + 50 + 60 + 30 + 3) / 6);
  EXPECT_EQ(c[1], 10);
  // The two-texel gap stays: (1, 0) and (2, 0) each have one opaque neighbour in the row and
  // none above (outside the texture).
  EXPECT_EQ(t.at(1, 0)[3], 0);
  EXPECT_EQ(t.at(2, 0)[3], 0);
  // The right column has opaque texels on one side only.
  for (int y = 0; y < 3; ++y) EXPECT_EQ(t.at(4, y)[3], 0) << y;
}

TEST(Planes, ASquarePatchGetsAnUnrotatedQuad) {
  // A square patch aligned with the cube: its PCA axes are undetermined, but the quad must not
  // be the rectangle of a rotated square (which would hold up to twice the texels).
  const double eps = 1.0 / 64;
  const PointSet s = Cluster(
      MakeSet(Rectangle({0.5, 0.5, 0.5}, {1, 0, 0}, {0, 1, 0}, 0.5, 0.5, eps / 3, eps / 5, 4)),
      kUnit, 64);
  const Detection d = DetectPlanes(s.position, eps, 1, RansacOptions{});
  ASSERT_EQ(d.planes.size(), 1u);
  EXPECT_LE(d.planes[0].quad.texels(), 33u * 33u);
  EXPECT_TRUE(d.remaining.empty());
}

TEST(Planes, RandomVolumePointsGiveNoQuad) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Vec3d> p(3000);
  for (auto& x : p) x = {u(rng), u(rng), u(rng)};
  const PointSet s = Cluster(MakeSet(p), kUnit, 64);
  const Detection d = DetectPlanes(s.position, 1.0 / 64, 1, RansacOptions{});
  EXPECT_TRUE(d.planes.empty());
  EXPECT_EQ(d.remaining.size(), s.size());
}

TEST(Planes, TwoPerpendicularPlanesGiveTwoQuads) {
  const double eps = 1.0 / 64;
  // Floor z = 0.3 (0.8 x 0.5) and wall x = 0.1 (0.5 x 0.6) meeting along y in [0.25, 0.75].
  std::vector<Vec3d> p =
      Rectangle({0.5, 0.5, 0.3}, {1, 0, 0}, {0, 1, 0}, 0.8, 0.5, eps / 2, eps / 5, 1);
  const std::vector<Vec3d> wall =
      Rectangle({0.1, 0.5, 0.6}, {0, 1, 0}, {0, 0, 1}, 0.5, 0.6, eps / 2, eps / 5, 2);
  p.insert(p.end(), wall.begin(), wall.end());
  const PointSet s = Cluster(MakeSet(p), kUnit, 64);
  const Detection d = DetectPlanes(s.position, eps, 1, RansacOptions{});
  ASSERT_EQ(d.planes.size(), 2u);
  EXPECT_LE(d.remaining.size(), s.size() / 100);
  const Quad& floor = d.planes[0].quad.normal.z * d.planes[0].quad.normal.z > 0.5
                          ? d.planes[0].quad
                          : d.planes[1].quad;
  const Quad& side = &floor == &d.planes[0].quad ? d.planes[1].quad : d.planes[0].quad;
  EXPECT_GT(std::fabs(floor.normal.z), std::cos(1.5 * M_PI / 180));
  EXPECT_GT(std::fabs(side.normal.x), std::cos(1.5 * M_PI / 180));
  // Each quad lies within eps of its true plane.
  for (const auto& c : floor.corner()) EXPECT_LE(std::fabs(c.z - 0.3), eps);
  for (const auto& c : side.corner()) EXPECT_LE(std::fabs(c.x - 0.1), eps);
}

TEST(Planes, PointsOnCellFacesFallIntoADeterministicCell) {
  const core::Box3d cube{{10, 10, 10}, {12, 12, 12}};  // cells of 1/32
  const double face = 10 + 3.0 / 32;                   // exactly representable
  EXPECT_EQ(CellOf({face, 10, 10}, cube, 64)[0], 3u);  // the cell above the face
  EXPECT_EQ(CellOf({std::nextafter(face, 0.0), 10, 10}, cube, 64)[0], 2u);
  EXPECT_EQ(CellOf({12, 12, 12}, cube, 64), (std::array<uint32_t, 3>{63, 63, 63}));  // max face
  EXPECT_EQ(CellOf({10, 10, 10}, cube, 64), (std::array<uint32_t, 3>{0, 0, 0}));
  EXPECT_EQ(CellOf({9, 13, 10.5}, cube, 64), (std::array<uint32_t, 3>{0, 63, 16}));  // outside
  // Two points on the same face cluster together, one just below it does not.
  PointSet in =
      MakeSet({{face, 10.5, 10.5}, {face, 10.51, 10.51}, {std::nextafter(face, 0.0), 10.5, 10.5}});
  const PointSet out = Cluster(in, cube, 64);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out.weight[0], 1u);  // cell x = 2 first (cell order)
  EXPECT_EQ(out.weight[1], 2u);
  // The 6-bit quantisation follows the same rule; x = max gives 64, clamped to 63.
  EXPECT_EQ(QuantizePoint({12, 10, face}, cube, {}).q, (std::array<uint8_t, 3>{63, 0, 3}));
}

TEST(Planes, ModelPointsOnCellFacesUseExactIntegerCells) {
  octree::Grid g;
  g.resolution = 1e-3;
  g.log2 = 10;  // root side 1024 units: root cells of 16 units, level-1 cells of 8
  const octree::NodeKey root{}, child{1, 1, 0, 1};
  EXPECT_EQ(GridCell(g, root, {48, 0, 1023}, 64), (std::array<uint32_t, 3>{3, 0, 63}));
  EXPECT_EQ(GridCell(g, root, {47, 1024, 0}, 64), (std::array<uint32_t, 3>{2, 63, 0}));  // max face
  EXPECT_EQ(GridCell(g, child, {512, 0, 520}, 64), (std::array<uint32_t, 3>{0, 0, 1}));
  // Child cells nest in the parent's: parent cell = (child cell + octant offset) / 2.
  for (int64_t x = 512; x < 1024; x += 7)
    for (int64_t z = 512; z < 1024; z += 5) {
      const auto c = GridCell(g, child, {x, 3, z}, 64), p = GridCell(g, root, {x, 3, z}, 64);
      EXPECT_EQ(p[0], (c[0] + 64) / 2);
      EXPECT_EQ(p[1], c[1] / 2);
      EXPECT_EQ(p[2], (c[2] + 64) / 2);
    }
}

TEST(Planes, ClusteringBottomUpEqualsClusteringTheRawPoints) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  PointSet raw;
  for (int i = 0; i < 20000; ++i) raw.Add({u(rng), u(rng), u(rng)}, {u(rng) * 255, 0, 0}, 1);
  const PointSet direct = Cluster(raw, kUnit, 64);
  // Children octants clustered first, their clusters clustered by the parent.
  PointSet merged;
  for (int o = 0; o < 8; ++o) {
    const Vec3d mn{double(o & 1) / 2, double((o >> 1) & 1) / 2, double((o >> 2) & 1) / 2};
    const core::Box3d child{mn, mn + Vec3d{0.5, 0.5, 0.5}};
    PointSet part;
    for (size_t i = 0; i < raw.size(); ++i) {
      const auto& p = raw.position[i];
      if (p.x >= child.min.x && p.x < child.max.x && p.y >= child.min.y && p.y < child.max.y &&
          p.z >= child.min.z && p.z < child.max.z)
        part.Add(p, raw.color[i], 1);
    }
    merged.Append(Cluster(part, child, 64));
  }
  const PointSet up = Cluster(merged, kUnit, 64);
  ASSERT_EQ(up.size(), direct.size());
  for (size_t i = 0; i < up.size(); ++i) {
    EXPECT_EQ(up.weight[i], direct.weight[i]);
    EXPECT_LT(core::Norm(up.position[i] - direct.position[i]), 1e-12);
    EXPECT_NEAR(up.color[i].x, direct.color[i].x, 1e-9);
  }
}

TEST(Planes, BitCountsAreExactly42And448) {
  EXPECT_EQ(kPointBits, 42);
  EXPECT_EQ(kQuadBits, 448);
  for (uint64_t n : {0u, 1u, 3u, 4u, 100u, 1001u}) {
    std::vector<RemainingPoint> pts(n);
    BitWriter w;
    for (size_t i = 0; i < n; ++i) {
      for (uint8_t q : pts[i].q) w.Put(q, kAxisBits);
      for (int c = 0; c < 3; ++c) w.Put(0, kChannelBits);
    }
    EXPECT_EQ(w.bits(), 42 * n);
    EXPECT_EQ(EncodePoints(pts).size(), (42 * n + 7) / 8) << n;
    EXPECT_EQ(PointStreamBytes(n), (42 * n + 7) / 8);
  }
  BitWriter w;
  EncodeQuad(QuadRecord{}, w);
  EXPECT_EQ(w.bits(), 448u);
  EncodeQuad(QuadRecord{}, w);
  EXPECT_EQ(w.bytes().size(), 2 * kQuadBytes);
  EXPECT_EQ(kQuadBytes, 56u);
}

TEST(Planes, EncodeDecodeRoundTripWithinHalfEps) {
  const core::Box3d cube{{-3.5, 100.25, 7}, {-1.5, 102.25, 9}};  // side 2, eps = 2 / 64
  const double eps = 2.0 / 64;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 2);
  std::vector<RemainingPoint> pts;
  std::vector<Vec3d> world;
  for (int i = 0; i < 777; ++i) {
    const Vec3d p = cube.min + Vec3d{u(rng), u(rng), u(rng)};
    world.push_back(p);
    pts.push_back(QuantizePoint(p, cube, {uint8_t(i), uint8_t(255 - i % 256), uint8_t(i * 7)}));
  }
  world.push_back(cube.max);  // the max corner
  pts.push_back(QuantizePoint(cube.max, cube, {1, 2, 3}));
  const auto bytes = EncodePoints(pts);
  std::vector<RemainingPoint> back;
  ASSERT_TRUE(DecodePoints(bytes.data(), bytes.size(), pts.size(), &back));
  ASSERT_EQ(back, pts);
  for (size_t i = 0; i < pts.size(); ++i) {
    const Vec3d d = DequantizePoint(back[i], cube) - world[i];
    for (int a = 0; a < 3; ++a) EXPECT_LE(std::fabs(d[a]), eps / 2 + 1e-12) << i;
  }
  EXPECT_FALSE(DecodePoints(bytes.data(), bytes.size() - 1, pts.size(), &back));
  // Quads: floats and texel coordinates come back bit for bit.
  QuadRecord q;
  q.corner = {core::Vec3f{0.1f, -2.5f, 3e-7f}, core::Vec3f{1, 2, 3}, core::Vec3f{-0.f, 1e30f, 5},
              core::Vec3f{7, 8, 9}};
  q.tex_min = {0, 65534};
  q.tex_max = {65535, 65535};
  BitWriter w;
  EncodeQuad(q, w);
  EncodeQuad(QuadRecord{}, w);
  BitReader r(w.bytes().data(), w.bytes().size());
  QuadRecord q1, q2, q3;
  ASSERT_TRUE(DecodeQuad(r, &q1));
  ASSERT_TRUE(DecodeQuad(r, &q2));
  EXPECT_EQ(q1, q);
  EXPECT_EQ(q2, QuadRecord{});
  EXPECT_FALSE(DecodeQuad(r, &q3));
}

TEST(Planes, ShelfPackingKeepsGuttersAndNeverOverlaps) {
  // Rectangles 4x5, 4x3, 4x3, 4x2 into width 8: rows of height 5 and 3.
  const std::vector<Size2> r = {{4, 3}, {4, 5}, {4, 2}, {4, 3}};
  const Packing p = ShelfPack(r, 8, 0);
  EXPECT_EQ(p.height, 8u);
  EXPECT_EQ(p.at[1].y, 0u);  // the tallest first
  EXPECT_EQ(p.at[0].y, 0u);
  EXPECT_EQ(p.at[3].y, 5u);
  EXPECT_EQ(p.at[2].y, 5u);
  std::mt19937_64 rng(9);
  std::uniform_int_distribution<uint32_t> d(1, 40);
  for (uint32_t gutter : {0u, 1u, 2u}) {
    std::vector<Size2> rects(300);
    for (auto& x : rects) x = {d(rng), d(rng)};
    const uint32_t width = AtlasWidth(rects, gutter);
    const Packing k = ShelfPack(rects, width, gutter);
    for (size_t i = 0; i < rects.size(); ++i) {
      EXPECT_LE(k.at[i].x + rects[i].w, width);
      EXPECT_LE(k.at[i].y + rects[i].h, k.height);
      for (size_t j = i + 1; j < rects.size(); ++j) {
        // Grown by the gutter on one side, two rectangles still do not overlap.
        const bool apart = k.at[i].x + rects[i].w + gutter <= k.at[j].x ||
                           k.at[j].x + rects[j].w + gutter <= k.at[i].x ||
                           k.at[i].y + rects[i].h + gutter <= k.at[j].y ||
                           k.at[j].y + rects[j].h + gutter <= k.at[i].y;
        EXPECT_TRUE(apart) << "rectangles " << i << " and " << j << " gutter " << gutter;
      }
    }
  }
}

Layer SampleLayer() {
  Layer l;
  l.header.model_generation = 4;
  l.header.generation = 2;
  l.header.seed = 99;
  l.header.candidates = 346;
  LayerNode a;
  a.key = {0, 0, 0, 0};
  a.cube = {{1, 2, 3}, {5, 6, 7}};
  LayerNode b;
  b.key = {1, 1, 0, 1};
  b.cube = {{3, 2, 5}, {5, 4, 7}};
  std::vector<QuadRecord> quads(2);
  quads[0].corner[1] = {1, 0, 0};
  quads[0].tex_min = {0, 0};
  quads[0].tex_max = {3, 2};
  quads[1].tex_min = {4, 0};
  quads[1].tex_max = {5, 5};
  std::vector<RemainingPoint> pts(5);
  for (size_t i = 0; i < pts.size(); ++i) pts[i] = {{uint8_t(i), 63, 1}, {9, uint8_t(i), 200}};
  BitWriter w;
  for (const auto& q : quads) EncodeQuad(q, w);
  b.quad_offset = 0;
  b.point_offset = w.bytes().size();
  l.data = w.bytes();
  const auto pb = EncodePoints(pts);
  l.data.insert(l.data.end(), pb.begin(), pb.end());
  b.simplified = 40;
  b.quads = 2;
  b.remaining = 5;
  b.texels = 3 * 2 + 1 * 5;
  b.atlas = 0;
  a.simplified = 10;
  a.quad_offset = a.point_offset = l.data.size();
  l.nodes = {a, b};
  l.atlases.push_back({{0, 0, 0, 0}, 6, 5, 123, 0xdeadbeef});
  return l;
}

TEST(Planes, LayerRoundTrip) {
  const Layer l = SampleLayer();
  const auto bytes = EncodeLayer(l);
  EXPECT_EQ(bytes.size(),
            kLayerHeaderBytes + 2 * kLayerNodeBytes + kLayerAtlasBytes + l.data.size());
  auto r = ParseLayer(bytes.data(), bytes.size(), "x/hybrid.bin");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->header.generation, 2u);
  EXPECT_EQ(r->header.model_generation, 4u);
  EXPECT_EQ(r->header.candidates, 346u);
  EXPECT_EQ(r->header.res, 64u);
  ASSERT_EQ(r->nodes.size(), 2u);
  EXPECT_EQ(r->nodes[1].key, (octree::NodeKey{1, 1, 0, 1}));
  EXPECT_EQ(r->nodes[1].cube, l.nodes[1].cube);
  EXPECT_EQ(r->nodes[0].simplified, 10u);
  EXPECT_EQ(r->nodes[0].atlas, kNoAtlas);
  EXPECT_EQ(r->data, l.data);
  ASSERT_EQ(r->atlases.size(), 1u);
  EXPECT_EQ(r->atlases[0].png_crc, 0xdeadbeefu);
  auto q = r->Quads(1, "x");
  ASSERT_TRUE(q.ok()) << q.error().message;
  ASSERT_EQ(q->size(), 2u);
  EXPECT_EQ((*q)[0].tex_max[0], 3);
  auto p = r->Points(1, "x");
  ASSERT_TRUE(p.ok());
  ASSERT_EQ(p->size(), 5u);
  EXPECT_EQ((*p)[4].color.g, 4);
  EXPECT_EQ(EncodeLayer(*r), bytes);
  // Through the file, written crash-safe.
  TempDir dir;
  ASSERT_TRUE(WriteLayerFile(dir.path(), l).ok());
  EXPECT_FALSE(fs::exists(dir.path() + "/hybrid.bin.tmp"));
  auto f = ReadLayer(dir.path());
  ASSERT_TRUE(f.ok()) << f.error().message;
  EXPECT_EQ(EncodeLayer(*f), bytes);
}

TEST(Planes, TruncatedOrCorruptLayerIsAnErrorNamingTheFile) {
  TempDir dir;
  const auto bytes = EncodeLayer(SampleLayer());
  const std::string path = dir.path() + "/hybrid.bin";
  auto write = [&](const std::vector<uint8_t>& b) {
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
  };
  auto expect_error = [&](const char* what) {
    auto r = ReadLayer(dir.path());
    ASSERT_FALSE(r.ok()) << what;
    EXPECT_NE(r.error().message.find(path), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find(what), std::string::npos) << r.error().message;
    EXPECT_EQ(r.error().message.find('\n'), std::string::npos);
  };
  for (size_t cut : {size_t(0), size_t(50), kLayerHeaderBytes, bytes.size() - 1}) {
    write(std::vector<uint8_t>(bytes.begin(), bytes.begin() + std::ptrdiff_t(cut)));
    expect_error("truncated");
  }
  std::vector<uint8_t> b = bytes;
  b.push_back(0);
  write(b);
  expect_error("after the announced end");
  b = bytes;
  b[b.size() - 3] ^= 0x10;  // in the data section
  write(b);
  expect_error("checksum");
  b = bytes;
  b[kLayerHeaderBytes + 5] ^= 1;  // in a node record
  write(b);
  expect_error("checksum");
  b = bytes;
  b[20] ^= 1;  // header field
  write(b);
  expect_error("header checksum");
  b = bytes;
  b[0] = 'X';
  write(b);
  expect_error("bad magic");
  fs::remove(path);
  expect_error("cannot open");
}

// A model of a coloured wall and floor plus scattered clutter, built with oct-gen's builder.
io::PointChunk Scene() {
  io::PointChunk c;
  c.attributes = io::kColor;
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(0, 1);
  auto add = [&](Vec3d p, uint16_t r, uint16_t g) {
    c.position.push_back(p);
    c.color.push_back({r, g, 0});
  };
  for (int i = 0; i < 60000; ++i) {
    const double s = u(rng) * 4, t = u(rng) * 3;
    const bool check = (int(s * 2) + int(t * 2)) % 2 == 0;
    add({s, 0.02, t}, check ? 65535 : 0, 30000);  // wall y = 0.02
    add({s, t, 0.01}, 20000, check ? 65535 : 0);  // floor z = 0.01
  }
  for (int i = 0; i < 3000; ++i) add({u(rng) * 4, u(rng) * 3, u(rng) * 3}, 1000, 1000);
  return c;
}

TEST(Planes, WholeModelRunWritesAReadableLayer) {
  TempDir dir;
  const std::string model = dir.path() + "/model";
  octree::BuildOptions bo;
  bo.capacity = 5000;
  bo.threads = 1;
  bo.memory = 64ull << 20;
  std::vector<octree::InputSpec> in = {octree::ChunkInput("scene", Scene())};
  auto built = octree::BuildModel(in, model, bo);
  ASSERT_TRUE(built.ok()) << built.error().message;
  HybridOptions ho;
  auto s = BuildHybrid(model, ho);
  ASSERT_TRUE(s.ok()) << s.error().message;
  auto m = octree::Model::Open(model);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(s->input_points, m->metadata().total_points);
  EXPECT_EQ(s->nodes, m->nodes().size());
  const std::string ldir = model + "/hybrid";
  auto l = ReadLayer(ldir);
  ASSERT_TRUE(l.ok()) << l.error().message;
  EXPECT_EQ(l->header.generation, 1u);
  EXPECT_EQ(l->header.model_generation, m->metadata().generation);
  ASSERT_EQ(l->nodes.size(), m->nodes().size());
  const octree::Grid grid = octree::Grid::Of(m->metadata());
  uint64_t quads = 0;
  for (size_t i = 0; i < l->nodes.size(); ++i) {
    const auto& n = l->nodes[i];
    const auto& mn = m->nodes()[i];
    EXPECT_EQ(n.key, mn.key);
    EXPECT_EQ(n.cube.min, mn.box.min);
    EXPECT_NEAR(n.cube.max.x - n.cube.min.x, mn.box.max.x - mn.box.min.x, 1e-12);
    // The node's input is every point in its cell: clustering all of its subtree's raw points
    // gives its simplified count.
    PointSet raw;
    std::vector<std::array<uint32_t, 3>> cells;
    std::vector<size_t> stack = {i};
    while (!stack.empty()) {
      const size_t k = stack.back();
      stack.pop_back();
      auto c = m->ReadNodeExact(k);
      ASSERT_TRUE(c.ok());
      for (const auto& p : c->position) {
        raw.Add(p, {}, 1);
        cells.push_back(GridCell(grid, mn.key, grid.Quantize(p), 64));
      }
      for (int32_t ch : m->nodes()[k].children)
        if (ch >= 0) stack.push_back(size_t(ch));
    }
    EXPECT_EQ(n.simplified, ClusterCells(raw, cells, 64).size()) << octree::ToString(mn.key);
    EXPECT_LE(n.remaining, n.simplified);
    auto q = l->Quads(i, ldir);
    ASSERT_TRUE(q.ok()) << q.error().message;
    auto p = l->Points(i, ldir);
    ASSERT_TRUE(p.ok()) << p.error().message;
    quads += q->size();
    // Corners are node-local. The inliers lie in the cube, within sqrt(3)/2 side of its centre;
    // a rectangle bounding them on any axes has its corners within sqrt(2) times that (plus the
    // growth to whole texels).
    const double side = mn.box.max.x - mn.box.min.x;
    const Vec3d centre{side / 2, side / 2, side / 2};
    for (const auto& qr : *q)
      for (const auto& c : qr.corner)
        EXPECT_LE(core::Norm(Vec3d{c.x, c.y, c.z} - centre), side * std::sqrt(6.0) / 2 + side / 32);
  }
  EXPECT_GT(quads, 0u);
  uint64_t sum_quads = 0;
  for (const auto& lv : s->levels) sum_quads += lv.quads;
  EXPECT_EQ(sum_quads, quads);
  // The root sees the wall and the floor as two large planes.
  EXPECT_GE(l->nodes[0].quads, 2u);
  ASSERT_EQ(l->atlases.size(), s->atlases);
  for (size_t a = 0; a < l->atlases.size(); ++a) {
    ASSERT_TRUE(VerifyAtlasFile(ldir, *l, a).ok());
    auto img = image::ReadImage(ldir + "/" + l->AtlasFile(a));
    ASSERT_TRUE(img.ok()) << img.error().message;
    EXPECT_EQ(uint32_t(img->width), l->atlases[a].width);
    EXPECT_EQ(uint32_t(img->height), l->atlases[a].height);
  }
  // A second run is a new generation and removes the first one's atlases.
  auto s2 = BuildHybrid(model, ho);
  ASSERT_TRUE(s2.ok()) << s2.error().message;
  EXPECT_EQ(s2->generation, 2u);
  for (const auto& e : fs::directory_iterator(ldir))
    EXPECT_NE(e.path().filename().string().rfind("atlas-1-", 0), 0u) << e.path();
  auto l2 = ReadLayer(ldir);
  ASSERT_TRUE(l2.ok());
  EXPECT_EQ(l2->data, l->data);  // deterministic
  EXPECT_TRUE(CheckLayerMatchesModel(*l2, *m, ldir).ok());
  // After oct-add the layer is stale.
  io::PointChunk more = Scene();
  for (auto& p : more.position) p.x += 0.5;
  std::vector<octree::InputSpec> in2 = {octree::ChunkInput("more", more)};
  ASSERT_TRUE(octree::AddToModel(model, in2, bo).ok());
  auto m2 = octree::Model::Open(model);
  ASSERT_TRUE(m2.ok());
  const auto stale = CheckLayerMatchesModel(*l2, *m2, ldir + "/hybrid.bin");
  ASSERT_FALSE(stale.ok());
  EXPECT_NE(stale.error().message.find("model generation"), std::string::npos)
      << stale.error().message;
  // A corrupt atlas is found.
  {
    std::fstream f(ldir + "/" + l2->AtlasFile(0), std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(40);
    const char c = char(f.get() ^ 0x55);
    f.seekp(40);
    f.put(c);
  }
  auto bad = VerifyAtlasFile(ldir, *l2, 0);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find(l2->AtlasFile(0)), std::string::npos);
}

}  // namespace
}  // namespace pw::planes
