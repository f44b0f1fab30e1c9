#include "server/standalone.h"

#include "server/soi_view.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "core/progress.h"
#include "gfx/context.h"
#include "image/image.h"
#include "viewer/camera_path.h"
#include "viewer/walk.h"

namespace pw::server {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kDeg = std::numbers::pi / 180;

int Error(const std::string& msg) {
  std::fprintf(stderr, "pw-server: %s\n", msg.c_str());
  return 1;
}

// Peak resident memory of this process in bytes (VmHWM), 0 when unknown.
uint64_t PeakRss() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stoull(line.substr(6)) * 1024;
  return 0;
}

nlohmann::json StatsJson(const viewer::FrameStats& s, double t) {
  nlohmann::json j = {{"frame", s.frame},
                      {"time", t},
                      {"frame_ms", s.frame_ms},
                      {"visibility_ms", s.visibility_ms},
                      {"draw_ms", s.draw_ms},
                      {"points_drawn", s.points_drawn},
                      {"quads_drawn", s.quads_drawn},
                      {"nodes_visible", s.nodes_visible},
                      {"nodes_drawn", s.nodes_drawn},
                      {"nodes_missing", s.nodes_missing},
                      {"cache_hits", s.cache_hits},
                      {"bytes_read", s.bytes_read},
                      {"disk_bytes_read", s.disk_bytes_read},
                      {"nodes_partial", s.nodes_partial},
                      {"prefetch_hits", s.prefetch_hits},
                      {"prefetched", s.prefetched},
                      {"cache_resident_bytes", s.cache_resident_bytes},
                      {"cache_evictions", s.cache_evictions},
                      {"lod", s.lod},
                      {"cells_projected", s.cells_projected},
                      {"front_cells", s.front_cells},
                      {"cplp_passes", s.cplp_passes}};
  if (s.accuracy >= 0) {
    j["accuracy"] = s.accuracy;
    j["accuracy_foreground"] = s.accuracy_foreground;
    j["accuracy_surface"] = s.accuracy_surface;
    j["accuracy_surface_foreground"] = s.accuracy_surface_foreground;
    j["color_psnr"] = s.color_psnr;
  }
  return j;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  size_t i = size_t(std::ceil(p * double(v.size())));
  return v[std::min(v.size() - 1, i == 0 ? 0 : i - 1)];
}

struct Clip {
  double near_plane, far_plane;
};
Clip ClipFor(const core::Box3d& b) {
  double diag = b.empty() ? 1.0 : std::max(1e-3, core::Norm(b.size()));
  return {std::max(1e-3, diag * 1e-4), diag * 10};
}

int RunOffscreen(const StandaloneOptions& o, viewer::FrameRenderer& r) {
  const core::Box3d bounds = r.model_bounds();
  viewer::CameraPath path;
  if (!o.path.empty()) {
    auto p = viewer::ReadCameraPath(o.path);
    if (!p.ok()) return Error(p.error().message);
    path = std::move(p).value();
  } else {
    auto p = viewer::OrbitPath(bounds, o.orbit, o.fps, o.fov_deg * kDeg);
    if (!p.ok()) return Error(o.model + ": " + p.error().message);
    path = std::move(p).value();
  }
  std::vector<double> times = path.FrameTimes(o.fps);
  if (o.orbit > 0 && o.path.empty())
    times.resize(size_t(o.orbit));  // the closing key repeats frame 0
  if (o.max_frames > 0 && times.size() > size_t(o.max_frames)) times.resize(size_t(o.max_frames));
  std::error_code ec;
  std::filesystem::create_directories(o.out, ec);
  if (ec) return Error(o.out + ": cannot create the output directory: " + ec.message());

  const Clip clip = ClipFor(bounds);
  const double aspect = double(o.render.width) / double(o.render.height);
  nlohmann::json frames = nlohmann::json::array();
  std::vector<double> ms;
  double acc_sum = 0, accf_sum = 0, accs_sum = 0;
  int acc_n = 0, missing_frames = 0;
  core::ProgressLine progress;
  auto write_stats = [&]() -> bool {
    std::string f = (std::filesystem::path(o.out) / "stats.json").string();
    std::ofstream out(f, std::ios::trunc);
    out << frames.dump(1) << "\n";
    out.flush();
    if (!out) {
      Error(f + ": write error");
      return false;
    }
    return true;
  };
  for (size_t i = 0; i < times.size(); ++i) {
    core::View v = path.ViewAt(times[i], aspect, clip.near_plane, clip.far_plane);
    r.SetTime(times[i]);
    auto st = r.Render(v, v.frustum());
    if (!st.ok()) {
      write_stats();
      return Error(st.error().message);
    }
    if (!o.no_png) {
      auto img = r.ReadColor();
      if (!img.ok()) return Error(img.error().message);
      char name[32];
      std::snprintf(name, sizeof name, "frame_%05zu.png", i);
      auto w = image::WritePng((std::filesystem::path(o.out) / name).string(), *img);
      if (!w.ok()) return Error(w.error().message);
    }
    frames.push_back(StatsJson(*st, times[i]));
    ms.push_back(st->frame_ms);
    if (st->nodes_missing > 0) ++missing_frames;
    if (st->accuracy >= 0) {
      acc_sum += st->accuracy;
      accf_sum += st->accuracy_foreground;
      accs_sum += st->accuracy_surface;
      ++acc_n;
    }
    progress({"rendering", i + 1, times.size(), "frames"});
  }
  progress.Finish();
  if (!write_stats()) return 1;
  if (o.json) {
    nlohmann::json s = {{"frames", times.size()},
                        {"median_frame_ms", Percentile(ms, 0.5)},
                        {"p99_frame_ms", Percentile(ms, 0.99)},
                        {"frames_missing_nodes", missing_frames},
                        {"peak_rss_bytes", PeakRss()},
                        {"out", o.out}};
    if (acc_n) {
      s["mean_accuracy"] = acc_sum / acc_n;
      s["mean_accuracy_foreground"] = accf_sum / acc_n;
      s["mean_accuracy_surface"] = accs_sum / acc_n;
    }
    std::printf("%s\n", s.dump().c_str());
  }
  return 0;
}

// Interactive walkthrough: W/S forward/back, A/D left/right, Q/E (or PageDown/PageUp) down/up,
// arrows or left-drag to look, +/- or scroll for speed, [ and ] coarser/finer level of detail,
// B/N halve/double the point budget, F adaptive LOD, V cycle visibility, P print the view,
// Escape quits. A status line (frame rate, lod, budget, points, missing nodes) is printed on the
// terminal once a second.
int RunWindow(const StandaloneOptions& o) {
  gfx::ContextOptions co;
  co.backend = "glfw";
  co.width = o.render.width;
  co.height = o.render.height;
  co.title = "pointwall - " + o.model;
  auto ctx = gfx::CreateContext(co);
  if (!ctx.ok()) return Error(ctx.error().message);
  viewer::RenderSettings rs = o.render;
  rs.cache_bytes = o.cache_mb << 20;
  auto rr = viewer::CreateFrameRenderer(o.model, rs, ctx->get());
  if (!rr.ok()) return Error(rr.error().message);
  viewer::FrameRenderer& r = **rr;
  viewer::RenderSettings* live = r.mutable_settings();
  const core::Box3d bounds = r.model_bounds();
  const Clip clip = ClipFor(bounds);

  // Start view: the path's first key, else the orbit's.
  core::View start_view;
  {
    viewer::CameraPath start;
    if (!o.path.empty()) {
      auto p = viewer::ReadCameraPath(o.path);
      if (!p.ok()) return Error(p.error().message);
      start = *p;
    } else {
      auto p = viewer::OrbitPath(bounds, 8, o.fps, o.fov_deg * kDeg);
      if (!p.ok()) return Error(o.model + ": " + p.error().message);
      start = *p;
    }
    start_view.position = start.keys[0].position;
    start_view.orientation = start.keys[0].orientation;
  }
  // The same controls and up axis as pw-client --interactive (viewer::WalkController).
  viewer::WalkController walk(
      start_view, std::max(0.1, 0.1 * (bounds.empty() ? 10.0 : core::Norm(bounds.size()))));
  viewer::PathRecorder rec;
  const auto t_start = Clock::now();
  auto last = t_start, last_status = t_start;
  int frames = 0, frames_since = 0;
  viewer::FrameStats st;
  const char* modes[] = {"frustum", "plp", "cplp"};
  while (!(*ctx)->ShouldClose()) {
    for (const gfx::Event& e : (*ctx)->PollEvents()) {
      using T = gfx::Event::Type;
      if (e.type == T::kClose) return 0;
      walk.Handle(e);
      if (e.type == T::kKey) {
        if (e.action != 1 || !live) continue;
        switch (e.key) {
          case gfx::kKeyEscape:
            goto done;
          case '[':
            live->lod = std::max(1.0 / 64, live->lod / 2);
            break;
          case ']':
            live->lod = std::min(1.0, live->lod * 2);
            break;
          case 'B':
            live->point_budget = std::max<uint64_t>(1000, live->point_budget / 2);
            break;
          case 'N':
            live->point_budget = std::min<uint64_t>(uint64_t(1) << 40, live->point_budget * 2);
            break;
          case 'F':
            live->adaptive_lod = !live->adaptive_lod;
            break;
          case 'V': {
            int k = 0;
            for (int m = 0; m < 3; ++m)
              if (live->visibility == modes[m]) k = m;
            live->visibility = modes[(k + 1) % 3];
            break;
          }
          case 'P': {
            const core::Vec3d eye = walk.position();
            std::fprintf(stderr, "\nview: eye %.3f %.3f %.3f yaw %.1f pitch %.1f\n", eye.x, eye.y,
                         eye.z, walk.yaw() / kDeg, walk.pitch() / kDeg);
            break;
          }
          default:
            break;
        }
      }
    }
    auto now = Clock::now();
    double dt = std::min(0.25, std::chrono::duration<double>(now - last).count());
    last = now;
    walk.Advance(dt);

    core::View v;
    v.fov_y = o.fov_deg * kDeg;
    v.aspect = double((*ctx)->width()) / std::max(1, (*ctx)->height());
    v.near_plane = clip.near_plane;
    v.far_plane = clip.far_plane;
    v = walk.View(v);
    double t = std::chrono::duration<double>(now - t_start).count();
    r.SetTime(t);
    auto fs = r.Render(v, v.frustum());
    if (!fs.ok()) return Error(fs.error().message);
    st = *fs;
    if (!o.record.empty()) rec.Add(t, v);
    auto d = r.Display(**ctx);
    if (!d.ok()) return Error(d.error().message);
    auto p = (*ctx)->Present();
    if (!p.ok()) return Error(p.error().message);
    ++frames;
    ++frames_since;
    double since = std::chrono::duration<double>(now - last_status).count();
    if (since >= 1.0) {
      std::fprintf(
          stderr,
          "\r%.1f fps  %.1f ms  lod %.4g%s  budget %.3g M  %s  %.3g M points  %llu/%llu nodes  "
          "%llu missing   ",
          frames_since / since, st.frame_ms, st.lod, live && live->adaptive_lod ? " (auto)" : "",
          double(live ? live->point_budget : 0) / 1e6, live ? live->visibility.c_str() : "",
          double(st.points_drawn) / 1e6, (unsigned long long)st.nodes_drawn,
          (unsigned long long)st.nodes_visible, (unsigned long long)st.nodes_missing);
      last_status = now;
      frames_since = 0;
    }
    if (o.window_frames > 0 && frames >= o.window_frames) break;
  }
done:
  std::fprintf(stderr, "\n");
  if (!o.record.empty()) {
    if (rec.path().keys.empty()) return Error(o.record + ": nothing recorded");
    auto w = viewer::WriteCameraPath(o.record, rec.path());
    if (!w.ok()) return Error(w.error().message);
  }
  return 0;
}

}  // namespace

void AddStandaloneOptions(CLI::App& app, StandaloneOptions& o) {
  auto* model = app.add_option("--model", o.model, "Model directory");
  app.add_option("--soi", o.soi, "Instead of --model: a Sea of Images file (cpu, --path)")
      ->excludes(model);
  app.add_flag("--soi-sync", o.soi_sync,
               "--soi: one cut cache update per frame on the render thread, no frame clock "
               "(reproducible frames; default: the cache thread and real-time frames)");
  app.add_option("--soi-read-mbps", o.soi_read_mbps,
                 "--soi: read frames no faster than a disk of this many MB/s (0: off)")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  auto* path = app.add_option("--path", o.path, "Camera path file (docs/formats/camera-path.md)");
  auto* orbit = app.add_option("--orbit", o.orbit,
                               "Instead of --path: N frames circling the model at eye height")
                    ->check(CLI::Range(1, 1000000));
  path->excludes(orbit);
  app.add_option("--out", o.out, "Output directory: frame_NNNNN.png and stats.json");
  app.add_flag("--window", o.window, "Interactive walkthrough in a window (GLFW)");
  app.add_option("--window-frames", o.window_frames, "--window: quit after N frames")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--record", o.record, "--window: write the flown camera path to this file");
  app.add_option("--fps", o.fps, "Frames per second of path time")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--fov", o.fov_deg, "Vertical field of view in degrees (orbit, window)")
      ->check(CLI::Range(1.0, 179.0))
      ->capture_default_str();
  app.add_option("--frames", o.max_frames, "Render at most N frames of the path")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--no-png", o.no_png, "Write statistics only");
  app.add_flag("--json", o.json, "Print a one-line JSON summary");
  viewer::RenderSettings& r = o.render;
  app.add_option("--backend", r.backend, "Draw backend: cpu, gl-points, gl-compute")
      ->check(CLI::IsMember({"cpu", "gl-points", "gl-compute"}))
      ->capture_default_str();
  app.add_option("--width", r.width, "Framebuffer width")
      ->check(CLI::Range(1, 16384))
      ->capture_default_str();
  app.add_option("--height", r.height, "Framebuffer height")
      ->check(CLI::Range(1, 16384))
      ->capture_default_str();
  app.add_option("--lod", r.lod, "Fraction of each node's points (1, 1/2, 1/4, ...)")
      ->check(CLI::Range(1.0 / 64, 1.0))
      ->capture_default_str();
  app.add_flag("--adaptive-lod", r.adaptive_lod, "Coarser level of detail while moving fast");
  app.add_option("--budget", r.point_budget, "Point budget per frame (points x lod)")
      ->capture_default_str();
  app.add_option("--visibility", r.visibility,
                 "frustum (exact), plp (budgeted) or cplp (conservative)")
      ->check(CLI::IsMember({"frustum", "plp", "cplp"}))
      ->capture_default_str();
  app.add_option("--cplp-method", r.cplp_method,
                 "cPLP: queries (occlusion queries) or ids (ID buffer passes)")
      ->check(CLI::IsMember({"queries", "ids"}))
      ->capture_default_str();
  app.add_option("--priority", r.priority, "PLP order: solidity or layer")
      ->check(CLI::IsMember({"solidity", "layer"}))
      ->capture_default_str();
  app.add_option("--cache-mb", o.cache_mb, "Node cache in MiB")
      ->check(CLI::Range(1, 1 << 24))
      ->capture_default_str();
  app.add_flag("--accuracy", r.measure_accuracy,
               "Also render the exact frame and report correct-pixel fractions");
  app.add_flag("--complete", r.complete, "Wait for every visible node (reference renders)");
  app.add_option("--color", r.color_mode,
                 "auto (rgb, else intensity stretched to the model's range, else elevation), rgb, "
                 "intensity, elevation or normal")
      ->check(CLI::IsMember({"auto", "rgb", "intensity", "elevation", "normal"}))
      ->capture_default_str();
  app.add_option("--point-size", r.point_size,
                 "Force this splat size in pixels (0: adaptive, each node's spacing projected)")
      ->check(CLI::Range(0.0, 64.0))
      ->capture_default_str();
  app.add_option("--max-point-size", r.max_point_size, "Adaptive splats: at most this many pixels")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app.add_option("--splat", r.splat, "Splat shape: square or round")
      ->check(CLI::IsMember({"square", "round"}))
      ->capture_default_str();
  app.add_flag("--edl", r.eye_dome_lighting, "Eye-dome lighting");
  app.add_option("--fetch-threads", r.fetch_threads, "Fetch threads")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app.add_option("--prefetch-threads", r.prefetch_threads, "Prefetch threads (0: no prefetching)")
      ->check(CLI::Range(0, 64))
      ->capture_default_str();
  app.add_option("--look-ahead", r.look_ahead_frames, "Predicted frames for prefetching (0: off)")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  app.add_option("--gpu", r.gpu_device, "EGL device index for the GL backends (-1: default)")
      ->capture_default_str();
  app.add_flag("--hybrid", r.hybrid,
               "Draw the model's hybrid layer (textured quads + remaining points, pw-prep planes)");
  app.add_option("--screen-error", r.screen_error, "--hybrid: projected error of the cut in pixels")
      ->check(CLI::Range(1e-6, 1e6))
      ->capture_default_str();
  app.add_flag("--no-crack-hiding{false}", r.crack_hiding,
               "--hybrid: draw the quads as stored (no enlarging and tilting by eps)");
}

int RunStandalone(const StandaloneOptions& o) {
  if (!o.soi.empty())
    return RunSoiView({o.soi, o.path, o.out, o.render.width, o.render.height, o.fps, o.max_frames,
                       o.cache_mb, o.no_png, o.json, o.soi_sync, uint64_t(o.soi_read_mbps * 1e6),
                       o.render.cpu_threads});
  if (o.model.empty()) return Error("--model (or --soi): a model directory is required");
  if (!o.path.empty() && o.orbit > 0) return Error("--path and --orbit exclude each other");
  if (o.window) return RunWindow(o);
  if (o.path.empty() && o.orbit <= 0) return Error("give --path PATH or --orbit N (or --window)");
  if (o.out.empty()) return Error("--out: an output directory is required");
  viewer::RenderSettings rs = o.render;
  rs.cache_bytes = o.cache_mb << 20;
  rs.frame_dt = 1.0 / o.fps;
  auto r = viewer::CreateFrameRenderer(o.model, rs);
  if (!r.ok()) return Error(r.error().message);
  return RunOffscreen(o, **r);
}

}  // namespace pw::server
