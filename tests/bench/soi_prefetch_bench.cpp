// Sea of Images prefetch benchmark (paper 002, like its Table 3; tests/bench/soi_prefetch_bench.sh
// writes docs/benchmarks-soi-prefetch.md). One SOI file, walked along a straight or serpentine
// path through its viewpoints' box at each speed at a fixed frame rate, twice in the same run:
//  - cut: the cut cache (common/soi/cut_cache.h);
//  - lru: the on-demand LRU of the three nearest images without a tree (common/soi/lru_baseline.h);
// both with a capacity of a fraction of the decoded data, reading and decoding through a SoiReader
// of their own at the same disk-like rate.
// Clocks: `simulated` (default) drives the cache or the baseline as one worker in simulated time,
// each step (a cut cache update with at most one fetch, or one on-demand load) costing its thread
// CPU time plus its bytes at the disk rate, frames ticking every 1/fps; `real` runs the cut
// cache's thread (or the baseline's loader thread) with SoiReader's throttle while this thread
// sleeps to the frame clock, so the machine's load shares the time.
// Frame f: at t_f the eye moves to p(t_f) (observer or request); at t_f + 1/fps, the time a
// renderer would take to draw it, the frame is judged from what is resident then: quality ratio
// (mean distance to its 3 images over the mean distance to the 3 nearest of all), whether the
// cut had a triangle around the eye, whether the 3 nearest images were all resident.
// Prints one JSON object per (method, speed) on stdout.
//
// Usage: soi_prefetch_bench SOI [--speeds 0.25,0.5,1.0] [--fps 30] [--read-mbps 4]
//        [--capacity-fraction 0.1] [--sigma 0.25] [--lookahead 0.5] [--rate-hz 20]
//        [--margin 0.15] [--rows 3] [--methods cut,lru] [--clock simulated|real]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "soi/cut_cache.h"
#include "soi/delaunay.h"
#include "soi/lru_baseline.h"

using namespace pw;
using namespace pw::soi;

namespace {

struct Args {
  std::string soi;
  std::vector<double> speeds{0.25, 0.5, 1.0};
  std::vector<std::string> methods{"cut", "lru"};
  double fps = 30, read_mbps = 4, capacity_fraction = 0.1, sigma = 0.25, lookahead = 0.5;
  double rate_hz = 20, margin = 0.15;
  int rows = 3;
  bool real_clock = false;
};

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  size_t a = 0;
  while (a <= s.size()) {
    const size_t b = std::min(s.find(',', a), s.size());
    if (b > a) out.push_back(s.substr(a, b - a));
    a = b + 1;
  }
  return out;
}

// The walk: a serpentine of `rows` straight legs along x through the viewpoints' box shrunk by
// `margin`, joined by legs along y; p(s) at arc length s.
struct Walk {
  std::vector<core::Vec3d> corner;
  std::vector<double> at;  // arc length at each corner
  double length() const { return at.back(); }
  // Position and unit direction of motion at arc length s.
  std::pair<core::Vec3d, core::Vec3d> Sample(double s) const {
    s = std::clamp(s, 0.0, length());
    size_t i = 0;
    while (i + 2 < corner.size() && at[i + 1] < s) ++i;
    const core::Vec3d d = corner[i + 1] - corner[i];
    const double len = core::Norm(d);
    const double u = len > 0 ? (s - at[i]) / len : 0;
    return {corner[i] + d * u, len > 0 ? d * (1 / len) : core::Vec3d{1, 0, 0}};
  }
};

Walk MakeWalk(const SoiIndex& index, double margin, int rows) {
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300, z = 0;
  int leaves = 0;
  for (const auto& n : index.nodes)
    if (n.tree.leaf()) {
      x0 = std::min(x0, n.pose.position.x);
      x1 = std::max(x1, n.pose.position.x);
      y0 = std::min(y0, n.pose.position.y);
      y1 = std::max(y1, n.pose.position.y);
      z += n.pose.position.z;
      ++leaves;
    }
  z /= std::max(1, leaves);
  x0 += margin, x1 -= margin, y0 += margin, y1 -= margin;
  Walk w;
  for (int r = 0; r < rows; ++r) {
    const double y = rows > 1 ? y0 + (y1 - y0) * r / (rows - 1) : 0.5 * (y0 + y1);
    const bool forward = r % 2 == 0;
    w.corner.push_back({forward ? x0 : x1, y, z});
    w.corner.push_back({forward ? x1 : x0, y, z});
  }
  w.at.push_back(0);
  for (size_t i = 1; i < w.corner.size(); ++i)
    w.at.push_back(w.at.back() + core::Norm(w.corner[i] - w.corner[i - 1]));
  return w;
}

double ThreadCpu() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / double(v.size());
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5))];
}

// The owners of the 3 leaves nearest (x, y).
std::vector<int> Nearest3(const SoiReader& r, const std::vector<int>& leaves, double x, double y) {
  std::vector<std::pair<double, int>> d;
  for (int l : leaves) {
    const auto& p = r.index().nodes[size_t(l)].pose.position;
    d.push_back({std::hypot(p.x - x, p.y - y), l});
  }
  const size_t k = std::min<size_t>(3, d.size());
  std::partial_sort(d.begin(), d.begin() + long(k), d.end());
  std::vector<int> out;
  for (size_t i = 0; i < k; ++i) out.push_back(r.Owner(d[i].second));
  return out;
}

int Die(const std::string& msg) {
  std::fprintf(stderr, "soi_prefetch_bench: %s\n", msg.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "soi_prefetch_bench: %s needs a value\n", k.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (k == "--speeds") {
      a.speeds.clear();
      for (const auto& s : Split(next())) a.speeds.push_back(std::atof(s.c_str()));
    } else if (k == "--methods") {
      a.methods = Split(next());
    } else if (k == "--fps") {
      a.fps = std::atof(next().c_str());
    } else if (k == "--read-mbps") {
      a.read_mbps = std::atof(next().c_str());
    } else if (k == "--capacity-fraction") {
      a.capacity_fraction = std::atof(next().c_str());
    } else if (k == "--sigma") {
      a.sigma = std::atof(next().c_str());
    } else if (k == "--lookahead") {
      a.lookahead = std::atof(next().c_str());
    } else if (k == "--rate-hz") {
      a.rate_hz = std::atof(next().c_str());
    } else if (k == "--margin") {
      a.margin = std::atof(next().c_str());
    } else if (k == "--clock") {
      const std::string c = next();
      if (c != "real" && c != "simulated") return Die("--clock: real or simulated");
      a.real_clock = c == "real";
    } else if (k == "--rows") {
      a.rows = std::atoi(next().c_str());
    } else if (k.size() > 1 && k[0] == '-') {
      return Die(k + ": unknown option");
    } else {
      a.soi = k;
    }
  }
  if (a.soi.empty()) return Die("usage: soi_prefetch_bench SOI [options] (see the source)");
  if (a.fps <= 0 || a.rows < 1) return Die("--fps and --rows must be positive");

  for (double speed : a.speeds)
    for (const std::string& method : a.methods) {
      if (method != "cut" && method != "lru") return Die(method + ": unknown method");
      auto reader = SoiReader::Open(a.soi);
      if (!reader) return Die(reader.error().message);
      SoiReader& r = **reader;
      const SoiIndex& index = r.index();
      const auto& cam = index.header.camera;
      const uint64_t image = uint64_t(cam.width) * uint64_t(cam.height) * 3;
      uint64_t coded = 0, coded_bytes = 0;
      std::vector<int> leaves;
      for (size_t i = 0; i < index.nodes.size(); ++i) {
        if (index.nodes[i].tree.kind != FrameKind::kReference) {
          ++coded;
          coded_bytes += index.nodes[i].size;
        }
        if (index.nodes[i].tree.leaf()) leaves.push_back(int(i));
      }
      const uint64_t capacity = uint64_t(a.capacity_fraction * double(coded * image));
      const Walk walk = MakeWalk(index, a.margin, a.rows);
      const double duration = walk.length() / speed;
      const size_t frames = size_t(std::floor(duration * a.fps)) + 1;
      std::unique_ptr<CutCache> cut;
      std::unique_ptr<LruBaseline> lru;
      const auto [p0, d0] = walk.Sample(0);
      const auto fill0 = std::chrono::steady_clock::now();
      if (method == "cut") {
        CutCacheOptions co;
        co.capacity_bytes = capacity;
        co.sigma = a.sigma;
        co.lookahead = a.lookahead;
        co.rate_hz = a.rate_hz;
        if (!a.real_clock) co.max_fetches_per_update = 1;  // a step is one fetch
        auto c = CutCache::Create(r, co);
        if (!c) return Die(c.error().message);
        cut = std::move(c).value();
        cut->SetObserver({p0, {}, d0});
        if (auto s = cut->Fill(); !s) return Die(s.error().message);
      } else {
        LruOptions lo;
        lo.capacity_bytes = capacity;
        auto l = LruBaseline::Create(r, lo);
        if (!l) return Die(l.error().message);
        lru = std::move(l).value();
        lru->Request(p0.x, p0.y);
        if (auto s = lru->Load(); !s) return Die(s.error().message);
      }
      const double fill_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - fill0).count();
      const uint64_t bytes0 = r.frame_bytes_read();

      // A frame judged from a snapshot: the cut's entries (cut) or the resident owners (lru).
      std::vector<double> ratio;
      size_t no_triangle = 0, not_nearest = 0, late = 0;
      auto judge = [&](const core::Vec3d& eye, const std::vector<int>& owners,
                       const std::vector<CutEntry>* entries) {
        const std::vector<int> want = Nearest3(r, leaves, eye.x, eye.y);
        bool all = true;
        for (int w : want) all &= std::find(owners.begin(), owners.end(), w) != owners.end();
        not_nearest += !all;
        std::vector<double> d;
        for (int o : owners) {
          const auto& p = index.nodes[size_t(o)].pose.position;
          d.push_back(std::hypot(p.x - eye.x, p.y - eye.y));
        }
        std::sort(d.begin(), d.end());
        double used = 0, best = 0;
        const size_t k = std::min<size_t>(3, d.size());
        for (size_t i = 0; i < k; ++i) used += d[i];
        for (int w : want) {
          const auto& p = index.nodes[size_t(w)].pose.position;
          best += std::hypot(p.x - eye.x, p.y - eye.y);
        }
        ratio.push_back(k == 0     ? 1e9
                        : best > 0 ? (used / double(k)) / (best / double(want.size()))
                                   : 1.0);
        if (entries) {
          Delaunay dt;
          for (size_t i = 0; i < entries->size(); ++i)
            dt.Insert((*entries)[i].pose.position.x, (*entries)[i].pose.position.y, int(i));
          const Location loc = dt.Locate(eye.x, eye.y);
          no_triangle += loc.count < 3 || loc.clamped;
        } else {
          no_triangle += owners.size() < 3;
        }
      };
      struct Snapshot {
        std::vector<int> owners;
        std::vector<CutEntry> entries;
      };
      auto snapshot = [&]() {
        Snapshot sn;
        if (cut) {
          sn.entries = cut->Cut();
          for (const auto& e : sn.entries) sn.owners.push_back(r.Owner(e.node));
        } else {
          sn.owners = lru->Resident();
        }
        return sn;
      };
      auto judge_snapshot = [&](const core::Vec3d& eye, const Snapshot& sn) {
        judge(eye, sn.owners, cut ? &sn.entries : nullptr);
        if (lru) (void)lru->Use(eye.x, eye.y);  // the images the frame uses count as used
      };
      auto set_eye = [&](size_t f, core::Vec3d& eye) {
        const auto [p, dir] = walk.Sample(speed * double(f) / a.fps);
        eye = p;
        if (cut) cut->SetObserver({p, dir * speed, dir});
        if (lru) lru->Request(p.x, p.y);
      };

      double wall = 0, busy = 0;
      core::Vec3d eye = p0;
      if (a.real_clock) {
        r.SetReadBytesPerSecond(uint64_t(a.read_mbps * 1e6));
        if (cut) cut->Start();
        if (lru) lru->Start();
        const auto clock0 = std::chrono::steady_clock::now();
        auto due = [&](size_t f) {
          return clock0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(double(f) / a.fps));
        };
        for (size_t f = 0; f <= frames; ++f) {
          if (std::chrono::steady_clock::now() > due(f) + std::chrono::milliseconds(5))
            ++late;
          else
            std::this_thread::sleep_until(due(f));
          // Frame f - 1 (eye `eye`) from what is resident at the end of its period.
          if (f > 0) judge_snapshot(eye, snapshot());
          if (f == frames) break;
          set_eye(f, eye);
        }
        wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - clock0).count();
        if (cut) cut->Stop();
        if (lru) lru->Stop();
        const core::Status thread = cut ? cut->ThreadStatus() : lru->ThreadStatus();
        if (!thread) return Die(thread.error().message);
      } else {
        // Simulated clock: one worker (the cache thread) whose every step costs its thread CPU
        // time plus its bytes at the disk rate; frames tick at 1/fps. A step that ends after a
        // tick is not seen by the frame judged at that tick.
        const double rate = a.read_mbps * 1e6;
        double t = 0;
        const auto clock0 = std::chrono::steady_clock::now();
        for (size_t f = 0; f <= frames; ++f) {
          const double tick = double(f) / a.fps;
          std::optional<Snapshot> before;
          while (t < tick) {
            Snapshot sn = snapshot();
            const double cpu0 = ThreadCpu();
            const uint64_t b0 = r.frame_bytes_read();
            bool worked = false;
            if (cut) {
              const uint64_t n0 = cut->Stats().fetched;
              if (auto st = cut->Update(); !st) return Die(st.error().message);
              worked = cut->Stats().fetched != n0;
            } else {
              auto st = lru->LoadNext();
              if (!st) return Die(st.error().message);
              worked = *st;
            }
            const double cost = ThreadCpu() - cpu0 + double(r.frame_bytes_read() - b0) / rate;
            busy += worked ? cost : 0;
            if (worked) {
              if (t + cost > tick) before = std::move(sn);
              t += cost;
            } else if (cut) {
              t = std::max(t + cost, std::floor(t * a.rate_hz + 1) / a.rate_hz);
            } else {
              t = tick;  // idle until the next request
            }
          }
          if (f > 0) judge_snapshot(eye, before ? *before : snapshot());
          if (f == frames) break;
          set_eye(f, eye);
        }
        wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - clock0).count();
      }
      nlohmann::json j{{"method", method},
                       {"speed", speed},
                       {"resolution", cam.width},
                       {"nodes", index.nodes.size()},
                       {"leaves", leaves.size()},
                       {"coded_frames", coded},
                       {"coded_bytes", coded_bytes},
                       {"decoded_bytes", coded * image},
                       {"capacity_bytes", capacity},
                       {"capacity_images", capacity / image},
                       {"read_mbps", a.read_mbps},
                       {"fps", a.fps},
                       {"walk_m", walk.length()},
                       {"frames", ratio.size()},
                       {"late_frames", late},
                       {"fill_s", fill_s},
                       {"wall_s", wall},
                       {"clock", a.real_clock ? "real" : "simulated"},
                       {"busy_s", busy},
                       {"mean_ratio", Mean(ratio)},
                       {"p95_ratio", Quantile(ratio, 0.95)},
                       {"max_ratio", Quantile(ratio, 1.0)},
                       {"frames_without_triangle", no_triangle},
                       {"frames_missing_nearest", not_nearest},
                       {"bytes_read", r.frame_bytes_read() - bytes0}};
      if (cut) {
        const CutStats st = cut->Stats();
        j["fetched"] = st.fetched;
        j["evicted"] = st.evicted;
        j["updates"] = st.updates;
        j["sigma"] = a.sigma;
        j["lookahead"] = a.lookahead;
        j["rate_hz"] = a.rate_hz;
      } else {
        const LruStats st = lru->Stats();
        j["fetched"] = st.loads + st.reference_loads;
        j["reference_loads"] = st.reference_loads;
        j["evicted"] = st.evicted;
      }
      std::printf("%s\n", j.dump().c_str());
      std::fflush(stdout);
      std::fprintf(stderr, "soi_prefetch_bench: %s %dpx %.2f m/s: mean ratio %.3f, %zu frames\n",
                   method.c_str(), cam.width, speed, Mean(ratio), ratio.size());
    }
  return 0;
}
