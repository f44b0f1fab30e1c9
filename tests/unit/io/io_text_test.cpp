// PTS and XYZ text readers and the XYZ writer.
#include <gtest/gtest.h>

#include "io_test_util.h"

namespace pw::io {
namespace {

using test::ExpectError;
using test::TempDir;
using test::WriteBytes;

TEST(Pts, SevenColumnsAndIntensityRange) {
  TempDir dir;
  std::string path = dir.File("a.pts");
  WriteBytes(path, "3\n1 2 3 -2048 0 128 255\n4.5 5 6 2047 1 2 3\r\n-7 8 9e1 0 10 20 30\n");
  auto r = OpenPointReader(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)->info().format, "pts");
  EXPECT_EQ((*r)->info().declared_points, 3u);
  auto c = ReadAll(path);
  ASSERT_TRUE(c.ok()) << c.error().message;
  ASSERT_EQ(c->size(), 3u);
  EXPECT_EQ(c->attributes, kIntensity | kColor);
  EXPECT_EQ(c->position[1], (core::Vec3d{4.5, 5, 6}));
  EXPECT_EQ(c->position[2], (core::Vec3d{-7, 8, 90}));
  EXPECT_FLOAT_EQ(c->intensity[0], 0.f);
  EXPECT_FLOAT_EQ(c->intensity[1], 1.f);
  EXPECT_FLOAT_EQ(c->intensity[2], static_cast<float>(2048.0 / 4095));
  EXPECT_EQ(c->color[0], (Rgb16{0, 128 * 257, 65535}));
}

TEST(Pts, SeveralBlocksAndFourColumns) {
  TempDir dir;
  std::string path = dir.File("b.pts");
  WriteBytes(path, "2\n1 1 1 5\n2 2 2 6\n\n1\n3 3 3 7\n");
  auto c = test::ReadChunked(path, 1);
  ASSERT_TRUE(c.ok()) << c.error().message;
  ASSERT_EQ(c->size(), 3u);
  EXPECT_EQ(c->attributes, kIntensity);
  EXPECT_EQ(c->position[2], (core::Vec3d{3, 3, 3}));
}

TEST(Pts, BadFiles) {
  TempDir dir;
  std::string path = dir.File("bad.pts");
  auto expect = [&](const std::string& text, std::initializer_list<const char*> parts) {
    WriteBytes(path, text);
    auto c = ReadAll(path);
    ASSERT_FALSE(c.ok()) << text;
    EXPECT_TRUE(ExpectError(c.error(), parts));
  };
  expect("3\n1 2 3 0\n4 5 6 0\n", {"line 3", "2 of 3"});
  expect("1\n1 2 3 0\n4 5 6 0\n", {"line 3", "more points than"});
  expect("x\n1 2 3 0\n", {"line 1", "point count"});
  expect("2\n1 2 3 0\n4 5 6\n", {"line 3", "point 1", "3 columns"});
  expect("1\n1 2 3 5000\n", {"line 2", "outside Leica"});
  expect("1\n1 inf 3 0\n", {"line 2", "point 0", "non-finite"});
  expect("1\n1 2 3 0 300 0 0\n", {"line 2", "0..255"});
  expect("", {"empty file"});
  expect("\n# only a comment\n", {"empty PTS"});
}

TEST(Xyz, ColumnLayouts) {
  TempDir dir;
  struct Case {
    std::string text;
    uint32_t attrs;
  };
  std::vector<Case> cases = {
      {"# comment\n1 2 3\n4 5 6\n", 0},
      {"1 2 3 0.5\n4 5 6 0.25\n", kIntensity},
      {"1,2,3,255,0,1\n4,5,6,0,0,0\n", kColor},
      {"1 2 3 0.5 255 0 1\n// note\n4 5 6 0.25 0 0 0\n", kIntensity | kColor},
      {"//X,Y,Z,R,G,B\n1,2,3,255,0,1\n4,5,6,0,0,0\n", kColor},
      {"x y z nx ny nz scalar_intensity extra\n1 2 3 0 0 1 0.5 9\n4 5 6 1 0 0 0.25 9\n",
       kNormal | kIntensity},
  };
  std::string path = dir.File("a.xyz");
  for (const auto& k : cases) {
    WriteBytes(path, k.text);
    auto c = ReadAll(path);
    ASSERT_TRUE(c.ok()) << c.error().message << "\n" << k.text;
    ASSERT_EQ(c->size(), 2u) << k.text;
    EXPECT_EQ(c->attributes, k.attrs) << k.text;
    EXPECT_EQ(c->position[0], (core::Vec3d{1, 2, 3}));
    EXPECT_EQ(c->position[1], (core::Vec3d{4, 5, 6}));
    if (k.attrs & kIntensity) {
      EXPECT_FLOAT_EQ(c->intensity[1], 0.25f);
    }
    if (k.attrs & kColor) {
      EXPECT_EQ(c->color[0], (Rgb16{65535, 0, 257}));
    }
    if (k.attrs & kNormal) {
      EXPECT_EQ(c->normal[1], (core::Vec3f{1, 0, 0}));
    }
  }
}

TEST(Xyz, BadFiles) {
  TempDir dir;
  std::string path = dir.File("bad.txt");
  auto expect = [&](const std::string& text, std::initializer_list<const char*> parts) {
    WriteBytes(path, text);
    auto c = ReadAll(path);
    ASSERT_FALSE(c.ok()) << text;
    EXPECT_TRUE(ExpectError(c.error(), parts));
  };
  expect("1 2 3\n4 5\n", {"line 2", "point 1", "2 columns"});
  expect("# c\n1 2 3\n4 5 nan\n", {"line 3", "point 1", "non-finite"});
  expect("1 2 3 4 5\n", {"line 1", "5 columns"});
  expect("1 2 3\n4 5 abc\n", {"line 2", "\"abc\" is not a number"});
  expect("a b c\n1 2 3\n", {"no x, y and z"});
}

TEST(Xyz, WriterRoundTrip) {
  TempDir dir;
  std::string path = dir.File("w.xyz");
  uint32_t attrs = kIntensity | kColor;
  PointChunk src = test::SampleCloud(500, attrs);
  for (auto& k : src.color)
    k = {static_cast<uint16_t>(k.r / 257 * 257), static_cast<uint16_t>(k.g / 257 * 257),
         static_cast<uint16_t>(k.b / 257 * 257)};  // 8-bit colours
  WriterOptions o;
  o.attributes = attrs;
  auto w = CreatePointWriter(path, o);
  ASSERT_TRUE(w.ok());
  ASSERT_TRUE((*w)->Write(src).ok());
  ASSERT_TRUE((*w)->Close().ok());
  auto c = test::ReadChunked(path, 99);
  ASSERT_TRUE(c.ok()) << c.error().message;
  test::ExpectSame(src, *c);
}

}  // namespace
}  // namespace pw::io
