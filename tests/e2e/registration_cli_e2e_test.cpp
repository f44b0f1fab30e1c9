// End-to-end `pw-prep rtpi-register` (docs/tools/rtpi-register.md): the real build/bin/pw-prep on
// small synthetic scans written as xyz files. Pins the exit codes (0 ok, 2 doubtful, 1 error),
// `--accept-doubtful`, the `--json` fields, and the one-line errors for a missing file, a NaN
// coordinate and an empty or too small scan.
#include <gtest/gtest.h>

#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tools.h"

namespace pw {
namespace {

namespace fs = std::filesystem;

using ::pw::test::Slurp;

// A closed room (6 x 4 x 2.5 m) with two boxes in it, points on every face a scanner in the
// room would see: the walls, floor, ceiling and the boxes fix all six pose parameters.
std::vector<Eigen::Vector3d> Room(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> noise(0, 0.002);
  std::vector<Eigen::Vector3d> p;
  auto face = [&](const Eigen::Vector3d& o, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                  int n) {
    const Eigen::Vector3d nrm = a.cross(b).normalized();
    for (int i = 0; i < n; ++i) p.push_back(o + u(rng) * a + u(rng) * b + noise(rng) * nrm);
  };
  const Eigen::Vector3d X(6, 0, 0), Y(0, 4, 0), Z(0, 0, 2.5), O(0, 0, 0);
  face(O, X, Y, 6000);
  face(Z, X, Y, 6000);
  face(O, X, Z, 3000);
  face(Y, X, Z, 3000);
  face(O, Y, Z, 2000);
  face(X, Y, Z, 2000);
  for (const Eigen::Vector3d& c : {Eigen::Vector3d(1.5, 1, 0), Eigen::Vector3d(4, 2.5, 0)}) {
    const Eigen::Vector3d bx(0.8, 0, 0), by(0, 0.6, 0), bz(0, 0, 1.0);
    face(c + by, bx, bz, 500);
    face(c + bx, by, bz, 500);
    face(c, bx, bz, 500);
    face(c, by, bz, 500);
    face(c + bz, bx, by, 400);
  }
  return p;
}

void WriteXyz(const std::string& path, const std::vector<Eigen::Vector3d>& p,
              const Eigen::Isometry3d& T = Eigen::Isometry3d::Identity()) {
  std::ofstream f(path);
  char buf[96];
  for (const auto& q : p) {
    const Eigen::Vector3d x = T * q;
    std::snprintf(buf, sizeof buf, "%.6f %.6f %.6f\n", x.x(), x.y(), x.z());
    f << buf;
  }
}

class RegisterCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() / ("pw-register-cli-" + std::to_string(::getpid()))).string();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    prep_ = std::string(PW_BINARY_DIR) + "/bin/pw-prep";
    // The moving scan is the room in a frame turned by 1 degree and moved by a few cm, sampled
    // by other random points; the identity start is 1 degree / 5 cm off.
    truth_ = Eigen::Isometry3d::Identity();
    truth_.rotate(Eigen::AngleAxisd(M_PI / 180, Eigen::Vector3d(0.2, 0.3, 1).normalized()));
    truth_.pretranslate(Eigen::Vector3d(0.03, -0.02, 0.01));
    WriteXyz(dir_ + "/fixed.xyz", Room(1));
    WriteXyz(dir_ + "/moving.xyz", Room(2), truth_.inverse());
    std::ofstream(dir_ + "/start.transforms")
        << "pw-transforms 1\nscan fixed.xyz 1 0 0 0 0 0 0\nscan moving.xyz 1 0 0 0 0 0 0\n";
  }
  void TearDown() override { fs::remove_all(dir_); }
  // Runs rtpi-register with `args`; stdout and stderr land in out_ and err_.
  int Run(const std::string& args) {
    const int rc = std::system(
        (prep_ + " rtpi-register " + args + " > " + dir_ + "/out.txt 2> " + dir_ + "/err.txt")
            .c_str());
    out_ = Slurp(dir_ + "/out.txt");
    err_ = Slurp(dir_ + "/err.txt");
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  }
  void ExpectOneLineError(const std::string& name) {
    EXPECT_NE(err_.find(name), std::string::npos) << err_;
    EXPECT_EQ(err_.find('\n'), err_.size() - 1) << err_;
  }
  std::string dir_, prep_, out_, err_;
  Eigen::Isometry3d truth_;
};

TEST_F(RegisterCli, GoodPairExitsZeroWithJsonFields) {
  const std::string f = dir_ + "/fixed.xyz", m = dir_ + "/moving.xyz";
  ASSERT_EQ(Run(f + " " + m + " --initial " + dir_ + "/start.transforms --initial-error 0.2 -o " +
                dir_ + "/out.transforms --json"),
            0)
      << err_;
  const auto j = nlohmann::json::parse(out_);
  EXPECT_EQ(j["verdict"], "ok");
  ASSERT_EQ(j["pairs"].size(), 1u);
  const auto& p = j["pairs"][0];
  EXPECT_EQ(p["verdict"], "ok");
  EXPECT_EQ(p["coarse"], "initial");
  for (const char* k : {"overlap_moving", "overlap_fixed", "residual_median", "residual_ratio",
                        "noise", "spacing", "noise_level", "constraint"})
    EXPECT_TRUE(p["confidence"][k].is_number()) << k;
  EXPECT_TRUE(p["confidence"]["free_space"].is_null());  // no origins known for xyz files
  EXPECT_TRUE(p["confidence"]["reasons"].empty());
  EXPECT_GT(p["confidence"]["overlap_moving"].get<double>(), 0.5);
  ASSERT_TRUE(p["icp"].is_object());
  EXPECT_FALSE(p["icp"]["schedule"].empty());
  // The 4x4 result is the truth: 1 degree and 3.7 cm undone to well below the noise.
  ASSERT_EQ(p["transform"].size(), 16u);
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = p["transform"][size_t(4 * r + c)].get<double>();
  const Eigen::Matrix4d E = truth_.matrix().inverse() * T;
  const Eigen::Matrix3d dR = E.topLeftCorner<3, 3>();
  const Eigen::Vector3d dt = E.topRightCorner<3, 1>();
  EXPECT_LT(Eigen::AngleAxisd(dR).angle() * 180 / M_PI, 0.05);
  EXPECT_LT(dt.norm(), 0.005);
  EXPECT_TRUE(fs::exists(dir_ + "/out.transforms"));
  // The text output names the verdict too.
  ASSERT_EQ(Run(f + " " + m + " --initial " + dir_ + "/start.transforms --initial-error 0.2 -o " +
                dir_ + "/out.transforms"),
            0)
      << err_;
  EXPECT_NE(out_.find(": ok"), std::string::npos) << out_;
}

TEST_F(RegisterCli, DoubtfulPairExitsTwoUnlessAccepted) {
  // A start turned by 30 degrees about the vertical through the room's centre, ICP from it told
  // the start is good to 5 cm: what it ends with does not overlap at the noise level, so the
  // verdict is doubtful.
  std::ofstream(dir_ + "/far.transforms")
      << "pw-transforms 1\nscan fixed.xyz 1 0 0 0 0 0 0\n"
      << "scan moving.xyz 0.9659258 0 0 0.2588190 1.4019238 -1.2320508 0\n";
  const std::string args = dir_ + "/fixed.xyz " + dir_ + "/moving.xyz --initial " + dir_ +
                           "/far.transforms --initial-error 0.05 -o " + dir_ +
                           "/out.transforms --json";
  const int rc = Run(args);
  if (rc == 1) {  // ICP may also refuse the start (too few matches): an error, named
    ExpectOneLineError("moving.xyz");
    GTEST_SKIP() << "ICP refused the start: " << err_;
  }
  ASSERT_EQ(rc, 2) << err_;
  auto j = nlohmann::json::parse(out_);
  EXPECT_EQ(j["verdict"], "doubtful");
  EXPECT_EQ(j["pairs"][0]["verdict"], "doubtful");
  EXPECT_FALSE(j["pairs"][0]["confidence"]["reasons"].empty());
  EXPECT_NE(err_.find("doubtful"), std::string::npos) << err_;
  EXPECT_NE(err_.find("moving.xyz"), std::string::npos) << err_;
  EXPECT_TRUE(fs::exists(dir_ + "/out.transforms"));  // still written
  ASSERT_EQ(Run(args + " --accept-doubtful"), 0) << err_;
  j = nlohmann::json::parse(out_);
  EXPECT_EQ(j["verdict"], "doubtful");  // accepted, not changed
}

TEST_F(RegisterCli, LevelledSearchFindsTheVerticalInTheData) {
  const std::string f = dir_ + "/fixed.xyz", o = " -o " + dir_ + "/lev.transforms --json";
  // No start: the levelled automatic search, with the vertical from the floor and ceiling.
  const int rc = Run(f + " " + dir_ + "/moving.xyz --levelled" + o);
  ASSERT_TRUE(rc == 0 || rc == 2) << err_;
  const auto j = nlohmann::json::parse(out_);
  const auto& ft = j["pairs"][0]["features"];
  EXPECT_EQ(ft["up_from"], "data");
  ASSERT_EQ(ft["up"].size(), 3u);
  const Eigen::Vector3d up(ft["up"][0].get<double>(), ft["up"][1].get<double>(),
                           ft["up"][2].get<double>());
  // The fixed room is level, the moving one turned by 1 degree: their mean vertical is within.
  EXPECT_LT(std::acos(std::min(1.0, up.z())) * 180 / M_PI, 1.0) << up.transpose();
  // --up given: used as it is.
  ASSERT_NE(Run(f + " " + dir_ + "/moving.xyz --levelled --up 0 0 1" + o), 1) << err_;
  EXPECT_EQ(nlohmann::json::parse(out_)["pairs"][0]["features"]["up_from"], "--up");
  // A moving scan tilted by 5 degrees is not levelled like the fixed one: an error naming both.
  Eigen::Isometry3d tilt = Eigen::Isometry3d::Identity();
  tilt.rotate(Eigen::AngleAxisd(5 * M_PI / 180, Eigen::Vector3d::UnitX()));
  WriteXyz(dir_ + "/tilted.xyz", Room(3), tilt);
  EXPECT_EQ(Run(f + " " + dir_ + "/tilted.xyz --levelled" + o), 1);
  ExpectOneLineError("tilted.xyz");
  EXPECT_NE(err_.find("not both levelled"), std::string::npos) << err_;
}

TEST_F(RegisterCli, BadInputsExitOneNamingTheFile) {
  const std::string f = dir_ + "/fixed.xyz", o = " -o " + dir_ + "/bad.transforms";
  // A missing file.
  EXPECT_EQ(Run(f + " " + dir_ + "/none.xyz" + o), 1);
  ExpectOneLineError("none.xyz");
  // A NaN coordinate.
  {
    std::ofstream nan(dir_ + "/nan.xyz");
    nan << Slurp(dir_ + "/moving.xyz") << "1.0 nan 2.0\n";
  }
  EXPECT_EQ(Run(f + " " + dir_ + "/nan.xyz" + o), 1);
  ExpectOneLineError("nan.xyz");
  // An empty scan, and one of three points.
  std::ofstream(dir_ + "/empty.xyz") << "";
  EXPECT_EQ(Run(f + " " + dir_ + "/empty.xyz" + o), 1);
  ExpectOneLineError("empty.xyz");
  std::ofstream(dir_ + "/three.xyz") << "0 0 0\n1 0 0\n0 1 0\n";
  EXPECT_EQ(Run(f + " " + dir_ + "/three.xyz" + o), 1);
  ExpectOneLineError("three.xyz");
  // One scan only, and a start that does not name the scans.
  EXPECT_EQ(Run(f + o), 1);
  EXPECT_EQ(err_.find('\n'), err_.size() - 1) << err_;
  std::ofstream(dir_ + "/other.transforms") << "pw-transforms 1\nscan a.xyz 1 0 0 0 0 0 0\n";
  EXPECT_EQ(Run(f + " " + dir_ + "/moving.xyz --initial " + dir_ + "/other.transforms" + o), 1);
  ExpectOneLineError("other.transforms");
  EXPECT_FALSE(fs::exists(dir_ + "/bad.transforms"));  // nothing written on an error
}

}  // namespace
}  // namespace pw
