// PCD reader: ascii, binary, binary_compressed (LZF), organized clouds with NaN points.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <random>

#include "io/source.h"
#include "io_test_util.h"

namespace pw::io {
namespace {

using test::ExpectError;
using test::Put;
using test::TempDir;

// A small but real LZF compressor (greedy, longest match in the 8 KiB window): enough to make
// binary_compressed files with both literal runs and overlapping back references.
std::string LzfCompress(const std::string& in) {
  std::string out;
  std::string lit;
  auto flush = [&] {
    for (size_t i = 0; i < lit.size(); i += 32) {
      size_t n = std::min<size_t>(32, lit.size() - i);
      out += static_cast<char>(n - 1);
      out.append(lit, i, n);
    }
    lit.clear();
  };
  size_t i = 0;
  while (i < in.size()) {
    size_t best = 0, best_off = 0;
    size_t lo = i > 8192 ? i - 8192 : 0;
    for (size_t j = lo; j < i; ++j) {
      size_t l = 0;
      while (i + l < in.size() && l < 264 && in[j + l] == in[i + l]) ++l;
      if (l > best) {
        best = l;
        best_off = i - j;
      }
    }
    if (best >= 3) {
      flush();
      size_t len = best - 2, off = best_off - 1;
      if (len < 7) {
        out += static_cast<char>((len << 5) | (off >> 8));
      } else {
        out += static_cast<char>((7 << 5) | (off >> 8));
        out += static_cast<char>(len - 7);
      }
      out += static_cast<char>(off & 255);
      i += best;
    } else {
      lit += in[i++];
    }
  }
  flush();
  return out;
}

TEST(Pcd, LzfKnownSequence) {
  // "abc" literal, then a back reference of length 7 at distance 3 (overlapping copy).
  const unsigned char in[] = {2, 'a', 'b', 'c', (5 << 5) | 0, 2};
  unsigned char out[10];
  ASSERT_TRUE(LzfDecompress(in, sizeof in, out, 10));
  EXPECT_EQ(std::string(reinterpret_cast<char*>(out), 10), "abcabcabca");
  EXPECT_FALSE(LzfDecompress(in, sizeof in, out, 9));     // output would overflow
  const unsigned char bad[] = {0, 'a', (1 << 5) | 0, 5};  // reference before the start
  EXPECT_FALSE(LzfDecompress(bad, sizeof bad, out, 4));
  std::string s = "hello hello hello hello world, worlds of hello";
  std::string c = LzfCompress(s);
  std::vector<unsigned char> o(s.size());
  ASSERT_TRUE(LzfDecompress(reinterpret_cast<const unsigned char*>(c.data()), c.size(), o.data(),
                            o.size()));
  EXPECT_EQ(std::string(o.begin(), o.end()), s);
  EXPECT_LT(c.size(), s.size());
}

TEST(Pcd, AsciiOrganizedWithNaNAndOddFields) {
  TempDir dir;
  std::string path = dir.File("a.pcd");
  float packed;
  uint32_t rgb = (10u << 16) | (20u << 8) | 30u;
  std::memcpy(&packed, &rgb, 4);
  char pf[64];
  std::snprintf(pf, sizeof pf, "%.9g", packed);
  test::WriteBytes(
      path, std::string("# .PCD v0.7\nVERSION 0.7\nFIELDS rgb z hist y x\nSIZE 4 4 4 4 4\n"
                        "TYPE F F F F F\nCOUNT 1 1 3 1 1\nWIDTH 3\nHEIGHT 2\n"
                        "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 6\nDATA ascii\n") +
                pf + " 3 0 0 0 2 1\n" + pf + " nan 0 0 0 nan nan\n" + pf + " 6 1 2 3 5 4\n" + pf +
                " 9 0 0 0 8 7\n" + pf + " 1 0 0 0 NaN 1\n" + pf + " 12 0 0 0 11 10\n");
  uint64_t skipped = 0;
  auto c = test::ReadChunked(path, 2, &skipped);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->attributes, kColor | kRowCol);
  ASSERT_EQ(c->size(), 4u);
  EXPECT_EQ(skipped, 2u);
  EXPECT_EQ(c->position[0], (core::Vec3d{1, 2, 3}));
  EXPECT_EQ(c->position[1], (core::Vec3d{4, 5, 6}));
  EXPECT_EQ(c->position[3], (core::Vec3d{10, 11, 12}));
  EXPECT_EQ(c->color[2], (Rgb16{10 * 257, 20 * 257, 30 * 257}));
  // Organized: index -> (row, col) with WIDTH 3; the NaN points 1 and 4 are gone.
  EXPECT_EQ(c->row, (std::vector<int32_t>{0, 0, 1, 1}));
  EXPECT_EQ(c->col, (std::vector<int32_t>{0, 2, 0, 2}));
}

// Binary point records: x y z as float, normals, an rgba uint, a padding field, intensity uchar.
std::string BinaryPcd(int n, bool compressed) {
  std::string h =
      "VERSION .7\nFIELDS normal_x normal_y normal_z _ rgba x y z intensity\n"
      "SIZE 4 4 4 1 4 8 4 4 1\nTYPE F F F U U F F F U\nCOUNT 1 1 1 3 1 1 1 1 1\n"
      "WIDTH " +
      std::to_string(n) + "\nHEIGHT 1\nPOINTS " + std::to_string(n) + "\nDATA " +
      (compressed ? "binary_compressed" : "binary") + "\n";
  const int sizes[] = {4, 4, 4, 3, 4, 8, 4, 4, 1};
  std::vector<std::string> cols(9);
  std::string aos;
  for (int i = 0; i < n; ++i) {
    std::string rec;
    std::string parts[9];
    Put<float>(parts[0], 0.5f);
    Put<float>(parts[1], -0.5f);
    Put<float>(parts[2], static_cast<float>(i) / 8);
    parts[3] = "pad";
    Put<uint32_t>(parts[4],
                  (0xFFu << 24) | (static_cast<uint32_t>(i % 256) << 16) | (7u << 8) | 200u);
    Put<double>(parts[5], 1e6 + 0.001 * i);
    Put<float>(parts[6], static_cast<float>(2 * i));
    Put<float>(parts[7], i % 5 == 4 ? std::nanf("") : static_cast<float>(-i));
    Put<uint8_t>(parts[8], static_cast<uint8_t>(i % 256));
    for (int k = 0; k < 9; ++k) {
      EXPECT_EQ(parts[k].size(), static_cast<size_t>(sizes[k]));
      aos += parts[k];
      cols[k] += parts[k];
    }
  }
  if (!compressed) return h + aos;
  std::string soa;
  for (auto& c : cols) soa += c;
  std::string z = LzfCompress(soa);
  std::string s = h;
  Put<uint32_t>(s, static_cast<uint32_t>(z.size()));
  Put<uint32_t>(s, static_cast<uint32_t>(soa.size()));
  return s + z;
}

void CheckBinary(const PointChunk& c, int n) {
  ASSERT_EQ(c.attributes, kIntensity | kColor | kNormal);
  size_t k = 0;
  for (int i = 0; i < n; ++i) {
    if (i % 5 == 4) continue;  // NaN z
    ASSERT_LT(k, c.size());
    EXPECT_EQ(c.position[k], (core::Vec3d{1e6 + 0.001 * i, 2.0 * i, -1.0 * i})) << i;
    EXPECT_EQ(c.normal[k], (core::Vec3f{0.5f, -0.5f, static_cast<float>(i) / 8})) << i;
    EXPECT_EQ(c.color[k], (Rgb16{static_cast<uint16_t>((i % 256) * 257), 7 * 257, 200 * 257}));
    EXPECT_FLOAT_EQ(c.intensity[k], static_cast<float>((i % 256) / 255.0));
    ++k;
  }
  EXPECT_EQ(k, c.size());
}

TEST(Pcd, Binary) {
  TempDir dir;
  std::string path = dir.File("b.pcd");
  test::WriteBytes(path, BinaryPcd(300, false));
  uint64_t skipped = 0;
  auto c = test::ReadChunked(path, 64, &skipped);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(skipped, 60u);
  CheckBinary(*c, 300);
}

TEST(Pcd, BinaryCompressedRoundTrip) {
  TempDir dir;
  std::string path = dir.File("c.pcd");
  test::WriteBytes(path, BinaryPcd(300, true));
  auto r = OpenPointReader(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)->info().format_version, ".7 binary_compressed");
  uint64_t skipped = 0;
  auto c = test::ReadChunked(path, 100, &skipped);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(skipped, 60u);
  CheckBinary(*c, 300);
}

template <class T>
void PutAt(std::string& s, size_t at, T v) {
  std::memcpy(s.data() + at, &v, sizeof v);
}

TEST(Pcd, BadFiles) {
  TempDir dir;
  std::string path = dir.File("bad.pcd");
  auto expect = [&](const std::string& bytes, std::initializer_list<const char*> parts) {
    test::WriteBytes(path, bytes);
    auto c = ReadAll(path);
    ASSERT_FALSE(c.ok()) << bytes.substr(0, 200);
    EXPECT_TRUE(ExpectError(c.error(), parts));
  };
  std::string hdr = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\n";
  expect("VERSION 0.9\n" + hdr + "POINTS 2\nDATA ascii\n1 2 3\n4 5 6\n", {"unknown PCD version"});
  expect(hdr + "POINTS 3\nDATA ascii\n1 2 3\n4 5 6\n", {"POINTS 3 disagrees"});
  expect(hdr + "POINTS 2\nDATA ascii\n1 2 3\n4 5\n", {"line 10", "1 of 2"});
  expect(hdr + "POINTS 2\nDATA ascii\n1 2 3\n4 5 x\n", {"line 10", "field z", "not a number"});
  expect(hdr + "POINTS 2\nDATA lzma\n", {"unknown DATA encoding"});
  expect("FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n", {"disagree"});
  expect("FIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nWIDTH 1\nDATA binary\n", {"size 3 is invalid"});
  expect("FIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nDATA ascii\n1 2\n", {"no x, y and z"});
  expect("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\n", {"no DATA line"});
  std::string bin = BinaryPcd(40, false);
  size_t body = bin.find("DATA binary\n") + 12;
  for (size_t cut : {body + 1, body + 100, bin.size() - 1})
    expect(bin.substr(0, cut), {"declares 40 points"});
  std::string z = BinaryPcd(40, true);
  body = z.find("DATA binary_compressed\n") + 23;
  for (size_t cut : {body + 3, body + 9, z.size() - 1}) expect(z.substr(0, cut), {path.c_str()});
  std::string corrupt = z;
  corrupt[body + 8] = 31;  // literal run longer than the data left
  expect(corrupt, {"corrupt LZF"});
  corrupt = z;
  PutAt(corrupt, body + 4, uint32_t{12});
  expect(corrupt, {"uncompressed size 12 disagrees"});
}

// A header may declare an uncompressed block that LZF could produce from the file's bytes but
// that is larger than the reader allows (1 GiB): refused before any allocation of that size.
TEST(Pcd, BinaryCompressedBeyondTheLimitIsRefused) {
  TempDir dir;
  std::string path = dir.File("huge.pcd");
  const uint64_t points = 100000000;  // 1.2 GB of x, y, z floats
  std::string h = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " +
                  std::to_string(points) + "\nHEIGHT 1\nPOINTS " + std::to_string(points) +
                  "\nDATA binary_compressed\n";
  const uint32_t csize = 10u << 20;  // LZF could expand this to the declared size
  const uint32_t usize = uint32_t(points * 12);
  h.append(reinterpret_cast<const char*>(&csize), 4);
  h.append(reinterpret_cast<const char*>(&usize), 4);
  test::WriteBytes(path, h);
  ASSERT_EQ(::truncate(path.c_str(), off_t(h.size() + csize)), 0);  // sparse: no disk used
  auto c = ReadAll(path);
  ASSERT_FALSE(c.ok());
  EXPECT_TRUE(ExpectError(c.error(), {path.c_str(), "1200000000", "limit of 1 GiB"}));
}

}  // namespace
}  // namespace pw::io
