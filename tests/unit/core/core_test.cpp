#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>

#include "core/box.h"
#include "core/file.h"
#include "core/format.h"
#include "core/result.h"
#include "temp_dir.h"

namespace pw::core {
namespace {

Result<int> Half(int x) {
  if (x % 2) return Fail("half: ", std::to_string(x), " is odd");
  return x / 2;
}

Result<int> Quarter(int x) {
  PW_TRY_ASSIGN(int h, Half(x));
  PW_TRY_ASSIGN(int q, Half(h));
  return q;
}

// The text reads back to the very same bits, for hard values and for random bit patterns.
template <class T, class Bits>
void ExpectRoundTrip(T v) {
  const std::string s = FormatNumber(v);
  T back{};
  const auto r = std::from_chars(s.data(), s.data() + s.size(), back);
  ASSERT_EQ(r.ec, std::errc()) << s;
  ASSERT_EQ(r.ptr, s.data() + s.size()) << s;
  Bits a, b;
  std::memcpy(&a, &v, sizeof v);
  std::memcpy(&b, &back, sizeof back);
  EXPECT_EQ(a, b) << s;
}

TEST(Format, NumbersReadBackToTheSameBits) {
  using L = std::numeric_limits<double>;
  for (double v : {0.0, -0.0, 0.1, 1.0 / 3, 2.0 / 3, 1e-310, L::denorm_min(), L::min(), L::max(),
                   -L::max(), L::epsilon(), 9007199254740993.0, 123456789.123456789, 1e22, 1e23})
    ExpectRoundTrip<double, uint64_t>(v);
  using F = std::numeric_limits<float>;
  for (float v : {0.1f, 1.0f / 3, F::denorm_min(), F::min(), F::max(), 16777217.0f})
    ExpectRoundTrip<float, uint32_t>(v);
  std::mt19937_64 rng(7);
  for (int i = 0; i < 20000; ++i) {
    const uint64_t bits = rng();
    double v;
    std::memcpy(&v, &bits, 8);
    if (std::isfinite(v)) ExpectRoundTrip<double, uint64_t>(v);
    const auto b32 = uint32_t(bits >> 32);
    float f;
    std::memcpy(&f, &b32, 4);
    if (std::isfinite(f)) ExpectRoundTrip<float, uint32_t>(f);
  }
}

TEST(Format, ShortestFormWithoutLocale) {
  EXPECT_EQ(FormatNumber(0.1), "0.1");
  EXPECT_EQ(FormatNumber(0.1f), "0.1");  // a float as a float, not as the double 0.100000001...
  EXPECT_EQ(FormatNumber(-0.0), "-0");
  EXPECT_EQ(FormatNumber(1e-7), "1e-07");
  // The shorter of the fixed and the exponent form: 300000 is "3e+05" (io::FormatDouble, which
  // keeps "300000" for messages, is the one other form).
  EXPECT_EQ(FormatNumber(300000.0), "3e+05");
  EXPECT_EQ(FormatNumber(123456.0), "123456");
  EXPECT_EQ(FormatNumber(uint8_t(7)), "7");
  EXPECT_EQ(FormatNumber(int64_t(-9007199254740993)), "-9007199254740993");
  std::string s = "x=";
  AppendNumber(s, 2.5);
  EXPECT_EQ(s, "x=2.5");
}

TEST(Result, PropagatesTheFirstError) {
  EXPECT_EQ(*Quarter(8), 2);
  auto r = Quarter(6);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "half: 3 is odd");
}

// Numbers in a message are digits, whatever their type; a char stays a character.
TEST(Result, FailWritesNumbersAsDigits) {
  const uint8_t format = 10;
  EXPECT_EQ(Fail("f.las: point format ", format, ", version ", 1.5, ", node ", int64_t(-7), ' ',
                 size_t(3), "!")
                .message,
            "f.las: point format 10, version 1.5, node -7 3!");
}

TEST(Box, EmptyUntilExtended) {
  Box3d b;
  EXPECT_TRUE(b.empty());
  b.extend(Vec3d{1, 2, 3});
  EXPECT_FALSE(b.empty());
  EXPECT_EQ(b.size(), (Vec3d{0, 0, 0}));
  b.extend(Vec3d{-1, 0, 5});
  EXPECT_EQ(b.min, (Vec3d{-1, 0, 3}));
  EXPECT_EQ(b.max, (Vec3d{1, 2, 5}));
  EXPECT_TRUE(b.contains_closed({1, 2, 5}));
  EXPECT_FALSE(b.contains_closed({1, 2, 5.0000001}));
}

}  // namespace
}  // namespace pw::core

#include <cmath>

#include "core/camera.h"

namespace pw::core {
namespace {

TEST(Camera, FrustumPlanesAgreeWithProjection) {
  View v;
  v.position = {500000.25, 5000000.5, 10};
  v.orientation = LookRotation({1, 2, -0.3}, {0, 0, 1});
  v.fov_y = 0.9;
  v.aspect = 1.5;
  v.near_plane = 0.5;
  v.far_plane = 200;
  Frustum fr = v.frustum();
  Mat4d pv = Mul(ProjectionMatrix(fr), ViewMatrix(v));
  auto planes = FrustumPlanes(v, fr);
  uint64_t s = 12345;
  auto rnd = [&] {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return (s >> 11) * 0x1.0p-53;
  };
  int inside = 0;
  for (int i = 0; i < 20000; ++i) {
    Vec3d p = v.position + Vec3d{rnd() * 400 - 200, rnd() * 400 - 200, rnd() * 400 - 200};
    Vec3d ndc = TransformPoint(pv, p);
    Vec3d cam = TransformPoint(ViewMatrix(v), p);
    bool in_ndc = cam.z < 0 && std::abs(ndc.x) <= 1 && std::abs(ndc.y) <= 1 && std::abs(ndc.z) <= 1;
    bool in_planes = true;
    for (const auto& pl : planes) in_planes = in_planes && Dot(pl.n, p) + pl.d >= 0;
    // Points within 1e-9 of a face may disagree by rounding; none should here.
    EXPECT_EQ(in_ndc, in_planes) << p.x << " " << p.y << " " << p.z;
    inside += in_ndc;
  }
  EXPECT_GT(inside, 50);  // the sample actually exercises the inside
}

TEST(Camera, LookRotationLooksDownMinusZ) {
  Vec3d fwd = Normalized(Vec3d{0.3, -1, 0.2});
  Quat q = LookRotation(fwd, {0, 0, 1});
  Vec3d f = Rotate(q, {0, 0, -1});
  EXPECT_NEAR(Norm(f - fwd), 0, 1e-14);
  EXPECT_GT(Rotate(q, {0, 1, 0}).z, 0);  // camera up has a positive world-z part
}

TEST(Camera, SlerpIsStableForNearlyIdenticalAndOppositeQuaternions) {
  Quat a = FromAxisAngle({0, 0, 1}, 0.3);
  Quat b = FromAxisAngle({0, 0, 1}, 0.3 + 1e-12);
  Quat m = Slerp(a, b, 0.5);
  EXPECT_TRUE(std::isfinite(m.w) && std::isfinite(m.x) && std::isfinite(m.y) && std::isfinite(m.z));
  EXPECT_NEAR(m.w, a.w, 1e-12);
  // -a is the same rotation as a: interpolating a -> -a must stay at a, not pass through 180 deg.
  Quat na{-a.w, -a.x, -a.y, -a.z};
  Quat h = Slerp(a, na, 0.5);
  Vec3d v = Rotate(h, {1, 0, 0}), va = Rotate(a, {1, 0, 0});
  EXPECT_NEAR(Norm(v - va), 0, 1e-12);
  // A quarter turn interpolates to an eighth turn.
  Quat c = Slerp(Quat{}, FromAxisAngle({0, 0, 1}, M_PI / 2), 0.5);
  EXPECT_NEAR(2 * std::atan2(std::hypot(c.x, std::hypot(c.y, c.z)), c.w), M_PI / 4, 1e-14);
}

}  // namespace
}  // namespace pw::core

TEST(File, AtomicWriteReplacesWholeAndReadsBack) {
  const pw::test::TempDir tmp;
  const std::string dir = tmp.path(), path = dir + "/a.bin";
  ASSERT_TRUE(pw::core::WriteFileAtomic(path, "old contents").ok());
  const std::string zeros(3, '\0');
  ASSERT_TRUE(pw::core::WriteFileAtomic(path, {"new", zeros, "tail"}).ok());
  auto back = pw::core::ReadWholeFile(path);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(*back, std::string("new") + zeros + "tail");
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
}

TEST(File, FailedWriteKeepsTheOldFileAndNamesIt) {
  const pw::test::TempDir tmp;
  const std::string dir = tmp.path();
  // A directory where the file should go: the rename must fail, the temporary must go, and the
  // directory must stay.
  const std::string target = dir + "/target";
  std::filesystem::create_directories(target + "/inside");
  auto s = pw::core::WriteFileAtomic(target, "data");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find(target), std::string::npos) << s.error().message;
  EXPECT_FALSE(std::filesystem::exists(target + ".tmp"));
  EXPECT_TRUE(std::filesystem::is_directory(target + "/inside"));
  // A missing directory: the error names the temporary's path and says why.
  auto m = pw::core::WriteFileAtomic(dir + "/missing/x.bin", "data");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().message.find("missing/x.bin"), std::string::npos) << m.error().message;
  auto r = pw::core::ReadWholeFile(dir + "/absent");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("absent: cannot open"), std::string::npos);
}

TEST(File, FullDiskIsAnErrorNotAPartialFile) {
  // /dev/full accepts the open and fails every write with ENOSPC.
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  auto s = pw::core::WriteFileDurable("/dev/full", "x", 1);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("/dev/full: write failed"), std::string::npos)
      << s.error().message;
}

namespace pw::core {
namespace {

// Bytes with a position-dependent pattern, so that a misplaced or lost block shows.
std::string Pattern(size_t n, unsigned seed) {
  std::string s(n, '\0');
  for (size_t i = 0; i < n; ++i) s[i] = char((i * 131 + seed) % 251);
  return s;
}

TEST(AtomicFileWriter, StreamsRewritesAndCommitsWhole) {
  const pw::test::TempDir tmp;
  const std::string dir = tmp.path(), path = dir + "/big.bin";
  ASSERT_TRUE(WriteFileAtomic(path, "old").ok());
  // Small appends stay in the buffer, a block larger than the buffer goes straight through,
  // and the rewrites land in both the flushed and the still-buffered part.
  const std::string a = Pattern(1000, 1), big = Pattern(700000, 2), c = Pattern(5000, 3);
  std::string expect = a + big + c;
  {
    AtomicFileWriter w;
    ASSERT_TRUE(w.Open(path).ok());
    EXPECT_EQ(w.temp_path(), path + ".tmp");
    ASSERT_TRUE(w.Write(a).ok());
    ASSERT_TRUE(w.Write(big).ok());
    ASSERT_TRUE(w.Write(c).ok());
    EXPECT_EQ(w.size(), expect.size());
    ASSERT_TRUE(w.WriteAt(0, "HEAD", 4).ok());
    ASSERT_TRUE(w.WriteAt(expect.size() - 4, "TAIL", 4).ok());
    expect.replace(0, 4, "HEAD");
    expect.replace(expect.size() - 4, 4, "TAIL");
    std::string back(8, '\0');
    ASSERT_TRUE(w.ReadAt(expect.size() - 8, back.data(), back.size()).ok());
    EXPECT_EQ(back, expect.substr(expect.size() - 8));
    // Until the commit, readers of `path` see the old file.
    EXPECT_EQ(*ReadWholeFile(path), "old");
    EXPECT_TRUE(std::filesystem::exists(path + ".tmp"));
    ASSERT_TRUE(w.Commit().ok());
    EXPECT_FALSE(w.is_open());
    EXPECT_FALSE(w.Write("x", 1).ok());
  }
  auto got = ReadWholeFile(path);
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(got->size(), expect.size());
  EXPECT_TRUE(*got == expect);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
}

TEST(AtomicFileWriter, WithoutCommitTheOldFileStaysAndTheTemporaryGoes) {
  const pw::test::TempDir tmp;
  const std::string dir = tmp.path(), path = dir + "/a.txt";
  ASSERT_TRUE(WriteFileAtomic(path, "old").ok());
  {
    AtomicFileWriter w;
    ASSERT_TRUE(w.Open(path).ok());
    ASSERT_TRUE(w.Write(Pattern(600000, 4)).ok());
    // Rewrites and reads stay inside what was written.
    auto past = w.WriteAt(599999, "ab", 2);
    ASSERT_FALSE(past.ok());
    EXPECT_NE(past.error().message.find(path + ".tmp: offset 599999"), std::string::npos)
        << past.error().message;
    char b[4];
    EXPECT_FALSE(w.ReadAt(600000, b, 1).ok());
  }
  EXPECT_EQ(*ReadWholeFile(path), "old");
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  // A missing directory: the open fails and names the temporary.
  AtomicFileWriter m;
  auto s = m.Open(dir + "/missing/x.bin");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("missing/x.bin.tmp: cannot create: "), std::string::npos)
      << s.error().message;
}

TEST(AtomicFileWriter, FailedRenameNamesTheFileAndRemovesTheTemporary) {
  const pw::test::TempDir tmp;
  const std::string dir = tmp.path(), target = dir + "/target";
  std::filesystem::create_directories(target + "/inside");
  AtomicFileWriter w;
  ASSERT_TRUE(w.Open(target).ok());
  ASSERT_TRUE(w.Write("data", 4).ok());
  auto s = w.Commit();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find(target + ": cannot rename the temporary file into place"),
            std::string::npos)
      << s.error().message;
  EXPECT_FALSE(std::filesystem::exists(target + ".tmp"));
  EXPECT_TRUE(std::filesystem::is_directory(target + "/inside"));
}

TEST(AtomicFileWriter, FullDiskIsAnErrorNotAPartialFile) {
  // The temporary is a link to /dev/full: the open succeeds and every write fails with ENOSPC,
  // as on a full disk.
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  const pw::test::TempDir tmp;
  const std::string dir = tmp.path(), path = dir + "/full.bin";
  for (size_t n : {size_t(10), size_t(1) << 20}) {  // buffered until Commit / written at once
    std::filesystem::remove(path + ".tmp");
    std::filesystem::create_symlink("/dev/full", path + ".tmp");
    Status s;
    {
      AtomicFileWriter w;
      ASSERT_TRUE(w.Open(path).ok());
      s = w.Write(Pattern(n, 5));
      if (s.ok()) s = w.Commit();
    }
    ASSERT_FALSE(s.ok()) << n;
    EXPECT_NE(s.error().message.find(path + ".tmp: offset 0: write failed: "), std::string::npos)
        << s.error().message;
    EXPECT_EQ(s.error().message.find('\n'), std::string::npos);
    EXPECT_FALSE(std::filesystem::exists(path));
    EXPECT_FALSE(std::filesystem::is_symlink(path + ".tmp"));
    EXPECT_TRUE(std::filesystem::exists("/dev/full"));
  }
}

}  // namespace
}  // namespace pw::core
