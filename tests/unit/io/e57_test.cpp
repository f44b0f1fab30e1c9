// E57 reader tests on synthetic files written by io/e57_writer (no real data needed).
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <random>
#include <string>

#include "io/e57_pages.h"
#include "io/e57_reader.h"
#include "io/e57_writer.h"
#include "io/rtpi.h"
#include "tools.h"

namespace pw::io {
namespace {

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "pw_e57_" + std::to_string(::getpid()) + "_" + name + ".e57";
}

using ::pw::test::Slurp;

void Dump(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), std::streamsize(bytes.size()));
}

// The logical byte stream of a file (checksums dropped) and back (checksums recomputed).
std::string Logical(const std::string& phys) {
  std::string l;
  for (size_t p = 0; p + e57::kPageSize <= phys.size(); p += e57::kPageSize)
    l.append(phys, p, e57::kPageData);
  return l;
}
std::string Physical(const std::string& logical) {
  std::string out;
  for (size_t p = 0; p < logical.size(); p += e57::kPageData) {
    std::string page = logical.substr(p, e57::kPageData);
    page.resize(e57::kPageSize, '\0');
    e57::StorePageCrc(reinterpret_cast<uint8_t*>(page.data()));
    out += page;
  }
  return out;
}
// Edits a file's logical bytes and rewrites it with valid checksums.
void MutateLogical(const std::string& path, const std::function<void(std::string&)>& fn) {
  std::string l = Logical(Slurp(path));
  fn(l);
  Dump(path, Physical(l));
}
void ReplaceOnce(std::string& s, const std::string& from, const std::string& to) {
  ASSERT_EQ(from.size(), to.size());
  size_t at = s.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  s.replace(at, from.size(), to);
}

struct ReadResult {
  PointChunk points;
  uint64_t skipped = 0;
  ScanInfo info;
};

core::Result<ReadResult> ReadE57(const std::string& path, size_t chunk = 100000) {
  PW_TRY_ASSIGN(auto reader, OpenE57Reader(path));
  ReadResult r;
  r.info = reader->info();
  r.points.attributes = r.info.attributes;
  PointChunk part;
  for (;;) {
    PW_TRY_ASSIGN(size_t n, reader->Read(part, chunk));
    if (n == 0) break;
    if (part.attributes != r.info.attributes) return core::Fail("attributes differ");
    if (n > chunk) return core::Fail("chunk too large");
    for (size_t i = 0; i < part.size(); ++i) r.points.append_from(part, i);
  }
  r.skipped = reader->skipped();
  return r;
}

Pose MakePose(double angle, core::Vec3d axis, core::Vec3d t) {
  axis = core::Normalized(axis);
  Pose p;
  p.qw = std::cos(angle / 2);
  p.qx = axis.x * std::sin(angle / 2);
  p.qy = axis.y * std::sin(angle / 2);
  p.qz = axis.z * std::sin(angle / 2);
  p.t = t;
  return p;
}

// A scan of n points: world = pose(local), local in [-10, 10]^3; exact-valued attributes.
E57WriteScan MakeScan(const std::string& name, const Pose& pose, size_t n, uint32_t seed,
                      uint32_t attrs = kIntensity | kColor | kRowCol) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-10, 10);
  E57WriteScan s;
  s.desc.name = name;
  s.desc.pose = pose;
  s.points.attributes = attrs;
  for (size_t i = 0; i < n; ++i) {
    s.points.position.push_back(PoseApply(pose, {u(rng), u(rng), u(rng)}));
    if (attrs & kIntensity) s.points.intensity.push_back(float(double(rng() % 65536) / 65535.0));
    if (attrs & kColor)
      s.points.color.push_back({uint16_t(rng()), uint16_t(rng()), uint16_t(rng())});
    if (attrs & kRowCol) {
      s.points.row.push_back(int32_t(i / 37));
      s.points.col.push_back(int32_t(i % 37) - 5);
    }
    if (attrs & kNormal) {
      core::Vec3d nd = core::Normalized({u(rng), u(rng), u(rng) + 0.1});
      s.points.normal.push_back({float(nd.x), float(nd.y), float(nd.z)});
    }
  }
  return s;
}

void ExpectAttributesEqual(const PointChunk& want, size_t wi, const PointChunk& got, size_t gi) {
  if (want.has(kIntensity)) {
    EXPECT_EQ(got.intensity[gi], want.intensity[wi]) << "point " << gi;
  }
  if (want.has(kColor)) {
    EXPECT_EQ(got.color[gi], want.color[wi]) << "point " << gi;
  }
  if (want.has(kRowCol)) {
    EXPECT_EQ(got.row[gi], want.row[wi]) << "point " << gi;
    EXPECT_EQ(got.col[gi], want.col[wi]) << "point " << gi;
  }
}

TEST(E57RoundTrip, SeveralScaledIntegerScansWithPoses) {
  const std::string path = TempPath("poses");
  std::vector<E57WriteScan> scans;
  scans.push_back(MakeScan("first", Pose{}, 1500, 1));
  scans.push_back(MakeScan("turned", MakePose(M_PI / 2, {0, 0, 1}, {5, -3, 2}), 2300, 2));
  scans.push_back(MakeScan(
      "utm & <far>", MakePose(0.7, {1, 2, 3}, {500000.123456, 5000000.654321, 312.5}), 900, 3));
  E57WriteOptions o;
  o.scale = 1e-4;
  ASSERT_TRUE(WriteE57(path, scans, o).ok());
  auto r = ReadE57(path, 777);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const ScanInfo& info = r->info;
  EXPECT_EQ(info.format, "e57");
  EXPECT_EQ(info.format_version, "1.0");
  EXPECT_EQ(info.declared_points, 4700u);
  EXPECT_TRUE(info.count_known);
  EXPECT_EQ(info.attributes, uint32_t(kIntensity | kColor | kRowCol | kScanIndex));
  ASSERT_EQ(info.scans.size(), 3u);
  EXPECT_EQ(info.scans[2].name, "utm & <far>");
  EXPECT_EQ(info.scans[1].points, 2300u);
  EXPECT_NEAR(info.scans[1].pose.qw, std::cos(M_PI / 4), 1e-15);
  EXPECT_NEAR(info.scans[1].pose.qz, std::sin(M_PI / 4), 1e-15);
  EXPECT_EQ(info.scans[2].pose.t.x, 500000.123456);
  EXPECT_EQ(info.scans[2].pose.t.y, 5000000.654321);
  ASSERT_EQ(r->points.size(), 4700u);
  EXPECT_EQ(r->skipped, 0u);
  size_t k = 0;
  const double tol = 0.5e-4 * std::sqrt(3.0) + 1e-8;
  for (size_t s = 0; s < scans.size(); ++s) {
    for (size_t i = 0; i < scans[s].points.size(); ++i, ++k) {
      const core::Vec3d d = r->points.position[k] - scans[s].points.position[i];
      ASSERT_LE(core::Norm(d), tol) << "scan " << s << " point " << i;
      ASSERT_TRUE(info.declared_bounds.contains_closed(r->points.position[k]));
      EXPECT_EQ(r->points.scan[k], s);
      ExpectAttributesEqual(scans[s].points, i, r->points, k);
    }
  }
  // The declared bounds are tight around the first scan at least (identity pose).
  EXPECT_LT(info.declared_bounds.min.x, -9.9);
  EXPECT_GT(info.declared_bounds.max.y, 5000000.0);
  std::remove(path.c_str());
}

// GCC 12's SLP vectorizer at -O3 drops a pairwise double(float(x)) round trip; the volatile keeps
// it.
double RoundToFloat(double v) {
  volatile float f = float(v);
  return double(f);
}

TEST(E57RoundTrip, DoubleCoordinatesAreExactAndFloatIsRoundedOnce) {
  for (auto c : {E57Coordinates::kDouble, E57Coordinates::kFloat}) {
    const std::string path = TempPath(c == E57Coordinates::kDouble ? "double" : "float");
    std::vector<E57WriteScan> scans = {MakeScan("a", Pose{}, 3000, 9, kIntensity | kColor)};
    E57WriteOptions o;
    o.coordinates = c;
    o.intensity_bits = 0;  // Float intensity
    o.color_bits = 8;
    for (auto& col : scans[0].points.color)
      col = {uint16_t(col.r / 257 * 257), uint16_t(col.g / 257 * 257), uint16_t(col.b / 257 * 257)};
    ASSERT_TRUE(WriteE57(path, scans, o).ok());
    auto r = ReadE57(path);
    ASSERT_TRUE(r.ok()) << r.error().message;
    ASSERT_EQ(r->points.size(), 3000u);
    for (size_t i = 0; i < 3000; ++i) {
      const core::Vec3d& p = scans[0].points.position[i];
      core::Vec3d w = p;
      if (c == E57Coordinates::kFloat)
        w = {RoundToFloat(p.x), RoundToFloat(p.y), RoundToFloat(p.z)};
      ASSERT_EQ(r->points.position[i], w) << i;
      ExpectAttributesEqual(scans[0].points, i, r->points, i);
    }
    std::remove(path.c_str());
  }
}

TEST(E57RoundTrip, SphericalCoordinatesBecomeCartesianInDouble) {
  const std::string path = TempPath("spherical");
  const Pose pose = MakePose(-1.1, {0.3, -1, 0.2}, {10, 20, 30});
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> r01(0, 1);
  E57WriteScan s;
  s.desc.name = "sph";
  s.desc.pose = pose;
  s.points.attributes = kIntensity;
  for (int i = 0; i < 4000; ++i) {
    s.spherical.push_back(
        {0.5 + 50 * r01(rng), -M_PI + 2 * M_PI * r01(rng), -M_PI / 2 + M_PI * r01(rng)});
    s.points.intensity.push_back(float(double(i % 65536) / 65535.0));
  }
  for (auto c : {E57Coordinates::kDouble, E57Coordinates::kScaledInteger}) {
    E57WriteOptions o;
    o.coordinates = c;
    ASSERT_TRUE(WriteE57(path, {s}, o).ok());
    auto r = ReadE57(path);
    ASSERT_TRUE(r.ok()) << r.error().message;
    ASSERT_EQ(r->points.size(), s.spherical.size());
    // Quantisation of ScaledInteger: range 1e-4 m, angles 1e-7 rad at up to 50.5 m.
    const double tol = c == E57Coordinates::kDouble ? 1e-9 : 0.5e-4 + 2 * 50.5 * 0.5e-7 + 1e-9;
    for (size_t i = 0; i < s.spherical.size(); ++i) {
      const auto& q = s.spherical[i];
      core::Vec3d local{q.x * std::cos(q.z) * std::cos(q.y), q.x * std::cos(q.z) * std::sin(q.y),
                        q.x * std::sin(q.z)};
      ASSERT_LE(core::Norm(r->points.position[i] - PoseApply(pose, local)), tol) << i;
      EXPECT_EQ(r->points.intensity[i], s.points.intensity[i]);
    }
  }
  std::remove(path.c_str());
}

TEST(E57RoundTrip, InvalidStatesAreSkippedAndCounted) {
  for (bool spherical : {false, true}) {
    const std::string path = TempPath(spherical ? "invalid_sph" : "invalid_cart");
    E57WriteScan s = MakeScan("inv", Pose{}, 2000, 5, kRowCol);
    if (spherical) {
      for (const auto& p : s.points.position) {
        RtpiSample q = LocalToRtpi(p, 0);
        s.spherical.push_back({q.r, q.theta, q.phi});
      }
    }
    uint64_t bad = 0;
    for (size_t i = 0; i < 2000; ++i) {
      uint8_t st = i % 5 == 1 ? 1 : (i % 7 == 3 ? 2 : 0);
      s.invalid_state.push_back(st);
      bad += st != 0;
    }
    E57WriteOptions o;
    o.coordinates = E57Coordinates::kDouble;
    ASSERT_TRUE(WriteE57(path, {s}, o).ok());
    auto r = ReadE57(path, 333);
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_EQ(r->info.declared_points, 2000u);
    EXPECT_EQ(r->skipped, bad);
    ASSERT_EQ(r->points.size(), 2000u - bad);
    size_t k = 0;
    for (size_t i = 0; i < 2000; ++i) {
      if (s.invalid_state[i] != 0) continue;
      ASSERT_LE(core::Norm(r->points.position[k] - s.points.position[i]), 1e-12) << i;
      EXPECT_EQ(r->points.row[k], s.points.row[i]);
      EXPECT_EQ(r->points.col[k], s.points.col[i]);
      ++k;
    }
    std::remove(path.c_str());
  }
}

// Counts the data packets of the first scan's section (the writer puts it at logical 48).
size_t CountDataPackets(const std::string& logical, size_t* empty_packets) {
  const auto* b = reinterpret_cast<const uint8_t*>(logical.data());
  const uint64_t end = 48 + e57::LoadU64(b + 48 + 8);
  uint64_t at = 0;
  e57::PhysicalToLogical(e57::LoadU64(b + 48 + 16), &at);
  size_t data = 0;
  *empty_packets = 0;
  while (at < end) {
    if (b[at] == 1) ++data;
    if (b[at] == 2) ++*empty_packets;
    at += uint64_t(e57::LoadU16(b + at + 2)) + 1;
  }
  return data;
}

TEST(E57RoundTrip, OddBitWidthsCrossByteAndPacketBoundaries) {
  const std::string path = TempPath("bits");
  std::mt19937 rng(6);
  const double scale = 1e-3;
  E57WriteScan s;
  s.desc.name = "bits";
  s.points.attributes = kIntensity | kRowCol;
  const size_t n = 5000;
  for (size_t i = 0; i < n; ++i) {
    int64_t x = i == 0 ? 0 : (i == 1 ? 8191 : int64_t(rng() % 8192));                  // 13 bits
    int64_t y = i == 0 ? -65536 : (i == 1 ? 65535 : int64_t(rng() % 131072) - 65536);  // 17 bits
    s.points.position.push_back({double(x) * scale, double(y) * scale, 0.25});         // z: 0 bits
    s.points.intensity.push_back(float(double(rng() % 8192) / 8191.0));                // 13 bits
    s.points.row.push_back(i == 0 ? 0 : (i == 1 ? 8191 : int32_t(rng() % 8192)));
    s.points.col.push_back(i == 0 ? 0 : (i == 1 ? 131071 : int32_t(rng() % 131072)));
  }
  E57WriteOptions o;
  o.scale = scale;
  o.intensity_bits = 13;
  o.packet_bytes = 64;
  o.empty_packets = true;
  ASSERT_TRUE(WriteE57(path, {s}, o).ok());
  const std::string logical = Logical(Slurp(path));
  EXPECT_NE(logical.find("<cartesianX type=\"ScaledInteger\" minimum=\"0\" maximum=\"8191\""),
            std::string::npos);
  EXPECT_NE(logical.find("<cartesianY type=\"ScaledInteger\" minimum=\"-65536\" maximum=\"65535\""),
            std::string::npos);
  EXPECT_NE(logical.find("<cartesianZ type=\"ScaledInteger\" minimum=\"250\" maximum=\"250\""),
            std::string::npos);
  EXPECT_NE(logical.find("<columnIndex type=\"Integer\" minimum=\"0\" maximum=\"131071\""),
            std::string::npos);
  size_t empty = 0;
  const size_t packets = CountDataPackets(logical, &empty);
  EXPECT_GT(packets, 1000u);  // values straddle hundreds of packet boundaries
  EXPECT_EQ(empty, packets);
  for (size_t chunk : {size_t(1), size_t(97), size_t(100000)}) {
    auto r = ReadE57(path, chunk);
    ASSERT_TRUE(r.ok()) << r.error().message;
    ASSERT_EQ(r->points.size(), n);
    for (size_t i = 0; i < n; ++i) {
      ASSERT_EQ(r->points.position[i].x, s.points.position[i].x) << i;
      ASSERT_EQ(r->points.position[i].y, s.points.position[i].y) << i;
      ASSERT_EQ(r->points.position[i].z, 250 * scale) << i;
      ASSERT_EQ(r->points.intensity[i], s.points.intensity[i]) << i;
      ASSERT_EQ(r->points.row[i], s.points.row[i]) << i;
      ASSERT_EQ(r->points.col[i], s.points.col[i]) << i;
    }
  }
  std::remove(path.c_str());
}

TEST(E57RoundTrip, NormalsFollowThePoseRotation) {
  const std::string path = TempPath("normals");
  const Pose pose = MakePose(0.9, {1, 0, 1}, {1, 2, 3});
  std::vector<E57WriteScan> scans = {MakeScan("n", pose, 500, 7, kNormal)};
  E57WriteOptions o;
  o.coordinates = E57Coordinates::kDouble;
  ASSERT_TRUE(WriteE57(path, scans, o).ok());
  auto r = ReadE57(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->info.attributes, uint32_t(kNormal | kScanIndex));
  for (size_t i = 0; i < 500; ++i) {
    const auto& a = r->points.normal[i];
    const auto& b = scans[0].points.normal[i];
    EXPECT_NEAR(a.x, b.x, 1e-6);
    EXPECT_NEAR(a.y, b.y, 1e-6);
    EXPECT_NEAR(a.z, b.z, 1e-6);
  }
  std::remove(path.c_str());
}

TEST(E57RoundTrip, EmptyScansAndNoScans) {
  const std::string path = TempPath("empty");
  ASSERT_TRUE(WriteE57(path, {}).ok());
  auto r = ReadE57(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->info.declared_points, 0u);
  EXPECT_TRUE(r->info.scans.empty());
  EXPECT_EQ(r->points.size(), 0u);
  std::vector<E57WriteScan> scans = {MakeScan("none", Pose{}, 0, 1),
                                     MakeScan("some", Pose{}, 10, 2)};
  ASSERT_TRUE(WriteE57(path, scans).ok());
  r = ReadE57(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->info.scans.size(), 2u);
  ASSERT_EQ(r->points.size(), 10u);
  EXPECT_EQ(r->points.scan[0], 1);
  std::remove(path.c_str());
}

TEST(E57RoundTrip, NormalisationUsesTheScanLimits) {
  const std::string path = TempPath("limits");
  E57WriteScan s = MakeScan("lim", Pose{}, 400, 12, kIntensity | kColor);
  ASSERT_TRUE(WriteE57(path, {s}).ok());
  // Halve the declared intensity and red maxima: values double and clamp at 1 / 65535.
  MutateLogical(path, [](std::string& l) {
    ReplaceOnce(l, "<intensityMaximum type=\"Integer\">65535<",
                "<intensityMaximum type=\"Integer\">32767<");
    ReplaceOnce(l, "<colorRedMaximum type=\"Integer\">65535<",
                "<colorRedMaximum type=\"Integer\">32767<");
  });
  auto r = ReadE57(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->points.size(), 400u);
  for (size_t i = 0; i < 400; ++i) {
    const double raw_i = std::round(double(s.points.intensity[i]) * 65535);
    EXPECT_EQ(r->points.intensity[i], float(std::min(1.0, raw_i / 32767.0))) << i;
    const double red = std::min(65535.0, std::round(s.points.color[i].r / 32767.0 * 65535.0));
    EXPECT_EQ(r->points.color[i].r, uint16_t(red)) << i;
    EXPECT_EQ(r->points.color[i].g, s.points.color[i].g) << i;
  }
  std::remove(path.c_str());
}

TEST(E57RoundTrip, ScansWithDifferentAttributesAreZeroFilled) {
  const std::string path = TempPath("mixed");
  std::vector<E57WriteScan> scans = {
      MakeScan("xyz", Pose{}, 50, 13, 0),
      MakeScan("all", Pose{}, 60, 14, kIntensity | kColor | kRowCol)};
  ASSERT_TRUE(WriteE57(path, scans).ok());
  auto r = ReadE57(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->info.attributes, uint32_t(kIntensity | kColor | kRowCol | kScanIndex));
  ASSERT_EQ(r->points.size(), 110u);
  for (size_t i = 0; i < 50; ++i) {
    EXPECT_EQ(r->points.intensity[i], 0.f);
    EXPECT_EQ(r->points.color[i], Rgb16{});
    EXPECT_EQ(r->points.row[i], 0);
    EXPECT_EQ(r->points.scan[i], 0);
  }
  for (size_t i = 0; i < 60; ++i) {
    ExpectAttributesEqual(scans[1].points, i, r->points, 50 + i);
    EXPECT_EQ(r->points.scan[50 + i], 1);
  }
  std::remove(path.c_str());
}

TEST(E57Writer, StreamingWriterRoundTripsAndNeverLeavesPartialFiles) {
  for (bool bounded : {false, true}) {
    const std::string path = TempPath(bounded ? "stream_scaled" : "stream_double");
    E57WriteScan s = MakeScan("x", Pose{}, 2500, 8, kIntensity | kColor | kRowCol);
    WriterOptions wo;
    wo.attributes = kIntensity | kColor | kRowCol;
    if (bounded) wo.bounds = core::Box3d({-10, -10, -10}, {10, 10, 10});
    {
      auto w = CreateE57Writer(path, wo);
      ASSERT_TRUE(w.ok()) << w.error().message;
      PointChunk part;
      part.attributes = s.points.attributes;
      for (size_t i = 0; i < s.points.size(); ++i) {
        part.append_from(s.points, i);
        if (part.size() == 1000 || i + 1 == s.points.size()) {
          ASSERT_TRUE((*w)->Write(part).ok());
          part.clear();
        }
      }
      EXPECT_NE(::access(path.c_str(), F_OK), 0);  // nothing at the target before Close
      ASSERT_TRUE((*w)->Close().ok());
    }
    auto r = ReadE57(path);
    ASSERT_TRUE(r.ok()) << r.error().message;
    ASSERT_EQ(r->points.size(), 2500u);
    for (size_t i = 0; i < 2500; ++i) {
      ASSERT_LE(core::Norm(r->points.position[i] - s.points.position[i]), bounded ? 1e-4 : 0.0);
      ExpectAttributesEqual(s.points, i, r->points, i);
    }
    std::remove(path.c_str());
  }
  const std::string path = TempPath("stream_abandoned");
  {
    WriterOptions wo;
    auto w = CreateE57Writer(path, wo);
    ASSERT_TRUE(w.ok());
    PointChunk c;
    c.position.push_back({1, 2, 3});
    ASSERT_TRUE((*w)->Write(c).ok());
  }
  EXPECT_NE(::access(path.c_str(), F_OK), 0);
  EXPECT_NE(::access((path + ".tmp").c_str(), F_OK), 0);
}

// ---- bad input -----------------------------------------------------------------------------

std::string WriteSample(const std::string& name, size_t n = 3000) {
  const std::string path = TempPath(name);
  EXPECT_TRUE(WriteE57(path, {MakeScan("s", MakePose(0.3, {0, 0, 1}, {1, 1, 1}), n, 11)}).ok());
  return path;
}

std::string ErrorOf(const std::string& path) {
  auto r = ReadE57(path);
  return r.ok() ? std::string("(no error)") : r.error().message;
}

#define EXPECT_ERROR(path, ...)                                                     \
  do {                                                                              \
    const std::string msg_ = ErrorOf(path);                                         \
    EXPECT_EQ(msg_.rfind(path, 0), 0u) << msg_;                                     \
    EXPECT_EQ(msg_.find('\n'), std::string::npos) << msg_;                          \
    for (const char* part_ : {__VA_ARGS__})                                         \
      EXPECT_NE(msg_.find(part_), std::string::npos) << msg_ << " lacks " << part_; \
  } while (0)

TEST(E57Errors, BadChecksumNamesThePage) {
  const std::string path = WriteSample("crc");
  std::string bytes = Slurp(path);
  ASSERT_GT(bytes.size(), 8 * e57::kPageSize);
  bytes[5 * e57::kPageSize + 100] ^= 0x10;  // inside point data
  Dump(path, bytes);
  EXPECT_ERROR(path, "page at physical offset 5120", "bad checksum");
  bytes = Slurp(path);
  bytes[5 * e57::kPageSize + 100] ^= 0x10;
  bytes[e57::kPageSize - 2] ^= 0x01;  // the stored checksum of page 0
  Dump(path, bytes);
  EXPECT_ERROR(path, "page at physical offset 0", "bad checksum");
  bytes[e57::kPageSize - 2] ^= 0x01;
  Dump(path, bytes);
  EXPECT_EQ(ErrorOf(path), "(no error)");
  std::remove(path.c_str());
}

TEST(E57Errors, TruncatedFiles) {
  const std::string path = WriteSample("trunc");
  const std::string bytes = Slurp(path);
  Dump(path, bytes.substr(0, bytes.size() - e57::kPageSize));
  EXPECT_ERROR(path, "filePhysicalLength", "truncated");
  Dump(path, bytes.substr(0, bytes.size() - 1));
  EXPECT_ERROR(path, "truncated");
  Dump(path, bytes.substr(0, 20));
  EXPECT_ERROR(path, "shorter than the 48-byte E57 header");
  Dump(path, "");
  EXPECT_ERROR(path, "shorter than");
  std::remove(path.c_str());
}

TEST(E57Errors, HeaderFields) {
  const std::string path = WriteSample("header");
  const std::string good = Slurp(path);
  std::string bad = good;
  bad[4] = 'X';
  Dump(path, bad);
  EXPECT_ERROR(path, "offset 0", "signature");
  auto patch = [&](size_t at, uint64_t v, int bytes) {
    Dump(path, good);
    MutateLogical(path, [&](std::string& l) {
      for (int i = 0; i < bytes; ++i) l[at + size_t(i)] = char(v >> (8 * i));
    });
  };
  patch(8, 2, 4);
  EXPECT_ERROR(path, "offset 8", "major version 2");
  patch(40, 512, 8);
  EXPECT_ERROR(path, "page size 512");
  patch(32, 1u << 30, 8);
  EXPECT_ERROR(path, "xmlLogicalLength", "past the end");
  patch(24, good.size() + 8, 8);
  EXPECT_ERROR(path, "xmlPhysicalOffset");
  patch(24, 1021, 8);  // points into page 0's checksum
  EXPECT_ERROR(path, "xmlPhysicalOffset 1021");
  patch(16, good.size() + 1024, 8);
  EXPECT_ERROR(path, "truncated");
  std::remove(path.c_str());
}

TEST(E57Errors, XmlProblemsNameTheElement) {
  const std::string path = WriteSample("xml");
  const std::string good = Slurp(path);
  auto edit = [&](const std::string& from, const std::string& to) {
    Dump(path, good);
    MutateLogical(path, [&](std::string& l) { ReplaceOnce(l, from, to); });
  };
  edit("</e57Root>", "</e57Roox>");
  EXPECT_ERROR(path, "XML section", "does not match");
  edit("<codecs type=\"Vector\" allowHeterogeneousChildren=\"1\"/>",
       "<codecs type=\"Vector\"><c><zLibCodec/></c></codecs>    ");
  EXPECT_ERROR(path, "data3D/0/points/codecs/0", "zLibCodec", "not supported");
  edit("<cartesianX type=\"ScaledInteger\"", "<cartesianQ type=\"ScaledInteger\"");
  EXPECT_ERROR(path, "data3D/0/points/prototype", "neither cartesianX");
  Dump(path, good);
  MutateLogical(path, [&](std::string& l) {
    ReplaceOnce(l, "<w type=\"Float\">", "<q type=\"Float\">");
    ReplaceOnce(l, "</w>", "</q>");
  });
  EXPECT_ERROR(path, "data3D/0/pose/rotation", "missing w");
  edit("<name type=\"String\">s</name>", "<name type=\"String\">s</nam3>");
  EXPECT_ERROR(path, "XML section at physical offset", "XML byte", "does not match <name>");
  std::remove(path.c_str());
}

TEST(E57Errors, PrototypeAndDataDisagree) {
  const std::string path = WriteSample("proto");
  const std::string good = Slurp(path);
  auto edit = [&](const std::string& from, const std::string& to) {
    Dump(path, good);
    MutateLogical(path, [&](std::string& l) { ReplaceOnce(l, from, to); });
  };
  edit("recordCount=\"3000\"", "recordCount=\"9000\"");
  EXPECT_ERROR(path, "section at physical offset 48", "recordCount 9000 needs more data");
  // Rows go up to 3000/37 = 81: a smaller maximum with the same bit width (7 bits) is exceeded.
  edit("<rowIndex type=\"Integer\" minimum=\"0\" maximum=\"81\"",
       "<rowIndex type=\"Integer\" minimum=\"0\" maximum=\"70\"");
  EXPECT_ERROR(path, "record", "rowIndex value exceeds the prototype's maximum 70");
  edit("minimum=\"0\" maximum=\"81\"", "minimum=\"0\" maximum=\"-1\"");
  EXPECT_ERROR(path, "rowIndex", "greater than maximum");
  edit("<intensity type=\"Integer\"", "<intensity type=\"Blobber\"");
  EXPECT_ERROR(path, "intensity", "not allowed in a CompressedVector prototype");
}

// Gives the first packet's colorBlue bytes (bytestream 6) to colorGreen (5): the packet stays well
// formed, every bit pattern is a valid 16-bit colour, and colorBlue runs out before the end.
void MoveBlueBytes(std::string& l) {
  auto* b = reinterpret_cast<uint8_t*>(l.data());
  const uint16_t green = e57::LoadU16(b + 86 + 2 * 5), blue = e57::LoadU16(b + 86 + 2 * 6);
  ASSERT_GT(blue, 0);
  e57::StoreU16(b + 86 + 2 * 5, uint16_t(green + blue));
  e57::StoreU16(b + 86 + 2 * 6, 0);
}

TEST(E57Errors, BinarySectionAndPackets) {
  const std::string path = WriteSample("packets");
  const std::string good = Slurp(path);
  auto patch = [&](const std::function<void(std::string&)>& fn) {
    Dump(path, good);
    MutateLogical(path, fn);
  };
  patch([](std::string& l) { l[48] = 3; });
  EXPECT_ERROR(path, "section at physical offset 48", "sectionId is 3");
  patch([](std::string& l) {
    for (int i = 0; i < 8; ++i) l[56 + size_t(i)] = char(0x7F);
  });
  EXPECT_ERROR(path, "sectionLogicalLength", "past the end");
  patch([](std::string& l) { l[80] = 9; });  // first packet's type
  EXPECT_ERROR(path, "packet at physical offset 80", "unknown packet type 9");
  patch([](std::string& l) {
    l[84] = 4;
    l[85] = 0;
  });  // bytestreamCount
  EXPECT_ERROR(path, "packet at physical offset 80", "4 bytestreams", "prototype has 9 fields");
  patch([](std::string& l) {
    l[86] = char(0xFF);
    l[87] = char(0x7F);
  });  // first buffer length
  EXPECT_ERROR(path, "packet at physical offset 80", "overflow the packet");
  patch(MoveBlueBytes);
  EXPECT_ERROR(path, "data3D/0/points: bytestream 6 (colorBlue) ends at record", "of 3000",
               "section ends at physical offset");
  patch([](std::string& l) {
    l[82] = char(0xFF);
    l[83] = char(0xFF);
  });  // packet length 65536
  // Either the section ends first or the next "packet" is garbage: both are clear errors.
  const std::string msg = ErrorOf(path);
  EXPECT_EQ(msg.rfind(path, 0), 0u) << msg;
  EXPECT_NE(msg.find("packet"), std::string::npos) << msg;
  std::remove(path.c_str());
}

TEST(E57Errors, ReaderStaysFailedAfterAnError) {
  const std::string path = WriteSample("sticky");
  MutateLogical(path, MoveBlueBytes);
  auto reader = OpenE57Reader(path);
  ASSERT_TRUE(reader.ok()) << reader.error().message;
  PointChunk c;
  size_t total = 0;
  core::Result<size_t> r = size_t(0);
  for (int i = 0; i < 1000; ++i) {
    r = (*reader)->Read(c, 100);
    if (!r.ok()) break;
    total += *r;
  }
  ASSERT_FALSE(r.ok());
  EXPECT_GT(total, 0u);
  EXPECT_LT(total, 3000u);
  EXPECT_FALSE((*reader)->Read(c, 1000).ok());
  EXPECT_TRUE(c.empty());
  std::remove(path.c_str());
}

}  // namespace
}  // namespace pw::io
