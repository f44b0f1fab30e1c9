// rtpi format: bit-exact round trip, rtpi <-> cartesian, streaming reader, bad files.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "core/camera.h"
#include "io/rtpi.h"
#include "io_test_util.h"

namespace pw::io {
namespace {

using test::ExpectError;
using test::TempDir;

RtpiScan MakeScan(int strips, int per_strip, uint32_t seed,
                  core::Vec3d t = {500123.25, 5000456.5, 87.125}) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  RtpiScan s;
  s.name = "station 7";
  core::Quat q =
      core::Normalized(core::Quat{u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5});
  s.pose = {q.w, q.x, q.y, q.z, t};
  for (int k = 0; k < strips; ++k) {
    RtpiStrip st;
    // Azimuths across (-pi, pi), away from the +-pi seam.
    double theta = -3.1 + 6.2 * (k + 0.5) / strips;
    for (int i = 0; i < per_strip; ++i) {
      RtpiSample x;
      x.theta = theta;
      x.phi = -1.5 + 3.0 * (i + u(rng) * 0.5) / per_strip;
      x.r = 0.5 + 80 * u(rng);
      x.intensity = static_cast<float>(u(rng));
      st.samples.push_back(x);
    }
    s.strips.push_back(std::move(st));
  }
  return s;
}

TEST(Rtpi, FileRoundTripIsBitExact) {
  TempDir dir;
  RtpiScan s = MakeScan(40, 25, 1);
  s.strips[3].samples.clear();  // an empty strip survives too
  std::string a = dir.File("a.rtpi"), b = dir.File("b.rtpi");
  ASSERT_TRUE(WriteRtpi(a, s).ok());
  auto back = ReadRtpi(a);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->name, s.name);
  EXPECT_EQ(std::memcmp(&back->pose, &s.pose, sizeof(Pose)), 0);
  ASSERT_EQ(back->strips.size(), s.strips.size());
  for (size_t k = 0; k < s.strips.size(); ++k) {
    ASSERT_EQ(back->strips[k].samples.size(), s.strips[k].samples.size());
    for (size_t i = 0; i < s.strips[k].samples.size(); ++i) {
      const auto &x = s.strips[k].samples[i], &y = back->strips[k].samples[i];
      ASSERT_EQ(x.r, y.r);
      ASSERT_EQ(x.theta, y.theta);
      ASSERT_EQ(x.phi, y.phi);
      ASSERT_EQ(x.intensity, y.intensity);
    }
  }
  ASSERT_TRUE(WriteRtpi(b, *back).ok());
  EXPECT_EQ(test::ReadBytes(a), test::ReadBytes(b));
  // Size: 92 + name + 16 per strip + 20 per sample.
  EXPECT_EQ(test::ReadBytes(a).size(), 92 + s.name.size() + 16 * 40 + 20 * (40 * 25 - 25));
}

// rtpi -> cartesian (world) -> rtpi. The cartesian detour rounds each coordinate to its ulp, so
// errors are relative to the size of the world coordinates, r + |t|.
void CartesianRoundTrip(core::Vec3d t, double tol) {
  TempDir dir;
  RtpiScan s = MakeScan(60, 30, 2, t);
  PointChunk pts = RtpiToPoints(s);
  ASSERT_EQ(pts.size(), 60u * 30u);
  EXPECT_EQ(pts.row[31], 1);
  EXPECT_EQ(pts.col[31], 1);
  // The local point agrees with the spherical definition.
  core::Vec3d local = PoseApplyInverse(s.pose, pts.position[0]);
  const RtpiSample& s0 = s.strips[0].samples[0];
  EXPECT_NEAR(local.z, s0.r * std::sin(s0.phi), 1e-9);
  WriterOptions o;
  o.attributes = kIntensity | kRowCol;
  o.pose = s.pose;
  o.scan_name = s.name;
  std::string path = dir.File("c.rtpi");
  auto w = CreatePointWriter(path, o);
  ASSERT_TRUE(w.ok()) << w.error().message;
  ASSERT_TRUE((*w)->Write(pts).ok());
  ASSERT_TRUE((*w)->Close().ok());
  auto back = ReadRtpi(path);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->name, s.name);
  ASSERT_EQ(back->strips.size(), s.strips.size());
  double scale_t = core::Norm(t);
  double worst_r = 0, worst_phi = 0, worst_arc = 0;
  for (size_t k = 0; k < s.strips.size(); ++k) {
    ASSERT_EQ(back->strips[k].samples.size(), s.strips[k].samples.size());
    for (size_t i = 0; i < s.strips[k].samples.size(); ++i) {
      const auto &x = s.strips[k].samples[i], &y = back->strips[k].samples[i];
      double m = x.r + scale_t;
      worst_r = std::max(worst_r, std::fabs(x.r - y.r) / m);
      worst_phi = std::max(worst_phi, std::fabs(x.phi - y.phi) * x.r / m);
      worst_arc = std::max(worst_arc, std::fabs(x.theta - y.theta) * x.r * std::cos(x.phi) / m);
      ASSERT_EQ(x.intensity, y.intensity);
    }
  }
  EXPECT_LT(worst_r, tol);
  EXPECT_LT(worst_phi, tol);
  EXPECT_LT(worst_arc, tol);
  // And once more to cartesian.
  PointChunk again = RtpiToPoints(*back);
  for (size_t i = 0; i < pts.size(); ++i) {
    ASSERT_LT(core::Norm(again.position[i] - pts.position[i]), tol * (scale_t + 100)) << i;
  }
}

TEST(Rtpi, CartesianAndBackIsExactTo1e12NearOrigin) {
  CartesianRoundTrip({3.5, -2.25, 1.5}, 1e-12);
}
TEST(Rtpi, CartesianAndBackAtUtmCoordinates) {
  CartesianRoundTrip({500123.25, 5000456.5, 87.125}, 1e-12);
}

TEST(Rtpi, WriterWithoutRowColGroupsByAzimuth) {
  TempDir dir;
  RtpiScan s = MakeScan(5, 4, 3);
  PointChunk pts = RtpiToPoints(s);
  pts.attributes = kIntensity;  // no row/col: strips come from theta alone
  pts.row.clear();
  pts.col.clear();
  WriterOptions o;
  o.pose = s.pose;
  std::string path = dir.File("g.rtpi");
  auto w = CreatePointWriter(path, o);
  ASSERT_TRUE(w.ok());
  ASSERT_TRUE((*w)->Write(pts).ok());
  ASSERT_TRUE((*w)->Close().ok());
  auto back = ReadRtpi(path);
  ASSERT_TRUE(back.ok());
  ASSERT_EQ(back->strips.size(), 5u);
  for (const auto& st : back->strips) EXPECT_EQ(st.samples.size(), 4u);
}

TEST(Rtpi, StreamingReaderMatchesRtpiToPoints) {
  TempDir dir;
  RtpiScan s = MakeScan(13, 11, 4);
  std::string path = dir.File("s.rtpi");
  ASSERT_TRUE(WriteRtpi(path, s).ok());
  auto r = OpenPointReader(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)->info().format, "rtpi");
  EXPECT_EQ((*r)->info().declared_points, 143u);
  ASSERT_EQ((*r)->info().scans.size(), 1u);
  EXPECT_EQ((*r)->info().scans[0].name, "station 7");
  auto c = test::ReadChunked(path, 5);
  ASSERT_TRUE(c.ok()) << c.error().message;
  test::ExpectSame(RtpiToPoints(s), *c);
}

TEST(Rtpi, WriteRejectsMixedAzimuthAndBadValues) {
  TempDir dir;
  RtpiScan s = MakeScan(2, 3, 5);
  s.strips[1].samples[2].theta += 1e-3;
  auto st = WriteRtpi(dir.File("m.rtpi"), s);
  ASSERT_FALSE(st.ok());
  EXPECT_TRUE(ExpectError(st.error(), {"strip 1 sample 2", "one azimuth per strip"}));
  s = MakeScan(2, 3, 5);
  s.strips[0].samples[1].r = -1;
  st = WriteRtpi(dir.File("m.rtpi"), s);
  ASSERT_FALSE(st.ok());
  EXPECT_TRUE(ExpectError(st.error(), {"strip 0 sample 1"}));
  EXPECT_FALSE(std::filesystem::exists(dir.File("m.rtpi")));
}

TEST(Rtpi, BadFilesGiveErrors) {
  TempDir dir;
  RtpiScan s = MakeScan(3, 4, 6);
  std::string path = dir.File("ok.rtpi");
  ASSERT_TRUE(WriteRtpi(path, s).ok());
  std::string good = test::ReadBytes(path);
  std::string bad = dir.File("bad.rtpi");
  // Truncations: in the header, in the name, in a strip header, in a sample.
  for (size_t cut :
       {size_t{5}, size_t{50}, size_t{95}, size_t{92 + 9 + 3}, good.size() - 1, good.size() - 25}) {
    test::WriteBytes(bad, good.substr(0, cut));
    auto c = ReadAll(bad);
    ASSERT_FALSE(c.ok()) << cut;
    EXPECT_TRUE(ExpectError(c.error(), {bad.c_str()}));
    EXPECT_FALSE(ReadRtpi(bad).ok()) << cut;
  }
  std::string v = good;
  v[8] = 2;
  test::WriteBytes(bad, v);
  EXPECT_TRUE(ExpectError(ReadRtpi(bad).error(), {"offset 8", "unknown rtpi version 2"}));
  v = good;
  v[1] = 'X';
  test::WriteBytes(bad, v + "x");  // magic wrong: by extension it is still read as rtpi
  EXPECT_TRUE(ExpectError(ReadAll(bad).error(), {"bad magic"}));
  v = good;
  v[80] = static_cast<char>(v[80] + 1);  // total sample count off by one
  test::WriteBytes(bad, v);
  EXPECT_TRUE(ExpectError(ReadRtpi(bad).error(), {"offset 72", "bytes follow the header"}));
  v = good;
  size_t strip0 = 92 + s.name.size();
  v[strip0 + 8] = 5;  // strip 0 claims 5 of its 4 samples: the strips no longer add up
  test::WriteBytes(bad, v);
  EXPECT_FALSE(ReadRtpi(bad).ok());
  EXPECT_FALSE(ReadAll(bad).ok());
  // NaN range.
  v = good;
  double nan = std::nan("");
  std::memcpy(v.data() + strip0 + 16 + 20, &nan, 8);
  test::WriteBytes(bad, v);
  EXPECT_TRUE(ExpectError(ReadAll(bad).error(), {"strip 0 sample 1", "finite"}));
}

}  // namespace
}  // namespace pw::io
