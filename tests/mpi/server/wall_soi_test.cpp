// The Sea of Images on the display wall (pw-server --wall CONFIG --soi SOI): a tiny SOI built
// here from the synthetic box room, four ranks on a 2x2 wall, and the stitched frames compared
// with one standalone reconstruction of the whole canvas (pw-server --standalone --soi at the
// canvas size, the same path). Each tile pixel casts the ray of its canvas pixel, computed by the
// same expression, and every rank's cut cache takes the standalone's steps (eye speeds from the
// send times, which are the path times), so the stitched frames must equal the standalone's
// exactly, and the cache figures too.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "child_process.h"
#include "image/image.h"
#include "net/transport.h"
#include "require.h"
#include "server/wall_soi.h"
#include "soi/build.h"
#include "soi/soi_file.h"
#include "synthetic_room.h"
#include "viewer/camera_path.h"
#include "wall/geometry.h"

namespace pw {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using test::Child;

std::string Bin(const std::string& name) { return std::string(PW_BINARY_DIR) + "/bin/" + name; }

std::vector<std::string> Mpirun(int n) {
  return {PW_MPIEXEC, "-n",  std::to_string(n), "--oversubscribe", "--bind-to",          "none",
          "--mca",    "btl", "self,vader",      "--mca",           "oob_tcp_if_include", "lo"};
}

struct Built {
  fs::path dir;
  std::string soi, error;
};

// 30 viewpoints (6 x 5, 15 cm apart) of 128 x 128 catadioptric images, 48 KiB each decoded: the
// 30 distinct images (59 tree nodes) need 1.4 MiB, more than the 1 MiB cut cache of the test
// holds, so the cache has to evict and choose.
const Built& Soi() {
  static const Built b = [] {
    Built r;
    r.dir = fs::path(PW_BINARY_DIR) / "tests" / "mpi_wall_soi" / std::to_string(getpid());
    fs::remove_all(r.dir);
    fs::create_directories(r.dir);
    const soi::test::Room room;
    const soi::OmniCamera cam{soi::OmniModel::kCatadioptric, 128, 128};
    const auto poses = soi::test::GridPoses(6, 5, 1.2, 1.0, 0.15);
    std::vector<soi::Pixels8> images;
    for (const auto& p : poses) images.push_back(room.Render(cam, p));
    soi::SoiIndex index;
    std::vector<std::vector<uint8_t>> frames;
    auto s = soi::EncodeSoi(
        cam, poses, [&](int v) -> core::Result<soi::Pixels8> { return images[size_t(v)]; },
        room.MakeProxy(), soi::BuildOptions{}, index, frames);
    if (!s.ok()) return r.error = s.error().message, r;
    r.soi = (r.dir / "room.soi").string();
    if (auto w = soi::WriteSoi(r.soi, index, frames); !w.ok()) r.error = w.error().message;
    return r;
  }();
  return b;
}

// A walk across the viewpoints, turning, the last view outside their hull (clamped).
viewer::CameraPath Path() {
  viewer::CameraPath p;
  const double xy[5][2] = {{1.3, 1.1}, {1.5, 1.25}, {1.7, 1.4}, {1.85, 1.55}, {2.1, 1.3}};
  for (int k = 0; k < 5; ++k) {
    viewer::PathKey key;
    key.time = k;
    key.position = {xy[k][0], xy[k][1], 1.5};
    const double a = 0.3 + 0.9 * k;
    key.orientation = core::LookRotation({std::cos(a), std::sin(a), -0.1}, {0, 0, 1});
    key.fov_y = 50.0 * M_PI / 180.0;
    p.keys.push_back(key);
  }
  return p;
}

std::string WallConfig(const fs::path& dir) {
  const std::string cfg = (dir / "wall.toml").string();
  std::ofstream(cfg) << "[wall]\ncolumns = 2\nrows = 2\ntile_width = 96\ntile_height = 72\n"
                        "[[tile]]\nrank = 0\ncolumn = 0\nrow = 0\n"
                        "[[tile]]\nrank = 1\ncolumn = 1\nrow = 0\n"
                        "[[tile]]\nrank = 2\ncolumn = 0\nrow = 1\n"
                        "[[tile]]\nrank = 3\ncolumn = 1\nrow = 1\n";
  return cfg;
}

// Runs `ranks` ranks of pw-server --wall CFG --soi SOI (1 MiB cut cache), sends each view once
// (a repeated view would step the cut caches once more) with the path time plus one second as its
// send time, and collects the statistics of each view.
void RunWall(const fs::path& dir, const std::string& cfg, int ranks, const std::string& soi,
             const std::vector<core::View>& views, const std::vector<double>& times,
             const fs::path& wall_dir, std::vector<net::StatsMessage>& stats) {
  auto link = net::ClientLink::Create("tcp://127.0.0.1:*", "tcp://127.0.0.1:*");
  ASSERT_TRUE(link.ok()) << link.error().message;
  auto& client = *link;
  std::vector<std::string> a = Mpirun(ranks);
  for (const std::string& s :
       {Bin("pw-server"), std::string("--wall"), cfg, std::string("--soi"), soi,
        std::string("--cache-mb"), std::string("1"), std::string("--present"),
        std::string("offscreen"), std::string("--view-endpoint"), client->view_endpoint(),
        std::string("--stats-endpoint"), client->stats_endpoint(), std::string("--write-wall"),
        wall_dir.string(), std::string("--json")})
    a.push_back(s);
  Child server(a, (dir / "server.log").string());
  auto end = Clock::now() + std::chrono::seconds(60);
  while (!client->WaitForSubscribers(1, 100)) {
    ASSERT_FALSE(server.Poll()) << server.Output();
    ASSERT_LT(Clock::now(), end) << "rank 0 never subscribed\n" << server.Output();
  }
  for (size_t i = 0; i < views.size(); ++i) {
    const uint64_t seq = i + 1;
    const int64_t send_us = int64_t(std::llround((times[i] + 1) * 1e6));
    bool got = false, sent = false;
    auto deadline = Clock::now() + std::chrono::seconds(60);
    while (!got && Clock::now() < deadline) {
      // Resent only when nothing came back for half a minute (a lost first view).
      if (!sent || Clock::now() > deadline - std::chrono::seconds(30)) {
        ASSERT_TRUE(client->Send(net::ViewMessage{seq, send_us, views[i]}).ok());
        sent = true;
      }
      auto s = client->ReceiveStats(200);
      ASSERT_TRUE(s.ok()) << s.error().message;
      if (*s && (*s)->view_seq == seq) {
        got = true;
        stats.push_back(**s);
      }
    }
    ASSERT_TRUE(got) << "no statistics for view " << seq << "\n" << server.Output();
  }
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(client->Send(net::ControlMessage{1000000, net::Command::kQuit}).ok());
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_EQ(server.Wait(60), 0) << server.Output();
}

TEST(WallSoi, FourTilesStitchToTheStandaloneCanvasReconstruction) {
  for (const char* b : {"pw-server"}) ASSERT_TRUE(fs::exists(Bin(b))) << Bin(b) << " is not built";
  const Built& built = Soi();
  ASSERT_TRUE(built.error.empty()) << built.error;
  const fs::path dir = built.dir / "stitch";
  fs::create_directories(dir);
  const std::string cfg = WallConfig(dir);
  const int W = 192, H = 144;

  const std::string path_file = (dir / "walk.path").string();
  ASSERT_TRUE(viewer::WriteCameraPath(path_file, Path()).ok());
  auto path = viewer::ReadCameraPath(path_file);
  ASSERT_TRUE(path.ok()) << path.error().message;
  const std::vector<double> times = path->FrameTimes(1);
  ASSERT_EQ(times.size(), 5u);
  const fs::path ref_dir = dir / "standalone";
  {
    Child sa({Bin("pw-server"), "--standalone", "--soi", built.soi, "--soi-sync", "--path",
              path_file, "--fps", "1", "--width", std::to_string(W), "--height", std::to_string(H),
              "--cache-mb", "1", "--out", ref_dir.string()},
             (dir / "standalone.log").string());
    ASSERT_EQ(sa.Wait(120), 0) << sa.Output();
  }

  const fs::path wall_dir = dir / "wall";
  std::vector<core::View> views;
  for (double t : times) views.push_back(path->ViewAt(t, double(W) / H, 0.05, 100));
  std::vector<net::StatsMessage> stats;
  RunWall(dir, cfg, 4, built.soi, views, times, wall_dir, stats);
  if (HasFatalFailure()) return;

  // Statistics: the SOI block is there, the ranks agreed on the images, and the ratio is the
  // standalone's (the same cut at the same eye).
  std::ifstream sin(ref_dir / "stats.json");
  const nlohmann::json ref_stats = nlohmann::json::parse(sin, nullptr, false);
  ASSERT_EQ(stats.size(), times.size());
  uint64_t fetched = 0;
  for (size_t i = 0; i < stats.size(); ++i) {
    const net::StatsMessage& s = stats[i];
    EXPECT_EQ(s.coherence_violations, 0u);
    ASSERT_EQ(s.tiles.size(), 4u);
    for (const auto& t : s.tiles) EXPECT_EQ(t.ok, 1u) << "rank " << t.rank;
    ASSERT_TRUE(s.soi.measured()) << "view " << i;
    EXPECT_GE(s.soi.quality_ratio, 1.0);
    EXPECT_GT(s.soi.cut_nodes, 0u);
    EXPECT_GT(s.soi.cache_bytes, 0u);
    EXPECT_LE(s.soi.cache_bytes, 1u << 20);
    EXPECT_GE(s.soi.fetched, fetched);
    fetched = s.soi.fetched;
    EXPECT_EQ(s.soi.source_mismatches, 0u) << "view " << i;
  }
  EXPECT_GT(fetched, 0u);

  uint64_t differing = 0, evicted = 0;
  for (size_t i = 0; i < times.size(); ++i) {
    char rn[64], wn[64];
    std::snprintf(rn, sizeof rn, "frame_%05zu.png", i);
    std::snprintf(wn, sizeof wn, "frame_%06zu.png", i + 1);
    auto ref = image::ReadImage((ref_dir / rn).string());
    auto got = image::ReadImage((wall_dir / wn).string());
    ASSERT_TRUE(ref.ok()) << ref.error().message;
    ASSERT_TRUE(got.ok()) << got.error().message;
    ASSERT_EQ(ref->width, W);
    ASSERT_EQ(ref->height, H);
    ASSERT_EQ(got->width, W);
    ASSERT_EQ(got->height, H);
    int max_d = 0, lit = 0;
    double se = 0;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        bool differs = false;
        for (int c = 0; c < 3; ++c) {
          const int d = std::abs(int(ref->at(x, y)[c]) - int(got->at(x, y)[c]));
          max_d = std::max(max_d, d);
          se += double(d) * d;
          differs |= d != 0;
        }
        differing += differs;
        lit += (ref->at(x, y)[0] | ref->at(x, y)[1] | ref->at(x, y)[2]) != 0;
      }
    const double mse = se / (3.0 * W * H);
    const double psnr = mse > 0 ? 10 * std::log10(255.0 * 255.0 / mse) : 99;
    EXPECT_EQ(max_d, 0) << "view " << i << ": PSNR " << psnr << " dB";
    // The catadioptric images see down to 10 degrees below the horizon only: the lower part
    // of these slightly downward views is black.
    EXPECT_GT(lit, W * H * 6 / 10) << "view " << i << ": the reference is mostly empty";
    // The cache took the standalone's steps: the same cut, bytes, fetches and quality ratio.
    ASSERT_TRUE(ref_stats.is_array() && ref_stats.size() == times.size()) << ref_stats.dump();
    const nlohmann::json& f = ref_stats[i];
    EXPECT_NEAR(f.value("quality_ratio", -1.0), stats[i].soi.quality_ratio, 1e-9) << "view " << i;
    EXPECT_EQ(f.value("cut", uint64_t(0)), stats[i].soi.cut_nodes) << "view " << i;
    EXPECT_EQ(f.value("cache_bytes", uint64_t(0)), stats[i].soi.cache_bytes) << "view " << i;
    EXPECT_EQ(f.value("fetched", uint64_t(0)), stats[i].soi.fetched) << "view " << i;
    evicted = std::max(evicted, f.value("evicted", uint64_t(0)));
  }
  EXPECT_GT(evicted, 0u) << "the cache never had to evict: the test proves less than it says";
  std::printf("pixels differing from the standalone canvas over %zu views: %llu of %d\n",
              times.size(), (unsigned long long)differing, int(times.size()) * W * H);
}

// A rank that draws another view (the fault switch PW_FAULT_STALE_VIEW_RANK: rank 1 renders the
// previous view) picks other images: rank 0 counts the tile in every frame after the first.
TEST(WallSoi, ATileWithOtherImagesIsCounted) {
  ASSERT_TRUE(fs::exists(Bin("pw-server"))) << Bin("pw-server") << " is not built";
  const Built& built = Soi();
  ASSERT_TRUE(built.error.empty()) << built.error;
  const fs::path dir = built.dir / "mismatch";
  fs::create_directories(dir);
  const std::string cfg = (dir / "wall.toml").string();
  std::ofstream(cfg) << "[wall]\ncolumns = 2\nrows = 1\ntile_width = 32\ntile_height = 24\n"
                        "[[tile]]\nrank = 0\ncolumn = 0\nrow = 0\n"
                        "[[tile]]\nrank = 1\ncolumn = 1\nrow = 0\n";
  const viewer::CameraPath path = Path();
  const std::vector<double> times = {0, 1, 2};
  std::vector<core::View> views;
  for (double t : times) views.push_back(path.ViewAt(t, 64.0 / 24, 0.05, 100));
  std::vector<net::StatsMessage> stats;
  setenv("PW_FAULT_STALE_VIEW_RANK", "1", 1);
  RunWall(dir, cfg, 2, built.soi, views, times, dir / "wall", stats);
  unsetenv("PW_FAULT_STALE_VIEW_RANK");
  if (HasFatalFailure()) return;
  ASSERT_EQ(stats.size(), 3u);
  for (size_t i = 0; i < stats.size(); ++i) {
    EXPECT_EQ(stats[i].soi.source_mismatches, i) << "view " << i;
    EXPECT_EQ(stats[i].coherence_violations, i) << "view " << i;
  }
}

// pw-client records what the SOI wall reports: per frame the quality ratio and cache figures in
// --stats-json and --stats-csv, and their summary.
TEST(WallSoi, TheClientRecordsTheSoiStatistics) {
  for (const char* b : {"pw-server", "pw-client"})
    ASSERT_TRUE(fs::exists(Bin(b))) << Bin(b) << " is not built";
  const Built& built = Soi();
  ASSERT_TRUE(built.error.empty()) << built.error;
  const fs::path dir = built.dir / "client";
  fs::create_directories(dir);
  const std::string cfg = (dir / "wall.toml").string();
  std::ofstream(cfg) << "[wall]\ncolumns = 2\nrows = 1\ntile_width = 32\ntile_height = 24\n"
                        "[[tile]]\nrank = 0\ncolumn = 0\nrow = 0\n"
                        "[[tile]]\nrank = 1\ncolumn = 1\nrow = 0\n";
  const std::string path_file = (dir / "walk.path").string();
  ASSERT_TRUE(viewer::WriteCameraPath(path_file, Path()).ok());
  const int vp = test::UnusedLoopbackPort(), sp = test::UnusedLoopbackPort();
  ASSERT_GT(vp, 0);
  ASSERT_GT(sp, 0);
  ASSERT_NE(vp, sp);
  const std::string ve = "tcp://127.0.0.1:" + std::to_string(vp);
  const std::string se = "tcp://127.0.0.1:" + std::to_string(sp);
  std::vector<std::string> a = Mpirun(2);
  for (const std::string& s :
       {Bin("pw-server"), std::string("--wall"), cfg, std::string("--soi"), built.soi,
        std::string("--cache-mb"), std::string("1"), std::string("--present"),
        std::string("offscreen"), std::string("--view-endpoint"), ve,
        std::string("--stats-endpoint"), se})
    a.push_back(s);
  Child server(a, (dir / "server.log").string());
  const std::string json = (dir / "stats.json").string(), csv = (dir / "stats.csv").string();
  Child client({Bin("pw-client"), "--view-endpoint", ve, "--stats-endpoint", se, "--path",
                path_file, "--paced", "--frames", "3", "--quit", "--stats-timeout", "60",
                "--connect-timeout", "90", "--stats-json", json, "--stats-csv", csv},
               (dir / "client.log").string());
  ASSERT_EQ(client.Wait(180), 0) << client.Output() << server.Output();
  ASSERT_EQ(server.Wait(60), 0) << server.Output();

  std::ifstream jf(json);
  const nlohmann::json j = nlohmann::json::parse(jf, nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << json;
  ASSERT_TRUE(j.contains("soi")) << j.dump(1);
  EXPECT_EQ(j["soi"]["frames"].get<int>(), 3);
  EXPECT_GE(j["soi"]["mean_quality_ratio"].get<double>(), 1.0);
  EXPECT_GT(j["soi"]["cache_bytes"].get<uint64_t>(), 0u);
  EXPECT_GT(j["soi"]["fetched"].get<uint64_t>(), 0u);
  EXPECT_EQ(j["soi"]["source_mismatches"].get<uint64_t>(), 0u);
  ASSERT_EQ(j["frames"].size(), 3u);
  for (const auto& f : j["frames"]) {
    ASSERT_TRUE(f.contains("soi")) << f.dump();
    EXPECT_GE(f["soi"]["quality_ratio"].get<double>(), 1.0);
    EXPECT_GT(f["soi"]["cut_nodes"].get<uint64_t>(), 0u);
  }

  std::ifstream cf(csv);
  std::string header, line;
  ASSERT_TRUE(std::getline(cf, header));
  EXPECT_NE(header.find(",soi_quality_ratio,soi_cut_nodes,soi_cache_bytes,soi_fetched,"
                        "soi_source_mismatches"),
            std::string::npos)
      << header;
  const auto count = [](const std::string& s) { return std::count(s.begin(), s.end(), ','); };
  int rows = 0;
  while (std::getline(cf, line)) {
    ++rows;
    EXPECT_EQ(count(line), count(header)) << line;
    // The last five fields: ratio >= 1, then the cut, bytes, fetches and 0 mismatches.
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    ASSERT_EQ(f.size(), size_t(count(header)) + 1) << line;
    EXPECT_GE(std::atof(f[f.size() - 5].c_str()), 1.0) << line;
    EXPECT_GT(std::atoll(f[f.size() - 4].c_str()), 0) << line;
    EXPECT_EQ(f.back(), "0") << line;
  }
  EXPECT_EQ(rows, 3);
}

// Each rank's renderer, without MPI: tiles placed on the canvas (bezel gaps included) equal the
// crops of one render of the whole canvas, for the centred frustum of an fov wall and for the
// off-axis frustum of a screen-mode wall (eye off the screen's centre), bit for bit.
TEST(WallSoi, TileRenderersStitchForCentredAndOffAxisCanvases) {
  const Built& built = Soi();
  ASSERT_TRUE(built.error.empty()) << built.error;
  wall::WallGeometry g;
  g.columns = 2;
  g.rows = 2;
  g.tile_width = 40;
  g.tile_height = 30;
  g.bezel_x = 4;
  g.bezel_y = 2;
  const int W = g.total_width(), H = g.total_height();
  const viewer::CameraPath path = Path();
  const core::View view = path.ViewAt(1, double(W) / H, 0.05, 100);
  const core::Frustum centred = wall::GlobalFrustumFromFov(g, view.fov_y, 0.05, 100);
  const core::Frustum off_axis{-0.03, 0.09, -0.05, 0.02, 0.05, 100};
  for (const core::Frustum& global : {centred, off_axis}) {
    auto whole = server::WallSoiRenderer::Create(built.soi, W, H, 1u << 20);
    ASSERT_TRUE(whole.ok()) << whole.error().message;
    (*whole)->SetTime(1);
    ASSERT_TRUE((*whole)->Render(view, global).ok());
    const image::Image canvas = (*whole)->ReadColor().value();
    int lit = 0;
    for (size_t k = 0; k < canvas.rgba.size(); k += 4)
      lit += (canvas.rgba[k] | canvas.rgba[k + 1] | canvas.rgba[k + 2]) != 0;
    EXPECT_GT(lit, W * H / 4) << "the canvas is mostly black";
    for (int j = 0; j < g.rows; ++j)
      for (int i = 0; i < g.columns; ++i) {
        auto tile =
            server::WallSoiRenderer::Create(built.soi, g.tile_width, g.tile_height, 1u << 20);
        ASSERT_TRUE(tile.ok()) << tile.error().message;
        const wall::TileOrigin o = wall::TileOriginBottomUp(g, i, j);
        (*tile)->SetCanvas({global, W, H, o.x0, o.y0});
        (*tile)->SetTime(1);
        ASSERT_TRUE((*tile)->Render(view, wall::TileFrustum(global, g, i, j)).ok());
        const image::Image img = (*tile)->ReadColor().value();
        const wall::CropRect c = wall::TileCropTopDown(g, i, j);
        int differ = 0;
        for (int y = 0; y < c.height; ++y)
          for (int x = 0; x < c.width; ++x)
            differ += std::memcmp(img.at(x, y), canvas.at(c.x + x, c.y + y), 4) != 0;
        EXPECT_EQ(differ, 0) << "tile " << i << "," << j << " of the "
                             << (global == centred ? "centred" : "off-axis") << " canvas";
      }
  }
}

// A bad SOI path or a truncated SOI: one line naming the file, and every rank exits non-zero at
// start-up (no frame, no hang).
TEST(WallSoi, BadSoiIsOneLineAndEveryRankExitsNonZero) {
  ASSERT_TRUE(fs::exists(Bin("pw-server"))) << Bin("pw-server") << " is not built";
  const Built& built = Soi();
  ASSERT_TRUE(built.error.empty()) << built.error;
  const fs::path dir = built.dir / "bad";
  fs::create_directories(dir);
  const std::string cfg = WallConfig(dir);
  std::string bytes;
  {
    std::ifstream in(built.soi, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const std::string truncated = (dir / "truncated.soi").string();
  std::ofstream(truncated, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  for (const std::string& soi : {(dir / "missing.soi").string(), truncated}) {
    fs::remove_all(dir / "rc");
    fs::create_directories(dir / "rc");
    // Each rank's exit status, through a shell around it.
    std::vector<std::string> a = Mpirun(4);
    a.push_back("/bin/sh");
    a.push_back("-c");
    a.push_back(
        "\"$0\" --wall \"$1\" --soi \"$2\" --present offscreen --view-endpoint "
        "tcp://127.0.0.1:1 --stats-endpoint tcp://127.0.0.1:2; echo $? > "
        "\"$3/rank$OMPI_COMM_WORLD_RANK\"");
    for (const std::string& s : {Bin("pw-server"), cfg, soi, (dir / "rc").string()}) a.push_back(s);
    Child server(a, (dir / "server.log").string());
    const int rc = server.Wait(60);
    ASSERT_NE(rc, -1) << "no exit within 60 s\n" << server.Output();
    const std::string out = server.Output();
    std::istringstream lines(out);
    std::vector<std::string> ours;
    for (std::string l; std::getline(lines, l);)
      if (l.rfind("pw-server:", 0) == 0) ours.push_back(l);
    ASSERT_EQ(ours.size(), 1u) << out;
    EXPECT_NE(ours[0].find(soi), std::string::npos) << ours[0];
    for (int r = 0; r < 4; ++r) {
      std::ifstream in(dir / "rc" / ("rank" + std::to_string(r)));
      int code = 0;
      ASSERT_TRUE(in >> code) << "rank " << r << " wrote no exit status\n" << out;
      EXPECT_NE(code, 0) << "rank " << r;
    }
  }
}

}  // namespace
}  // namespace pw
