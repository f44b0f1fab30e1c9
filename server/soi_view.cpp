#include "server/soi_view.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/camera.h"
#include "core/progress.h"
#include "image/image.h"
#include "soi/cut_cache.h"
#include "soi/delaunay.h"
#include "soi/reconstruct.h"
#include "soi/sources.h"
#include "viewer/camera_path.h"

namespace pw::server {
namespace {

int Fail(const std::string& msg) {
  std::fprintf(stderr, "pw-server: %s\n", msg.c_str());
  return 1;
}

}  // namespace

int RunSoiView(const SoiViewOptions& o) {
  if (o.path.empty()) return Fail("--soi needs --path PATH");
  if (o.out.empty() && !o.no_png) return Fail("--out: an output directory is required");
  auto reader = soi::SoiReader::Open(o.soi);
  if (!reader.ok()) return Fail(reader.error().message);
  auto path = viewer::ReadCameraPath(o.path);
  if (!path.ok()) return Fail(path.error().message);
  (*reader)->SetReadBytesPerSecond(o.read_bytes_per_second);
  soi::CutCacheOptions co;
  co.capacity_bytes = o.cache_mb << 20;
  auto cache = soi::CutCache::Create(**reader, co);
  if (!cache.ok()) return Fail(cache.error().message);
  std::vector<double> times = path->FrameTimes(o.fps);
  if (o.max_frames > 0 && times.size() > size_t(o.max_frames)) times.resize(size_t(o.max_frames));
  auto observer = [](const viewer::PathKey& key, const core::Vec3d& previous, double dt) {
    return soi::PredictObserver(key.position, core::Rotate(key.orientation, {0, 0, -1}), previous,
                                dt);
  };
  const int threads =
      o.threads > 0 ? o.threads : std::max(1, int(std::thread::hardware_concurrency()));
  // The first view loads before the clock starts, as a viewer's first frame would.
  if (!times.empty()) {
    (*cache)->SetObserver(observer(path->Sample(times[0]), {}, 0));
    if (auto s = (*cache)->Fill(); !s) return Fail(s.error().message);
  }
  if (!o.sync) (*cache)->Start();
  if (!o.out.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(o.out, ec);
    if (ec) return Fail(o.out + ": cannot create the output directory: " + ec.message());
  }
  const auto& header = (*reader)->index().header;
  nlohmann::json frames = nlohmann::json::array();
  double ratio_sum = 0, ms_sum = 0;
  size_t without_triangle = 0, late = 0;
  core::ProgressLine progress;
  core::Vec3d last = path->Sample(times.empty() ? 0 : times[0]).position;
  const auto clock0 = std::chrono::steady_clock::now();
  for (size_t f = 0; f < times.size(); ++f) {
    if (!o.sync) {
      // The frame clock: the cache thread gets the real time between frames.
      const auto due = clock0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                    std::chrono::duration<double>(times[f] - times[0]));
      if (std::chrono::steady_clock::now() > due)
        late += f > 0;
      else
        std::this_thread::sleep_until(due);
      if (auto s = (*cache)->ThreadStatus(); !s) return Fail(s.error().message);
    }
    const auto t0 = std::chrono::steady_clock::now();
    const viewer::PathKey key = path->Sample(times[f]);
    const soi::Observer obs = observer(key, last, 1.0 / o.fps);
    last = key.position;
    (*cache)->SetObserver(obs);
    if (o.sync)
      if (auto s = (*cache)->Update(); !s) return Fail(s.error().message);
    const soi::EyeSources eye = soi::SourcesAtEye((*cache)->Cut(), key.position.x, key.position.y);
    const soi::Location& loc = eye.location;
    // Fewer than 3 cut viewpoints, or the eye outside their hull: the 1 or 2 images at the hull
    // point nearest the eye (Location's clamping).
    const bool triangle = loc.count == 3 && !loc.clamped;
    without_triangle += !triangle;
    soi::OutputView view;
    view.width = o.width;
    view.height = o.height;
    view.hfov = 2 * std::atan(std::tan(0.5 * key.fov_y) * double(o.width) / double(o.height));
    view.pose = soi::EyePose({key.position, key.orientation});
    const soi::Pixels8 img = soi::Reconstruct(header.camera, (*reader)->proxy(), view, eye.sources,
                                              {.threads = threads});
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const double ratio = (*cache)->QualityRatio(key.position.x, key.position.y);
    const soi::CutStats st = (*cache)->Stats();
    ratio_sum += ratio;
    ms_sum += ms;
    frames.push_back({{"frame", f},
                      {"ms", ms},
                      {"images", loc.count},
                      {"clamped", loc.clamped},
                      {"triangle", triangle},
                      {"quality_ratio", ratio},
                      {"cut", eye.cut.size()},
                      {"cached_nodes", st.cached},
                      {"cache_bytes", st.bytes},
                      {"fetched", st.fetched},
                      {"evicted", st.evicted},
                      {"frames_read", st.frames_read},
                      {"bytes_read", st.bytes_read}});
    if (!o.no_png) {
      image::Image out(img.width, img.height);
      for (size_t i = 0; i < size_t(img.width) * size_t(img.height); ++i) {
        for (int c = 0; c < 3; ++c) out.rgba[i * 4 + size_t(c)] = img.data[i * 3 + size_t(c)];
        out.rgba[i * 4 + 3] = 255;
      }
      char name[32];
      std::snprintf(name, sizeof name, "frame_%05zu.png", f);
      if (auto s = image::WritePng((std::filesystem::path(o.out) / name).string(), out); !s)
        return Fail(s.error().message);
    }
    progress({"rendering", f + 1, times.size(), "frames"});
  }
  progress.Finish();
  (*cache)->Stop();
  if (auto s = (*cache)->ThreadStatus(); !s) return Fail(s.error().message);
  const soi::CutStats final_stats = (*cache)->Stats();
  if (!o.out.empty()) {
    std::ofstream(std::filesystem::path(o.out) / "stats.json", std::ios::trunc)
        << frames.dump(1) << "\n";
  }
  const double n = double(std::max<size_t>(1, times.size()));
  if (o.json)
    std::printf("%s\n", nlohmann::json{{"soi", o.soi},
                                       {"frames", times.size()},
                                       {"mean_ms", ms_sum / n},
                                       {"mean_quality_ratio", ratio_sum / n},
                                       {"frames_without_triangle", without_triangle},
                                       {"late_frames", late},
                                       {"cache", o.sync ? "sync" : "thread"},
                                       {"bytes_read", final_stats.bytes_read}}
                            .dump()
                            .c_str());
  else
    std::printf(
        "pw-server: %s: %zu frames, %.1f ms a frame, mean quality ratio %.3f, %zu without a "
        "cached triangle, %zu late\n",
        o.soi.c_str(), times.size(), ms_sum / n, ratio_sum / n, without_triangle, late);
  return 0;
}

}  // namespace pw::server
