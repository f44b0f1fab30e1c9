// oct-gen / oct-add --transforms FILE (docs/tools/pw-prep.md): each input's registered pose is
// applied to its points; inputs and entries must match one to one. Drives the real pw-prep.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <unistd.h>

#include "io/rtpi.h"
#include "io/writer.h"
#include "octree/model.h"
#include "registration/transforms_file.h"

namespace pw {
namespace {

namespace fs = std::filesystem;

std::string Prep() { return std::string(PW_BINARY_DIR) + "/bin/pw-prep"; }

int Sh(const std::string& cmd, std::string* err = nullptr) {
  const std::string e =
      (fs::temp_directory_path() / ("pw_tf_err_" + std::to_string(::getpid()))).string();
  const int rc = std::system((cmd + " >/dev/null 2>" + e).c_str());
  if (err) {
    std::ifstream in(e);
    std::stringstream ss;
    ss << in.rdbuf();
    *err = ss.str();
  }
  fs::remove(e);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
}

io::PointChunk Grid(double offset) {
  io::PointChunk c;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) c.position.push_back({offset + 0.1 * i, 0.05 * j, 0.01 * (i + j)});
  return c;
}

void WritePly(const fs::path& p, const io::PointChunk& c) {
  auto w = io::CreatePointWriter(p.string(), io::WriterOptions{});
  ASSERT_TRUE(w.ok());
  ASSERT_TRUE((*w)->Write(c).ok());
  ASSERT_TRUE((*w)->Close().ok());
}

std::vector<core::Vec3d> ModelPoints(const fs::path& dir) {
  auto m = octree::Model::Open(dir.string());
  EXPECT_TRUE(m.ok()) << (m.ok() ? "" : m.error().message);
  std::vector<core::Vec3d> out;
  if (!m.ok()) return out;
  for (size_t i = 0; i < m->nodes().size(); ++i) {
    auto c = m->ReadNodeExact(i);
    EXPECT_TRUE(c.ok());
    if (c.ok()) out.insert(out.end(), c->position.begin(), c->position.end());
  }
  auto key = [](const core::Vec3d& a, const core::Vec3d& b) {
    return std::tie(a.x, a.y, a.z) < std::tie(b.x, b.y, b.z);
  };
  std::sort(out.begin(), out.end(), key);
  return out;
}

class OctTransforms : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(Prep())) << Prep() << " is not built";
    dir_ = fs::temp_directory_path() / ("pw_oct_tf_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "in");
    WritePly(dir_ / "in" / "a.ply", Grid(0));
    WritePly(dir_ / "in" / "b.ply", Grid(5));
    pa_.qw = 1;
    pb_.qw = std::cos(0.25);  // 28.6 degrees about z, then a shift
    pb_.qz = std::sin(0.25);
    pb_.t = {10.0, -3.0, 0.5};
  }
  void TearDown() override { fs::remove_all(dir_); }
  void WriteTf(const std::vector<std::pair<std::string, io::Pose>>& entries) {
    reg::TransformsFile tf;
    for (const auto& [n, p] : entries) tf.scans.push_back({n, p});
    ASSERT_TRUE(reg::WriteTransforms((dir_ / "t.transforms").string(), tf).ok());
  }
  std::vector<core::Vec3d> Expected(bool with_b) {
    std::vector<core::Vec3d> e;
    for (const auto& p : Grid(0).position) e.push_back(io::PoseApply(pa_, p));
    if (with_b)
      for (const auto& p : Grid(5).position) e.push_back(io::PoseApply(pb_, p));
    std::sort(e.begin(), e.end(), [](const core::Vec3d& a, const core::Vec3d& b) {
      return std::tie(a.x, a.y, a.z) < std::tie(b.x, b.y, b.z);
    });
    return e;
  }
  void ExpectSame(const std::vector<core::Vec3d>& got, const std::vector<core::Vec3d>& want) {
    ASSERT_EQ(got.size(), want.size());
    for (size_t i = 0; i < got.size(); ++i) {
      // resolution 1e-4: exact to 5e-5
      EXPECT_NEAR(got[i].x, want[i].x, 5.1e-5) << i;
      EXPECT_NEAR(got[i].y, want[i].y, 5.1e-5) << i;
      EXPECT_NEAR(got[i].z, want[i].z, 5.1e-5) << i;
    }
  }
  std::string Q(const fs::path& p) {
    std::string s(1, '\'');  // appended, not "'" + s: GCC 12 -O3 warns falsely (-Wrestrict) there
    s += p.string();
    s += '\'';
    return s;
  }
  fs::path dir_;
  io::Pose pa_, pb_;
};

TEST_F(OctTransforms, GenAppliesEachPose) {
  WriteTf({{"a.ply", pa_}, {"b.ply", pb_}});
  ASSERT_EQ(Sh(Prep() + " oct-gen " + Q(dir_ / "in" / "a.ply") + " " + Q(dir_ / "in" / "b.ply") +
               " -o " + Q(dir_ / "m") + " --threads 2 --transforms " + Q(dir_ / "t.transforms")),
            0);
  ExpectSame(ModelPoints(dir_ / "m"), Expected(true));
  EXPECT_EQ(Sh(Prep() + " oct-verify " + Q(dir_ / "m")), 0);
  // Without --transforms the file coordinates are stored: the option is what moved b.
  ASSERT_EQ(Sh(Prep() + " oct-gen " + Q(dir_ / "in" / "b.ply") + " -o " + Q(dir_ / "plain")), 0);
  const auto plain = ModelPoints(dir_ / "plain");
  ASSERT_EQ(plain.size(), 100u);
  EXPECT_NEAR(plain.front().x, 5.0, 1e-4);
}

TEST_F(OctTransforms, AddAppliesThePose) {
  WriteTf({{"b.ply", pb_}});
  ASSERT_EQ(Sh(Prep() + " oct-gen " + Q(dir_ / "in" / "a.ply") + " -o " + Q(dir_ / "m")), 0);
  ASSERT_EQ(Sh(Prep() + " oct-add " + Q(dir_ / "m") + " " + Q(dir_ / "in" / "b.ply") +
               " --transforms " + Q(dir_ / "t.transforms")),
            0);
  ExpectSame(ModelPoints(dir_ / "m"), Expected(true));
  EXPECT_EQ(Sh(Prep() + " oct-verify " + Q(dir_ / "m")), 0);
}

TEST_F(OctTransforms, InputWithoutEntryIsAnError) {
  WriteTf({{"a.ply", pa_}});
  std::string err;
  EXPECT_NE(Sh(Prep() + " oct-gen " + Q(dir_ / "in" / "a.ply") + " " + Q(dir_ / "in" / "b.ply") +
                   " -o " + Q(dir_ / "m") + " --transforms " + Q(dir_ / "t.transforms"),
               &err),
            0);
  EXPECT_NE(err.find("t.transforms"), std::string::npos) << err;
  EXPECT_NE(err.find("b.ply"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(dir_ / "m"));
}

TEST_F(OctTransforms, EntryWithoutInputIsAnError) {
  WriteTf({{"a.ply", pa_}, {"c.ply", pb_}});
  std::string err;
  EXPECT_NE(Sh(Prep() + " oct-gen " + Q(dir_ / "in" / "a.ply") + " -o " + Q(dir_ / "m") +
                   " --transforms " + Q(dir_ / "t.transforms"),
               &err),
            0);
  EXPECT_NE(err.find("t.transforms"), std::string::npos) << err;
  EXPECT_NE(err.find("c.ply"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(dir_ / "m"));
}

TEST_F(OctTransforms, BadTransformsFileIsAnError) {
  std::ofstream(dir_ / "t.transforms") << "pw-transforms 2\n";
  std::string err;
  EXPECT_NE(Sh(Prep() + " oct-gen " + Q(dir_ / "in" / "a.ply") + " -o " + Q(dir_ / "m") +
                   " --transforms " + Q(dir_ / "t.transforms"),
               &err),
            0);
  EXPECT_NE(err.find("t.transforms"), std::string::npos) << err;
}

}  // namespace
}  // namespace pw
