// LAS reader (every point format, versions 1.0-1.4, header checks) and the LAS 1.4 writer.
#include <gtest/gtest.h>

#include <cstring>

#include <cmath>

#include "io_test_util.h"

namespace pw::io {
namespace {

using test::ExpectError;
using test::TempDir;

constexpr int kMinLength[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
constexpr int kRgbOffset[11] = {0, 0, 20, 28, 0, 28, 0, 30, 30, 0, 30};

struct LasSpec {
  int minor = 2;
  int format = 0;
  int extra = 0;  // extra bytes per record
  int points = 10;
  int vlr_gap = 0;  // bytes between header and point data (stands in for VLRs)
  bool count64_only = false;
};

template <class T>
void PutAt(std::string& s, size_t at, T v) {
  std::memcpy(s.data() + at, &v, sizeof v);
}

// Synthetic LAS file: point i has X = 1000 + i, Y = -2000 - 3i, Z = 7i (scale 0.01, offset
// (100, 200, 300)), intensity 1000 i, RGB (i, 2i, 65535 - i).
std::string MakeLas(const LasSpec& sp) {
  int hs = sp.minor >= 4 ? 375 : (sp.minor == 3 ? 235 : 227);
  int rl = kMinLength[sp.format] + sp.extra;
  std::string s(hs, '\0');
  std::memcpy(s.data(), "LASF", 4);
  s[24] = 1;
  s[25] = static_cast<char>(sp.minor);
  PutAt<uint16_t>(s, 94, static_cast<uint16_t>(hs));
  PutAt<uint32_t>(s, 96, static_cast<uint32_t>(hs + sp.vlr_gap));
  s[104] = static_cast<char>(sp.format);
  PutAt<uint16_t>(s, 105, static_cast<uint16_t>(rl));
  if (!sp.count64_only) PutAt<uint32_t>(s, 107, static_cast<uint32_t>(sp.points));
  double scale[3] = {0.01, 0.01, 0.01}, off[3] = {100, 200, 300};
  for (int a = 0; a < 3; ++a) {
    PutAt(s, 131 + 8 * a, scale[a]);
    PutAt(s, 155 + 8 * a, off[a]);
  }
  // Header bounds.
  int n = sp.points;
  PutAt<double>(s, 179, 100 + 0.01 * (1000 + n - 1));
  PutAt<double>(s, 187, 100 + 0.01 * 1000);
  PutAt<double>(s, 195, 200 + 0.01 * (-2000));
  PutAt<double>(s, 203, 200 + 0.01 * (-2000 - 3 * (n - 1)));
  PutAt<double>(s, 211, 300 + 0.01 * 7 * (n - 1));
  PutAt<double>(s, 219, 300.0);
  if (sp.minor >= 4) PutAt<uint64_t>(s, 247, static_cast<uint64_t>(n));
  s += std::string(sp.vlr_gap, 'v');
  for (int i = 0; i < n; ++i) {
    std::string r(rl, '\x5a');
    PutAt<int32_t>(r, 0, 1000 + i);
    PutAt<int32_t>(r, 4, -2000 - 3 * i);
    PutAt<int32_t>(r, 8, 7 * i);
    PutAt<uint16_t>(r, 12, static_cast<uint16_t>(1000 * i));
    if (int o = kRgbOffset[sp.format]) {
      PutAt<uint16_t>(r, o, static_cast<uint16_t>(i));
      PutAt<uint16_t>(r, o + 2, static_cast<uint16_t>(2 * i));
      PutAt<uint16_t>(r, o + 4, static_cast<uint16_t>(65535 - i));
    }
    s += r;
  }
  return s;
}

TEST(Las, AllPointFormats) {
  TempDir dir;
  for (int f = 0; f <= 10; ++f) {
    for (int extra : {0, 5}) {
      LasSpec sp;
      sp.format = f;
      sp.minor = f >= 6 ? 4 : (f >= 4 ? 3 : (f == 1 ? 0 : 2));
      sp.extra = extra;
      sp.points = 37;
      sp.vlr_gap = 54 * (extra > 0);
      std::string path = dir.File(std::to_string(f) + "_f.las");
      test::WriteBytes(path, MakeLas(sp));
      auto r = OpenPointReader(path);
      ASSERT_TRUE(r.ok()) << r.error().message;
      const ScanInfo& info = (*r)->info();
      EXPECT_EQ(info.format, "las");
      EXPECT_EQ(info.format_version, "1." + std::to_string(sp.minor));
      EXPECT_EQ(info.declared_points, 37u);
      bool rgb = kRgbOffset[f] != 0;
      EXPECT_EQ(info.attributes, kIntensity | (rgb ? kColor : 0u)) << f;
      EXPECT_DOUBLE_EQ(info.declared_bounds.min.x, 110.0);
      EXPECT_DOUBLE_EQ(info.declared_bounds.max.z, 300 + 0.07 * 36);
      auto c = test::ReadChunked(path, 10);
      ASSERT_TRUE(c.ok()) << c.error().message;
      ASSERT_EQ(c->size(), 37u) << f;
      for (int i = 0; i < 37; ++i) {
        ASSERT_DOUBLE_EQ(c->position[i].x, (1000 + i) * 0.01 + 100) << f << " " << i;
        ASSERT_DOUBLE_EQ(c->position[i].y, (-2000 - 3 * i) * 0.01 + 200) << f << " " << i;
        ASSERT_DOUBLE_EQ(c->position[i].z, 7 * i * 0.01 + 300) << f << " " << i;
        ASSERT_FLOAT_EQ(c->intensity[i], static_cast<float>(1000 * i / 65535.0));
        if (rgb) {
          ASSERT_EQ(c->color[i], (Rgb16{static_cast<uint16_t>(i), static_cast<uint16_t>(2 * i),
                                        static_cast<uint16_t>(65535 - i)}));
        }
      }
    }
  }
}

TEST(Las, Las14SixtyFourBitCount) {
  TempDir dir;
  LasSpec sp;
  sp.minor = 4;
  sp.format = 6;
  sp.count64_only = true;
  std::string path = dir.File("c64.las");
  test::WriteBytes(path, MakeLas(sp));
  auto c = ReadAll(path);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->size(), 10u);
}

TEST(Las, BadHeaders) {
  TempDir dir;
  std::string path = dir.File("bad.las");
  std::string good = MakeLas({});
  auto expect = [&](std::string bytes, std::initializer_list<const char*> parts) {
    test::WriteBytes(path, bytes);
    auto c = ReadAll(path);
    ASSERT_FALSE(c.ok());
    EXPECT_TRUE(ExpectError(c.error(), parts));
  };
  std::string s = good;
  s[0] = 'X';
  expect(s + "", {"not a LAS file"});  // by extension
  s = good;
  s[25] = 5;
  expect(s, {"offset 24", "unknown LAS version 1.5"});
  s = good;
  s[104] = static_cast<char>(0x80);  // compressed, but no LASzip VLR (tests/unit/io/laz_test.cpp)
  expect(s, {"LAZ", "no LASzip VLR"});
  s = good;
  s[104] = 11;
  expect(s, {"unknown point data format 11"});
  s = good;
  PutAt<uint16_t>(s, 105, 19);
  expect(s, {"offset 105", "shorter than format 0's 20 bytes"});
  s = good;
  PutAt<uint16_t>(s, 94, 100);
  expect(s, {"offset 94", "header size 100"});
  s = good;
  PutAt<uint32_t>(s, 96, 100);
  expect(s, {"offset 96", "offset to point data 100"});
  s = good;
  PutAt<uint32_t>(s, 107, 11);
  expect(s, {"declares 11 points of 20 bytes"});
  s = good;
  PutAt<double>(s, 131, 0.0);
  expect(s, {"offset 131", "scale"});
  s = good;
  PutAt<double>(s, 147, 1e308);  // z scale: int32 coordinates would overflow to infinity
  expect(s, {"offset 147", "scale"});
  // Truncations at several offsets: errors, never short results.
  for (size_t cut :
       {size_t{3}, size_t{100}, size_t{226}, size_t{227}, size_t{240}, good.size() - 1}) {
    test::WriteBytes(path, good.substr(0, cut));
    auto c = ReadAll(path);
    ASSERT_FALSE(c.ok()) << cut;
    EXPECT_TRUE(ExpectError(c.error(), {path.c_str()})) << c.error().message;
  }
  // A .laz file whose header says compressed but that has no LASzip VLR.
  std::string laz = dir.File("x.laz");
  s = good;
  s[104] = static_cast<char>(0x80);
  test::WriteBytes(laz, s);
  EXPECT_TRUE(ExpectError(ReadAll(laz).error(), {"x.laz", "no LASzip VLR"}));
}

void WriterRoundTrip(uint32_t attrs) {
  TempDir dir;
  std::string path = dir.File("w.las");
  PointChunk src = test::SampleCloud(2000, attrs);
  WriterOptions o;
  o.attributes = attrs;
  o.las_scale = 1e-4;
  auto w = CreatePointWriter(path, o);
  ASSERT_TRUE(w.ok()) << w.error().message;
  ASSERT_TRUE((*w)->Write(src).ok());
  ASSERT_TRUE((*w)->Close().ok());
  auto r = OpenPointReader(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)->info().format_version, "1.4");
  EXPECT_EQ((*r)->info().declared_points, 2000u);
  EXPECT_EQ((*r)->info().attributes, kIntensity | (attrs & kColor));
  core::Box3d b;
  for (const auto& p : src.position) b.extend(p);
  const core::Box3d& hb = (*r)->info().declared_bounds;
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(hb.min[a], b.min[a], 0.5e-4 + 1e-9);
    EXPECT_NEAR(hb.max[a], b.max[a], 0.5e-4 + 1e-9);
  }
  auto c = test::ReadChunked(path, 333);
  ASSERT_TRUE(c.ok()) << c.error().message;
  ASSERT_EQ(c->size(), src.size());
  for (size_t i = 0; i < src.size(); ++i) {
    for (int a = 0; a < 3; ++a) ASSERT_NEAR(c->position[i][a], src.position[i][a], 0.5e-4 + 1e-9);
    if (attrs & kIntensity) {
      ASSERT_NEAR(c->intensity[i], src.intensity[i], 0.5 / 65535 + 1e-7);
    }
    if (attrs & kColor) {
      ASSERT_EQ(c->color[i], src.color[i]);
    }
  }
}

TEST(Las, WriterRoundTripWithColour) { WriterRoundTrip(kIntensity | kColor); }
TEST(Las, WriterRoundTripNoColour) { WriterRoundTrip(kIntensity); }

// A source without intensity: the LAS file's intensity fields are zeros that are not data, and
// pointwall's attributes VLR says so, so reading it back does not invent an intensity.
TEST(Las, WriterWithoutIntensityDoesNotInventOne) {
  TempDir dir;
  for (uint32_t attrs : {uint32_t{0}, uint32_t{kColor}, uint32_t{kIntensity}}) {
    PointChunk c = test::SampleCloud(100, attrs);
    WriterOptions o;
    o.attributes = attrs;
    const std::string path = dir.File("n.las");
    auto w = CreatePointWriter(path, o);
    ASSERT_TRUE(w.ok()) << w.error().message;
    ASSERT_TRUE((*w)->Write(c).ok());
    ASSERT_TRUE((*w)->Close().ok());
    auto r = OpenPointReader(path);
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_EQ((*r)->info().attributes, attrs) << attrs;
    auto back = ReadAll(path);
    ASSERT_TRUE(back.ok()) << back.error().message;
    ASSERT_EQ(back->size(), 100u);
    EXPECT_NEAR(back->position[7].x, c.position[7].x, 1e-4);
    const std::string b = test::ReadBytes(path);
    uint32_t vlrs = 0, offset = 0;
    std::memcpy(&vlrs, b.data() + 100, 4);
    std::memcpy(&offset, b.data() + 96, 4);
    EXPECT_EQ(vlrs, (attrs & kIntensity) ? 0u : 1u);
    EXPECT_EQ(offset, (attrs & kIntensity) ? 375u : 375u + 54u + 12u);
    EXPECT_EQ(b.size(), offset + 100u * ((attrs & kColor) ? 36u : 30u));
  }
}

TEST(Las, WriterReportsInt32Overflow) {
  TempDir dir;
  WriterOptions o;
  o.las_scale = 1e-4;  // +-214 km around the offset
  auto w = CreatePointWriter(dir.File("o.las"), o);
  ASSERT_TRUE(w.ok());
  PointChunk c;
  c.position = {{0, 0, 0}, {1, 2, 3}, {300000, 0, 0}};
  auto st = (*w)->Write(c);
  ASSERT_FALSE(st.ok());
  EXPECT_TRUE(ExpectError(st.error(), {"point 2", "x = 300000", "int32 overflow"}));
  // At 1 mm it fits.
  o.las_scale = 1e-3;
  auto w2 = CreatePointWriter(dir.File("o2.las"), o);
  ASSERT_TRUE(w2.ok());
  ASSERT_TRUE((*w2)->Write(c).ok());
  ASSERT_TRUE((*w2)->Close().ok());
  auto back = ReadAll(dir.File("o2.las"));
  ASSERT_TRUE(back.ok());
  EXPECT_DOUBLE_EQ(back->position[2].x, 300000);
}

}  // namespace
}  // namespace pw::io
