// End-to-end tests/bench/building_gen (docs/tools/building_gen.md): a tiny building is written,
// read back with pw::io's LAS reader and checked against the tool's JSON summary (count,
// bounds, rooms), for closed surfaces (the scanner grid leaves no holes in a floor) and for
// determinism (the same seed writes the same points, another seed other ones); bad arguments
// give one line and exit 2.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/reader.h"
#include "viewer/camera_path.h"

namespace pw::io {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const std::string& path) {
  std::ifstream f(path);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

class BuildingGen : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() / ("pw-building-gen-" + std::to_string(::getpid()))).string();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // Runs the tool with `args`; returns its exit status, stdout in *out, stderr in *err.
  int Gen(const std::string& args, std::string* out = nullptr, std::string* err = nullptr) {
    const std::string tool = std::string(PW_BINARY_DIR) + "/tests/bench/building_gen";
    const int rc = std::system(
        (tool + " " + args + " > " + dir_ + "/out.txt 2> " + dir_ + "/err.txt").c_str());
    if (out) *out = Slurp(dir_ + "/out.txt");
    if (err) *err = Slurp(dir_ + "/err.txt");
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  }
  std::string dir_;
};

constexpr const char* kTiny = " --floors 2 --rooms 6 --spacing 0.05 --no-progress";

TEST_F(BuildingGen, WritesWhatItsSummarySaysReadableByTheLasReader) {
  std::string out, err;
  ASSERT_EQ(Gen(dir_ + "/a.las" + kTiny + " --json", &out, &err), 0) << err;
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["floors"].get<int>(), 2);
  EXPECT_GE(j["rooms"].get<int>(), 6);
  EXPECT_EQ(j["rooms"].get<int>() % 4, 0);  // two equal rows per floor
  const uint64_t n = j["points"].get<uint64_t>();
  EXPECT_EQ(j["written"].get<uint64_t>(), n);
  EXPECT_GT(n, 10000u);
  auto back = ReadAll(dir_ + "/a.las");
  ASSERT_TRUE(back.ok()) << back.error().message;
  ASSERT_EQ(back->size(), n);
  ASSERT_TRUE(back->has(kColor));
  ASSERT_TRUE(back->has(kIntensity));
  // Every point within the surfaces' bounds, up to the scanner noise (a few mm).
  core::Vec3d lo{1e9, 1e9, 1e9}, hi{-1e9, -1e9, -1e9};
  for (const auto& p : back->position)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], p[a]);
      hi[a] = std::max(hi[a], p[a]);
    }
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(lo[a], j["bounds_min"][a].get<double>(), 0.02) << a;
    EXPECT_NEAR(hi[a], j["bounds_max"][a].get<double>(), 0.02) << a;
  }
  // Two storeys of 3.2 m and a roof on top.
  EXPECT_NEAR(hi.z, 6.4, 0.02);
  // Coloured walls: not every colour the same.
  size_t differ = 0;
  for (size_t i = 1; i < back->size(); ++i) differ += !(back->color[i] == back->color[0]);
  EXPECT_GT(differ, back->size() / 2);
  // The dry run counts the same points and writes nothing.
  ASSERT_EQ(Gen(std::string("--dry-run") + kTiny + " --json", &out, &err), 0) << err;
  EXPECT_EQ(nlohmann::json::parse(out)["points"].get<uint64_t>(), n);
  EXPECT_EQ(nlohmann::json::parse(out)["written"].get<uint64_t>(), 0u);
}

TEST_F(BuildingGen, FloorsAreClosedSurfaces) {
  // The ground floor's slab (z near 0) under the first room, x in [0.2, 3.8], y in [0.2, 4.8]:
  // every cell of 1.5 x the spacing holds a point (uniformly random samples leave holes here).
  const double s = 0.05;
  std::string err;
  ASSERT_EQ(Gen(dir_ + "/a.las --floors 1 --rooms 2 --spacing 0.05 --no-progress", nullptr, &err),
            0)
      << err;
  auto back = ReadAll(dir_ + "/a.las");
  ASSERT_TRUE(back.ok()) << back.error().message;
  const double cell = 1.5 * s, x0 = 0.2, y0 = 0.2;
  const int nx = int(3.6 / cell), ny = int(4.6 / cell);
  std::vector<int> hits(size_t(nx * ny), 0);
  for (const auto& p : back->position) {
    if (std::fabs(p.z) > 0.01) continue;
    const int i = int(std::floor((p.x - x0) / cell)), k = int(std::floor((p.y - y0) / cell));
    if (i >= 0 && i < nx && k >= 0 && k < ny) ++hits[size_t(k * nx + i)];
  }
  int empty = 0;
  for (int h : hits) empty += h == 0;
  EXPECT_EQ(empty, 0) << "of " << hits.size() << " cells";
}

TEST_F(BuildingGen, DeterministicForASeed) {
  std::string err;
  ASSERT_EQ(Gen(dir_ + "/a.las" + kTiny, nullptr, &err), 0) << err;
  ASSERT_EQ(Gen(dir_ + "/b.las" + kTiny, nullptr, &err), 0) << err;
  ASSERT_EQ(Gen(dir_ + "/c.las" + kTiny + " --seed 2", nullptr, &err), 0) << err;
  auto a = ReadAll(dir_ + "/a.las"), b = ReadAll(dir_ + "/b.las"), c = ReadAll(dir_ + "/c.las");
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  ASSERT_EQ(a->size(), b->size());
  size_t same_ab = 0;
  for (size_t i = 0; i < a->size(); ++i)
    same_ab += a->position[i] == b->position[i] && a->color[i] == b->color[i] &&
               a->intensity[i] == b->intensity[i];
  EXPECT_EQ(same_ab, a->size());
  // Another seed moves the furniture and the jitter.
  size_t same_ac = 0;
  for (size_t i = 0; i < std::min(a->size(), c->size()); ++i)
    same_ac += a->position[i] == c->position[i];
  EXPECT_LT(same_ac, a->size() / 100);
}

TEST_F(BuildingGen, ViewsAreInsideRooms) {
  std::string err;
  ASSERT_EQ(Gen("--dry-run --floors 3 --rooms 12 --views 30 " + dir_ + "/v.path", nullptr, &err), 0)
      << err;
  auto path = viewer::ReadCameraPath(dir_ + "/v.path");
  ASSERT_TRUE(path.ok()) << path.error().message;
  ASSERT_EQ(path->keys.size(), 30u);
  for (const auto& k : path->keys) {
    const core::Vec3d& p = k.position;
    // Two rows of 2 rooms (4 x 5 m) per floor either side of the 2 m corridor (y 5-7).
    EXPECT_GT(p.x, 0.5);
    EXPECT_LT(p.x, 2 * 4.0 - 0.5);
    EXPECT_TRUE((p.y > 0.5 && p.y < 4.5) || (p.y > 7.5 && p.y < 11.5)) << p.y;
    const double above = std::fmod(p.z, 3.2);
    EXPECT_GE(above, 1.3 - 1e-9);
    EXPECT_LE(above, 1.8 + 1e-9);
    EXPECT_LT(p.z, 3 * 3.2);
  }
}

TEST_F(BuildingGen, BadArgumentsGiveOneLineAndExit2) {
  for (const char* args : {"x.las --spacing 0", "x.las --floors two", "x.las --rooms 1",
                           "x.las --bogus", "", "x.las --spacing", "x.las --views 3"}) {
    std::string err;
    EXPECT_EQ(Gen(args, nullptr, &err), 2) << args;
    EXPECT_NE(err.find("building_gen: "), std::string::npos) << args << ": " << err;
    EXPECT_EQ(err.find('\n'), err.size() - 1) << args << ": " << err;
  }
  std::string out;
  EXPECT_EQ(Gen("--help", &out), 0);
  EXPECT_NE(out.find("--spacing"), std::string::npos);
  EXPECT_EQ(Gen("--version", &out), 0);
  EXPECT_EQ(out.rfind("building_gen ", 0), 0u) << out;
  // An output that cannot be created: exit 1, the path named.
  std::string err;
  EXPECT_EQ(Gen("/nonexistent-dir/x.las" + std::string(kTiny), nullptr, &err), 1);
  EXPECT_NE(err.find("/nonexistent-dir/x.las"), std::string::npos) << err;
}

}  // namespace
}  // namespace pw::io
