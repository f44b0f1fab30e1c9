#include "server/soi_view.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "core/camera.h"
#include "core/progress.h"
#include "image/image.h"
#include "soi/cut_cache.h"
#include "soi/delaunay.h"
#include "soi/reconstruct.h"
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
  soi::CutCacheOptions co;
  co.capacity_bytes = o.cache_mb << 20;
  auto cache = soi::CutCache::Create(**reader, co);
  if (!cache.ok()) return Fail(cache.error().message);
  std::vector<double> times = path->FrameTimes(o.fps);
  if (o.max_frames > 0 && times.size() > size_t(o.max_frames)) times.resize(size_t(o.max_frames));
  if (!o.out.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(o.out, ec);
    if (ec) return Fail(o.out + ": cannot create the output directory: " + ec.message());
  }
  const auto& header = (*reader)->index().header;
  nlohmann::json frames = nlohmann::json::array();
  double ratio_sum = 0, ms_sum = 0;
  core::ProgressLine progress;
  core::Vec3d last = path->Sample(times.empty() ? 0 : times[0]).position;
  for (size_t f = 0; f < times.size(); ++f) {
    const auto t0 = std::chrono::steady_clock::now();
    const viewer::PathKey key = path->Sample(times[f]);
    const core::Vec3d fwd = core::Rotate(key.orientation, {0, 0, -1});
    soi::Observer obs{key.position, (key.position - last) * o.fps, fwd};
    last = key.position;
    (*cache)->SetObserver(obs);
    if (auto s = (*cache)->Update(); !s) return Fail(s.error().message);
    const auto cut = (*cache)->Cut();
    soi::Delaunay dt;
    for (size_t i = 0; i < cut.size(); ++i)
      dt.Insert(cut[i].pose.position.x, cut[i].pose.position.y, int(i));
    const soi::Location loc = dt.Locate(key.position.x, key.position.y);
    std::vector<soi::Source> src;
    for (int k = 0; k < loc.count; ++k) {
      const auto& e = cut[size_t(loc.id[size_t(k)])];
      src.push_back({e.pose, e.image.get(), loc.weight[size_t(k)]});
    }
    soi::OutputView view;
    view.width = o.width;
    view.height = o.height;
    view.hfov = 2 * std::atan(std::tan(0.5 * key.fov_y) * double(o.width) / double(o.height));
    view.pose = {key.position, std::atan2(fwd.y, fwd.x)};
    const soi::Pixels8 img = soi::Reconstruct(header.camera, (*reader)->proxy(), view, src);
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
                      {"quality_ratio", ratio},
                      {"cut", cut.size()},
                      {"cached_nodes", st.cached},
                      {"cache_bytes", st.bytes},
                      {"fetched", st.fetched},
                      {"evicted", st.evicted}});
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
  if (!o.out.empty()) {
    std::ofstream(std::filesystem::path(o.out) / "stats.json", std::ios::trunc)
        << frames.dump(1) << "\n";
  }
  const double n = double(std::max<size_t>(1, times.size()));
  if (o.json)
    std::printf("%s\n", nlohmann::json{{"soi", o.soi},
                                       {"frames", times.size()},
                                       {"mean_ms", ms_sum / n},
                                       {"mean_quality_ratio", ratio_sum / n}}
                            .dump()
                            .c_str());
  else
    std::printf("pw-server: %s: %zu frames, %.1f ms a frame, mean quality ratio %.3f\n",
                o.soi.c_str(), times.size(), ms_sum / n, ratio_sum / n);
  return 0;
}

}  // namespace pw::server
