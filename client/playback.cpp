#include "client/playback.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/format.h"
#include "viewer/camera_path.h"

namespace pw::client {

using core::Fail;
using Clock = std::chrono::steady_clock;

ViewSource OrbitSource(const core::Vec3d& center, double radius, double height, double period_s,
                       double fov_y, double near_plane, double far_plane) {
  return [=](double t, uint64_t) {
    const viewer::PathKey k =
        viewer::OrbitKey(center, radius, height, 2 * M_PI * t / period_s, fov_y);
    core::View v;
    v.position = k.position;
    v.orientation = k.orientation;
    v.fov_y = fov_y;
    v.near_plane = near_plane;
    v.far_plane = far_plane;
    return v;
  };
}

int64_t WallClockUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  size_t k = size_t(std::clamp(p * double(v.size() - 1) + 0.5, 0.0, double(v.size() - 1)));
  return v[k];
}

core::Result<PlaybackResult> Play(const PlaybackOptions& o, const ViewSource& source,
                                  const std::function<void(uint64_t, uint64_t)>& progress) {
  PW_TRY_ASSIGN(auto link, net::ClientLink::Create(o.view_endpoint, o.stats_endpoint, o.curve,
                                                   o.connect_timeout_s));
  if (o.wait_subscribers > 0 &&
      !link->WaitForSubscribers(o.wait_subscribers, int(o.connect_timeout_s * 1000)))
    return Fail(link->view_endpoint(), ": no render server subscribed within ",
                core::FormatNumber(o.connect_timeout_s),
                " s (is pw-server running with this endpoint?)");
  PlaybackResult res;
  std::map<uint64_t, size_t> by_seq;
  const auto start = Clock::now();
  auto since = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  uint64_t seq = 0;

  auto send = [&](double t_path, uint64_t k) -> core::Status {
    FrameRecord fr;
    fr.seq = ++seq;
    fr.t_path = t_path;
    fr.view = source(t_path, k);
    fr.send_s = since();
    net::ViewMessage vm{fr.seq, WallClockUs(), fr.view};
    PW_TRY(link->Send(vm));
    by_seq[fr.seq] = res.frames.size();
    res.frames.push_back(fr);
    return core::Ok();
  };
  auto take = [&](const net::StatsMessage& s) {
    auto it = by_seq.find(s.view_seq);
    if (it == by_seq.end()) return false;  // another client's or an old frame
    FrameRecord& fr = res.frames[it->second];
    if (fr.answered) return false;
    fr.answered = true;
    fr.stats = s;
    fr.latency_ms = (since() - fr.send_s) * 1000;
    return true;
  };

  if (o.paced) {
    for (uint64_t k = 0; k < o.frames; ++k) {
      double t = o.rate_hz > 0 ? double(k) / o.rate_hz : double(k);
      PW_TRY(send(t, k));
      auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                         std::chrono::duration<double>(o.stats_timeout_s));
      while (true) {
        auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
        PW_TRY_ASSIGN(auto s, link->ReceiveStats(int(std::max<int64_t>(left.count(), 0))));
        if (s && take(*s) && s->view_seq == seq) break;
        if (Clock::now() >= deadline) {  // lost view or statistics: send the same view again
          ++res.resends;
          PW_TRY(send(t, k));
          deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(o.stats_timeout_s));
        }
      }
      if (progress) progress(k + 1, o.frames);
    }
  } else {
    uint64_t total = o.duration_s > 0 ? uint64_t(std::ceil(o.duration_s * o.rate_hz)) : o.frames;
    const double dt = 1.0 / o.rate_hz;
    for (uint64_t k = 0; k < total; ++k) {
      double due = double(k) * dt;
      PW_TRY(send(due, k));
      while (true) {  // collect statistics until the next view is due
        double left = double(k + 1) * dt - since();
        if (left <= 0) break;
        PW_TRY_ASSIGN(auto s, link->ReceiveStats(std::max(1, int(left * 1000))));
        if (s) take(*s);
      }
      if (progress) progress(k + 1, total);
    }
    auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(o.settle_s));
    while (Clock::now() < end) {
      PW_TRY_ASSIGN(auto s, link->ReceiveStats(20));
      if (s) take(*s);
      if (!res.frames.empty() && res.frames.back().answered) break;
    }
  }
  if (o.quit_at_end) PW_TRY(link->Send(net::ControlMessage{++seq, net::Command::kQuit}));
  res.elapsed_s = since();
  res.stats_dropped = link->counters().dropped;
  return res;
}

std::string SummaryJson(const PlaybackResult& r, bool with_frames) {
  nlohmann::json j;
  std::vector<double> wall, slow, lat, sync;
  uint64_t answered = 0, points = 0, violations = 0, dropped = 0;
  for (const FrameRecord& f : r.frames) {
    if (!f.answered) continue;
    ++answered;
    wall.push_back(f.stats.wall_ms);
    slow.push_back(f.stats.slowest_tile_ms);
    sync.push_back(f.stats.wall_ms - f.stats.slowest_tile_ms);
    lat.push_back(f.latency_ms);
    points += f.stats.points_drawn;
    violations = std::max(violations, f.stats.coherence_violations);
    dropped = std::max(dropped, f.stats.dropped_messages);
  }
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0.0 : s / double(v.size());
  };
  j["views_sent"] = r.frames.size();
  j["frames_answered"] = answered;
  j["resends"] = r.resends;
  j["elapsed_s"] = r.elapsed_s;
  j["frames_per_s"] = r.elapsed_s > 0 ? double(answered) / r.elapsed_s : 0.0;
  j["wall_ms"] = {
      {"mean", mean(wall)}, {"p50", Percentile(wall, 0.5)}, {"p95", Percentile(wall, 0.95)}};
  j["slowest_tile_ms"] = {
      {"mean", mean(slow)}, {"p50", Percentile(slow, 0.5)}, {"p95", Percentile(slow, 0.95)}};
  j["sync_overhead_ms"] = {
      {"mean", mean(sync)}, {"p50", Percentile(sync, 0.5)}, {"p95", Percentile(sync, 0.95)}};
  j["sync_overhead_fraction"] = mean(wall) > 0 ? (mean(wall) - mean(slow)) / mean(wall) : 0.0;
  j["latency_ms"] = {
      {"mean", mean(lat)}, {"p50", Percentile(lat, 0.5)}, {"p95", Percentile(lat, 0.95)}};
  j["points_drawn_mean"] = answered ? double(points) / double(answered) : 0.0;
  j["coherence_violations"] = violations;
  j["server_dropped_messages"] = dropped;
  j["stats_dropped"] = r.stats_dropped;
  // Whole-wall accuracy (pw-server --accuracy): means over the frames that measured it.
  double acc[3] = {0, 0, 0};
  uint64_t acc_n = 0;
  for (const FrameRecord& f : r.frames)
    if (f.answered && f.stats.accuracy.measured()) {
      acc[0] += f.stats.accuracy.all;
      acc[1] += f.stats.accuracy.foreground;
      acc[2] += f.stats.accuracy.surface;
      ++acc_n;
    }
  if (acc_n)
    j["accuracy"] = {{"frames", acc_n},
                     {"mean", double(acc[0]) / double(acc_n)},
                     {"mean_foreground", acc[1] / double(acc_n)},
                     {"mean_surface", acc[2] / double(acc_n)}};
  // Sea of Images walls (pw-server --wall --soi): the cut's quality ratio over the frames, and
  // the cache figures of the last answered frame (fetches and mismatched tiles count from the
  // start).
  double ratio_sum = 0;
  uint64_t soi_n = 0;
  const net::SoiStats* last_soi = nullptr;
  for (const FrameRecord& f : r.frames)
    if (f.answered && f.stats.soi.measured()) {
      ratio_sum += f.stats.soi.quality_ratio;
      ++soi_n;
      last_soi = &f.stats.soi;
    }
  if (soi_n)
    j["soi"] = {{"frames", soi_n},
                {"mean_quality_ratio", ratio_sum / double(soi_n)},
                {"fetched", last_soi->fetched},
                {"cache_bytes", last_soi->cache_bytes},
                {"source_mismatches", last_soi->source_mismatches}};
  auto soi_json = [](const net::SoiStats& s) {
    return nlohmann::json{{"quality_ratio", s.quality_ratio},
                          {"cut_nodes", s.cut_nodes},
                          {"cache_bytes", s.cache_bytes},
                          {"fetched", s.fetched},
                          {"source_mismatches", s.source_mismatches}};
  };
  auto accuracy_json = [](const net::AccuracyStats& a) {
    return nlohmann::json{{"all", a.all}, {"foreground", a.foreground}, {"surface", a.surface}};
  };
  if (with_frames) {
    j["frames"] = nlohmann::json::array();
    for (const FrameRecord& f : r.frames) {
      nlohmann::json fj{{"seq", f.seq}, {"send_s", f.send_s}, {"answered", f.answered}};
      if (f.answered) {
        fj["frame"] = f.stats.frame;
        fj["wall_ms"] = f.stats.wall_ms;
        fj["slowest_tile_ms"] = f.stats.slowest_tile_ms;
        fj["slowest_rank"] = f.stats.slowest_rank;
        fj["latency_ms"] = f.latency_ms;
        fj["points_drawn"] = f.stats.points_drawn;
        fj["coherence_violations"] = f.stats.coherence_violations;
        if (f.stats.accuracy.measured()) fj["accuracy"] = accuracy_json(f.stats.accuracy);
        if (f.stats.soi.measured()) fj["soi"] = soi_json(f.stats.soi);
        nlohmann::json tiles = nlohmann::json::array();
        for (const auto& t : f.stats.tiles) {
          nlohmann::json tj{{"rank", t.rank},         {"ok", t.ok == 1},
                            {"view_seq", t.view_seq}, {"render_ms", t.render_ms},
                            {"wait_ms", t.wait_ms},   {"points_drawn", t.points_drawn}};
          if (t.accuracy.measured()) {
            tj["accuracy"] = accuracy_json(t.accuracy);
            tj["foreground_pixels"] = t.foreground_pixels;
          }
          tiles.push_back(tj);
        }
        fj["tiles"] = tiles;
      }
      j["frames"].push_back(fj);
    }
  }
  return j.dump(2);
}

std::string FramesCsv(const PlaybackResult& r) {
  std::string s =
      "seq,send_s,answered,frame,wall_ms,slowest_tile_ms,slowest_rank,latency_ms,points_drawn,"
      "coherence_violations,dropped_messages,accuracy,accuracy_foreground,accuracy_surface,"
      "soi_quality_ratio,soi_cut_nodes,soi_cache_bytes,soi_fetched,soi_source_mismatches\n";
  for (const FrameRecord& f : r.frames) {
    s += std::to_string(f.seq) + "," + core::FormatNumber(f.send_s) + "," +
         (f.answered ? "1" : "0") + ",";
    if (f.answered)
      s += std::to_string(f.stats.frame) + "," + core::FormatNumber(f.stats.wall_ms) + "," +
           core::FormatNumber(f.stats.slowest_tile_ms) + "," +
           std::to_string(f.stats.slowest_rank) + "," + core::FormatNumber(f.latency_ms) + "," +
           std::to_string(f.stats.points_drawn) + "," +
           std::to_string(f.stats.coherence_violations) + "," +
           std::to_string(f.stats.dropped_messages) + "," +
           (f.stats.accuracy.measured() ? core::FormatNumber(f.stats.accuracy.all) + "," +
                                              core::FormatNumber(f.stats.accuracy.foreground) +
                                              "," + core::FormatNumber(f.stats.accuracy.surface)
                                        : std::string(",,")) +
           "," +
           (f.stats.soi.measured() ? core::FormatNumber(f.stats.soi.quality_ratio) + "," +
                                         std::to_string(f.stats.soi.cut_nodes) + "," +
                                         std::to_string(f.stats.soi.cache_bytes) + "," +
                                         std::to_string(f.stats.soi.fetched) + "," +
                                         std::to_string(f.stats.soi.source_mismatches)
                                   : std::string(",,,,"));
    else
      s += ",,,,,,,,,,,,,,,";
    s += "\n";
  }
  return s;
}

}  // namespace pw::client
