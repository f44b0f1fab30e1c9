// The model tools through the real pw-prep binary: convert --max-level, oct-gen over an existing
// model (replaced in place, never absent), oct-rebalance.
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include <gtest/gtest.h>

#include "io/reader.h"
#include "io/writer.h"
#include "octree/builder.h"
#include "octree/input.h"
#include "octree/model.h"
#include "octree/verify.h"
#include "test_util.h"

namespace pw::octree {
namespace {

using test::Contents;
using test::RandomPoints;
using test::SmallOptions;
using test::TempDir;

const std::string kPwPrep = std::string(PW_BINARY_DIR) + "/bin/pw-prep";

// Runs pw-prep with the arguments (output discarded); returns its exit status (-1: killed).
int RunPrep(const std::string& args) {
  int st = std::system((kPwPrep + " " + args + " >/dev/null 2>&1").c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

void WritePly(const std::string& path, const io::PointChunk& c) {
  io::WriterOptions w;
  w.attributes = c.attributes;
  auto writer = io::CreatePointWriter(path, w);
  ASSERT_TRUE(writer.ok()) << writer.error().message;
  ASSERT_TRUE((*writer)->Write(c).ok());
  ASSERT_TRUE((*writer)->Close().ok());
}

io::PointChunk ReadAll(const std::string& path) {
  io::PointChunk all, c;
  auto r = io::OpenPointReader(path);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
  if (!r.ok()) return all;
  all.attributes = (*r)->info().attributes;
  for (;;) {
    auto got = (*r)->Read(c, 4096);
    EXPECT_TRUE(got.ok());
    if (!got.ok() || *got == 0) break;
    for (size_t i = 0; i < c.size(); ++i) all.append_from(c, i);
  }
  return all;
}

TEST(Convert, MaxLevelExportsOnlyLevelsZeroToL) {
  ASSERT_TRUE(std::filesystem::exists(kPwPrep)) << kPwPrep << " is not built";
  TempDir t;
  auto a = RandomPoints(30000, 0, 10, 51);
  ASSERT_TRUE(BuildModel({ChunkInput("a", a)}, t / "m", SmallOptions(500)).ok());
  auto m = test::OpenOrDie(t / "m");
  int depth = 0;
  for (const auto& n : m.nodes()) depth = std::max<int>(depth, n.key.level);
  ASSERT_GE(depth, 3);
  for (int level : {0, 1, 2}) {
    io::PointChunk expect;
    expect.attributes = m.metadata().attributes;
    for (size_t i = 0; i < m.nodes().size(); ++i) {
      if (m.nodes()[i].key.level > level) continue;
      auto c = m.ReadNodeExact(i);
      ASSERT_TRUE(c.ok());
      for (size_t k = 0; k < c->size(); ++k) expect.append_from(*c, k);
    }
    const std::string out = t / ("l" + std::to_string(level) + ".ply");
    ASSERT_EQ(
        RunPrep("convert " + t / "m" + " -o " + out + " --max-level " + std::to_string(level)), 0);
    auto got = ReadAll(out);
    EXPECT_EQ(got.size(), expect.size()) << "level " << level;
    EXPECT_EQ(Contents(got), Contents(expect)) << "level " << level;
    EXPECT_LT(got.size(), a.size());
  }
  // Without it, every point; with it on a scan file, a one-line error.
  ASSERT_EQ(RunPrep("convert " + t / "m" + " -o " + t / "all.ply"), 0);
  EXPECT_EQ(Contents(ReadAll(t / "all.ply")), Contents(a));
  EXPECT_NE(RunPrep("convert " + t / "all.ply" + " -o " + t / "x.ply" + " --max-level 1"), 0);
}

// oct-gen --force over a model commits the new model inside the same directory: a reader polling
// it never finds it missing, and a directory handle opened before still names the model.
TEST(OctGen, ReplacingAModelIsAtomic) {
  ASSERT_TRUE(std::filesystem::exists(kPwPrep)) << kPwPrep << " is not built";
  TempDir t;
  auto a = RandomPoints(20000, 0, 10, 52);
  auto b = RandomPoints(25000, 0, 12, 53);
  WritePly(t / "a.ply", a);
  WritePly(t / "b.ply", b);
  ASSERT_EQ(RunPrep("oct-gen --capacity 500 -o " + t / "m " + t / "a.ply"), 0);
  int dir_fd = ::open((t / "m").c_str(), O_RDONLY | O_DIRECTORY);
  ASSERT_GE(dir_fd, 0);

  std::atomic<bool> stop{false};
  std::atomic<int> opened{0}, missing{0};
  std::thread reader([&] {
    while (!stop.load()) {
      auto m = Model::Open(t / "m");
      if (m.ok())
        ++opened;
      else
        ++missing;
    }
  });
  for (int k = 0; k < 6; ++k)
    ASSERT_EQ(RunPrep("oct-gen --force --capacity 500 -o " + t / "m " +
                      (k % 2 ? t / "a.ply" : t / "b.ply")),
              0);
  stop = true;
  reader.join();
  EXPECT_EQ(missing.load(), 0) << "a reader found no model while oct-gen replaced it";
  EXPECT_GT(opened.load(), 0);

  // The directory opened before the replacements is the model's directory still.
  EXPECT_EQ(::faccessat(dir_fd, "model.json", R_OK, 0), 0) << "the model's directory was replaced";
  ::close(dir_fd);
  auto m = test::OpenOrDie(t / "m");
  EXPECT_EQ(Contents(m), Contents(a));
  EXPECT_EQ(m.metadata().generation, 7u);
  VerifyReport rep = VerifyModel(t / "m");
  EXPECT_TRUE(rep.ok());
  EXPECT_TRUE(rep.leftovers.empty());
  // Nothing left beside it.
  for (const auto& e : std::filesystem::directory_iterator(t.path()))
    EXPECT_TRUE(e.path().filename() == "m" || e.path().extension() == ".ply") << e.path();
}

// A scan added inside a model reaches only its leaves; oct-rebalance makes every coarse node a
// fair sample of its subtree again, keeping the points, the scans and the grid.
TEST(OctRebalance, CoarseLevelsGetTheAddedScansShare) {
  ASSERT_TRUE(std::filesystem::exists(kPwPrep)) << kPwPrep << " is not built";
  TempDir t;
  auto a = RandomPoints(45000, 0, 10, 54);
  auto b = RandomPoints(5000, 0, 10, 55);
  auto o = SmallOptions(500);
  ASSERT_TRUE(BuildModel({ChunkInput("a", a)}, t / "m", o).ok());
  auto r = AddToModel(t / "m", {ChunkInput("b", b)}, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->growth_steps, 0);
  Metadata before;
  {
    auto m = test::OpenOrDie(t / "m");
    before = m.metadata();
    EXPECT_LT(test::ScanShares(m, 1)[0].OwnFraction(), 0.02);  // what oct-add leaves
  }
  ASSERT_EQ(RunPrep("oct-rebalance " + t / "m"), 0);
  auto m = test::OpenOrDie(t / "m");
  EXPECT_EQ(Contents(m), Contents(test::Concat(a, b)));
  EXPECT_EQ(m.metadata().generation, before.generation + 1);
  EXPECT_EQ(m.metadata().scans.size(), 2u);
  EXPECT_EQ(m.metadata().node_capacity, 500u);
  EXPECT_EQ(m.metadata().cube_min, before.cube_min);
  EXPECT_EQ(m.metadata().cube_log2, before.cube_log2);
  auto shares = test::ScanShares(m, 1);
  EXPECT_NEAR(shares[0].OwnFraction(), 0.10, 0.03);
  size_t coarse = 0;
  for (size_t i = 0; i < m.nodes().size(); ++i)
    if (m.nodes()[i].key.level <= 1 && shares[i].own_total >= 400) {
      EXPECT_NEAR(shares[i].OwnFraction(), shares[i].SubFraction(), 0.05)
          << ToString(m.nodes()[i].key);
      ++coarse;
    }
  EXPECT_GE(coarse, 5u);
  VerifyReport rep = VerifyModel(t / "m");
  EXPECT_TRUE(rep.ok());
  EXPECT_TRUE(rep.leftovers.empty());
  EXPECT_NE(RunPrep("oct-rebalance " + t / "nothing"), 0);
}

}  // namespace
}  // namespace pw::octree
