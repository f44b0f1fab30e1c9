// ../shared/data/pump-e57: the E57 reader must agree point for point with pumpA.derived.ply.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <string>

#include "io/e57_reader.h"
#include "io/reader.h"

namespace pw::io {
namespace {

const std::string kDir = std::string(PW_SOURCE_DIR) + "/../shared/data/pump-e57/";
const std::string kE57 = kDir + "pumpAVisualReferenceImage.e57";
const std::string kPly = kDir + "pumpA.derived.ply";

bool Exists(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0;
}

TEST(E57Pump, HeaderAndScanDescription) {
  if (!Exists(kE57)) GTEST_SKIP() << "real data not present: " << kE57;
  auto r = OpenE57Reader(kE57);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const ScanInfo& info = (*r)->info();
  EXPECT_EQ(info.format, "e57");
  EXPECT_EQ(info.format_version, "1.0");
  EXPECT_EQ(info.declared_points, 155201u);
  EXPECT_EQ(info.attributes, uint32_t(kIntensity | kColor | kRowCol | kScanIndex));
  ASSERT_EQ(info.scans.size(), 1u);
  EXPECT_EQ(info.scans[0].name, "pumpA");
  EXPECT_EQ(info.scans[0].pose.qw, 1.0);  // the file has no pose
  // cartesianBounds of the XML section.
  EXPECT_DOUBLE_EQ(info.declared_bounds.min.x, -2.9037639999999998);
  EXPECT_DOUBLE_EQ(info.declared_bounds.max.x, 1.7216039999999999);
  EXPECT_DOUBLE_EQ(info.declared_bounds.min.y, -5.3011029999999995);
  EXPECT_DOUBLE_EQ(info.declared_bounds.max.y, -7.9264699999999999e-001);
  EXPECT_DOUBLE_EQ(info.declared_bounds.min.z, -1.899705);
  EXPECT_DOUBLE_EQ(info.declared_bounds.max.z, 1.8430029999999999);
}

TEST(E57Pump, AgreesPointForPointWithTheDerivedPly) {
  if (!Exists(kE57) || !Exists(kPly)) GTEST_SKIP() << "real data not present in " << kDir;
  auto t0 = std::chrono::steady_clock::now();
  auto reader = OpenE57Reader(kE57);
  ASSERT_TRUE(reader.ok()) << reader.error().message;
  PointChunk e57, part;
  e57.attributes = (*reader)->info().attributes;
  for (;;) {
    auto n = (*reader)->Read(part, 10000);
    ASSERT_TRUE(n.ok()) << n.error().message;
    if (*n == 0) break;
    for (size_t i = 0; i < part.size(); ++i) e57.append_from(part, i);
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("pump E57: %zu points in %.3f s (%.1f M points/s)\n", e57.size(), secs,
              double(e57.size()) / secs * 1e-6);
  EXPECT_EQ((*reader)->skipped(), 0u);
  auto ply = ReadAll(kPly);
  ASSERT_TRUE(ply.ok()) << ply.error().message;
  ASSERT_EQ(e57.size(), 155201u);
  ASSERT_EQ(ply->size(), 155201u);
  ASSERT_TRUE(ply->has(kIntensity | kColor | kRowCol));
  const core::Box3d declared = (*reader)->info().declared_bounds;
  size_t bad_pos = 0, bad_int = 0, bad_col = 0, bad_rc = 0;
  double worst = 0;
  for (size_t i = 0; i < e57.size(); ++i) {
    const double d = core::Norm(e57.position[i] - ply->position[i]);
    worst = std::max(worst, d);
    bad_pos += d > 1e-6;
    bad_int += e57.intensity[i] != ply->intensity[i];
    bad_col += !(e57.color[i] == ply->color[i]);
    bad_rc += e57.row[i] != ply->row[i] || e57.col[i] != ply->col[i];
    EXPECT_EQ(e57.scan[i], 0);
    if (bad_pos + bad_int + bad_col + bad_rc == 1 &&
        (d > 1e-6 || e57.intensity[i] != ply->intensity[i] || !(e57.color[i] == ply->color[i])))
      ADD_FAILURE() << "first difference at point " << i;
  }
  std::printf("pump E57 vs PLY: largest position difference %.3g m\n", worst);
  EXPECT_EQ(bad_pos, 0u);
  EXPECT_EQ(bad_int, 0u);
  EXPECT_EQ(bad_col, 0u);
  EXPECT_EQ(bad_rc, 0u);
  // Every point lies inside the declared bounds, which the file states one quantum (1e-6 m)
  // wider than the points on some faces.
  core::Box3d got;
  for (const auto& p : e57.position) got.extend(p);
  for (int k = 0; k < 3; ++k) {
    EXPECT_GE(got.min[k], declared.min[k]);
    EXPECT_LE(got.max[k], declared.max[k]);
    EXPECT_NEAR(got.min[k], declared.min[k], 1.5e-6);
    EXPECT_NEAR(got.max[k], declared.max[k], 1.5e-6);
  }
  // Grid indices: 1074 x 345 (indexBounds of the file).
  int32_t max_row = 0, max_col = 0;
  for (size_t i = 0; i < e57.size(); ++i) {
    max_row = std::max(max_row, e57.row[i]);
    max_col = std::max(max_col, e57.col[i]);
  }
  EXPECT_EQ(max_row, 1073);
  EXPECT_EQ(max_col, 344);
}

}  // namespace
}  // namespace pw::io
