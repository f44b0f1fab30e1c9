// Crash safety of oct-add: kill -9 the real `pw-prep oct-add` at 20 random moments; after each,
// oct-verify passes and the model holds exactly the old points or the old plus the new ones.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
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

// With extra environment entries ("NAME=value") besides the test's own; stderr goes to
// `err_path` when given.
pid_t Spawn(const std::vector<std::string>& args, const std::vector<std::string>& env,
            const std::string& err_path = "/dev/null") {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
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

// The generation model.json names (0 when it cannot be read).
uint64_t CommittedGeneration(const std::string& dir) {
  auto text = ReadWholeFile(dir + "/model.json");
  if (!text.ok()) return 0;
  auto m = ParseMetadata(*text, dir);
  return m.ok() ? m->generation : 0;
}

// Descriptors of process `pid` open on directory `dir`.
int OpenDescriptorsOf(pid_t pid, const std::string& dir) {
  const auto want = std::filesystem::canonical(dir);
  int n = 0;
  std::error_code ec;
  for (const auto& e :
       std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec)) {
    std::error_code ec2;
    auto target = std::filesystem::read_symlink(e.path(), ec2);
    n += !ec2 && target == want;
  }
  return n;
}

// Each commit step is a point of its own: oct-add stopped (not killed) at each one shows that
// step's state of the model directory, and carries on to the new model when let go.
TEST(CommitFaults, EachStepIsADistinctPointOfTheProtocol) {
  ASSERT_TRUE(std::filesystem::exists(kPwPrep))
      << kPwPrep << " is not built (build the pw-prep target)";
  TempDir t;
  auto a = RandomPoints(20000, 0, 20, 61);
  auto b = RandomPoints(5000, 5, 15, 62);
  ASSERT_TRUE(BuildModel({ChunkInput("a", a)}, t / "base", test::SmallOptions(1000)).ok());
  {
    io::WriterOptions w;
    w.attributes = b.attributes;
    auto writer = io::CreatePointWriter(t / "b.ply", w);
    ASSERT_TRUE(writer.ok()) << writer.error().message;
    ASSERT_TRUE((*writer)->Write(b).ok());
    ASSERT_TRUE((*writer)->Close().ok());
  }
  const std::string dir = t / "m";
  for (const std::string& step : kSteps) {
    std::filesystem::remove_all(dir);
    std::filesystem::copy(t / "base", dir, std::filesystem::copy_options::recursive);
    pid_t p = Spawn({kPwPrep, "oct-add", dir, t / "b.ply"},
                    {"PW_FAULT_COMMIT_STEP=" + step, "PW_FAULT_COMMIT_ACTION=stop"});
    ASSERT_GT(p, 0);
    int st = 0;
    ASSERT_EQ(waitpid(p, &st, WUNTRACED), p);
    ASSERT_TRUE(WIFSTOPPED(st)) << step << ": the process did not stop at the step";
    const bool new_hierarchy = std::filesystem::exists(dir + "/hierarchy-2.bin");
    const bool temp_metadata = std::filesystem::exists(dir + "/model.json.tmp");
    const uint64_t generation = CommittedGeneration(dir);
    const int dir_fds = OpenDescriptorsOf(p, dir);
    ::kill(p, SIGCONT);
    const int end = Wait(p);
    EXPECT_TRUE(WIFEXITED(end) && WEXITSTATUS(end) == 0) << step << ": oct-add did not finish";
    EXPECT_TRUE(VerifyModel(dir).ok()) << step;
    if (step == "pack-fsync") {
      EXPECT_FALSE(new_hierarchy) << step;
      EXPECT_EQ(generation, 1u) << step;
    } else if (step == "hierarchy") {
      EXPECT_TRUE(new_hierarchy) << step;
      EXPECT_FALSE(temp_metadata) << step;
      EXPECT_EQ(generation, 1u) << step;
    } else if (step == "before-rename") {
      EXPECT_TRUE(temp_metadata) << step;
      EXPECT_EQ(generation, 1u) << step;
    } else if (step == "after-rename") {
      EXPECT_FALSE(temp_metadata) << step;
      EXPECT_EQ(generation, 2u) << step;
      EXPECT_EQ(dir_fds, 0) << step << ": the directory is open already";
    } else {
      ASSERT_EQ(step, "before-dir-fsync");
      EXPECT_FALSE(temp_metadata) << step;
      EXPECT_EQ(generation, 2u) << step;
      EXPECT_EQ(dir_fds, 1) << step << ": the directory is not open for its fsync";
    }
  }
}

// A killed oct-gen leaves its MODEL.tmp-<pid> directory; the next oct-add on that model, or
// oct-gen of it, removes those of processes that no longer run (and says so in one line), never
// one whose process runs or whose lock is held.
TEST(CommitFaults, NextRunRemovesTheTempDirsOfKilledBuildsOnly) {
  ASSERT_TRUE(std::filesystem::exists(kPwPrep))
      << kPwPrep << " is not built (build the pw-prep target)";
  TempDir t;
  auto a = RandomPoints(20000, 0, 20, 71);
  auto b = RandomPoints(5000, 5, 15, 72);
  ASSERT_TRUE(BuildModel({ChunkInput("a", a)}, t / "m", test::SmallOptions(1000)).ok());
  {
    io::WriterOptions w;
    w.attributes = b.attributes;
    auto writer = io::CreatePointWriter(t / "b.ply", w);
    ASSERT_TRUE(writer.ok()) << writer.error().message;
    ASSERT_TRUE((*writer)->Write(b).ok());
    ASSERT_TRUE((*writer)->Close().ok());
  }
  // oct-gen --force over the model, and oct-gen of a new model, killed before their end.
  auto killed_gen = [&](const std::string& out, const std::string& step) {
    pid_t p = Spawn({kPwPrep, "oct-gen", "--force", "--capacity", "1000", "-o", out, t / "b.ply"},
                    {"PW_FAULT_COMMIT_STEP=" + step});
    EXPECT_GT(p, 0);
    const int st = Wait(p);
    EXPECT_TRUE(WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL) << out << ": not killed at " << step;
    const std::string left = out + ".tmp-" + std::to_string(p);
    EXPECT_TRUE(std::filesystem::is_directory(left)) << left << ": the kill left nothing";
    return left;
  };
  const std::string stale_m = killed_gen(t / "m", "pack-fsync");
  const std::string stale_n = killed_gen(t / "n", "hierarchy");
  // A live build's directory (this process runs), and one of a process that is gone but whose
  // lock is held (as by a build in another PID namespace).
  const std::string live = t / ("m.tmp-" + std::to_string(::getpid()));
  std::filesystem::create_directories(live);
  pid_t gone = Spawn({"/bin/true"}, {});
  ASSERT_GT(gone, 0);
  Wait(gone);
  const std::string locked = t / ("m.tmp-" + std::to_string(gone));
  std::filesystem::create_directories(locked);
  int lock_fd = ::open((locked + "/lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  ASSERT_GE(lock_fd, 0);
  ASSERT_EQ(::flock(lock_fd, LOCK_EX), 0);

  auto run = [&](const std::vector<std::string>& args) {
    const std::string err = t / "stderr.txt";
    pid_t p = Spawn(args, {}, err);
    EXPECT_GT(p, 0);
    const int st = Wait(p);
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << args[1] << " failed";
    std::ifstream f(err);
    std::stringstream text;
    text << f.rdbuf();
    return text.str();
  };
  const std::string said = run({kPwPrep, "oct-add", t / "m", t / "b.ply"});
  EXPECT_FALSE(std::filesystem::exists(stale_m)) << stale_m;
  EXPECT_TRUE(std::filesystem::is_directory(live)) << "a live build's directory was removed";
  EXPECT_TRUE(std::filesystem::is_directory(locked)) << "a locked directory was removed";
  EXPECT_TRUE(std::filesystem::is_directory(stale_n)) << "another model's directory was removed";
  const std::string name = std::filesystem::path(stale_m).filename().string();
  EXPECT_EQ(std::count(said.begin(), said.end(), '\n'), 1) << said;
  EXPECT_NE(said.find("removed"), std::string::npos) << said;
  EXPECT_NE(said.find(name), std::string::npos) << said;
  EXPECT_EQ(said.find(std::filesystem::path(live).filename().string()), std::string::npos);
  EXPECT_TRUE(VerifyModel(t / "m").ok());

  run({kPwPrep, "oct-gen", "--capacity", "1000", "-o", t / "n", t / "b.ply"});
  EXPECT_FALSE(std::filesystem::exists(stale_n)) << stale_n;
  EXPECT_TRUE(VerifyModel(t / "n").ok());
  // Once its lock is released, the dead build's directory goes too.
  ::close(lock_fd);
  run({kPwPrep, "oct-add", t / "m", t / "b.ply"});
  EXPECT_FALSE(std::filesystem::exists(locked)) << locked;
  EXPECT_TRUE(std::filesystem::is_directory(live));
  std::filesystem::remove_all(live);
}

}  // namespace
}  // namespace pw::octree
