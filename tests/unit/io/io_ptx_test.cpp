// PTX reader (docs/formats/ptx.md): per-scan transforms applied (row-vector 4x4 matrices), grid
// rows and columns, no-return points skipped, several scans, and one-line errors naming the
// file and line for every kind of bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "io/reader.h"
#include "io_test_util.h"

namespace pw::io {
namespace {

using test::ExpectError;
using test::TempDir;

const char* kIdentity = "1 0 0 0\n0 1 0 0\n0 0 1 0\n";
const char* kAxes = "0 0 0\n1 0 0\n0 1 0\n0 0 1\n";

std::string Header(int cols, int rows, const std::string& matrix) {
  return std::to_string(cols) + "\n" + std::to_string(rows) + "\n" + kAxes + matrix;
}

TEST(Ptx, TransformsGridAndNoReturnPoints) {
  TempDir dir;
  // Scan 0: 2 columns x 2 rows (column by column), identity, one no-return point. Scan 1: a
  // quarter turn about z (local x -> world y) and a translation.
  std::string s = Header(2, 2, std::string(kIdentity) + "0 0 0 1\n") +
                  "1 2 3 0.5\n0 0 0 0.5\n4 5 6 0.25\n7 8 9 1\n" +
                  Header(1, 2, "0 1 0 0\n-1 0 0 0\n0 0 1 0\n10 20 30 1\n") +
                  "1 0 0 0.1\n0 2 0 0.9\n";
  const std::string path = dir.File("a.ptx");
  test::WriteBytes(path, s);
  auto r = OpenPointReader(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)->info().format, "ptx");
  EXPECT_EQ((*r)->info().attributes, uint32_t{kIntensity | kRowCol});
  EXPECT_EQ((*r)->info().declared_points, 4u);
  PointChunk all, c;
  all.attributes = (*r)->info().attributes;
  while (true) {
    auto n = (*r)->Read(c, 2);
    ASSERT_TRUE(n.ok()) << n.error().message;
    if (*n == 0) break;
    for (size_t i = 0; i < c.size(); ++i) all.append_from(c, i);
  }
  ASSERT_EQ(all.size(), 5u);
  EXPECT_EQ((*r)->skipped(), 1u);
  const core::Vec3d want[5] = {{1, 2, 3}, {4, 5, 6}, {7, 8, 9}, {10, 21, 30}, {8, 20, 30}};
  const int row[5] = {0, 0, 1, 0, 1}, col[5] = {0, 1, 1, 0, 0};
  const float inten[5] = {0.5f, 0.25f, 1.f, 0.1f, 0.9f};
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_NEAR(all.position[i].x, want[i].x, 1e-12) << i;
    EXPECT_NEAR(all.position[i].y, want[i].y, 1e-12) << i;
    EXPECT_NEAR(all.position[i].z, want[i].z, 1e-12) << i;
    EXPECT_EQ(all.row[i], row[i]) << i;
    EXPECT_EQ(all.col[i], col[i]) << i;
    EXPECT_FLOAT_EQ(all.intensity[i], inten[i]) << i;
  }
  const auto& scans = (*r)->info().scans;
  ASSERT_EQ(scans.size(), 2u);
  EXPECT_EQ(scans[1].points, 2u);
  // The quarter turn about z as a quaternion: (cos 45, 0, 0, sin 45).
  EXPECT_NEAR(scans[1].pose.qw, std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(scans[1].pose.qz, std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(scans[1].pose.t.x, 10, 1e-12);
  EXPECT_NEAR(scans[1].pose.t.y, 20, 1e-12);
}

TEST(Ptx, ColourColumns) {
  TempDir dir;
  const std::string path = dir.File("c.ptx");
  test::WriteBytes(path,
                   Header(1, 1, std::string(kIdentity) + "0 0 0 1\n") + "1 1 1 0.5 255 0 7\n");
  auto c = ReadAll(path);
  ASSERT_TRUE(c.ok()) << c.error().message;
  ASSERT_EQ(c->size(), 1u);
  EXPECT_EQ(c->attributes, uint32_t{kIntensity | kColor | kRowCol});
  EXPECT_EQ(c->color[0].r, 65535);
  EXPECT_EQ(c->color[0].g, 0);
  EXPECT_EQ(c->color[0].b, 7 * 257);
}

TEST(Ptx, BadInputIsAOneLineErrorNamingFileAndLine) {
  TempDir dir;
  const std::string ok_head = Header(1, 2, std::string(kIdentity) + "0 0 0 1\n");
  struct Case {
    std::string text;
    std::initializer_list<const char*> parts;
  };
  const Case cases[] = {
      {"", {"empty"}},
      {"\n\n", {"empty PTX file"}},
      {"x\n2\n", {"line 1", "columns"}},
      {"0\n2\n", {"line 1", "columns"}},
      {"1\n-2\n", {"line 2", "rows"}},
      {"1\n2\n0 0\n", {"line 3", "scanner position", "2 numbers"}},
      {"1\n2\n0 0 0\n1 0 0\n", {"scanner y axis"}},
      {Header(1, 1, "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 2\n") + "1 2 3 0.5\n",
       {"line 10", "0 0 0 1"}},
      {Header(1, 1, "2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n") + "1 2 3 0.5\n", {"orthonormal"}},
      {Header(1, 1, "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 nan 1\n") + "1 2 3 0.5\n",
       {"line 10", "finite"}},
      {ok_head + "1 2 3 0.5\n", {"line 11", "scan 0 ends after 1 of its 2 points"}},
      {ok_head + "1 2 3 0.5\n4 5\n", {"line 12", "2 columns"}},
      {ok_head + "1 2 3 0.5\n4 5 nan 0.5\n", {"line 12", "finite"}},
      {ok_head + "1 2 3 0.5\n4 5 6 1.5\n", {"line 12", "intensity 1.5"}},
      {ok_head + "1 2 3 0.5 1 2 3\n4 5 6 0.5 1 2 300\n", {"line 12", "colour 300"}},
      {ok_head + "1 2 3 0.5 6\n", {"line 11", "5 columns"}},
      {ok_head + "1 2 3 0.5\n1\n", {"scan 0 ends after 1 of its 2 points"}},
      {ok_head + "1 2 3 0.5\n4 5 6 0.5\n2\n", {"the scan header ends"}},
  };
  int k = 0;
  for (const auto& c : cases) {
    const std::string path = dir.File("bad" + std::to_string(k++) + ".ptx");
    test::WriteBytes(path, c.text);
    auto all = ReadAll(path);
    ASSERT_FALSE(all.ok()) << c.text;
    EXPECT_TRUE(ExpectError(all.error(), c.parts)) << c.text;
    EXPECT_NE(all.error().message.find("bad"), std::string::npos) << all.error().message;
  }
}

}  // namespace
}  // namespace pw::io
