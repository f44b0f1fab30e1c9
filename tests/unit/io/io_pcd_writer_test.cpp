// PCD writing (binary and ascii) read back by the PCD reader: positions exactly, intensity,
// 8-bit colour, normals; only the asked attributes are written; non-finite points are refused.
#include <gtest/gtest.h>

#include <cmath>

#include "io/reader.h"
#include "io/writer.h"
#include "io_test_util.h"

namespace pw::io {
namespace {

PointChunk Sample() {
  PointChunk c;
  c.attributes = kIntensity | kColor | kNormal;
  for (int i = 0; i < 100; ++i) {
    c.position.push_back({500000.123456789 + i * 0.001, -2.5 + 1e-9 * i, 1.0 / (i + 1)});
    c.intensity.push_back(float(i) * 0.5f);
    c.color.push_back({uint16_t((i * 2) * 257), uint16_t(255 * 257), uint16_t((i % 7) * 257)});
    const float s = std::sqrt(1.f / 3.f);
    c.normal.push_back({s, -s, s});
  }
  return c;
}

void RoundTrip(bool ascii) {
  test::TempDir dir;
  const std::string path = dir.File(ascii ? "a.pcd" : "b.pcd");
  const PointChunk in = Sample();
  WriterOptions wo;
  wo.attributes = in.attributes;
  wo.ascii = ascii;
  auto w = CreatePointWriter(path, wo);
  ASSERT_TRUE(w.ok()) << w.error().message;
  ASSERT_TRUE((*w)->Write(in).ok());
  ASSERT_TRUE((*w)->Close().ok());
  const std::string bytes = test::ReadBytes(path);
  EXPECT_NE(bytes.find(ascii ? "DATA ascii\n" : "DATA binary\n"), std::string::npos);
  auto r = ReadAll(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->size(), in.size());
  EXPECT_TRUE(r->has(kIntensity));
  EXPECT_TRUE(r->has(kColor));
  EXPECT_TRUE(r->has(kNormal));
  for (size_t i = 0; i < in.size(); ++i) {
    EXPECT_EQ(r->position[i].x, in.position[i].x) << i;  // doubles, shortest round-trip text
    EXPECT_EQ(r->position[i].y, in.position[i].y) << i;
    EXPECT_EQ(r->position[i].z, in.position[i].z) << i;
    EXPECT_EQ(r->intensity[i], in.intensity[i]) << i;
    EXPECT_EQ(r->color[i].r, in.color[i].r) << i;  // 8-bit values survive exactly
    EXPECT_EQ(r->color[i].g, in.color[i].g) << i;
    EXPECT_EQ(r->color[i].b, in.color[i].b) << i;
    EXPECT_EQ(r->normal[i].y, in.normal[i].y) << i;
  }
}

TEST(PcdWriter, BinaryRoundTrip) { RoundTrip(false); }
TEST(PcdWriter, AsciiRoundTrip) { RoundTrip(true); }

TEST(PcdWriter, OnlyAskedAttributesAndBadPoints) {
  test::TempDir dir;
  const std::string path = dir.File("xyz.pcd");
  WriterOptions wo;  // no attributes: x y z only
  auto w = CreatePointWriter(path, wo);
  ASSERT_TRUE(w.ok());
  ASSERT_TRUE((*w)->Write(Sample()).ok());
  ASSERT_TRUE((*w)->Close().ok());
  auto r = ReadAll(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->size(), 100u);
  EXPECT_FALSE(r->has(kIntensity));
  EXPECT_FALSE(r->has(kColor));
  EXPECT_NE(test::ReadBytes(path).find("FIELDS x y z\n"), std::string::npos);
  PointChunk bad = Sample();
  bad.position[3].y = NAN;
  auto w2 = CreatePointWriter(dir.File("bad.pcd"), wo);
  ASSERT_TRUE(w2.ok());
  auto st = (*w2)->Write(bad);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("point 3: non-finite"), std::string::npos)
      << st.error().message;
}

}  // namespace
}  // namespace pw::io
