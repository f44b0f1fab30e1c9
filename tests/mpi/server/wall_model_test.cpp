// The display wall with the real out-of-core renderer: a generated model (PLY -> pw-prep oct-gen),
// four ranks on a 2x2 wall with the cpu backend, frustum visibility and --complete, and the
// stitched frames compared pixel for pixel with one standalone render of the whole canvas
// (pw-server --standalone at the canvas size, same views). The cpu backend must be exact.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "child_process.h"
#include "image/image.h"
#include "io/point_chunk.h"
#include "io/writer.h"
#include "net/transport.h"
#include "require.h"
#include "viewer/camera_path.h"
#include "viewer/frame_renderer.h"
#include "wall/wall_config.h"

namespace pw {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string Bin(const std::string& name) { return std::string(PW_BINARY_DIR) + "/bin/" + name; }

using test::Child;

// A coloured scene: a ground plane, a sphere and two boxes' faces, ~40k points in [-2, 2]^3.
io::PointChunk Scene() {
  io::PointChunk c;
  c.attributes = io::kColor;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  auto add = [&](core::Vec3d p, uint16_t r, uint16_t g, uint16_t b) {
    c.position.push_back(p);
    c.color.push_back({r, g, b});
  };
  for (int k = 0; k < 16000; ++k) {  // ground, checkered
    double x = -2 + 4 * u(rng), z = -2 + 4 * u(rng);
    bool dark = (int(std::floor(x * 2)) + int(std::floor(z * 2))) & 1;
    add({x, -1, z}, dark ? 12000 : 50000, dark ? 20000 : 52000, dark ? 30000 : 40000);
  }
  for (int k = 0; k < 14000; ++k) {  // sphere, coloured by direction
    double zz = 2 * u(rng) - 1, a = 2 * M_PI * u(rng), s = std::sqrt(1 - zz * zz);
    core::Vec3d d{s * std::cos(a), zz, s * std::sin(a)};
    add({0.9 * d.x, 0.9 * d.y, 0.9 * d.z}, uint16_t(32767 * (d.x + 1)), uint16_t(32767 * (d.y + 1)),
        uint16_t(32767 * (d.z + 1)));
  }
  for (int k = 0; k < 10000; ++k) {  // two walls
    double a = -2 + 4 * u(rng), h = -1 + 3 * u(rng);
    if (k & 1)
      add({a, h, -2}, 60000, 20000, 10000);
    else
      add({-2, h, a}, 10000, 30000, 60000);
  }
  return c;
}

// Views along a short orbit: written as a camera path for the standalone render, and read back
// through the same reader so that the wall gets bit-identical views.
viewer::CameraPath Path() {
  viewer::CameraPath p;
  for (int k = 0; k < 4; ++k) {
    double a = 0.5 + 0.45 * k;
    viewer::PathKey key;
    key.time = k;
    key.position = {3.6 * std::sin(a), 0.6 + 0.2 * k, 3.6 * std::cos(a)};
    key.orientation = core::LookRotation(core::Vec3d{0, -0.2, 0} - key.position, {0, 1, 0});
    key.fov_y = 55.0 * M_PI / 180.0;
    p.keys.push_back(key);
  }
  return p;
}

// The generated model, built once per test process: the directory, or an error to report.
struct Built {
  fs::path dir;
  std::string model, error;
};
const Built& Model() {
  static const Built b = [] {
    Built r;
    r.dir = fs::path(PW_BINARY_DIR) / "tests" / "mpi_wall_model" / std::to_string(getpid());
    fs::remove_all(r.dir);
    fs::create_directories(r.dir);
    std::string ply = (r.dir / "scene.ply").string();
    r.model = (r.dir / "model").string();
    io::WriterOptions wo;
    wo.attributes = io::kColor;
    auto w = io::CreatePointWriter(ply, wo);
    if (!w.ok()) return r.error = w.error().message, r;
    if (auto st = (*w)->Write(Scene()); !st.ok()) return r.error = st.error().message, r;
    if (auto st = (*w)->Close(); !st.ok()) return r.error = st.error().message, r;
    // A small node capacity, so that the model has several levels and tiles see different nodes.
    Child prep({Bin("pw-prep"), "oct-gen", ply, "-o", r.model, "--capacity", "2000"},
               (r.dir / "prep.log").string());
    if (prep.Wait(300) != 0) r.error = "pw-prep oct-gen failed: " + prep.Output();
    return r;
  }();
  return b;
}

struct StitchOptions {
  StitchOptions& Extra(std::vector<std::string> v) { return extra = std::move(v), *this; }
  StitchOptions& WallOnly(std::vector<std::string> v) { return wall_only = std::move(v), *this; }
  StitchOptions& SkipInnerBorder() { return skip_inner_border = true, *this; }
  StitchOptions& PathTimes() { return path_times = true, *this; }
  StitchOptions& NoCompare() { return compare = false, *this; }
  std::vector<std::string> extra;      // render options of both the wall and the standalone
  std::vector<std::string> wall_only;  // options of the wall only (--accuracy)
  // Eye-dome lighting shades each tile with its own depth buffer: the pixels next to an inner
  // tile border (the tile's outermost ring) are compared separately, not required equal.
  bool skip_inner_border = false;
  // Send each view stamped with its path time (the standalone's time), so that --adaptive-lod
  // sees the same eye speed on the wall as standalone.
  bool path_times = false;
  bool compare = true;  // compare the stitched frames with the standalone canvas
};

struct StitchResult {
  std::vector<net::StatsMessage> stats;  // per view
  nlohmann::json standalone;             // the standalone's stats.json
  uint64_t border_pixels_differing = 0, border_pixels = 0;
};

// Four ranks render the tiles of a 2x2 wall; the stitched frames must equal one standalone
// render of the whole canvas, pixel for pixel.
void StitchedEqualsWholeCanvas(const std::string& name, const StitchOptions& so,
                               StitchResult& result) {
  const std::vector<std::string>& extra = so.extra;
  for (const char* b : {"pw-prep", "pw-server"})
    ASSERT_TRUE(fs::exists(Bin(b))) << Bin(b) << " is not built";
  const Built& built = Model();
  ASSERT_TRUE(built.error.empty()) << built.error;
  const std::string& model = built.model;
  const fs::path dir = built.dir / name;
  fs::create_directories(dir);

  // The wall: 2x2 tiles of 160x120, no bezels; canvas 320x240. No fov/near/far in the config:
  // the client's view is used as sent.
  std::string cfg_path = (dir / "wall.toml").string();
  std::ofstream(cfg_path) << "[wall]\ncolumns = 2\nrows = 2\ntile_width = 160\ntile_height = 120\n"
                             "[model]\npath = \""
                          << model
                          << "\"\n"
                             "[[tile]]\nrank = 0\ncolumn = 0\nrow = 0\n"
                             "[[tile]]\nrank = 1\ncolumn = 1\nrow = 0\n"
                             "[[tile]]\nrank = 2\ncolumn = 0\nrow = 1\n"
                             "[[tile]]\nrank = 3\ncolumn = 1\nrow = 1\n";
  auto cfg = wall::LoadWallConfig(cfg_path);
  ASSERT_TRUE(cfg.ok()) << cfg.error().message;
  const wall::WallGeometry& g = cfg->geometry;
  const int W = g.total_width(), H = g.total_height();

  // The standalone reference: the same path at the canvas size.
  std::string path_file = (dir / "views.path").string();
  ASSERT_TRUE(viewer::WriteCameraPath(path_file, Path()).ok());
  auto path = viewer::ReadCameraPath(path_file);
  ASSERT_TRUE(path.ok()) << path.error().message;
  fs::path ref_dir = dir / "standalone";
  std::vector<std::string> render_opts = {"--backend", "cpu",        "--visibility",
                                          "frustum",   "--complete", "--lod",
                                          "1",         "--budget",   "100000000"};
  // An option given in `extra` replaces the default one (and its value).
  for (const std::string& e : extra)
    for (size_t k = 0; k < render_opts.size(); ++k)
      if (e.rfind("--", 0) == 0 && render_opts[k] == e) {
        const bool has_value = k + 1 < render_opts.size() && render_opts[k + 1].rfind("--", 0);
        render_opts.erase(render_opts.begin() + long(k),
                          render_opts.begin() + long(k + (has_value ? 2 : 1)));
      }
  render_opts.insert(render_opts.end(), extra.begin(), extra.end());
  {
    std::vector<std::string> a = {
        Bin("pw-server"), "--standalone",    "--model", model,           "--path",
        path_file,        "--fps",           "1",       "--width",       std::to_string(W),
        "--height",       std::to_string(H), "--out",   ref_dir.string()};
    a.insert(a.end(), render_opts.begin(), render_opts.end());
    Child sa(a, (dir / "standalone.log").string());
    ASSERT_EQ(sa.Wait(300), 0) << sa.Output();
  }

  // The same views as the standalone renders them (its clip planes come from the model bounds).
  core::Box3d bounds;
  {
    viewer::RenderSettings s;
    s.backend = "cpu";
    s.width = 8;
    s.height = 8;
    auto r = viewer::CreateFrameRenderer(model, s);
    ASSERT_TRUE(r.ok()) << r.error().message;
    bounds = (*r)->model_bounds();
  }
  const double diag = std::max(1e-3, core::Norm(bounds.size()));
  const double near_plane = std::max(1e-3, diag * 1e-4), far_plane = diag * 10;
  const std::vector<double> times = path->FrameTimes(1);
  ASSERT_EQ(times.size(), 4u);

  // Four ranks.
  auto link = net::ClientLink::Create("tcp://127.0.0.1:*", "tcp://127.0.0.1:*");
  ASSERT_TRUE(link.ok()) << link.error().message;
  auto& client = *link;
  fs::path wall_dir = dir / "wall";
  std::vector<std::string> a = {PW_MPIEXEC,
                                "-n",
                                "4",
                                "--oversubscribe",
                                "--bind-to",
                                "none",
                                "--mca",
                                "btl",
                                "self,vader",
                                "--mca",
                                "oob_tcp_if_include",
                                "lo",
                                Bin("pw-server"),
                                "--wall",
                                cfg_path,
                                "--renderer",
                                "model",
                                "--view-endpoint",
                                client->view_endpoint(),
                                "--stats-endpoint",
                                client->stats_endpoint(),
                                "--write-wall",
                                wall_dir.string(),
                                "--json"};
  a.insert(a.end(), render_opts.begin(), render_opts.end());
  a.insert(a.end(), so.wall_only.begin(), so.wall_only.end());
  Child server(a, (dir / "server.log").string());
  auto end = Clock::now() + std::chrono::seconds(120);
  while (!client->WaitForSubscribers(1, 100)) {
    ASSERT_FALSE(server.Poll()) << server.Output();
    ASSERT_LT(Clock::now(), end) << "rank 0 never subscribed\n" << server.Output();
  }
  std::vector<uint64_t> points(times.size());
  for (size_t i = 0; i < times.size(); ++i) {
    core::View v = path->ViewAt(times[i], double(W) / H, near_plane, far_plane);
    const uint64_t seq = i + 1;
    bool got = false;
    auto deadline = Clock::now() + std::chrono::seconds(120);
    while (!got && Clock::now() < deadline) {
      const int64_t send_us = so.path_times ? int64_t(std::llround((times[i] + 1) * 1e6)) : 0;
      ASSERT_TRUE(client->Send(net::ViewMessage{seq, send_us, v}).ok());
      auto resend = Clock::now() + std::chrono::seconds(5);
      while (!got && Clock::now() < resend) {
        auto s = client->ReceiveStats(100);
        ASSERT_TRUE(s.ok()) << s.error().message;
        if (*s && (*s)->view_seq == seq) {
          got = true;
          EXPECT_EQ((*s)->coherence_violations, 0u);
          for (const auto& t : (*s)->tiles) EXPECT_EQ(t.ok, 1u) << "rank " << t.rank;
          points[i] = (*s)->points_drawn;
          result.stats.push_back(**s);
        }
      }
    }
    ASSERT_TRUE(got) << "no statistics for view " << seq << "\n" << server.Output();
  }
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(client->Send(net::ControlMessage{1000000, net::Command::kQuit}).ok());
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_EQ(server.Wait(60), 0) << server.Output();
  {
    std::ifstream in(ref_dir / "stats.json");
    result.standalone = nlohmann::json::parse(in, nullptr, false);
  }
  if (!so.compare) return;

  // Pixels next to an inner tile border: the columns and rows on either side of it.
  auto inner_border = [&](int x, int y) {
    for (int c = 1; c < g.columns; ++c) {
      const int bx = c * g.tile_width;
      if (x == bx - 1 || x == bx) return true;
    }
    for (int r = 1; r < g.rows; ++r) {
      const int by = r * g.tile_height;
      if (y == by - 1 || y == by) return true;
    }
    return false;
  };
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
    int diff = 0, lit = 0;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const bool differs = std::memcmp(ref->at(x, y), got->at(x, y), 4) != 0;
        if (so.skip_inner_border && inner_border(x, y)) {
          ++result.border_pixels;
          result.border_pixels_differing += differs;
        } else {
          diff += differs;
        }
        lit += (ref->at(x, y)[0] | ref->at(x, y)[1] | ref->at(x, y)[2]) != 0;
      }
    EXPECT_EQ(diff, 0) << "view " << i << ": " << diff << " of " << W * H << " pixels differ";
    EXPECT_GT(lit, W * H / 4) << "view " << i << ": the reference is nearly empty";
    // Every tile drew something; together at least the whole render's points (sort-first
    // overlap makes it more: a node crossing a tile border is drawn by both tiles).
    EXPECT_GT(points[i], 0u);
  }
}

TEST(WallModel, FourRanksStitchedEqualStandaloneWholeCanvasRender) {
  StitchResult r;
  StitchedEqualsWholeCanvas("stitch", StitchOptions{}, r);
}

// Eye-dome lighting and a colour mode on the wall: every tile equals the same crop of the
// standalone canvas render with the same options, except the pixels next to an inner tile border
// (EDL shades a tile's outermost ring without its neighbour's depths); of those most still agree.
TEST(WallModel, EdlAndElevationColoursOnTheWallEqualTheStandaloneCrop) {
  StitchResult r;
  StitchedEqualsWholeCanvas(
      "edl", StitchOptions().Extra({"--edl", "--color", "elevation"}).SkipInnerBorder(), r);
  ASSERT_GT(r.border_pixels, 0u);
  EXPECT_LT(double(r.border_pixels_differing), 0.5 * double(r.border_pixels))
      << r.border_pixels_differing << " of " << r.border_pixels << " border pixels differ";
  // EDL is on: the frames differ from the unshaded ones (the option reached the renderer).
  StitchResult plain;
  StitchedEqualsWholeCanvas("edl-off", StitchOptions().Extra({"--color", "elevation"}).NoCompare(),
                            plain);
  const Built& built = Model();
  for (size_t i = 1; i <= 4; ++i) {
    char wn[64];
    std::snprintf(wn, sizeof wn, "frame_%06zu.png", i);
    auto a = image::ReadImage((built.dir / "edl" / "wall" / wn).string());
    auto b = image::ReadImage((built.dir / "edl-off" / "wall" / wn).string());
    ASSERT_TRUE(a.ok() && b.ok());
    ASSERT_EQ(a->rgba.size(), b->rgba.size());
    size_t differ = 0;
    for (size_t k = 0; k < a->rgba.size(); k += 4)
      differ += std::memcmp(&a->rgba[k], &b->rgba[k], 3) != 0;
    EXPECT_GT(differ, a->rgba.size() / 4 / 20) << "view " << i << ": EDL changed almost nothing";
  }
}

// --adaptive-lod on the wall: every rank takes the eye speed from the view's send time (the
// same on all ranks), so the tiles pick the standalone's level of detail and stitch to its
// canvas render exactly; the path moves fast enough that the level drops below 1.
TEST(WallModel, AdaptiveLodTilesEqualTheStandaloneCanvas) {
  StitchResult r;
  StitchedEqualsWholeCanvas("adaptive", StitchOptions().Extra({"--adaptive-lod"}).PathTimes(), r);
  ASSERT_TRUE(r.standalone.is_array()) << "no standalone stats.json";
  double lowest = 1;
  for (const auto& f : r.standalone) lowest = std::min(lowest, f.value("lod", 1.0));
  EXPECT_LT(lowest, 1.0) << "the path never lowered the level of detail: the test proves nothing";
}

// --accuracy on the wall: each rank compares its tile with its exact tile. Frustum visibility
// with --complete is the exact frame: 1 for every tile and the wall, both definitions. PLP at
// a tiny budget misses most nodes: below 1, and the wall's values are its tiles' combined by
// pixels. Without --accuracy nothing is measured.
TEST(WallModel, AccuracyPerTileAndWholeWall) {
  StitchResult exact;
  StitchedEqualsWholeCanvas("acc-exact", StitchOptions().WallOnly({"--accuracy"}), exact);
  ASSERT_EQ(exact.stats.size(), 4u);
  for (const net::StatsMessage& s : exact.stats) {
    ASSERT_TRUE(s.accuracy.measured()) << "frame " << s.frame;
    EXPECT_EQ(s.accuracy.all, 1.0);
    EXPECT_EQ(s.accuracy.foreground, 1.0);
    EXPECT_EQ(s.accuracy.surface, 1.0);
    ASSERT_EQ(s.tiles.size(), 4u);
    for (const net::TileStats& t : s.tiles) {
      EXPECT_EQ(t.accuracy.all, 1.0) << "rank " << t.rank;
      EXPECT_EQ(t.accuracy.foreground, 1.0) << "rank " << t.rank;
      EXPECT_EQ(t.accuracy.surface, 1.0) << "rank " << t.rank;
      EXPECT_GT(t.foreground_pixels, 0u) << "rank " << t.rank;
    }
  }
  StitchResult plp;
  StitchedEqualsWholeCanvas("acc-plp",
                            StitchOptions()
                                .Extra({"--visibility", "plp", "--budget", "3000"})
                                .WallOnly({"--accuracy"})
                                .NoCompare(),
                            plp);
  ASSERT_EQ(plp.stats.size(), 4u);
  for (const net::StatsMessage& s : plp.stats) {
    ASSERT_TRUE(s.accuracy.measured()) << "frame " << s.frame;
    EXPECT_LT(s.accuracy.all, 1.0) << "frame " << s.frame;
    EXPECT_LT(s.accuracy.foreground, 1.0) << "frame " << s.frame;
    EXPECT_LT(s.accuracy.surface, 1.0) << "frame " << s.frame;
    double all = 0, fg = 0, fg_right = 0;
    for (const net::TileStats& t : s.tiles) {
      ASSERT_TRUE(t.accuracy.measured()) << "rank " << t.rank;
      all += t.accuracy.all / 4;
      fg += double(t.foreground_pixels);
      fg_right += t.accuracy.foreground * double(t.foreground_pixels);
    }
    EXPECT_NEAR(s.accuracy.all, all, 1e-12);
    EXPECT_NEAR(s.accuracy.foreground, fg_right / fg, 1e-12);
  }
  StitchResult none;
  StitchedEqualsWholeCanvas("acc-none", StitchOptions().NoCompare(), none);
  ASSERT_FALSE(none.stats.empty());
  for (const net::StatsMessage& s : none.stats) {
    EXPECT_FALSE(s.accuracy.measured());
    for (const net::TileStats& t : s.tiles) EXPECT_FALSE(t.accuracy.measured());
  }
}

// 3-pixel splats on the real model stitch exactly too. (On this model every border splat's node
// also reaches into the neighbouring tile; the case where it does not, which needs the grown
// culling frustum, is pinned by tests/gl/viewer/tile_cull_test.cpp.)
TEST(WallModel, ThreePixelSplatsStitchEqualTheWholeCanvas) {
  StitchResult r;
  StitchedEqualsWholeCanvas("stitch3", StitchOptions().Extra({"--point-size", "3"}), r);
}

// The hybrid layer (pw-prep planes: textured quads plus remaining points) on the wall: the
// stitched tiles equal the whole-canvas hybrid render, and quads were drawn.
TEST(WallModel, HybridTilesStitchEqualTheWholeCanvas) {
  const Built& built = Model();
  ASSERT_TRUE(built.error.empty()) << built.error;
  if (!fs::exists(fs::path(built.model) / "hybrid")) {
    Child planes({Bin("pw-prep"), "planes", built.model}, (built.dir / "planes.log").string());
    ASSERT_EQ(planes.Wait(300), 0) << planes.Output();
  }
  StitchResult r;
  StitchedEqualsWholeCanvas("hybrid", StitchOptions().Extra({"--hybrid"}), r);
  std::ifstream in(built.dir / "hybrid" / "standalone" / "stats.json");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str(), key = "\"quads_drawn\": ";
  int frames = 0, with_quads = 0;
  for (size_t at = text.find(key); at != std::string::npos; at = text.find(key, at + 1)) {
    ++frames;
    with_quads += std::strtoull(text.c_str() + at + key.size(), nullptr, 10) > 0;
  }
  EXPECT_EQ(frames, 4) << text;
  EXPECT_EQ(with_quads, frames) << "frames without quads: the hybrid layer was not drawn";
}

// Tiles in windows: two ranks under xvfb-run, each with a GLFW window at its tile's position;
// the windows exist with the tile size at the configured places while the wall runs, and the
// job renders and ends cleanly. (The window contents cannot be read back here: the context
// interface has no window read-back; the tiles written alongside are the same frames.)
TEST(WallModel, TwoRanksInWindowsUnderXvfb) {
  for (const char* b : {"pw-prep", "pw-server", "pw-client"})
    ASSERT_TRUE(fs::exists(Bin(b))) << Bin(b) << " is not built";
  if (std::system("command -v xvfb-run > /dev/null 2>&1 && command -v xwininfo > /dev/null 2>&1") !=
      0)
    PW_SKIP_UNLESS_REQUIRED(
        "TOOLS", "xvfb-run or xwininfo is not installed (apt-get install xvfb x11-utils)");
  const Built& built = Model();
  ASSERT_TRUE(built.error.empty()) << built.error;
  const fs::path dir = built.dir / "windows";
  fs::create_directories(dir);
  std::string cfg = (dir / "wall.toml").string();
  std::ofstream(cfg) << "[wall]\ncolumns = 2\nrows = 1\ntile_width = 160\ntile_height = 120\n"
                        "fullscreen = false\n[model]\npath = \""
                     << built.model
                     << "\"\n"
                        "[client]\nview_endpoint = \"tcp://127.0.0.1:5871\"\n"
                        "stats_endpoint = \"tcp://127.0.0.1:5872\"\n"
                        "[[tile]]\nrank = 0\ncolumn = 0\nrow = 0\nwindow_x = 10\nwindow_y = 20\n"
                        "[[tile]]\nrank = 1\ncolumn = 1\nrow = 0\nwindow_x = 300\nwindow_y = 20\n";
  // One X server for the ranks, the client and xwininfo: the script runs inside xvfb-run.
  std::string script = (dir / "run.sh").string();
  std::ofstream(script)
      << "set -u\n"
      << "export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1\n"
      << PW_MPIEXEC << " -n 2 --oversubscribe --bind-to none --mca btl self,vader --mca "
      << "oob_tcp_if_include lo " << Bin("pw-server") << " --wall " << cfg
      << " --present window --backend cpu --visibility frustum --complete --write-tiles "
      << (dir / "tiles").string() << " --json > " << (dir / "server.log").string() << " 2>&1 &\n"
      << "srv=$!\n"
      << Bin("pw-client") << " --config " << cfg << " --orbit-center 0 0 0 --orbit-radius 3.5 "
      << "--paced --frames 5 --connect-timeout 120 > " << (dir / "client1.log").string()
      << " 2>&1\n"
      << "xwininfo -root -tree > " << (dir / "windows.txt").string() << " 2>&1\n"
      << Bin("pw-client") << " --config " << cfg << " --orbit-center 0 0 0 --paced --frames 1 "
      << "--quit --connect-timeout 60 > " << (dir / "client2.log").string() << " 2>&1\n"
      << "wait $srv\n";
  Child run(
      {"/bin/sh", "-c", "exec xvfb-run -a -s '-screen 0 800x600x24 -noreset' /bin/sh " + script},
      (dir / "run.log").string());
  int rc = run.Wait(300);
  auto read = [](const fs::path& f) {
    std::ifstream in(f);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  const std::string server = read(dir / "server.log"), windows = read(dir / "windows.txt");
  ASSERT_EQ(rc, 0) << run.Output() << server << read(dir / "client1.log");
  EXPECT_NE(server.find("\"present\":\"window\""), std::string::npos) << server;
  EXPECT_NE(server.find("\"coherence_violations\":0"), std::string::npos) << server;
  for (int r = 0; r < 2; ++r) {
    std::string title = "\"pointwall rank " + std::to_string(r) + " (column " + std::to_string(r);
    size_t at = windows.find(title);
    ASSERT_NE(at, std::string::npos) << "no window of rank " << r << ":\n" << windows;
    std::string line = windows.substr(at, windows.find('\n', at) - at);
    EXPECT_NE(line.find("160x120+"), std::string::npos) << line;
    // Every rank drew its tile: the last frame written has lit pixels.
    std::string last;
    for (auto& e : fs::directory_iterator(dir / "tiles"))
      if (e.path().string().ends_with("_r" + std::to_string(r) + ".png") &&
          e.path().string() > last)
        last = e.path().string();
    ASSERT_FALSE(last.empty()) << "rank " << r << " wrote no tile";
    auto img = image::ReadImage(last);
    ASSERT_TRUE(img.ok()) << img.error().message;
    int lit = 0;
    for (int y = 0; y < img->height; ++y)
      for (int x = 0; x < img->width; ++x)
        lit += (img->at(x, y)[0] | img->at(x, y)[1] | img->at(x, y)[2]) != 0;
    EXPECT_GT(lit, 1000) << "rank " << r;
  }
}

}  // namespace
}  // namespace pw
