#include "server/wall_server.h"

#include <mpi.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <thread>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

#include "gfx/context.h"
#include "image/image.h"
#include "net/messages.h"
#include "net/transport.h"
#include "server/wall_soi.h"
#include "wall/hang_timeout.h"
#include "wall/wall_config.h"

namespace pw::server {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

enum class Kind : uint32_t { kIdle = 0, kFrame = 1, kQuit = 2 };

// What rank 0 broadcasts every iteration (fixed size; the view is the validated wire record).
struct Command {
  uint32_t kind = 0;
  uint32_t view_bytes = 0;
  uint64_t frame = 0;
  uint8_t view[128] = {};
  double timeout_s = 0;  // the hang timeout every rank applies until the next command
  // The frame's time in seconds, the same on every rank (adaptive LOD and look-ahead take the
  // eye's speed from it): the client's send time, or rank 0's clock when the view has none.
  double time_s = 0;
};
static_assert(std::is_trivially_copyable_v<Command> && sizeof(Command) == 160,
              "docs/formats/protocol.md gives the command's size");

// What every rank reports to rank 0 after its draw finished.
struct TileReport {
  uint32_t rank = 0, ok = 0;
  uint64_t frame = 0, view_seq = 0;  // the frame and the view this rank rendered
  double render_ms = 0;
  uint64_t points = 0;
  uint64_t view_fingerprint = 0;  // net::ViewFingerprint of the decoded view it rendered
  double accuracy = -1, accuracy_foreground = -1, accuracy_surface = -1;
  uint64_t foreground_pixels = 0;
  // --soi: the rank's cut cache after this frame's update and the images it reconstructed from.
  double soi_quality_ratio = -1;
  uint64_t soi_cut_nodes = 0, soi_cache_bytes = 0, soi_fetched = 0;
  uint64_t soi_sources = 0;  // soi::EyeSources::fingerprint
};
static_assert(std::is_trivially_copyable_v<TileReport> && sizeof(TileReport) == 120,
              "docs/formats/protocol.md gives the report's size");

constexpr int kTagReport = 17;
constexpr int kTagCommand = 18;
constexpr size_t kErrBytes = 480;
constexpr size_t kHostBytes = 64;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

int g_rank = 0;

[[noreturn]] void Abort(const std::string& msg, int code = 3) {
  std::fprintf(stderr, "pw-server: rank %d: %s; ending the job\n", g_rank, msg.c_str());
  std::fflush(stderr);
  MPI_Abort(MPI_COMM_WORLD, code);
  std::_Exit(code);
}

void CheckMpi(int rc, const char* what) {
  if (rc == MPI_SUCCESS) return;
  char s[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(rc, s, &len);
  Abort(std::string("MPI error in ") + what + ": " + std::string(s, size_t(len)));
}

// Polls requests until all are done or the timeout passes, sleeping between tests so that
// waiting ranks leave the cores to the ones still drawing. Returns the indices still pending.
// `done_at`, when given, receives the time each request was seen complete.
std::vector<int> WaitEach(std::vector<MPI_Request>& reqs, double timeout_s, const char* what,
                          std::vector<Clock::time_point>* done_at = nullptr) {
  auto end = Clock::now() +
             std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
  if (done_at) done_at->assign(reqs.size(), Clock::now());
  int spins = 0;
  while (true) {
    bool all = true;
    for (size_t k = 0; k < reqs.size(); ++k) {
      MPI_Request& r = reqs[k];
      if (r == MPI_REQUEST_NULL) continue;
      int flag = 0;
      CheckMpi(MPI_Test(&r, &flag, MPI_STATUS_IGNORE), what);
      if (!flag)
        all = false;
      else if (done_at)
        (*done_at)[k] = Clock::now();
    }
    if (all) return {};
    if (Clock::now() >= end) break;
    if (++spins < 200)
      std::this_thread::yield();
    else
      std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
  std::vector<int> pending;
  for (size_t k = 0; k < reqs.size(); ++k)
    if (reqs[k] != MPI_REQUEST_NULL) pending.push_back(int(k));
  return pending;
}

std::string Seconds(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f s", s);
  return b;
}

// Test hooks (docs/tools/pw-server.md "Fault switches"): unset in normal runs.
struct Faults {
  int stale_view_rank = -1;  // PW_FAULT_STALE_VIEW_RANK=N: rank N renders the previous view
  int slow_rank = -1;        // PW_FAULT_SLOW_RANK=N:FILE: rank N sleeps FILE's milliseconds
  std::string slow_file;     //   before each render (read every frame; no file: no sleep)
};

Faults ReadFaults() {
  Faults f;
  if (const char* e = std::getenv("PW_FAULT_STALE_VIEW_RANK"); e && *e)
    f.stale_view_rank = std::atoi(e);
  if (const char* e = std::getenv("PW_FAULT_SLOW_RANK"); e && *e) {
    std::string v = e;
    size_t colon = v.find(':');
    if (colon != std::string::npos) {
      f.slow_rank = std::atoi(v.substr(0, colon).c_str());
      f.slow_file = v.substr(colon + 1);
    }
  }
  return f;
}

double SlowFaultMs(const Faults& f) {
  std::ifstream in(f.slow_file);
  double ms = 0;
  if (!(in >> ms) || !(ms > 0) || ms > 600000) return 0;
  return ms;
}

std::string Trunc(std::string s, size_t n) {
  if (s.size() >= n) s.resize(n - 1);
  return s;
}

struct RankSetup {
  wall::WallConfig cfg;
  std::unique_ptr<gfx::Context> window;  // declared before the renderer: destroyed after it
  std::unique_ptr<viewer::FrameRenderer> renderer;
  WallSoiRenderer* soi = nullptr;  // the renderer, when it is the Sea of Images
  std::unique_ptr<net::ServerLink> link;
};

std::string HostName() {
  char h[256] = {};
  if (gethostname(h, sizeof h - 1) != 0) return "unknown-host";
  return h;
}

// Everything that can fail before the first frame; returns an empty string or one line.
std::string Setup(const WallServerOptions& o, int rank, int size, int ranks_on_host,
                  const std::string& host, RankSetup& rs) {
  auto cfg = wall::LoadWallConfig(o.wall_config);
  if (!cfg.ok()) return cfg.error().message;
  rs.cfg = std::move(*cfg);
  if (size != rs.cfg.ranks())
    return o.wall_config + ": the wall has " + std::to_string(rs.cfg.ranks()) +
           " tiles (ranks) but mpirun started " + std::to_string(size) + " ranks";
  const wall::TileConfig& tile = rs.cfg.tiles[size_t(rank)];
  if (!tile.display.empty()) setenv("DISPLAY", tile.display.c_str(), 1);
  std::string model = rs.cfg.ModelPathFor(rank);
  if (o.check_model && o.soi.empty()) {
    if (model.empty())
      return o.wall_config + ": no model location for rank " + std::to_string(rank) +
             " (set [model] path, [model.local] or the tile's model_path)";
    std::error_code ec;
    if (!fs::exists(model, ec))
      return "host " + host + ": model '" + model + "' not found (rank " + std::to_string(rank) +
             ", tile column " + std::to_string(tile.column) + " row " + std::to_string(tile.row) +
             " of " + o.wall_config + ")";
  }
  viewer::RenderSettings s = o.render;
  s.width = rs.cfg.geometry.tile_width;
  s.height = rs.cfg.geometry.tile_height;
  s.cpu_threads =
      o.cpu_threads > 0
          ? o.cpu_threads
          : std::max(1, int(std::thread::hardware_concurrency()) / std::max(1, ranks_on_host));
  bool windows = o.present == "window";
  if (o.present == "auto") {
    windows = rs.cfg.fullscreen && gfx::WindowSystemAvailable();
  } else if (o.present != "window" && o.present != "offscreen") {
    return "unknown --present '" + o.present + "' (auto, window or offscreen)";
  }
  if (windows) {
    if (o.renderer != "model" || !o.soi.empty())
      return "tiles in windows need --renderer model (--soi and the test scene draw offscreen: "
             "--present offscreen)";
    gfx::ContextOptions co;
    co.backend = "glfw";
    co.width = s.width;
    co.height = s.height;
    co.title = "pointwall rank " + std::to_string(rank) + " (column " +
               std::to_string(tile.column) + ", row " + std::to_string(tile.row) + ")";
    co.fullscreen = rs.cfg.fullscreen;
    co.monitor = tile.monitor;
    co.set_position = !rs.cfg.fullscreen;
    co.x = tile.window_x;
    co.y = tile.window_y;
    auto c = gfx::CreateContext(co);
    if (!c.ok())
      return "host " + host + ": display '" +
             (tile.display.empty() ? std::string("(inherited)") : tile.display) +
             "': " + c.error().message;
    rs.window = std::move(*c);
  }
  if (!o.soi.empty()) {
    if (o.renderer == "test") return "--soi and --renderer test exclude each other";
    auto r = WallSoiRenderer::Create(o.soi, s.width, s.height, o.render.cache_bytes, s.cpu_threads);
    if (!r.ok()) return "host " + host + ": " + r.error().message;
    rs.soi = r->get();
    rs.renderer = std::move(*r);
  } else if (o.renderer == "test") {
    rs.renderer = CreateTestSceneRenderer(s, o.test_scene);
  } else if (o.renderer == "model") {
    auto r = rs.window ? viewer::CreateFrameRenderer(model, s, rs.window.get())
                       : viewer::CreateFrameRenderer(model, s);
    if (!r.ok()) return "host " + host + ": " + r.error().message;
    rs.renderer = std::move(*r);
  } else {
    return "unknown renderer '" + o.renderer + "' (model or test)";
  }
  for (const std::string& d : {o.write_tiles, o.write_wall}) {
    if (d.empty()) continue;
    std::error_code ec;
    fs::create_directories(d, ec);
    if (!fs::is_directory(d)) return d + ": cannot create the output directory";
  }
  if (!o.status_dir.empty()) {
    std::ofstream(o.status_dir + "/rank" + std::to_string(rank) + ".pid") << getpid() << "\n";
  }
  if (rank == 0) {
    // Rank 0 holds the wall's own key pair and the client's public key, never the client's secret.
    net::CurveKeys ck;
    if (rs.cfg.curve.enabled()) {
      auto secret = net::ReadCurveSecret(rs.cfg.curve.server_secret_file);
      if (!secret.ok()) return "host " + host + ": " + secret.error().message;
      ck = {rs.cfg.curve.server_public, *secret, rs.cfg.curve.client_public, ""};
    }
    auto link = net::ServerLink::Create(
        o.view_endpoint.empty() ? rs.cfg.view_endpoint : o.view_endpoint,
        o.stats_endpoint.empty() ? rs.cfg.stats_endpoint : o.stats_endpoint, ck);
    if (!link.ok()) return link.error().message;
    rs.link = std::move(*link);
  }
  return "";
}

}  // namespace

int RunWallServer(int argc, char** argv, const WallServerOptions& o) {
  if (MPI_Init(&argc, &argv) != MPI_SUCCESS) {
    std::fprintf(stderr, "pw-server: MPI_Init failed\n");
    return 1;
  }
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  g_rank = rank;
  const std::string host = HostName();

  // Start-up: every rank checks its own part; rank 0 prints all problems, by rank and host.
  // Ranks sharing this host (and its cores).
  int ranks_on_host = 1;
  {
    MPI_Comm local;
    if (MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank, MPI_INFO_NULL, &local) ==
        MPI_SUCCESS) {
      MPI_Comm_size(local, &ranks_on_host);
      MPI_Comm_free(&local);
    }
  }
  RankSetup rs;
  std::string err = Setup(o, rank, size, ranks_on_host, host, rs);
  std::vector<char> mine(kErrBytes + kHostBytes, 0), all;
  std::strncpy(mine.data(), Trunc(err, kErrBytes).c_str(), kErrBytes - 1);
  std::strncpy(mine.data() + kErrBytes, Trunc(host, kHostBytes).c_str(), kHostBytes - 1);
  all.resize(mine.size() * size_t(size));
  CheckMpi(MPI_Allgather(mine.data(), int(mine.size()), MPI_CHAR, all.data(), int(mine.size()),
                         MPI_CHAR, MPI_COMM_WORLD),
           "start-up gather");
  int failed = 0;
  std::vector<std::string> hosts(static_cast<size_t>(size));
  std::string previous;
  for (int r = 0; r < size; ++r) {
    const char* e = all.data() + size_t(r) * mine.size();
    hosts[size_t(r)] = std::string(e + kErrBytes);
    if (!*e) continue;
    ++failed;
    if (rank == 0 && previous != e) std::fprintf(stderr, "pw-server: rank %d: %s\n", r, e);
    previous = e;
  }
  if (failed) {
    MPI_Finalize();
    return 1;
  }
  const wall::WallConfig& cfg = rs.cfg;

  uint64_t frames = 0, violations = 0, incoherent_frames = 0, failures = 0;
  double sum_wall = 0, sum_slowest = 0, acc_sum[3] = {0, 0, 0};
  uint64_t acc_frames = 0;
  uint64_t soi_mismatches = 0, soi_frames = 0;
  double soi_ratio_sum = 0;
  int render_errors_printed = 0, incoherence_printed = 0;
  const Faults faults = ReadFaults();
  std::optional<net::ViewMessage> previous_view;  // for the stale-view fault switch
  wall::HangTimeout hang(o.hang_timeout_s, o.hang_factor);
  double timeout_s = hang.seconds();  // as broadcast by rank 0
  bool stop_next = false;
  std::vector<TileReport> reports(static_cast<size_t>(size));
  const Clock::time_point t_begin = Clock::now();
  const uint64_t tile_pixels =
      uint64_t(cfg.geometry.tile_width) * uint64_t(cfg.geometry.tile_height);

  while (true) {
    Command cmd;
    if (rank == 0) {
      std::optional<net::Message> m;
      if (stop_next)
        cmd.kind = uint32_t(Kind::kQuit);
      else
        m = rs.link->Receive(o.poll_ms);
      for (const std::string& line : rs.link->TakeLog())
        std::fprintf(stderr, "pw-server: rank 0: %s\n", line.c_str());
      if (m && std::holds_alternative<net::ControlMessage>(*m)) {
        cmd.kind = uint32_t(Kind::kQuit);
      } else if (m) {
        auto bytes = net::Encode(*m);
        cmd.kind = uint32_t(Kind::kFrame);
        cmd.frame = frames + 1;
        cmd.view_bytes = uint32_t(bytes.size());
        std::memcpy(cmd.view, bytes.data(), bytes.size());
        const int64_t sent_us = std::get<net::ViewMessage>(*m).send_time_us;
        cmd.time_s = sent_us > 0 ? double(sent_us) * 1e-6
                                 : std::chrono::duration<double>(Clock::now() - t_begin).count();
      }
      cmd.timeout_s = hang.seconds();
    }
    const Clock::time_point t_start = Clock::now();
    {
      // Rank 0 sends the command to every rank itself (not down a tree): a rank's start never
      // waits for another rank to be scheduled and forward it (ranks that share cores).
      std::vector<MPI_Request> req(rank == 0 ? size_t(size) : 1, MPI_REQUEST_NULL);
      if (rank == 0) {
        for (int r = 1; r < size; ++r)
          CheckMpi(MPI_Isend(&cmd, int(sizeof cmd), MPI_BYTE, r, kTagCommand, MPI_COMM_WORLD,
                             &req[size_t(r)]),
                   "send command");
      } else {
        CheckMpi(
            MPI_Irecv(&cmd, int(sizeof cmd), MPI_BYTE, 0, kTagCommand, MPI_COMM_WORLD, &req[0]),
            "receive command");
      }
      auto pending = WaitEach(req, timeout_s + (rank == 0 ? 0.0 : 2.0), "command");
      if (!pending.empty()) {
        if (rank != 0)
          Abort("no broadcast from rank 0 (host " + hosts[0] + ") for " + Seconds(timeout_s) +
                ": it hangs or died");
        Abort("the command to rank " + std::to_string(pending.front()) + " (host " +
              hosts[size_t(pending.front())] + ") was not taken within " + Seconds(timeout_s) +
              ": a rank hangs or died");
      }
    }
    if (std::isfinite(cmd.timeout_s) && cmd.timeout_s > 0) timeout_s = cmd.timeout_s;
    if (cmd.kind == uint32_t(Kind::kQuit)) break;
    if (cmd.kind != uint32_t(Kind::kFrame)) continue;

    auto decoded = net::Decode(cmd.view, cmd.view_bytes, "broadcast from rank 0");
    if (!decoded.ok() || !std::holds_alternative<net::ViewMessage>(*decoded))
      Abort("frame " + std::to_string(cmd.frame) + ": bad broadcast view: " +
            (decoded.ok() ? std::string("not a view") : decoded.error().message));
    const net::ViewMessage vm = std::get<net::ViewMessage>(*decoded);
    // What this rank draws: the broadcast view, unless the stale-view fault switch says otherwise.
    net::ViewMessage drawn = vm;
    if (faults.stale_view_rank == rank && previous_view) drawn = *previous_view;
    previous_view = vm;

    TileReport rep;
    rep.rank = uint32_t(rank);
    rep.frame = cmd.frame;
    rep.view_seq = drawn.seq;
    rep.view_fingerprint = net::ViewFingerprint(drawn);
    auto tv = wall::ResolveTileView(cfg, drawn.view, rank);
    std::string render_error;
    if (!tv.ok()) {
      render_error = tv.error().message;
    } else {
      const wall::WallGeometry& geo = cfg.geometry;
      const wall::TileConfig& t = cfg.tiles[size_t(rank)];
      const wall::TileOrigin org = wall::TileOriginBottomUp(geo, t.i(), t.j(geo.rows));
      viewer::CanvasPlacement cp;
      cp.global = tv->global;
      cp.width = geo.total_width();
      cp.height = geo.total_height();
      cp.x = org.x0;
      cp.y = org.y0;
      rs.renderer->SetCanvas(cp);
      rs.renderer->SetTime(cmd.time_s);
      auto t0 = Clock::now();
      if (faults.slow_rank == rank)
        if (double ms = SlowFaultMs(faults); ms > 0)
          std::this_thread::sleep_for(std::chrono::microseconds(int64_t(ms * 1000)));
      auto st = rs.renderer->Render(tv->view, tv->tile);
      rep.render_ms = Ms(Clock::now() - t0);
      if (st.ok()) {
        rep.ok = 1;
        rep.points = st->points_drawn;
        if (st->accuracy >= 0) {
          rep.accuracy = st->accuracy;
          rep.accuracy_foreground = st->accuracy_foreground;
          rep.accuracy_surface = st->accuracy_surface;
          rep.foreground_pixels = st->accuracy_foreground_pixels;
        }
        if (rs.soi) {
          const WallSoiFrame& sf = rs.soi->last_frame();
          rep.soi_quality_ratio = sf.quality_ratio;
          rep.soi_cut_nodes = sf.cut_nodes;
          rep.soi_cache_bytes = sf.cache_bytes;
          rep.soi_fetched = sf.fetched;
          rep.soi_sources = sf.sources_fingerprint;
        }
      } else {
        render_error = st.error().message;
      }
    }
    // A window gets the finished image now; it is swapped only after the barrier.
    if (rs.window && rep.ok) {
      if (auto ds = rs.renderer->Display(*rs.window); !ds.ok()) {
        rep.ok = 0;
        render_error = ds.error().message;
      }
    }
    if (!render_error.empty() && render_errors_printed++ < 5)
      std::fprintf(stderr, "pw-server: rank %d: frame %llu: %s\n", rank,
                   (unsigned long long)cmd.frame, render_error.c_str());

    // Reports to rank 0 and the end-of-frame barrier, both watched by the hang timeout.
    const Clock::time_point t_drawn = Clock::now();
    std::vector<MPI_Request> req;
    if (rank == 0) {
      reports[0] = rep;
      req.assign(size_t(size), MPI_REQUEST_NULL);
      for (int r = 1; r < size; ++r)
        CheckMpi(MPI_Irecv(&reports[size_t(r)], int(sizeof(TileReport)), MPI_BYTE, r, kTagReport,
                           MPI_COMM_WORLD, &req[size_t(r)]),
                 "receive report");
    } else {
      req.assign(1, MPI_REQUEST_NULL);
      CheckMpi(MPI_Isend(&rep, int(sizeof rep), MPI_BYTE, 0, kTagReport, MPI_COMM_WORLD, &req[0]),
               "send report");
    }
    {
      // The MPI barrier that ends every frame: no rank starts the next frame (or swaps its
      // window) before every tile of this one is drawn.
      MPI_Request barrier;
      CheckMpi(MPI_Ibarrier(MPI_COMM_WORLD, &barrier), "barrier");
      req.push_back(barrier);
    }
    // Non-root ranks wait a little longer, so that rank 0, which knows who is missing, speaks
    // first.
    std::vector<Clock::time_point> arrived;
    auto pending = WaitEach(req, timeout_s + (rank == 0 ? 0.0 : 2.0), "end of frame",
                            rank == 0 ? &arrived : nullptr);
    if (!pending.empty()) {
      std::string who;
      if (rank == 0)
        for (int k : pending)
          if (k > 0 && k < size)
            who += (who.empty() ? "" : ", ") + std::string("rank ") + std::to_string(k) +
                   " (host " + hosts[size_t(k)] + ")";
      Abort("frame " + std::to_string(cmd.frame) + ": " +
            (who.empty() ? std::string("the end-of-frame barrier did not complete")
                         : "no report from " + who) +
            " within " + Seconds(timeout_s) + ": a rank hangs or died");
    }
    const double wall_ms = Ms(Clock::now() - t_start);

    if (rank == 0) {
      net::StatsMessage s;
      s.frame = cmd.frame;
      s.view_seq = vm.seq;
      s.send_time_us = vm.send_time_us;
      s.wall_ms = wall_ms;
      const uint64_t fingerprint = net::ViewFingerprint(vm);
      bool incoherent = false;
      for (int r = 0; r < size; ++r) {
        const TileReport& t = reports[size_t(r)];
        if (t.frame != cmd.frame || t.view_seq != vm.seq || t.view_fingerprint != fingerprint ||
            t.rank != uint32_t(r)) {
          ++violations;
          incoherent = true;
          if (incoherence_printed++ < 5)
            std::fprintf(stderr,
                         "pw-server: rank 0: frame %llu: rank %d (host %s) rendered frame %llu, "
                         "view %llu (fingerprint %016llx) instead of view %llu (%016llx)\n",
                         (unsigned long long)cmd.frame, r, hosts[size_t(r)].c_str(),
                         (unsigned long long)t.frame, (unsigned long long)t.view_seq,
                         (unsigned long long)t.view_fingerprint, (unsigned long long)vm.seq,
                         (unsigned long long)fingerprint);
        }
        if (!t.ok) ++failures;
        net::TileStats ts;
        ts.rank = t.rank;
        ts.ok = t.ok;
        ts.view_seq = t.view_seq;
        ts.render_ms = t.render_ms;
        ts.points_drawn = t.points;
        const Clock::time_point at = r == 0 ? t_drawn : arrived[size_t(r)];
        ts.wait_ms = std::max(0.0, Ms(at - t_start) - t.render_ms);
        if (t.accuracy >= 0) {
          ts.accuracy = {t.accuracy, t.accuracy_foreground, t.accuracy_surface};
          ts.foreground_pixels = t.foreground_pixels;
        }
        s.tiles.push_back(ts);
        s.points_drawn += t.points;
        if (t.render_ms >= s.slowest_tile_ms) {
          s.slowest_tile_ms = t.render_ms;
          s.slowest_rank = uint32_t(r);
        }
      }
      s.accuracy = net::WallAccuracy(s.tiles, tile_pixels);
      if (s.accuracy.measured()) {
        acc_sum[0] += s.accuracy.all;
        acc_sum[1] += s.accuracy.foreground;
        acc_sum[2] += s.accuracy.surface;
        ++acc_frames;
      }
      if (rs.soi && reports[0].ok) {
        // Rank 0's cache stands for all: every rank's follows the same observer in the same
        // steps. A tile that drew from other images than rank 0's is counted.
        for (int r = 1; r < size; ++r)
          if (reports[size_t(r)].ok && reports[size_t(r)].soi_sources != reports[0].soi_sources)
            ++soi_mismatches;
        s.soi.quality_ratio = reports[0].soi_quality_ratio;
        s.soi.cut_nodes = reports[0].soi_cut_nodes;
        s.soi.cache_bytes = reports[0].soi_cache_bytes;
        s.soi.fetched = reports[0].soi_fetched;
        s.soi.source_mismatches = soi_mismatches;
        soi_ratio_sum += s.soi.quality_ratio;
        ++soi_frames;
      }
      if (incoherent) ++incoherent_frames;
      s.coherence_violations = violations;
      s.dropped_messages = rs.link->counters().dropped;
      (void)rs.link->SendStats(s);  // best effort: a client that is gone does not stop the wall
      sum_wall += wall_ms;
      sum_slowest += s.slowest_tile_ms;
      hang.AddFrame(s.slowest_tile_ms);
    }
    ++frames;

    // Present / write, after the barrier (outside the timed frame): every tile swaps after
    // every tile has finished drawing.
    if (rs.window) {
      if (auto ps = rs.window->Present(); !ps.ok() && render_errors_printed++ < 5)
        std::fprintf(stderr, "pw-server: rank %d: %s\n", rank, ps.error().message.c_str());
      (void)rs.window->PollEvents();
    }
    if (!o.write_tiles.empty() || !o.write_wall.empty()) {
      auto img = rs.renderer->ReadColor();
      image::Image tile_img = img.ok()
                                  ? std::move(*img)
                                  : image::Image(cfg.geometry.tile_width, cfg.geometry.tile_height);
      if (tile_img.width != cfg.geometry.tile_width || tile_img.height != cfg.geometry.tile_height)
        Abort("renderer returned a " + std::to_string(tile_img.width) + "x" +
              std::to_string(tile_img.height) + " image for a " +
              std::to_string(cfg.geometry.tile_width) + "x" +
              std::to_string(cfg.geometry.tile_height) + " tile");
      if (!o.write_tiles.empty()) {
        char name[64];
        std::snprintf(name, sizeof name, "/frame_%06llu_r%d.png", (unsigned long long)vm.seq, rank);
        std::string p = o.write_tiles + name;
        if (auto st = image::WritePng(p, tile_img); !st.ok())
          std::fprintf(stderr, "pw-server: rank %d: %s\n", rank, st.error().message.c_str());
      }
      if (!o.write_wall.empty()) {
        std::vector<uint8_t> gathered;
        if (rank == 0) gathered.resize(tile_img.rgba.size() * size_t(size));
        std::vector<MPI_Request> g(1);
        CheckMpi(
            MPI_Igather(tile_img.rgba.data(), int(tile_img.rgba.size()), MPI_BYTE, gathered.data(),
                        int(tile_img.rgba.size()), MPI_BYTE, 0, MPI_COMM_WORLD, &g[0]),
            "gather tiles");
        if (!WaitEach(g, timeout_s + (rank == 0 ? 0.0 : 2.0), "gather tiles").empty())
          Abort("frame " + std::to_string(cmd.frame) + ": tile gather did not complete within " +
                Seconds(timeout_s));
        if (rank == 0) {
          const wall::WallGeometry& geo = cfg.geometry;
          image::Image canvas(geo.total_width(), geo.total_height());
          for (size_t k = 3; k < canvas.rgba.size(); k += 4) canvas.rgba[k] = 255;
          for (int r = 0; r < size; ++r) {
            const wall::TileConfig& t = cfg.tiles[size_t(r)];
            wall::CropRect c = wall::TileCropTopDown(geo, t.i(), t.j(geo.rows));
            const uint8_t* src = gathered.data() + tile_img.rgba.size() * size_t(r);
            for (int y = 0; y < c.height; ++y)
              std::memcpy(canvas.at(c.x, c.y + y), src + size_t(y) * c.width * 4,
                          size_t(c.width) * 4);
          }
          char name[64];
          std::snprintf(name, sizeof name, "/frame_%06llu.png", (unsigned long long)vm.seq);
          std::string p = o.write_wall + name;
          if (auto st = image::WritePng(p, canvas); !st.ok())
            std::fprintf(stderr, "pw-server: rank 0: %s\n", st.error().message.c_str());
        }
      }
    }
    if (rank == 0 && o.max_frames && frames >= o.max_frames) stop_next = true;
  }

  if (rank == 0 && o.json) {
    nlohmann::json j;
    j["present"] = rs.window ? rs.window->info().platform : std::string("offscreen");
    j["frames"] = frames;
    j["ranks"] = size;
    j["coherence_violations"] = violations;
    j["incoherent_frames"] = incoherent_frames;
    j["render_failures"] = failures;
    j["dropped_messages"] = rs.link->counters().dropped;
    j["received_messages"] = rs.link->counters().received;
    j["reconnects"] = rs.link->counters().reconnects;
    j["mean_wall_ms"] = frames ? sum_wall / double(frames) : 0.0;
    j["mean_slowest_tile_ms"] = frames ? sum_slowest / double(frames) : 0.0;
    j["median_slowest_tile_ms"] = hang.median_ms();
    j["hang_timeout_s"] = hang.seconds();
    if (rs.soi) {
      j["soi_frames"] = soi_frames;
      j["mean_quality_ratio"] = soi_frames ? soi_ratio_sum / double(soi_frames) : 0.0;
      j["soi_source_mismatches"] = soi_mismatches;
      j["soi_fetched"] = rs.soi->last_frame().fetched;
    }
    if (acc_frames) {
      j["mean_accuracy"] = acc_sum[0] / double(acc_frames);
      j["mean_accuracy_foreground"] = acc_sum[1] / double(acc_frames);
      j["mean_accuracy_surface"] = acc_sum[2] / double(acc_frames);
    }
    std::printf("%s\n", j.dump().c_str());
    std::fflush(stdout);
  }
  rs.link.reset();
  rs.renderer.reset();
  MPI_Finalize();
  return 0;
}

}  // namespace pw::server
