// PLY reader and writer.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "io/reader.h"
#include "io/writer.h"
#include "io_test_util.h"

namespace pw::io {
namespace {

using test::ExpectError;
using test::Put;
using test::TempDir;
using test::WriteBytes;

constexpr uint32_t kAll = kIntensity | kColor | kNormal | kRowCol | kScanIndex;

void RoundTrip(bool ascii, uint32_t attrs) {
  TempDir dir;
  std::string path = dir.File("cloud.ply");
  PointChunk src = test::SampleCloud(1000, attrs);
  WriterOptions o;
  o.attributes = attrs;
  o.ascii = ascii;
  auto w = CreatePointWriter(path, o);
  ASSERT_TRUE(w.ok()) << w.error().message;
  // Two chunks.
  PointChunk a, b;
  a.attributes = b.attributes = attrs;
  for (size_t i = 0; i < src.size(); ++i) (i < 400 ? a : b).append_from(src, i);
  ASSERT_TRUE((*w)->Write(a).ok());
  ASSERT_TRUE((*w)->Write(b).ok());
  EXPECT_FALSE(std::filesystem::exists(path)) << "target must not exist before Close";
  auto st = (*w)->Close();
  ASSERT_TRUE(st.ok()) << st.error().message;
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  auto r = OpenPointReader(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)->info().format, "ply");
  EXPECT_EQ((*r)->info().declared_points, 1000u);
  EXPECT_EQ((*r)->info().attributes, attrs);
  auto back = test::ReadChunked(path, 77);
  ASSERT_TRUE(back.ok()) << back.error().message;
  test::ExpectSame(src, *back);
}

TEST(Ply, BinaryRoundTripAllAttributes) { RoundTrip(false, kAll); }
TEST(Ply, AsciiRoundTripAllAttributes) { RoundTrip(true, kAll); }
TEST(Ply, BinaryRoundTripPositionsOnly) { RoundTrip(false, 0); }

TEST(Ply, EmptyCloudRoundTrip) {
  TempDir dir;
  std::string path = dir.File("empty.ply");
  auto w = CreatePointWriter(path, {});
  ASSERT_TRUE(w.ok());
  ASSERT_TRUE((*w)->Close().ok());
  auto all = ReadAll(path);
  ASSERT_TRUE(all.ok()) << all.error().message;
  EXPECT_EQ(all->size(), 0u);
}

TEST(Ply, WriterWithoutCloseLeavesNothing) {
  TempDir dir;
  std::string path = dir.File("never.ply");
  {
    auto w = CreatePointWriter(path, {});
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->Write(test::SampleCloud(10, 0)).ok());
    EXPECT_TRUE(std::filesystem::exists(path + ".tmp"));
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
}

TEST(Ply, AsciiOddOrderAliasesAndFaces) {
  TempDir dir;
  std::string path = dir.File("odd.ply");
  WriteBytes(path,
             "ply\r\nformat ascii 1.0\r\ncomment hand made\r\n"
             "element material 1\r\nproperty list uchar int ids\r\nproperty float shine\r\n"
             "element vertex 3\r\n"
             "property uchar diffuse_blue\r\nproperty float nz\r\nproperty double z\r\n"
             "property list uchar float junk\r\n"
             "property uchar scalar_intensity\r\nproperty float y\r\nproperty uchar diffuse_red\r\n"
             "property float x\r\nproperty uchar diffuse_green\r\nproperty float nx\r\nproperty "
             "float ny\r\n"
             "property int scan_row\r\nproperty int scan_col\r\n"
             "element face 1\r\nproperty list uchar int vertex_indices\r\n"
             "end_header\r\n"
             "3 1 2 3 0.5\r\n"
             "10 2 3.5 2 9 9 255 -2 0 1.5 20 0 1 4 5\r\n"
             "11 0 -1 0 0 7 3 0 30 0 0 1 6\r\n"
             "12 0 0 1 1 1 128 0 0.25 0 0 0 2 7\r\n"
             "3 0 1 2\r\n");
  auto c = ReadAll(path);
  ASSERT_TRUE(c.ok()) << c.error().message;
  ASSERT_EQ(c->size(), 3u);
  EXPECT_EQ(c->attributes, kIntensity | kColor | kNormal | kRowCol);
  EXPECT_EQ(c->position[0], (core::Vec3d{1.5, -2, 3.5}));
  EXPECT_FLOAT_EQ(c->intensity[0], 255.f / 255.f);
  EXPECT_EQ(c->color[0], (Rgb16{0, 20 * 257, 10 * 257}));
  EXPECT_EQ(c->normal[0], (core::Vec3f{0, 1, 2}));
  EXPECT_EQ(c->row[0], 4);
  EXPECT_EQ(c->col[0], 5);
  EXPECT_EQ(c->position[1], (core::Vec3d{0, 7, -1}));
  EXPECT_FLOAT_EQ(c->intensity[2], 1.f / 255.f);
  EXPECT_EQ(c->position[2], (core::Vec3d{0.25, 128, 0}));
  EXPECT_EQ(c->row[2], 2);
  EXPECT_EQ(c->col[2], 7);
}

// Big-endian binary with mixed scalar types, a list-bearing element before the vertices and a
// face element after them.
std::string BigEndianFile(int vertices) {
  std::string s =
      "ply\nformat binary_big_endian 1.0\n"
      "element camera 2\nproperty list uint8 int32 junk\nproperty short k\n"
      "element vertex " +
      std::to_string(vertices) +
      "\n"
      "property char pad\nproperty int x\nproperty double y\nproperty float z\n"
      "property ushort intensity\nproperty uint8 red\nproperty uint8 green\nproperty uint8 blue\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  // camera 0: list of 2 ints + short; camera 1: empty list + short
  Put<uint8_t>(s, 2);
  Put<int32_t>(s, 1, true);
  Put<int32_t>(s, 2, true);
  Put<int16_t>(s, 3, true);
  Put<uint8_t>(s, 0);
  Put<int16_t>(s, 4, true);
  for (int i = 0; i < vertices; ++i) {
    Put<int8_t>(s, -1);
    Put<int32_t>(s, -100000 + i, true);
    Put<double>(s, 0.125 * i, true);
    Put<float>(s, 1e6f + static_cast<float>(i), true);
    Put<uint16_t>(s, static_cast<uint16_t>(i * 1000), true);
    Put<uint8_t>(s, static_cast<uint8_t>(i));
    Put<uint8_t>(s, 1);
    Put<uint8_t>(s, 255);
  }
  Put<uint8_t>(s, 3);
  Put<int32_t>(s, 0, true);
  Put<int32_t>(s, 1, true);
  Put<int32_t>(s, 2, true);
  return s;
}

TEST(Ply, BigEndianMixedTypes) {
  TempDir dir;
  std::string path = dir.File("be.ply");
  WriteBytes(path, BigEndianFile(50));
  auto r = OpenPointReader(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)->info().format_version, "binary_big_endian 1.0");
  auto c = test::ReadChunked(path, 16);
  ASSERT_TRUE(c.ok()) << c.error().message;
  ASSERT_EQ(c->size(), 50u);
  for (int i = 0; i < 50; ++i) {
    EXPECT_EQ(c->position[i], (core::Vec3d{-100000.0 + i, 0.125 * i, 1e6 + i}));
    EXPECT_FLOAT_EQ(c->intensity[i], static_cast<float>(i * 1000 / 65535.0));
    EXPECT_EQ(c->color[i], (Rgb16{static_cast<uint16_t>(i * 257), 257, 65535}));
  }
}

TEST(Ply, TruncatedFilesGiveErrors) {
  TempDir dir;
  std::string full = BigEndianFile(20);
  size_t header = full.find("end_header\n") + 11;
  std::string path = dir.File("t.ply");
  // Cut inside the header, inside the pre-vertex element, inside the vertices.
  for (size_t cut :
       {size_t{10}, header - 3, header + 5, header + 20, header + 200, full.size() - 13 - 1}) {
    WriteBytes(path, full.substr(0, cut));
    auto c = ReadAll(path);
    ASSERT_FALSE(c.ok()) << "cut at " << cut << " gave " << c->size() << " points";
    EXPECT_TRUE(ExpectError(c.error(), {path.c_str()})) << cut;
  }
  // Ascii: fewer lines than declared.
  WriteBytes(path,
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
             "property float z\nend_header\n1 2 3\n4 5 6\n");
  auto c = ReadAll(path);
  ASSERT_FALSE(c.ok());
  EXPECT_TRUE(ExpectError(c.error(), {"line 9", "2 of 3"}));
}

TEST(Ply, BadHeadersAndValues) {
  TempDir dir;
  std::string path = dir.File("bad.ply");
  struct Case {
    std::string text;
    const char* expect;
  };
  std::vector<Case> cases = {
      {"plx\nformat ascii 1.0\n", "not a PLY file"},
      {"ply\nformat ascii 2.0\nend_header\n", "unknown PLY version"},
      {"ply\nformat binary_middle_endian 1.0\nend_header\n", "unknown format"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 "
       "2\n",
       "lacks x, y or z"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\n", "unknown property type"},
      {"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
       "property float z\nend_header\n1 2 3\n1 nan 3\n",
       "vertex 1: non-finite"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
       "property float z\nend_header\n1 2 abc\n",
       "is not a number"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "no end_header"},
      {"ply\nformat binary_little_endian 1.0\nelement vertex 1000\nproperty float x\nproperty "
       "float y\n"
       "property float z\nend_header\n0123456789",
       "declares 1000 points"},
  };
  for (const auto& k : cases) {
    WriteBytes(path, k.text);
    auto c = ReadAll(path);
    ASSERT_FALSE(c.ok()) << k.text;
    EXPECT_TRUE(ExpectError(c.error(), {path.c_str(), k.expect}));
  }
}

TEST(Ply, HugeEmptyElementBeforeVertex) {
  TempDir dir;
  std::string path = dir.File("e.ply");
  WriteBytes(path,
             "ply\nformat ascii 1.0\nelement nothing 1000000000000000000\nelement vertex 1\n"
             "property float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n");
  auto c = ReadAll(path);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->size(), 1u);
}

TEST(Ply, WriterRejectsNonFinite) {
  TempDir dir;
  auto w = CreatePointWriter(dir.File("n.ply"), {});
  ASSERT_TRUE(w.ok());
  PointChunk c = test::SampleCloud(5, 0);
  c.position[3].y = std::nan("");
  auto st = (*w)->Write(c);
  ASSERT_FALSE(st.ok());
  EXPECT_TRUE(ExpectError(st.error(), {"point 3", "non-finite"}));
}

}  // namespace
}  // namespace pw::io
