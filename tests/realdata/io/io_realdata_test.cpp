// Readers on the real files of ../shared/data (skipped when the folder is absent).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "io/reader.h"

namespace pw::io {
namespace {

std::string DataDir() { return std::string(PW_SOURCE_DIR) + "/../shared/data"; }

std::string Need(const std::string& rel) {
  std::string p = DataDir() + "/" + rel;
  return std::filesystem::exists(p) ? p : "";
}

#define NEED(var, rel)         \
  std::string var = Need(rel); \
  if (var.empty()) GTEST_SKIP() << "../shared/data/" << rel << " is absent";

struct Stats {
  uint64_t points = 0, skipped = 0;
  core::Box3d bounds;
  uint32_t attributes = 0;
  ScanInfo info;
};

core::Result<Stats> Scan(const std::string& path) {
  PW_TRY_ASSIGN(auto r, OpenPointReader(path));
  Stats s;
  s.info = r->info();
  s.attributes = r->info().attributes;
  PointChunk c;
  while (true) {
    PW_TRY_ASSIGN(size_t n, r->Read(c, 10000));
    if (n == 0) break;
    for (const auto& p : c.position) s.bounds.extend(p);
    s.points += n;
  }
  s.skipped = r->skipped();
  return s;
}

TEST(RealData, BunnyPly) {
  NEED(path, "bunny-scans/bun000.ply");
  auto s = Scan(path);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->points, 40256u);  // "element vertex 40256"; the range_grid element follows
  EXPECT_EQ(s->info.format_version, "ascii 1.0");
  EXPECT_EQ(s->attributes, 0u);
  // The bunny scan is about 15 cm across.
  EXPECT_GT(s->bounds.max_extent(), 0.1);
  EXPECT_LT(s->bounds.max_extent(), 0.3);
}

TEST(RealData, PumpDerivedPly) {
  NEED(path, "pump-e57/pumpA.derived.ply");
  auto s = Scan(path);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->points, 155201u);
  EXPECT_EQ(s->attributes, kIntensity | kColor | kRowCol);
}

// The computed bounds must equal the header's (LAS writers store the exact extremes) up to
// the coordinate resolution.
void ExpectBoundsMatchHeader(const Stats& s, double tol) {
  ASSERT_FALSE(s.info.declared_bounds.empty());
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(s.bounds.min[a], s.info.declared_bounds.min[a], tol) << a;
    EXPECT_NEAR(s.bounds.max[a], s.info.declared_bounds.max[a], tol) << a;
  }
}

TEST(RealData, AutzenLas) {
  NEED(path, "autzen-las/autzen_trim.las");
  auto s = Scan(path);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->info.format_version, "1.2");
  EXPECT_EQ(s->points, 110000u);
  EXPECT_EQ(s->info.declared_points, 110000u);
  EXPECT_EQ(s->attributes, kIntensity | kColor);
  ExpectBoundsMatchHeader(*s, 0.01);
}

TEST(RealData, LasWithColor) {
  NEED(path, "autzen-las/1.2-with-color.las");
  auto c = ReadAll(path);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->size(), 1065u);
  ASSERT_TRUE(c->has(kColor));
  size_t coloured = 0;
  for (const auto& k : c->color) coloured += (k.r | k.g | k.b) != 0;
  EXPECT_GT(coloured, 1000u);
  auto s = Scan(path);
  ASSERT_TRUE(s.ok());
  ExpectBoundsMatchHeader(*s, 0.01);
}

// PDAL's PTX sample holds the points of 1.2-with-color.las in the same order (one 15 x 71 scan,
// identity transform): the same positions, its colours are the LAS file's (8-bit values), its
// intensities the LAS values / 4096 (as PDAL wrote them, 6 decimals).
TEST(RealData, PtxMatchesItsLasTwin) {
  NEED(ptx, "autzen-las/1.2-with-color.ptx");
  NEED(las, "autzen-las/1.2-with-color.las");
  auto a = ReadAll(ptx);
  ASSERT_TRUE(a.ok()) << a.error().message;
  auto b = ReadAll(las);
  ASSERT_TRUE(b.ok()) << b.error().message;
  ASSERT_EQ(a->size(), 1065u);
  ASSERT_EQ(b->size(), 1065u);
  ASSERT_TRUE(a->has(kIntensity) && a->has(kColor) && a->has(kRowCol));
  for (size_t i = 0; i < a->size(); ++i) {
    EXPECT_NEAR(a->position[i].x, b->position[i].x, 1e-6) << i;
    EXPECT_NEAR(a->position[i].y, b->position[i].y, 1e-6) << i;
    EXPECT_NEAR(a->position[i].z, b->position[i].z, 1e-6) << i;
    EXPECT_EQ(a->color[i].r / 257, b->color[i].r) << i;
    EXPECT_EQ(a->color[i].g / 257, b->color[i].g) << i;
    EXPECT_EQ(a->color[i].b / 257, b->color[i].b) << i;
    const double raw = std::round(double(b->intensity[i]) * 65535.0);
    EXPECT_NEAR(a->intensity[i], raw / 4096.0, 1e-6) << i;
    EXPECT_EQ(a->row[i], int(i % 71)) << i;
    EXPECT_EQ(a->col[i], int(i / 71)) << i;
  }
}

TEST(RealData, PclBun0) {
  NEED(path, "pcl/bun0.pcd");
  auto s = Scan(path);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->points, 397u);
  EXPECT_EQ(s->skipped, 0u);
  EXPECT_EQ(s->attributes, kNormal);
}

TEST(RealData, PclSacPlaneWithNormals) {
  NEED(path, "pcl/sac_plane_test.pcd");
  auto c = ReadAll(path);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->size(), 3283u);
  ASSERT_TRUE(c->has(kNormal));
  // 15 points have "nan" normals (their positions are valid, so they are kept).
  int nan_normals = 0;
  for (const auto& n : c->normal) {
    double len = std::sqrt(n.x * n.x + n.y * n.y + n.z * n.z);
    if (std::isnan(len)) {
      ++nan_normals;
      continue;
    }
    ASSERT_NEAR(len, 1.0, 1e-3);
  }
  EXPECT_EQ(nan_normals, 15);
}

// Organized 640x480 Kinect clouds, LZF-compressed, with NaN where there was no depth: every
// point is either returned or counted as skipped.
void CheckOrganized(const std::string& path) {
  auto r = OpenPointReader(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)->info().declared_points, 640u * 480u);
  EXPECT_EQ((*r)->info().attributes, kColor | kRowCol);
  PointChunk c;
  uint64_t valid = 0;
  int32_t max_row = 0, max_col = 0;
  while (true) {
    auto n = (*r)->Read(c, 50000);
    ASSERT_TRUE(n.ok()) << n.error().message;
    if (*n == 0) break;
    valid += *n;
    for (size_t i = 0; i < c.size(); ++i) {
      ASSERT_TRUE(core::IsFinite(c.position[i]));
      max_row = std::max(max_row, c.row[i]);
      max_col = std::max(max_col, c.col[i]);
    }
  }
  EXPECT_GT(valid, 100000u);
  EXPECT_GT((*r)->skipped(), 0u);
  EXPECT_EQ(valid + (*r)->skipped(), 640u * 480u);
  EXPECT_LE(max_row, 479);
  EXPECT_LE(max_col, 639);
  EXPECT_GT(max_row, 400);
}

TEST(RealData, PclTableSceneOrganized) {
  NEED(path, "pcl/table_scene_mug_stereo_textured.pcd");
  CheckOrganized(path);
}

TEST(RealData, PclOffice1Organized) {
  NEED(path, "pcl/office1.pcd");  // packed float rgb rather than uint rgba
  CheckOrganized(path);
}

TEST(RealData, KinectFrames) {
  NEED(dir, "kinect-rgbd/pcd");
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".pcd") continue;
    SCOPED_TRACE(e.path().string());
    CheckOrganized(e.path().string());
    ++n;
  }
  EXPECT_EQ(n, 3);
}

TEST(RealData, PclMilkColor) {
  NEED(path, "pcl/milk_color.pcd");
  auto c = ReadAll(path);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->size(), 13704u);
  size_t coloured = 0;
  for (const auto& k : c->color) coloured += (k.r | k.g | k.b) != 0;
  EXPECT_GT(coloured, 13000u);
}

TEST(RealData, LeicaPts) {
  NEED(path, "autzen-las/test.pts");
  auto c = ReadAll(path);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->size(), 19u);  // the count line says 19
  EXPECT_EQ(c->attributes, kIntensity | kColor);
  // First point: 3.980972 -2.006119 -0.010086 -1035 97 59 38
  EXPECT_EQ(c->position[0], (core::Vec3d{3.980972, -2.006119, -0.010086}));
  EXPECT_FLOAT_EQ(c->intensity[0], static_cast<float>((-1035 + 2048) / 4095.0));
  EXPECT_EQ(c->color[0], (Rgb16{97 * 257, 59 * 257, 38 * 257}));
}

}  // namespace
}  // namespace pw::io
