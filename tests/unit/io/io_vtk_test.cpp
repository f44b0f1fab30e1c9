// VTK legacy POLYDATA points: ASCII and BINARY (big-endian float and double) files made byte by
// byte here read back exactly; wrong headers, other datasets and truncated data are one-line
// errors naming the file.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>

#include "io/reader.h"
#include "io_test_util.h"

namespace pw::io {
namespace {

const std::vector<core::Vec3d> kPts = {
    {1.5, -2.25, 3.0}, {500000.125, 4999999.5, -0.001}, {0, 0, 1e-7}};

std::string Header(const char* mode, const char* type, size_t n) {
  std::string h = "# vtk DataFile Version 3.0\nwritten by a test\n";
  h.append(mode);
  h.append("\nDATASET POLYDATA\nPOINTS ");
  h.append(std::to_string(n));
  h.append(" ");
  h.append(type);
  h.append("\n");
  return h;
}

template <class T>
void PutBE(std::string& s, T v) {
  using U = std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>;
  const U u = std::bit_cast<U>(v);
  for (int i = int(sizeof(T)) - 1; i >= 0; --i) s += char((u >> (8 * i)) & 0xff);
}

std::string Tail(size_t n) {
  std::string t = "\nVERTICES 1 ";
  t.append(std::to_string(n + 1));
  t.append("\n");
  t.append(std::to_string(n));
  for (size_t i = 0; i < n; ++i) {
    t.append(" ");
    t.append(std::to_string(i));
  }
  t.append("\n");
  return t;
}

TEST(Vtk, AsciiPoints) {
  test::TempDir dir;
  std::string s = Header("ASCII", "double", kPts.size());
  for (const auto& p : kPts) {
    char b[128];
    std::snprintf(b, sizeof b, "%.17g %.17g\n%.17g ", p.x, p.y, p.z);  // values may wrap lines
    s += b;
  }
  s += Tail(kPts.size());
  test::WriteBytes(dir.File("a.vtk"), s);
  auto r = ReadAll(dir.File("a.vtk"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->size(), kPts.size());
  for (size_t i = 0; i < kPts.size(); ++i) {
    EXPECT_EQ(r->position[i].x, kPts[i].x);
    EXPECT_EQ(r->position[i].y, kPts[i].y);
    EXPECT_EQ(r->position[i].z, kPts[i].z);
  }
}

TEST(Vtk, BinaryFloatAndDouble) {
  test::TempDir dir;
  std::string f = Header("BINARY", "float", kPts.size()),
              d = Header("BINARY", "double", kPts.size());
  for (const auto& p : kPts)
    for (double v : {p.x, p.y, p.z}) {
      PutBE(f, float(v));
      PutBE(d, v);
    }
  f += Tail(kPts.size());
  d += Tail(kPts.size());
  test::WriteBytes(dir.File("f.vtk"), f);
  test::WriteBytes(dir.File("d.vtk"), d);
  auto rf = ReadAll(dir.File("f.vtk"));
  auto rd = ReadAll(dir.File("d.vtk"));
  ASSERT_TRUE(rf.ok()) << rf.error().message;
  ASSERT_TRUE(rd.ok()) << rd.error().message;
  ASSERT_EQ(rf->size(), kPts.size());
  ASSERT_EQ(rd->size(), kPts.size());
  for (size_t i = 0; i < kPts.size(); ++i) {
    EXPECT_EQ(rd->position[i].x, kPts[i].x);
    EXPECT_EQ(rd->position[i].z, kPts[i].z);
    EXPECT_EQ(rf->position[i].y, double(float(kPts[i].y)));
  }
}

void ExpectError(const std::string& bytes, const std::string& part) {
  test::TempDir dir;
  const std::string path = dir.File("bad.vtk");
  test::WriteBytes(path, bytes);
  auto r = ReadAll(path);
  ASSERT_FALSE(r.ok()) << part;
  EXPECT_NE(r.error().message.find(path), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find(part), std::string::npos) << r.error().message;
  EXPECT_EQ(r.error().message.find('\n'), std::string::npos);
}

TEST(Vtk, BadFilesAreOneLineErrors) {
  ExpectError(
      "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 1 float\n0 0 0\n",
      "only POLYDATA");
  ExpectError("# vtk DataFile Version 3.0\nt\nUTF8\nDATASET POLYDATA\n",
              "expected ASCII or BINARY");
  ExpectError(Header("ASCII", "float", 3) + "1 2 3\n4 5\n", "file ends after 1 of 3 points");
  ExpectError(Header("ASCII", "float", 2) + "1 2 3\n4 x 6\n", "bad number");
  ExpectError(Header("ASCII", "int", 1) + "1 2 3\n", "is not read (float or double)");
  ExpectError(Header("BINARY", "double", 1000000) + "abc", "do not fit");
  std::string trunc = Header("BINARY", "double", 2);
  for (int i = 0; i < 4; ++i) PutBE(trunc, 1.0);
  ExpectError(trunc, "POINTS 2 do not fit in the 32 bytes left");  // checked before reading
  ExpectError("# vtk DataFile Version 3.0\n", "file ends before");
}

TEST(Vtk, NonFinitePointsAreSkipped) {
  test::TempDir dir;
  test::WriteBytes(dir.File("n.vtk"), Header("ASCII", "float", 3) + "1 2 3 nan 0 0 4 5 6\n");
  auto r = ReadAll(dir.File("n.vtk"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ(r->position[1].x, 4.0);
}

}  // namespace
}  // namespace pw::io
