// Crash safety of oct-add: kill -9 the real `pw-prep oct-add` at 20 random moments; after each,
// oct-verify passes and the model holds exactly the old points or the old plus the new ones.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "io/writer.h"
#include "octree/builder.h"
#include "octree/store.h"
#include "octree/verify.h"
#include "test_util.h"

extern char** environ;

namespace pw::octree {
namespace {

using test::Contents;
using test::RandomPoints;
using test::TempDir;

const std::string kPwPrep = std::string(PW_BINARY_DIR) + "/bin/pw-prep";

// With extra environment entries ("NAME=value") besides the test's own.
pid_t Spawn(const std::vector<std::string>& args, const std::vector<std::string>& env) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  std::vector<char*> envp;
  for (const auto& e : env) envp.push_back(const_cast<char*>(e.c_str()));
  for (char** e = environ; *e; ++e) envp.push_back(*e);
  envp.push_back(nullptr);
  pid_t pid = -1;
  int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

pid_t Spawn(const std::vector<std::string>& args) { return Spawn(args, {}); }

int Wait(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return status;
}

TEST(OctAddCrash, KillNineAtTwentyRandomMomentsLeavesOldOrOldPlusNew) {
  ASSERT_TRUE(std::filesystem::exists(kPwPrep))
      << kPwPrep << " is not built (build the pw-prep target)";
  TempDir t;
  auto a = RandomPoints(40000, 0, 20, 21);
  auto b = RandomPoints(150000, 10, 40, 22);  // overlaps A and grows the root
  BuildOptions o = test::SmallOptions(2000);
  ASSERT_TRUE(BuildModel({ChunkInput("a", a)}, t / "base", o).ok());
  {
    io::WriterOptions w;
    w.attributes = b.attributes;
    auto writer = io::CreatePointWriter(t / "b.ply", w);
    ASSERT_TRUE(writer.ok()) << writer.error().message;
    ASSERT_TRUE((*writer)->Write(b).ok());
    ASSERT_TRUE((*writer)->Close().ok());
  }
  auto old_contents = Contents(test::Concat(a, io::PointChunk{}));
  auto new_contents = Contents(test::Concat(a, b));

  // One uninterrupted run for the duration.
  std::filesystem::copy(t / "base", t / "full", std::filesystem::copy_options::recursive);
  auto t0 = std::chrono::steady_clock::now();
  pid_t pid = Spawn({kPwPrep, "oct-add", t / "full", t / "b.ply", "--threads", "2"});
  ASSERT_GT(pid, 0);
  int st = Wait(pid);
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << "oct-add failed";
  double full_us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  {
    auto m = Model::Open(t / "full");
    ASSERT_TRUE(m.ok());
    EXPECT_EQ(Contents(*m), new_contents);
  }

  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> when(0.0, 1.1 * full_us);
  int saw_old = 0, saw_new = 0;
  for (int trial = 0; trial < 20; ++trial) {
    std::string dir = t / ("trial" + std::to_string(trial));
    std::filesystem::copy(t / "base", dir, std::filesystem::copy_options::recursive);
    pid_t p = Spawn({kPwPrep, "oct-add", dir, t / "b.ply", "--threads", "2"});
    ASSERT_GT(p, 0);
    std::this_thread::sleep_for(std::chrono::microseconds(int64_t(when(rng))));
    ::kill(p, SIGKILL);
    Wait(p);
    VerifyReport rep = VerifyModel(dir);
    std::string problems;
    for (const auto& s : rep.problems) problems += s + "\n";
    ASSERT_TRUE(rep.ok()) << "trial " << trial << ":\n" << problems;
    auto m = Model::Open(dir);
    ASSERT_TRUE(m.ok()) << m.error().message;
    auto c = Contents(*m);
    if (c == old_contents) {
      ++saw_old;
      EXPECT_EQ(m->metadata().generation, 1u);
    } else {
      EXPECT_EQ(c, new_contents) << "trial " << trial << ": neither old nor old+new";
      ++saw_new;
    }
    // The next update cleans up whatever the killed one left and completes.
    if (trial % 5 == 0) {
      pid_t q = Spawn({kPwPrep, "oct-add", dir, t / "b.ply"});
      ASSERT_GT(q, 0);
      int s2 = Wait(q);
      ASSERT_TRUE(WIFEXITED(s2) && WEXITSTATUS(s2) == 0);
      VerifyReport rep2 = VerifyModel(dir);
      EXPECT_TRUE(rep2.ok());
      EXPECT_TRUE(rep2.leftovers.empty());
      auto m2 = Model::Open(dir);
      ASSERT_TRUE(m2.ok());
      EXPECT_EQ(m2->metadata().total_points, c.size() + b.size());
    }
    std::filesystem::remove_all(dir);
  }
  std::printf("crash test: %d trials left the old model, %d the new one (full run %.0f ms)\n",
              saw_old, saw_new, full_us / 1000);
  EXPECT_GT(saw_old, 0);  // the kills did land during the update
}

// The commit protocol's steps in order; a kill at the first three leaves the old model, at the
// last two the new one (the rename of model.json is the commit point).
const std::vector<std::string> kSteps = {"pack-fsync", "hierarchy", "before-rename", "after-rename",
                                         "before-dir-fsync"};

struct StepCounts {
  int old_model = 0, new_model = 0;
};

// Runs `args` (with the model directory `dir` a fresh copy of `base`) killed at each step;
// every result must verify and be the old or the new contents, as the step's place predicts.
void KillAtEachStep(const std::string& base, const std::string& dir, std::vector<std::string> args,
                    const std::vector<test::PointKey>& old_contents,
                    const std::vector<test::PointKey>& new_contents, StepCounts& counts) {
  for (size_t s = 0; s < kSteps.size(); ++s) {
    std::filesystem::remove_all(dir);
    std::filesystem::copy(base, dir, std::filesystem::copy_options::recursive);
    pid_t p = Spawn(args, {"PW_FAULT_COMMIT_STEP=" + kSteps[s]});
    ASSERT_GT(p, 0);
    int st = Wait(p);
    ASSERT_TRUE(WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL)
        << kSteps[s] << ": the process was not stopped at the step (status " << st << ")";
    VerifyReport rep = VerifyModel(dir);
    std::string problems;
    for (const auto& x : rep.problems) problems += x + "\n";
    ASSERT_TRUE(rep.ok()) << kSteps[s] << ":\n" << problems;
    auto m = Model::Open(dir);
    ASSERT_TRUE(m.ok()) << kSteps[s] << ": " << m.error().message;
    auto c = Contents(*m);
    if (s < 3) {
      EXPECT_EQ(c, old_contents) << kSteps[s] << ": not the old model";
      counts.old_model += c == old_contents;
    } else {
      EXPECT_EQ(c, new_contents) << kSteps[s] << ": not the new model";
      counts.new_model += c == new_contents;
    }
    // The next writer cleans up what the killed one left.
    pid_t q = Spawn({kPwPrep, "oct-add", dir, args.back()});
    ASSERT_GT(q, 0);
    int s2 = Wait(q);
    ASSERT_TRUE(WIFEXITED(s2) && WEXITSTATUS(s2) == 0) << kSteps[s] << ": the next oct-add failed";
    VerifyReport rep2 = VerifyModel(dir);
    EXPECT_TRUE(rep2.ok()) << kSteps[s];
    EXPECT_TRUE(rep2.leftovers.empty()) << kSteps[s];
  }
}

TEST(CommitFaults, OctAddAndOctGenKilledAtEachStepLeaveOldOrNew) {
  ASSERT_TRUE(std::filesystem::exists(kPwPrep))
      << kPwPrep << " is not built (build the pw-prep target)";
  TempDir t;
  auto a = RandomPoints(20000, 0, 20, 41);
  auto b = RandomPoints(30000, 10, 40, 42);  // overlaps A and grows the root
  BuildOptions o = test::SmallOptions(1000);
  ASSERT_TRUE(BuildModel({ChunkInput("a", a)}, t / "base", o).ok());
  {
    io::WriterOptions w;
    w.attributes = b.attributes;
    auto writer = io::CreatePointWriter(t / "b.ply", w);
    ASSERT_TRUE(writer.ok()) << writer.error().message;
    ASSERT_TRUE((*writer)->Write(b).ok());
    ASSERT_TRUE((*writer)->Close().ok());
  }
  auto old_contents = Contents(test::Concat(a, io::PointChunk{}));
  auto union_contents = Contents(test::Concat(a, b));
  auto b_contents = Contents(test::Concat(b, io::PointChunk{}));

  StepCounts add, gen;
  KillAtEachStep(t / "base", t / "add", {kPwPrep, "oct-add", t / "add", t / "b.ply"}, old_contents,
                 union_contents, add);
  // oct-gen over an existing model replaces it inside its directory.
  KillAtEachStep(
      t / "base", t / "gen",
      {kPwPrep, "oct-gen", "--force", "--capacity", "1000", "-o", t / "gen", t / "b.ply"},
      old_contents, b_contents, gen);
  EXPECT_EQ(add.old_model, 3);
  EXPECT_EQ(add.new_model, 2);
  EXPECT_EQ(gen.old_model, 3);
  EXPECT_EQ(gen.new_model, 2);
  std::printf("commit faults: oct-add %d old / %d new, oct-gen %d old / %d new of %zu steps each\n",
              add.old_model, add.new_model, gen.old_model, gen.new_model, kSteps.size());
}

}  // namespace
}  // namespace pw::octree
