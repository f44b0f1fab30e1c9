// The display wall end to end: mpirun on loopback (127.0.0.1 only, shared-memory transport),
// pw-server with the synthetic test scene, and a ZeroMQ client in this process or pw-client.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "child_process.h"
#include "image/image.h"
#include "net/transport.h"
#include "require.h"
#include "wall/point_renderer.h"
#include "wall/wall_config.h"

namespace pw {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr size_t kPoints = 30000;
constexpr uint64_t kSeed = 4;

using test::Child;

class WallMpi : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(PW_BINARY_DIR) / "tests" / "mpi_wall" /
           (std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    auto c = net::ClientLink::Create("tcp://127.0.0.1:*", "tcp://127.0.0.1:*");
    ASSERT_TRUE(c.ok()) << c.error().message;
    client_ = std::move(*c);
  }

  std::string Config(const std::string& name) {
    return std::string(PW_SOURCE_DIR) + "/config/walls/" + name;
  }

  std::unique_ptr<Child> StartServer(int ranks, const std::string& config,
                                     std::vector<std::string> extra, bool model_check = false,
                                     size_t points = kPoints,
                                     const std::vector<std::string>& mpirun_args = {}) {
    std::vector<std::string> a = {
        PW_MPIEXEC, "-n",  std::to_string(ranks), "--oversubscribe", "--bind-to",          "none",
        "--mca",    "btl", "self,vader",          "--mca",           "oob_tcp_if_include", "lo"};
    a.insert(a.end(), mpirun_args.begin(), mpirun_args.end());
    for (std::string x : {std::string(PW_SERVER_BIN), std::string("--wall"), config})
      a.push_back(x);
    for (std::string x :
         {std::string("--renderer"), std::string("test"), std::string("--test-points"),
          std::to_string(points), std::string("--test-seed"), std::to_string(kSeed),
          std::string("--view-endpoint"), client_->view_endpoint(), std::string("--stats-endpoint"),
          client_->stats_endpoint(), std::string("--status-dir"), dir_.string(),
          std::string("--json")})
      a.push_back(x);
    if (!model_check) a.push_back("--no-model-check");
    for (auto& e : extra) a.push_back(e);
    return std::make_unique<Child>(a, (dir_ / "server.log").string());
  }

  static core::View ViewFor(uint64_t k) {
    core::View v;
    double a = 0.37 * double(k);
    v.position = {2.8 * std::sin(a), 0.4 + 0.1 * std::cos(3 * a), 2.8 * std::cos(a)};
    v.orientation = core::LookRotation(core::Vec3d{0, 0, 0} - v.position, {0, 1, 0});
    v.fov_y = 0.9;  // the configs fix 60 degrees; this one is overridden
    v.near_plane = 0.05;
    v.far_plane = 100;
    return v;
  }

  // Sends view `seq` until its statistics come back (or the deadline passes).
  std::optional<net::StatsMessage> Frame(uint64_t seq, double timeout_s = 60) {
    auto end = Clock::now() + std::chrono::milliseconds(int(timeout_s * 1000));
    while (Clock::now() < end) {
      EXPECT_TRUE(client_->Send(net::ViewMessage{seq, 0, ViewFor(seq)}).ok());
      auto resend = Clock::now() + std::chrono::seconds(3);
      while (Clock::now() < resend) {
        auto s = client_->ReceiveStats(100);
        if (!s.ok()) return std::nullopt;
        if (*s && (*s)->view_seq == seq) return **s;
      }
    }
    return std::nullopt;
  }

  void Quit() {
    for (int k = 0; k < 3; ++k) {
      ASSERT_TRUE(client_->Send(net::ControlMessage{1000000, net::Command::kQuit}).ok());
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }

  bool WaitSubscribed(Child& server, double seconds = 90) {
    auto end = Clock::now() + std::chrono::milliseconds(int(seconds * 1000));
    while (Clock::now() < end) {
      if (client_->WaitForSubscribers(1, 100)) return true;
      if (server.Poll()) return false;
    }
    return false;
  }

  int ReadPid(int rank) {
    std::ifstream f(dir_ / ("rank" + std::to_string(rank) + ".pid"));
    int pid = 0;
    f >> pid;
    return pid;
  }

  fs::path dir_;
  std::unique_ptr<net::ClientLink> client_;
};

// Reference: one render of the whole canvas with the global frustum.
image::Image WholeCanvas(const wall::WallConfig& cfg, const core::View& v) {
  static const auto pts = wall::TestScene(kSeed, kPoints);
  auto tv = wall::ResolveTileView(cfg, v, 0);
  EXPECT_TRUE(tv.ok());
  return wall::RenderPoints(pts, tv->view, tv->global, cfg.geometry.total_width(),
                            cfg.geometry.total_height(), 1);
}

std::string HostName() {
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  return host;
}

// Output names of pw-server: DIR/frame_<seq>.png (stitched), DIR/frame_<seq>_r<rank>.png (tiles).
std::string Name(const fs::path& dir, uint64_t seq, int rank) {
  char b[64];
  if (rank < 0)
    std::snprintf(b, sizeof b, "frame_%06llu.png", (unsigned long long)seq);
  else
    std::snprintf(b, sizeof b, "frame_%06llu_r%d.png", (unsigned long long)seq, rank);
  return (dir / b).string();
}

TEST_F(WallMpi, FourRanksStitchedFramesEqualSingleRenders) {
  // The shipped 2x2 wall (no bezels: the whole stitched canvas must match) and a variant with
  // bezels and a different tile order (every tile must match its crop).
  std::string bezel_cfg = (dir_ / "bezels-2x2.toml").string();
  std::ofstream(bezel_cfg) << "[wall]\ncolumns = 2\nrows = 2\ntile_width = 200\ntile_height = 150\n"
                              "bezel_x = 16\nbezel_y = 12\n[view]\nfov_y_deg = 55.0\n"
                              "[[tile]]\nrank = 0\ncolumn = 1\nrow = 1\n"
                              "[[tile]]\nrank = 1\ncolumn = 0\nrow = 1\n"
                              "[[tile]]\nrank = 2\ncolumn = 1\nrow = 0\n"
                              "[[tile]]\nrank = 3\ncolumn = 0\nrow = 0\n";
  for (const std::string& cfg_path : {Config("local-2x2.toml"), bezel_cfg}) {
    auto cfg = wall::LoadWallConfig(cfg_path);
    ASSERT_TRUE(cfg.ok()) << cfg.error().message;
    fs::path tiles = dir_ / "tiles", whole = dir_ / "wall";
    fs::remove_all(tiles);
    fs::remove_all(whole);
    auto server =
        StartServer(4, cfg_path, {"--write-tiles", tiles.string(), "--write-wall", whole.string()});
    ASSERT_TRUE(WaitSubscribed(*server)) << server->Output();
    for (uint64_t seq = 1; seq <= 4; ++seq) ASSERT_TRUE(Frame(seq).has_value()) << server->Output();
    Quit();
    ASSERT_EQ(server->Wait(60), 0) << server->Output();
    const wall::WallGeometry& g = cfg->geometry;
    for (uint64_t seq = 1; seq <= 4; ++seq) {
      image::Image ref = WholeCanvas(*cfg, ViewFor(seq));
      auto stitched = image::ReadImage(Name(whole, seq, -1));
      ASSERT_TRUE(stitched.ok()) << stitched.error().message;
      ASSERT_EQ(stitched->width, g.total_width());
      ASSERT_EQ(stitched->height, g.total_height());
      for (int r = 0; r < 4; ++r) {
        const wall::TileConfig& t = cfg->tiles[size_t(r)];
        wall::CropRect c = wall::TileCropTopDown(g, t.i(), t.j(g.rows));
        auto tile = image::ReadImage(Name(tiles, seq, r));
        ASSERT_TRUE(tile.ok()) << tile.error().message;
        int diff_tile = 0, diff_stitched = 0, lit = 0;
        for (int y = 0; y < c.height; ++y)
          for (int x = 0; x < c.width; ++x) {
            const uint8_t* want = ref.at(c.x + x, c.y + y);
            diff_tile += std::memcmp(tile->at(x, y), want, 4) != 0;
            diff_stitched += std::memcmp(stitched->at(c.x + x, c.y + y), want, 4) != 0;
            lit += (want[0] | want[1] | want[2]) != 0;
          }
        EXPECT_EQ(diff_tile, 0) << cfg_path << " view " << seq << " rank " << r;
        EXPECT_EQ(diff_stitched, 0) << cfg_path << " view " << seq << " rank " << r;
        EXPECT_GT(lit, 100) << "rank " << r << " tile is nearly empty: the test would prove little";
      }
      if (g.bezel_x == 0 && g.bezel_y == 0) {
        EXPECT_EQ(stitched->rgba, ref.rgba) << "view " << seq;
      }
    }
  }
}

TEST_F(WallMpi, HundredFramesWithoutCoherenceViolations) {
  auto server = StartServer(4, Config("local-2x2.toml"), {}, false, 5000);
  ASSERT_TRUE(WaitSubscribed(*server)) << server->Output();
  uint64_t last_frame = 0;
  for (uint64_t seq = 1; seq <= 100; ++seq) {
    auto s = Frame(seq);
    ASSERT_TRUE(s.has_value()) << "view " << seq << "\n" << server->Output();
    EXPECT_EQ(s->coherence_violations, 0u);
    EXPECT_GT(s->frame, last_frame);
    last_frame = s->frame;
    ASSERT_EQ(s->tiles.size(), 4u);
    for (uint32_t r = 0; r < 4; ++r) {
      EXPECT_EQ(s->tiles[r].rank, r);
      EXPECT_EQ(s->tiles[r].view_seq, seq) << "rank " << r << " rendered another view";
      EXPECT_EQ(s->tiles[r].ok, 1u);
    }
    EXPECT_GE(s->wall_ms, s->slowest_tile_ms);
  }
  Quit();
  ASSERT_EQ(server->Wait(60), 0) << server->Output();
  std::string out = server->Output();
  EXPECT_NE(out.find("\"coherence_violations\":0"), std::string::npos) << out;
  EXPECT_NE(out.find("\"frames\":100"), std::string::npos) << out;
}

TEST_F(WallMpi, ClientKilledAndRestartedMidRun) {
  // The client goes away and comes back on the same endpoints, so they are fixed ports outside
  // the ephemeral range (see UnusedLoopbackPort).
  int vp = test::UnusedLoopbackPort(), sp = test::UnusedLoopbackPort();
  ASSERT_GT(vp, 0);
  ASSERT_GT(sp, 0);
  ASSERT_NE(vp, sp);
  std::string ve = "tcp://127.0.0.1:" + std::to_string(vp);
  std::string se = "tcp://127.0.0.1:" + std::to_string(sp);
  fs::path tiles = dir_ / "tiles";
  auto make_client = [&] {
    auto c = net::ClientLink::Create(ve, se, {}, 10);
    EXPECT_TRUE(c.ok()) << c.error().message;
    return c.ok() ? std::move(*c) : nullptr;
  };
  client_ = make_client();  // only to fill the server's endpoint arguments
  ASSERT_TRUE(client_);
  auto server = StartServer(4, Config("local-2x2.toml"), {"--write-tiles", tiles.string()});
  client_.reset();
  auto count_frames = [&] {
    int n = 0;
    if (fs::exists(tiles))
      for (auto& e : fs::directory_iterator(tiles)) n += e.path().string().ends_with("_r3.png");
    return n;
  };
  Child first({PW_CLIENT_BIN, "--view-endpoint", ve, "--stats-endpoint", se, "--rate", "20",
               "--duration", "300", "--connect-timeout", "120"},
              (dir_ / "client1.log").string());
  auto end = Clock::now() + std::chrono::seconds(120);
  while (count_frames() < 5 && Clock::now() < end && !server->Poll() && !first.Poll())
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_GE(count_frames(), 5) << server->Output() << first.Output();
  first.Kill(SIGKILL);
  first.Wait(10);
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  int frozen = count_frames();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_LE(count_frames(), frozen + 1) << "frames kept coming without a client";
  EXPECT_FALSE(server->Poll()) << "the wall ended when its client died:\n" << server->Output();

  // A new client on the same endpoints is picked up without restarting the servers.
  client_ = make_client();
  ASSERT_TRUE(client_);
  ASSERT_TRUE(WaitSubscribed(*server)) << server->Output();
  for (uint64_t seq = 1; seq <= 5; ++seq) {
    auto s = Frame(seq);
    ASSERT_TRUE(s.has_value()) << server->Output();
    EXPECT_EQ(s->coherence_violations, 0u);
  }
  Quit();
  ASSERT_EQ(server->Wait(60), 0) << server->Output();
}

TEST_F(WallMpi, GarbageAndTruncatedMessagesAreDroppedAndCounted) {
  auto server = StartServer(4, Config("local-2x2.toml"), {}, false, 5000);
  ASSERT_TRUE(WaitSubscribed(*server)) << server->Output();
  ASSERT_TRUE(Frame(1).has_value()) << server->Output();
  auto truncated = net::Encode(net::ViewMessage{2, 0, ViewFor(2)});
  truncated.resize(truncated.size() / 2);
  auto nan_view = net::Encode(net::ViewMessage{3, 0, ViewFor(3)});
  double nan = std::nan("");
  std::memcpy(nan_view.data() + net::kHeaderBytes + 16, &nan, 8);
  auto old_version = net::Encode(net::ViewMessage{4, 0, ViewFor(4)});
  old_version[4] = 0;
  const std::vector<std::vector<uint8_t>> bad = {
      std::vector<uint8_t>(64, 0x5A),       truncated, nan_view, old_version, {},
      std::vector<uint8_t>(200 * 1024, 'P')};
  uint64_t seq = 10;
  for (const auto& b : bad) {
    ASSERT_TRUE(client_->SendRaw(b).ok());  // and a good view right behind it, no pause
    auto s = Frame(++seq);
    ASSERT_TRUE(s.has_value()) << "the wall stopped answering after a bad message\n"
                               << server->Output();
  }
  ASSERT_TRUE(
      client_->SendRawParts({net::Encode(net::ViewMessage{1, 0, ViewFor(1)}), {1, 2}}).ok());
  auto s = Frame(++seq);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->dropped_messages, bad.size() + 1) << server->Output();
  EXPECT_EQ(s->coherence_violations, 0u);

  // A message over libzmq's limit ends the connection; the wall subscribes again at once.
  ASSERT_TRUE(client_->SendRaw(std::vector<uint8_t>(64u << 20, 'P')).ok());
  const uint64_t first_after = seq + 1;
  std::optional<net::StatsMessage> back;
  auto t0 = Clock::now();
  while (!back && Clock::now() - t0 < std::chrono::seconds(2)) {
    ASSERT_TRUE(client_->Send(net::ViewMessage{++seq, 0, ViewFor(seq)}).ok());
    auto r = client_->ReceiveStats(50);
    ASSERT_TRUE(r.ok());
    if (*r && (*r)->view_seq >= first_after) back = **r;
  }
  ASSERT_TRUE(back.has_value()) << "the wall went deaf after a 64 MiB message\n"
                                << server->Output();
  Quit();
  ASSERT_EQ(server->Wait(60), 0) << server->Output();
  std::string out = server->Output();
  EXPECT_NE(out.find("offset 0: bad magic"), std::string::npos) << out;
  EXPECT_NE(out.find("offset 28: view position.x is not finite"), std::string::npos) << out;
  EXPECT_NE(out.find("offset 4: protocol version 0"), std::string::npos) << out;
  EXPECT_NE(out.find("offset 0: truncated header: 0 of 12 bytes"), std::string::npos) << out;
  EXPECT_NE(out.find("exceeds the limit"), std::string::npos) << out;
  EXPECT_NE(out.find("multi-part message of 2 parts"), std::string::npos) << out;
  EXPECT_NE(out.find("pw-server: rank 0: connection loss 1: "), std::string::npos) << out;
  EXPECT_EQ(out.find("\"reconnects\":0"), std::string::npos) << out;
}

TEST_F(WallMpi, AKilledRankEndsTheJobNamingIt) {
  auto server = StartServer(4, Config("local-2x2.toml"), {"--hang-timeout", "5"}, false, 5000);
  ASSERT_TRUE(WaitSubscribed(*server)) << server->Output();
  ASSERT_TRUE(Frame(1).has_value()) << server->Output();
  int victim = ReadPid(2);
  ASSERT_GT(victim, 0);
  std::atomic<bool> stop{false};
  std::thread feeder([&] {  // keep the wall busy while a rank dies
    for (uint64_t k = 2; !stop; ++k) {
      (void)client_->Send(net::ViewMessage{k, 0, ViewFor(k)});
      std::this_thread::sleep_for(std::chrono::milliseconds(30));
    }
  });
  auto t0 = Clock::now();
  kill(victim, SIGKILL);
  int rc = server->Wait(30);
  double took = std::chrono::duration<double>(Clock::now() - t0).count();
  stop = true;
  feeder.join();
  ASSERT_NE(rc, -1) << "the job hung after rank 2 died\n" << server->Output();
  EXPECT_NE(rc, 0);
  EXPECT_LT(took, 15.0);
  std::string out = server->Output();
  EXPECT_NE(out.find("rank 2"), std::string::npos) << out;
}

// With mpirun --enable-recovery mpirun does not end the job itself when a rank dies, so pw-server's
// hang timeout must: its own line names the dead rank and its host (mpirun's text never says
// "no report from").
TEST_F(WallMpi, AKilledRankIsNamedByPwServerItself) {
  auto server = StartServer(4, Config("local-2x2.toml"), {"--hang-timeout", "3"}, false, 5000,
                            {"--enable-recovery"});
  ASSERT_TRUE(WaitSubscribed(*server)) << server->Output();
  ASSERT_TRUE(Frame(1).has_value()) << server->Output();
  int victim = ReadPid(2);
  ASSERT_GT(victim, 0);
  std::atomic<bool> stop{false};
  std::thread feeder([&] {
    for (uint64_t k = 2; !stop; ++k) {
      (void)client_->Send(net::ViewMessage{k, 0, ViewFor(k)});
      std::this_thread::sleep_for(std::chrono::milliseconds(30));
    }
  });
  auto t0 = Clock::now();
  kill(victim, SIGKILL);
  int rc = server->Wait(40);
  double took = std::chrono::duration<double>(Clock::now() - t0).count();
  stop = true;
  feeder.join();
  ASSERT_NE(rc, -1) << "the job hung after rank 2 died\n" << server->Output();
  EXPECT_LT(took, 15.0);
  std::string out = server->Output();
  const size_t line = out.find("pw-server: rank 0: frame ");
  ASSERT_NE(line, std::string::npos) << out;
  EXPECT_NE(out.find(": no report from rank 2 (host " + HostName() + ") within 3.0 s", line),
            std::string::npos)
      << out;
}

TEST_F(WallMpi, AHangingRankEndsTheJobNamingIt) {
  auto server = StartServer(4, Config("local-2x2.toml"), {"--hang-timeout", "3"}, false, 5000);
  ASSERT_TRUE(WaitSubscribed(*server)) << server->Output();
  ASSERT_TRUE(Frame(1).has_value()) << server->Output();
  int victim = ReadPid(1);
  ASSERT_GT(victim, 0);
  kill(victim, SIGSTOP);
  auto t0 = Clock::now();
  (void)client_->Send(net::ViewMessage{2, 0, ViewFor(2)});
  int rc = server->Wait(40);
  double took = std::chrono::duration<double>(Clock::now() - t0).count();
  kill(victim, SIGCONT);
  ASSERT_NE(rc, -1) << "the job hung with rank 1 stopped\n" << server->Output();
  EXPECT_NE(rc, 0);
  EXPECT_LT(took, 20.0);
  std::string out = server->Output();
  EXPECT_NE(out.find("no report from rank 1"), std::string::npos) << out;
}

// The coherence check can fail: a rank made to draw the previous view is caught every frame.
TEST_F(WallMpi, ARankRenderingTheStaleViewIsCaughtAndCounted) {
  auto server = StartServer(4, Config("local-2x2.toml"), {}, false, 5000,
                            {"-x", "PW_FAULT_STALE_VIEW_RANK=2"});
  ASSERT_TRUE(WaitSubscribed(*server)) << server->Output();
  for (uint64_t seq = 1; seq <= 6; ++seq) {
    auto s = Frame(seq);
    ASSERT_TRUE(s.has_value()) << "view " << seq << "\n" << server->Output();
    ASSERT_EQ(s->tiles.size(), 4u);
    // The first frame has no previous view: every rank draws it.
    const uint64_t stale = seq == 1 ? 1 : seq - 1;
    EXPECT_EQ(s->tiles[2].view_seq, stale) << "view " << seq;
    for (uint32_t r : {0u, 1u, 3u}) EXPECT_EQ(s->tiles[r].view_seq, seq) << "rank " << r;
    EXPECT_EQ(s->coherence_violations, seq - 1) << "view " << seq;
  }
  Quit();
  ASSERT_EQ(server->Wait(60), 0) << server->Output();
  std::string out = server->Output();
  EXPECT_NE(out.find("\"incoherent_frames\":5"), std::string::npos) << out;
  EXPECT_NE(out.find("\"coherence_violations\":5"), std::string::npos) << out;
  EXPECT_NE(out.find("pw-server: rank 0: frame 2: rank 2 (host " + HostName() +
                     ") rendered frame 2, view 1 "),
            std::string::npos)
      << out;
}

// The hang timeout follows the frame times: frames slower than its minimum go on, a stopped
// rank still ends the job within the relative timeout, named by pw-server itself.
TEST_F(WallMpi, ASlowWallIsNotADeadOneButAStoppedRankEndsTheJob) {
  const fs::path slow = dir_ / "slow_ms";
  std::ofstream(slow) << 300;
  auto server =
      StartServer(4, Config("local-2x2.toml"), {"--hang-timeout", "1", "--hang-factor", "10"},
                  false, 5000, {"-x", "PW_FAULT_SLOW_RANK=3:" + slow.string()});
  ASSERT_TRUE(WaitSubscribed(*server)) << server->Output();
  for (uint64_t seq = 1; seq <= 5; ++seq) ASSERT_TRUE(Frame(seq).has_value()) << server->Output();
  std::ofstream(slow) << 1600;  // longer than the 1 s minimum; 10 x the 300 ms median allows it
  for (uint64_t seq = 6; seq <= 7; ++seq) {
    auto s = Frame(seq);
    ASSERT_TRUE(s.has_value()) << "a slow frame was taken for a dead rank\n" << server->Output();
    EXPECT_GE(s->slowest_tile_ms, 1600.0);
    EXPECT_EQ(s->slowest_rank, 3u);
  }
  std::ofstream(slow) << 0;
  int victim = ReadPid(1);
  ASSERT_GT(victim, 0);
  kill(victim, SIGSTOP);
  auto t0 = Clock::now();
  (void)client_->Send(net::ViewMessage{8, 0, ViewFor(8)});
  int rc = server->Wait(40);
  double took = std::chrono::duration<double>(Clock::now() - t0).count();
  kill(victim, SIGCONT);
  ASSERT_NE(rc, -1) << "the job hung with rank 1 stopped\n" << server->Output();
  EXPECT_NE(rc, 0);
  EXPECT_LT(took, 15.0) << "the timeout should be about 3 s (10 x 300 ms)";
  std::string out = server->Output();
  const size_t line = out.find("pw-server: rank 0: frame ");
  ASSERT_NE(line, std::string::npos) << out;
  EXPECT_NE(out.find(": no report from rank 1 (host " + HostName() + ") within 3.", line),
            std::string::npos)
      << out;
}

// CURVE end to end with split keys: pw-client --curve-keygen writes one secret per side; the
// wall config holds only public keys and rank 0's key file; the client brings its own secret.
TEST_F(WallMpi, CurveWallWithSplitKeys) {
  const fs::path keys = dir_ / "keys";
  fs::create_directories(keys);
  Child keygen({PW_CLIENT_BIN, "--curve-keygen", keys.string()}, (dir_ / "keygen.log").string());
  ASSERT_EQ(keygen.Wait(30), 0) << keygen.Output();
  const std::string section = keygen.Output();
  if (section.find("without CURVE") != std::string::npos) PW_SKIP_UNLESS_REQUIRED("CURVE", section);
  ASSERT_NE(section.find("[curve]"), std::string::npos) << section;
  EXPECT_EQ(section.find("secret ="), std::string::npos) << "a secret in the printed section\n"
                                                         << section;
  int vp = test::UnusedLoopbackPort(), sp = test::UnusedLoopbackPort();
  ASSERT_GT(vp, 0);
  ASSERT_GT(sp, 0);
  ASSERT_NE(vp, sp);
  const std::string ve = "tcp://127.0.0.1:" + std::to_string(vp);
  const std::string se = "tcp://127.0.0.1:" + std::to_string(sp);
  const std::string cfg = (dir_ / "curve.toml").string();
  std::ofstream(cfg) << "[wall]\ncolumns = 2\nrows = 1\ntile_width = 64\ntile_height = 48\n"
                        "[client]\nview_endpoint = \""
                     << ve << "\"\nstats_endpoint = \"" << se << "\"\n"
                     << section;
  client_.reset();
  auto c = net::ClientLink::Create(ve, se, {}, 10);  // only to fill StartServer's endpoints
  ASSERT_TRUE(c.ok()) << c.error().message;
  client_ = std::move(*c);
  auto server = StartServer(2, cfg, {});
  client_.reset();
  // Without its secret, or with the wall's, pw-client refuses to start.
  Child no_secret({PW_CLIENT_BIN, "--config", cfg, "--frames", "1"}, (dir_ / "c0.log").string());
  EXPECT_EQ(no_secret.Wait(30), 1) << no_secret.Output();
  EXPECT_NE(no_secret.Output().find("--curve-secret"), std::string::npos) << no_secret.Output();
  Child wrong({PW_CLIENT_BIN, "--config", cfg, "--curve-secret", (keys / "server.secret").string(),
               "--frames", "1"},
              (dir_ / "c1.log").string());
  EXPECT_EQ(wrong.Wait(30), 1) << wrong.Output();
  EXPECT_NE(wrong.Output().find("does not belong to client_public"), std::string::npos)
      << wrong.Output();
  Child good({PW_CLIENT_BIN, "--config", cfg, "--curve-secret", (keys / "client.secret").string(),
              "--paced", "--frames", "5", "--quit", "--json", "--connect-timeout", "90"},
             (dir_ / "c2.log").string());
  EXPECT_EQ(good.Wait(120), 0) << good.Output() << server->Output();
  EXPECT_NE(good.Output().find("\"frames_answered\": 5"), std::string::npos) << good.Output();
  ASSERT_EQ(server->Wait(60), 0) << server->Output();
  // A paced client resends a view whose statistics are late (--stats-timeout, 2 s: a loaded
  // machine's first CURVE frame can take that long); the wall renders every view it receives.
  const std::string out = good.Output();
  const size_t at = out.find("\"resends\": ");
  ASSERT_NE(at, std::string::npos) << out;
  const int resends = std::atoi(out.c_str() + at + 12);
  EXPECT_NE(server->Output().find("\"frames\":" + std::to_string(5 + resends)), std::string::npos)
      << resends << " resends\n"
      << server->Output();
}

// pw-client --interactive stamps each view's send time; the wall echoes it, and the client
// prints the latency (publish to statistics received) median and p95 at the end.
TEST_F(WallMpi, InteractiveClientReportsLatency) {
  const char* xvfb = "/usr/bin/xvfb-run";
  if (access(xvfb, X_OK) != 0)
    PW_SKIP_UNLESS_REQUIRED("TOOLS",
                            "xvfb-run is not installed (apt-get install xvfb): the "
                            "interactive client needs a display");
  int vp = test::UnusedLoopbackPort(), sp = test::UnusedLoopbackPort();
  ASSERT_GT(vp, 0);
  ASSERT_GT(sp, 0);
  ASSERT_NE(vp, sp);
  const std::string ve = "tcp://127.0.0.1:" + std::to_string(vp);
  const std::string se = "tcp://127.0.0.1:" + std::to_string(sp);
  client_.reset();
  auto c = net::ClientLink::Create(ve, se, {}, 10);  // only to fill StartServer's endpoints
  ASSERT_TRUE(c.ok()) << c.error().message;
  client_ = std::move(*c);
  auto server = StartServer(4, Config("local-2x2.toml"), {}, false, 5000);
  client_.reset();
  Child ui({xvfb, "-a", "-s", "-noreset", PW_CLIENT_BIN, "--interactive", "--view-endpoint", ve,
            "--stats-endpoint", se, "--rate", "30", "--window-frames", "90", "--quit"},
           (dir_ / "interactive.log").string());
  int rc = ui.Wait(120);
  std::string out = ui.Output();
  if (rc != 0 && (out.find("no window system") != std::string::npos ||
                  out.find("no graphics context library") != std::string::npos))
    PW_SKIP_UNLESS_REQUIRED("DISPLAY", out);
  ASSERT_EQ(rc, 0) << out << server->Output();
  ASSERT_EQ(server->Wait(60), 0) << server->Output();
  const std::string key = "latency (publish to statistics received) median ";
  size_t at = out.rfind(key);
  ASSERT_NE(at, std::string::npos) << out;
  double median = -1, p95 = -1;
  size_t frames = 0;
  ASSERT_EQ(std::sscanf(out.c_str() + at + key.size(), "%lf ms, p95 %lf ms over %zu frames",
                        &median, &p95, &frames),
            3)
      << out.substr(at);
  EXPECT_GT(frames, 10u) << out.substr(at);
  EXPECT_GT(median, 0.0);
  EXPECT_LE(median, p95);
  EXPECT_LT(p95, 5000.0) << "a latency of seconds: the send times are not this client's clock";
}

TEST_F(WallMpi, MissingModelIsReportedByHostAndPathAtStartUp) {
  fs::create_directories(dir_ / "model");
  std::string cfg = (dir_ / "wall.toml").string();
  std::ofstream(cfg)
      << "[wall]\ncolumns = 2\nrows = 1\ntile_width = 64\ntile_height = 48\n"
         "[model]\npath = \""
      << (dir_ / "model").string()
      << "\"\n"
         "[[tile]]\nrank = 0\ncolumn = 0\nrow = 0\n"
         "[[tile]]\nrank = 1\ncolumn = 1\nrow = 0\nmodel_path = \"/nonexistent/pw-model\"\n";
  auto server = StartServer(2, cfg, {}, /*model_check=*/true);
  int rc = server->Wait(60);
  ASSERT_NE(rc, -1) << server->Output();
  EXPECT_NE(rc, 0);
  std::string out = server->Output();
  std::string want = "pw-server: rank 1: host ";
  want += HostName();
  want += ": model '/nonexistent/pw-model' not found (rank 1";
  EXPECT_NE(out.find(want), std::string::npos) << out;
  EXPECT_EQ(out.find("pw-server: rank 0:"), std::string::npos) << "rank 0's model exists\n" << out;
}

TEST_F(WallMpi, RankCountMustMatchTheWall) {
  auto server = StartServer(3, Config("local-2x2.toml"), {});
  int rc = server->Wait(60);
  ASSERT_NE(rc, -1);
  EXPECT_NE(rc, 0);
  EXPECT_NE(server->Output().find("the wall has 4 tiles (ranks) but mpirun started 3 ranks"),
            std::string::npos)
      << server->Output();
}

}  // namespace
}  // namespace pw
