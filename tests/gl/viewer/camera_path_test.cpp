// Camera paths: format round trip and errors, interpolation (stable for nearly identical and
// opposite quaternions), playback times, recording, orbit paths.
#include <gtest/gtest.h>

#include <clocale>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "viewer/camera_path.h"

namespace pw::viewer {
namespace {

CameraPath TwoKeys(core::Quat a, core::Quat b) {
  CameraPath p;
  p.keys.push_back({0.0, {0, 0, 0}, a, 1.0});
  p.keys.push_back({1.0, {10, 0, 0}, b, 0.5});
  return p;
}

double Norm(const core::Quat& q) {
  return std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
}

TEST(CameraPath, RoundTripIsExact) {
  CameraPath p;
  for (int i = 0; i < 7; ++i)
    p.keys.push_back({0.1 * i + 1e-13 * i,
                      {500000.123456789 + i, 5000000.987654321, 10.5 * i},
                      core::Normalized({1, 0.1 * i, -0.2, 0.3}),
                      0.3 + 0.1 * i});
  auto back = ParseCameraPath(FormatCameraPath(p), "p");
  ASSERT_TRUE(back.ok()) << back.error().message;
  ASSERT_EQ(back->keys.size(), p.keys.size());
  for (size_t i = 0; i < p.keys.size(); ++i) {
    EXPECT_EQ(back->keys[i].time, p.keys[i].time);
    EXPECT_EQ(back->keys[i].position, p.keys[i].position);
    EXPECT_NEAR(back->keys[i].orientation.x, p.keys[i].orientation.x, 1e-15);
    EXPECT_NEAR(back->keys[i].fov_y, p.keys[i].fov_y, 1e-15);
  }
  // Through a file, under a locale with a decimal comma.
  std::setlocale(LC_ALL, "de_DE.UTF-8");
  auto dir = std::filesystem::temp_directory_path() / "pw_camera_path_test";
  std::filesystem::create_directories(dir);
  std::string f = (dir / "a.path").string();
  ASSERT_TRUE(WriteCameraPath(f, p).ok());
  auto r = ReadCameraPath(f);
  std::setlocale(LC_ALL, "C");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->keys[3].position, p.keys[3].position);
  std::filesystem::remove_all(dir);
}

TEST(CameraPath, BadFilesGiveOneLineErrors) {
  auto err = [](const std::string& text) {
    auto r = ParseCameraPath(text, "x.path");
    return r.ok() ? std::string("ok") : r.error().message;
  };
  EXPECT_EQ(err(""), "x.path: empty file (not a camera path)");
  EXPECT_NE(err("hello 1\n").find("x.path:1: not a camera path"), std::string::npos);
  EXPECT_NE(err("pwpath 2\n").find("version 2 is not supported"), std::string::npos);
  EXPECT_NE(err("pwpath 1\n0 0 0 0 1 0 0 0\n").find("x.path:2: expected 9 numbers"),
            std::string::npos);
  EXPECT_NE(err("pwpath 1\n0 0 0 0 1 0 0 0 6o\n").find("field 9 \"6o\" is not a number"),
            std::string::npos);
  EXPECT_NE(
      err("pwpath 1\n0 0 0 0 1 0 0 0 60\n0 1 1 1 1 0 0 0 60\n").find("key 1: time 0 is not after"),
      std::string::npos);
  EXPECT_NE(err("pwpath 1\n0 0 0 0 0 0 0 0 60\n").find("orientation is zero"), std::string::npos);
  EXPECT_NE(err("pwpath 1\n0 nan 0 0 1 0 0 0 60\n").find("position is not finite"),
            std::string::npos);
  EXPECT_NE(err("pwpath 1\n0 0 0 0 1 0 0 0 180\n").find("field of view 180"), std::string::npos);
  EXPECT_NE(err("pwpath 1\n").find("no keys"), std::string::npos);
  EXPECT_EQ(err("# comment\npwpath 1 # header\n\n0 0 0 0 2 0 0 0 60 # unnormalised\n"), "ok");
  EXPECT_FALSE(ReadCameraPath("/nonexistent/dir/a.path").ok());
}

TEST(CameraPath, InterpolatesPositionOrientationAndFov) {
  core::Quat a = core::FromAxisAngle({0, 0, 1}, 0), b = core::FromAxisAngle({0, 0, 1}, 1.0);
  CameraPath p = TwoKeys(a, b);
  PathKey k = p.Sample(0.25);
  EXPECT_DOUBLE_EQ(k.position.x, 2.5);
  EXPECT_DOUBLE_EQ(k.fov_y, 0.875);
  core::Vec3d fwd = core::Rotate(k.orientation, {1, 0, 0});
  EXPECT_NEAR(std::atan2(fwd.y, fwd.x), 0.25, 1e-12);
  EXPECT_EQ(p.Sample(-5).position.x, 0);  // clamped
  EXPECT_EQ(p.Sample(5).position.x, 10);
}

TEST(CameraPath, StableForNearlyIdenticalAndOppositeQuaternions) {
  core::Quat a = core::Normalized({0.9, 0.1, 0.3, -0.2});
  core::Quat near_a = core::Normalized({a.w + 1e-12, a.x, a.y - 1e-12, a.z});
  CameraPath p = TwoKeys(a, near_a);
  for (double t = 0; t <= 1; t += 0.125) {
    core::Quat q = p.Sample(t).orientation;
    EXPECT_TRUE(std::isfinite(q.w) && std::isfinite(q.x));
    EXPECT_NEAR(Norm(q), 1.0, 1e-12);
    EXPECT_NEAR(std::abs(q.w * a.w + q.x * a.x + q.y * a.y + q.z * a.z), 1.0, 1e-9);
  }
  // -a is the same rotation: every sample is that rotation, with no half-turn in between.
  CameraPath o = TwoKeys(a, {-a.w, -a.x, -a.y, -a.z});
  core::Vec3d v{0.3, -0.5, 0.8};
  core::Vec3d want = core::Rotate(a, v);
  for (double t = 0; t <= 1; t += 0.125) {
    core::Vec3d got = core::Rotate(o.Sample(t).orientation, v);
    EXPECT_NEAR(got.x, want.x, 1e-12);
    EXPECT_NEAR(got.y, want.y, 1e-12);
    EXPECT_NEAR(got.z, want.z, 1e-12);
  }
  // Nearly opposite (a and -a perturbed): still the short way, no flip.
  core::Quat b = core::Normalized({-a.w + 1e-9, -a.x, -a.y, -a.z - 1e-9});
  CameraPath n = TwoKeys(a, b);
  for (double t = 0; t <= 1; t += 0.125) {
    core::Vec3d got = core::Rotate(n.Sample(t).orientation, v);
    EXPECT_NEAR(got.x, want.x, 1e-7);
  }
}

TEST(CameraPath, PlaybackRecordAndOrbit) {
  CameraPath p = TwoKeys({1, 0, 0, 0}, {1, 0, 0, 0});
  auto times = p.FrameTimes(4);
  ASSERT_EQ(times.size(), 5u);
  EXPECT_DOUBLE_EQ(times[2], 0.5);
  EXPECT_DOUBLE_EQ(times.back(), 1.0);
  PathRecorder rec;
  core::View v;
  v.position = {1, 2, 3};
  rec.Add(0, v);
  rec.Add(0, v);  // not later: dropped
  v.position = {2, 2, 3};
  rec.Add(0.5, v);
  ASSERT_EQ(rec.path().keys.size(), 2u);
  EXPECT_EQ(rec.path().Sample(0.25).position.x, 1.5);

  core::Box3d b({10, 20, 0}, {30, 60, 12});
  auto orbit = OrbitPath(b, 8, 10, 1.0);
  ASSERT_TRUE(orbit.ok());
  ASSERT_EQ(orbit->keys.size(), 9u);
  double r = 1.25 * 0.5 * std::hypot(20.0, 40.0);
  for (const PathKey& k : orbit->keys) {
    EXPECT_NEAR(std::hypot(k.position.x - 20, k.position.y - 40), r, 1e-9);
    EXPECT_DOUBLE_EQ(k.position.z, 1.7);
    core::Vec3d fwd = core::Rotate(k.orientation, {0, 0, -1});  // looks at the centre, level
    core::Vec3d to_c = core::Normalized(core::Vec3d{20, 40, 1.7} - k.position);
    EXPECT_NEAR(core::Dot(fwd, to_c), 1.0, 1e-12);
  }
  EXPECT_NEAR(orbit->keys.back().position.x, orbit->keys.front().position.x, 1e-9);
  EXPECT_DOUBLE_EQ(orbit->keys[1].time, 0.1);
  EXPECT_FALSE(OrbitPath(core::Box3d(), 8, 10, 1).ok());
  EXPECT_FALSE(OrbitPath(b, 0, 10, 1).ok());
  // A small model: eye at half its height.
  auto small = OrbitPath(core::Box3d({0, 0, 0}, {1, 1, 1}), 4, 10, 1.0);
  EXPECT_DOUBLE_EQ(small->keys[0].position.z, 0.5);
}

}  // namespace
}  // namespace pw::viewer

namespace pw::viewer {
namespace {

// Every shipped camera path parses (config/paths), also under a decimal-comma locale.
TEST(CameraPath, EveryShippedPathParses) {
  int n = 0;
  for (const char* locale : {"C", "de_DE.UTF-8"}) {
    std::setlocale(LC_ALL, locale);
    for (const auto& e :
         std::filesystem::directory_iterator(std::string(PW_SOURCE_DIR) + "/config/paths")) {
      if (e.path().extension() != ".path") continue;
      auto p = ReadCameraPath(e.path().string());
      ASSERT_TRUE(p.ok()) << p.error().message;
      EXPECT_GE(p->keys.size(), 2u) << e.path();
      ++n;
    }
  }
  std::setlocale(LC_ALL, "C");
  EXPECT_GE(n, 2);  // at least one path, read under both locales
}

}  // namespace
}  // namespace pw::viewer
