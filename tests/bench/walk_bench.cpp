// Prefix reads and prefetching on a walk through a model (docs/benchmarks-walk.md): the frame
// renderer (cpu backend) walking through the model at 1.5 m/s, 30 frames per second.
//  (a) Bytes read against the level of detail: the same walk at LOD 1, 1/2, 1/4, 1/8 (every
//      visible node waited for, so each run reads exactly what its frames draw) and with
//      adaptive LOD on a walk that stops and starts, once on the version 3 model (prefix reads)
//      and once on a version 2 view of the same files (whole-node reads).
//  (b) Prefetching: the cache at a fraction of the model (default 5%), node reads held to a
//      disk-like speed (the cache's read_bytes_per_second, default 200 MB/s), frames in real
//      time (each frame starts at its time; a node not yet loaded is skipped): the fraction of
//      frames that miss a visible node and the p99 frame time against the median, with and
//      without the prefetch thread, with and without prefix reads.
// Without --model it builds its own model (a floor of rooms, --points points) in --work.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/crc32c.h"
#include "octree/builder.h"
#include "octree/format.h"
#include "octree/input.h"
#include "octree/model.h"
#include "octree/store.h"
#include "viewer/frame_renderer.h"

namespace {

using namespace pw;
namespace fs = std::filesystem;

struct Options {
  std::string model, work = "/tmp/pw-bench-walk", json, only;
  uint64_t points = 4'000'000;  // own model
  int frames = 300, lod_frames = 120, warmup = 15;
  int width = 1024, height = 768;
  uint64_t budget = 1'000'000;
  double read_mbps = 200, cache_fraction = 0.05, speed = 1.5;
};

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5))];
}

// A floor of nx x ny rooms of 5 x 4 m, 3 m high, each wall with a door, a box per room.
io::PointChunk Rooms(uint64_t points, int nx, int ny) {
  io::PointChunk c;
  c.attributes = io::kColor;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  struct Quad {
    core::Vec3d o, a, b;
    double area;
  };
  std::vector<Quad> q;
  auto quad = [&](core::Vec3d o, core::Vec3d a, core::Vec3d b) {
    q.push_back({o, a, b, core::Norm(core::Cross(a, b))});
  };
  const double W = 5, D = 4, H = 3;
  quad({0, 0, 0}, {nx * W, 0, 0}, {0, ny * D, 0});
  for (int i = 0; i <= nx; ++i)
    for (int j = 0; j < ny; ++j) {
      const double x = i * W, y = j * D;
      quad({x, y, 0}, {0, 1.5, 0}, {0, 0, H});
      quad({x, y + 2.5, 0}, {0, 1.5, 0}, {0, 0, H});
      quad({x, y + 1.5, 2.1}, {0, 1, 0}, {0, 0, H - 2.1});
    }
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double x = i * W, y = j * D;
      quad({x, y, 0}, {2, 0, 0}, {0, 0, H});
      quad({x + 3, y, 0}, {2, 0, 0}, {0, 0, H});
      quad({x + 2, y, 2.1}, {1, 0, 0}, {0, 0, H - 2.1});
    }
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j) {
      const core::Vec3d b{i * W + 1.0 + (i + j) % 3, j * D + 1.0, 0};
      quad(b + core::Vec3d{0, 0, 1}, {1.2, 0, 0}, {0, 0.8, 0});
      quad(b, {1.2, 0, 0}, {0, 0, 1});
      quad(b, {0, 0.8, 0}, {0, 0, 1});
    }
  double total = 0;
  for (const Quad& s : q) total += s.area;
  for (const Quad& s : q) {
    const uint64_t n = uint64_t(double(points) * s.area / total);
    for (uint64_t k = 0; k < n; ++k) {
      const core::Vec3d p = s.o + s.a * u(rng) + s.b * u(rng);
      const int room = int(std::min(p.x / W, nx - 1.0)) + nx * int(std::min(p.y / D, ny - 1.0));
      c.position.push_back(p);
      c.color.push_back({uint16_t(9000 * (room % 7)), uint16_t(20000 + 4000 * (room % 9)),
                         uint16_t(60000 - 5000 * (room % 11))});
    }
  }
  return c;
}

// A version 2 view of a version 3 model: its pack files linked, its hierarchy written without
// block checksums (whole-node reads, as before prefix reads).
core::Status MakeVersionTwoView(const std::string& v3, const std::string& v2) {
  fs::remove_all(v2);
  fs::create_directories(v2);
  PW_TRY_ASSIGN(std::string text, octree::ReadWholeFile(v3 + "/model.json"));
  PW_TRY_ASSIGN(octree::Metadata m, octree::ParseMetadata(text, v3 + "/model.json"));
  PW_TRY_ASSIGN(std::string hb, octree::ReadWholeFile(v3 + "/" + m.hierarchy_file));
  PW_TRY_ASSIGN(auto nodes, octree::ParseHierarchy(reinterpret_cast<const uint8_t*>(hb.data()),
                                                   hb.size(), v3 + "/" + m.hierarchy_file));
  for (const auto& p : m.packs)
    fs::create_symlink(fs::absolute(v3 + "/" + octree::PackName(p.index)),
                       v2 + "/" + octree::PackName(p.index));
  std::vector<uint8_t> h = octree::EncodeHierarchy(nodes, m.generation, 2);
  PW_TRY(octree::WriteFileDurable(v2 + "/" + m.hierarchy_file, h.data(), h.size()));
  m.version = 2;
  m.hierarchy_bytes = h.size();
  m.hierarchy_crc = core::Crc32c(h.data(), h.size());
  const std::string out = octree::EncodeMetadata(m);
  return octree::WriteFileDurable(v2 + "/model.json", out.data(), out.size());
}

// The walk: along the model's longer horizontal axis at eye height (1.6 m above the lowest
// point), halfway across, looking ahead with the gaze swinging +-30 degrees; `stops` makes
// the walker stand still for 1 s of every 3 (adaptive LOD rises while standing).
struct Walk {
  core::Box3d b;
  double speed = 1.5;
  bool stops = false;
  double Distance(double t) const {
    if (!stops) return speed * t;
    const double cycles = std::floor(t / 3), r = t - 3 * cycles;
    return speed * (2 * cycles + std::min(r, 2.0));
  }
  core::View At(double t, double aspect) const {
    const bool along_x = b.max.x - b.min.x >= b.max.y - b.min.y;
    const double len = along_x ? b.max.x - b.min.x : b.max.y - b.min.y;
    const double margin = std::min(2.0, 0.1 * len), run = std::max(len - 2 * margin, 1e-3);
    double d = std::fmod(Distance(t), 2 * run);
    const bool back = d > run;
    if (back) d = 2 * run - d;
    const double a = (along_x ? b.min.x : b.min.y) + margin + d;
    const double c = along_x ? 0.5 * (b.min.y + b.max.y) : 0.5 * (b.min.x + b.max.x);
    core::View v;
    v.position = along_x ? core::Vec3d{a, c, b.min.z + 1.6} : core::Vec3d{c, a, b.min.z + 1.6};
    const double yaw = 0.5236 * std::sin(0.4 * t);
    core::Vec3d fwd =
        along_x ? core::Vec3d{back ? -1.0 : 1.0, 0, 0} : core::Vec3d{0, back ? -1.0 : 1.0, 0};
    fwd = {fwd.x * std::cos(yaw) - fwd.y * std::sin(yaw),
           fwd.x * std::sin(yaw) + fwd.y * std::cos(yaw), -0.05};
    v.orientation = core::LookRotation(fwd, {0, 0, 1});
    v.fov_y = 1.0;
    v.aspect = aspect;
    v.near_plane = 0.05;
    v.far_plane = 200;
    return v;
  }
};

uint64_t PackBytes(const std::string& dir) {
  uint64_t n = 0;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().rfind("data-", 0) == 0) n += fs::file_size(e.path());
  return n;
}

struct RunResult {
  std::vector<double> ms;
  uint64_t disk_bytes = 0, points = 0;
  int frames_missing = 0, frames_partial = 0;
  uint64_t node_misses = 0;
};

core::Result<RunResult> RunWalk(const std::string& model, viewer::RenderSettings s,
                                const Walk& walk, int frames, int warmup, bool real_time,
                                const char* label) {
  PW_TRY_ASSIGN(auto r, viewer::CreateFrameRenderer(model, s));
  RunResult out;
  const double dt = 1.0 / 30;
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < frames; ++k) {
    const double t = k * dt;
    if (real_time)
      std::this_thread::sleep_until(start + std::chrono::microseconds(int64_t(t * 1e6)));
    const core::View v = walk.At(t, double(s.width) / s.height);
    r->SetTime(t);
    PW_TRY_ASSIGN(viewer::FrameStats f, r->Render(v, v.frustum()));
    out.disk_bytes += f.disk_bytes_read;
    if (k < warmup) continue;
    out.ms.push_back(f.frame_ms);
    out.points += f.points_drawn;
    out.frames_missing += f.nodes_missing > 0;
    out.frames_partial += f.nodes_partial > 0;
    out.node_misses += f.nodes_missing;
    if ((k + 1) % 30 == 0 || k + 1 == frames)
      std::fprintf(stderr, "\rwalk_bench: %s, frame %d/%d   ", label, k + 1, frames);
  }
  std::fprintf(stderr, "\n");
  return out;
}

int Report(const core::Error& e) {
  std::fprintf(stderr, "walk_bench: %s\n", e.message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    auto next = [&](const char* what) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "walk_bench: %s needs a value\n", what);
        std::exit(2);
      }
      return argv[++i];
    };
    const std::string a = argv[i];
    if (a == "--model")
      o.model = next("--model");
    else if (a == "--work")
      o.work = next("--work");
    else if (a == "--json")
      o.json = next("--json");
    else if (a == "--points")
      o.points = std::strtoull(next("--points"), nullptr, 10);
    else if (a == "--frames")
      o.frames = std::atoi(next("--frames"));
    else if (a == "--lod-frames")
      o.lod_frames = std::atoi(next("--lod-frames"));
    else if (a == "--width")
      o.width = std::atoi(next("--width"));
    else if (a == "--height")
      o.height = std::atoi(next("--height"));
    else if (a == "--budget")
      o.budget = std::strtoull(next("--budget"), nullptr, 10);
    else if (a == "--read-mbps")
      o.read_mbps = std::atof(next("--read-mbps"));
    else if (a == "--cache-fraction")
      o.cache_fraction = std::atof(next("--cache-fraction"));
    else if (a == "--only")
      o.only = next("--only");
    else if (a == "--help" || a == "-h") {
      std::printf(
          "walk_bench: prefix reads and prefetching on a walk (docs/benchmarks-walk.md)\n"
          "  --model DIR          a version 3 model (default: build a floor of rooms in --work)\n"
          "  --work DIR           scratch directory (default /tmp/pw-bench-walk)\n"
          "  --points N           points of the model built without --model (4000000)\n"
          "  --frames N           frames of the prefetch walks (300, 10 s at 30 fps)\n"
          "  --lod-frames N       frames of the bytes-against-LOD walks (120)\n"
          "  --width W --height H framebuffer (1024 x 768)\n"
          "  --budget N           PLP point budget (1000000)\n"
          "  --read-mbps R        emulated disk speed of the prefetch walks, MB/s (200)\n"
          "  --cache-fraction F   cache size of the prefetch walks, fraction of the model (0.05)\n"
          "  --only lod|prefetch  run only part (a) or part (b)\n"
          "  --json FILE          also write the results as JSON\n");
      return 0;
    } else {
      std::fprintf(stderr, "walk_bench: unknown option %s (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (o.frames <= o.warmup || o.lod_frames < 2 || o.width < 1 || o.height < 1 ||
      !(o.read_mbps > 0) || !(o.cache_fraction > 0) ||
      (!o.only.empty() && o.only != "lod" && o.only != "prefetch")) {
    std::fprintf(stderr, "walk_bench: bad option values (see --help)\n");
    return 2;
  }
  fs::create_directories(o.work);
  std::string v3 = o.model;
  if (v3.empty()) {
    v3 = o.work + "/rooms-model";
    if (!fs::exists(v3 + "/model.json")) {
      std::fprintf(stderr, "walk_bench: building a floor of rooms, %llu points, in %s\n",
                   (unsigned long long)o.points, v3.c_str());
      octree::BuildOptions b;
      b.capacity = 4000;
      b.overwrite = true;
      auto built = octree::BuildModel({octree::ChunkInput("rooms", Rooms(o.points, 10, 4))}, v3, b);
      if (!built.ok()) return Report(built.error());
    }
  }
  core::Box3d bounds;
  uint64_t total_points = 0;
  {
    auto m = octree::Model::Open(v3);
    if (!m.ok()) return Report(m.error());
    if (m->metadata().version < 3)
      return Report(
          core::Error{v3 + ": a version " + std::to_string(m->metadata().version) +
                      " model has no block checksums (run pw-prep oct-rebalance on a copy)"});
    bounds = m->metadata().bounds;
    total_points = m->metadata().total_points;
  }
  const std::string v2 = o.work + "/v2-view";
  if (auto st = MakeVersionTwoView(v3, v2); !st.ok()) return Report(st.error());
  const uint64_t model_bytes = PackBytes(v3);
  char host[256] = "?";
  if (FILE* f = std::fopen("/proc/sys/kernel/hostname", "r")) {
    if (std::fgets(host, sizeof host, f)) host[std::strcspn(host, "\n")] = 0;
    std::fclose(f);
  }
  // The model by its directory's name (the benchmark's page names no machine paths).
  const std::string model_name = o.model.empty()
                                     ? std::string("own floor of rooms (10 x 4 rooms)")
                                     : fs::path(v3).lexically_normal().filename().string();
  std::printf(
      "model: %s, version 3, %llu points, %.1f MiB of node data; cpu backend, %dx%d, PLP budget "
      "%llu\n",
      model_name.c_str(), (unsigned long long)total_points, double(model_bytes) / 1048576.0,
      o.width, o.height, (unsigned long long)o.budget);
  nlohmann::json j = {{"model", model_name}, {"points", total_points}, {"model_bytes", model_bytes},
                      {"width", o.width},    {"height", o.height},     {"budget", o.budget}};

  viewer::RenderSettings base;
  base.backend = "cpu";
  base.width = o.width;
  base.height = o.height;
  base.visibility = "plp";
  base.point_budget = o.budget;
  base.look_ahead_frames = 0;
  base.prefetch_threads = 0;
  base.complete = true;
  base.cache_bytes = std::max<uint64_t>(64ull << 20, model_bytes / 4);
  if (o.only != "prefetch") {  // (a) Bytes read against LOD.
    std::printf(
        "\n(a) bytes read on a %d-frame walk (%.1f m), every visible node waited for, cache "
        "%.0f MiB\n",
        o.lod_frames, o.speed * o.lod_frames / 30.0, double(base.cache_bytes) / 1048576.0);
    std::printf(
        "| LOD | points drawn per frame (median) | MiB read, whole nodes (v2) | MiB read, "
        "prefix reads (v3) | prefix / whole |\n|---|---|---|---|---|\n");
    nlohmann::json lod_rows = nlohmann::json::array();
    struct LodCase {
      const char* name;
      double lod;
      bool adaptive, stops;
    };
    for (const LodCase& c :
         {LodCase{"1", 1, false, false}, LodCase{"1/2", 0.5, false, false},
          LodCase{"1/4", 0.25, false, false}, LodCase{"1/8", 0.125, false, false},
          LodCase{"adaptive, walk with stops", 1, true, true}}) {
      viewer::RenderSettings s = base;
      s.lod = c.lod;
      s.adaptive_lod = c.adaptive;
      s.reference_speed = 0.5;  // adaptive: LOD 1/2 at 0.5 m/s, 1/4 at 1.5 m/s
      Walk w{bounds, o.speed, c.stops};
      double mib[2] = {0, 0};
      double pts = 0;
      for (int prefix = 0; prefix < 2; ++prefix) {
        auto r =
            RunWalk(prefix ? v3 : v2, s, w, o.lod_frames, 0, false,
                    (std::string("LOD ") + c.name + (prefix ? ", prefix" : ", whole")).c_str());
        if (!r.ok()) return Report(r.error());
        mib[prefix] = double(r->disk_bytes) / 1048576.0;
        pts = double(r->points) / double(r->ms.size());
      }
      std::printf("| %s | %.0f | %.1f | %.1f | %.2f |\n", c.name, pts, mib[0], mib[1],
                  mib[0] > 0 ? mib[1] / mib[0] : 0.0);
      std::fflush(stdout);
      lod_rows.push_back({{"lod", c.name},
                          {"points_per_frame", pts},
                          {"mib_whole", mib[0]},
                          {"mib_prefix", mib[1]}});
    }
    j["bytes_against_lod"] = lod_rows;
  }
  if (o.only == "lod") {
    if (!o.json.empty()) std::ofstream(o.json) << j.dump(2) << "\n";
    return 0;
  }

  // (b) Prefetching with a small cache and a disk-speed read path.
  const uint64_t cache =
      std::max<uint64_t>(1 << 20, uint64_t(double(model_bytes) * o.cache_fraction));
  std::printf(
      "\n(b) prefetching: a %d-frame walk at 30 fps in real time (the first %d frames "
      "not counted), cache %.0f MiB (%.0f%% of the model), reads at %.0f MB/s, adaptive "
      "LOD\n",
      o.frames, o.warmup, double(cache) / 1048576.0, 100 * o.cache_fraction, o.read_mbps);
  std::printf(
      "| reads | prefetch | frames missing a visible node | frames with a growing node | "
      "frame ms median | frame ms p99 | p99 / median | MiB read |\n"
      "|---|---|---|---|---|---|---|---|\n");
  nlohmann::json pre_rows = nlohmann::json::array();
  struct PreCase {
    bool prefix, prefetch;
  };
  for (const PreCase& c : {PreCase{true, true}, PreCase{true, false}, PreCase{false, true}}) {
    viewer::RenderSettings s = base;
    s.complete = false;
    s.adaptive_lod = true;
    s.reference_speed = 0.5;
    s.cache_bytes = cache;
    s.read_bytes_per_second = uint64_t(o.read_mbps * 1e6);
    s.prefetch_threads = c.prefetch ? 1 : 0;
    s.look_ahead_frames = c.prefetch ? 8 : 0;
    s.frame_dt = 1.0 / 30;
    Walk w{bounds, o.speed, true};
    const std::string label =
        std::string(c.prefix ? "prefix" : "whole") + (c.prefetch ? ", prefetch" : ", no prefetch");
    auto r = RunWalk(c.prefix ? v3 : v2, s, w, o.frames, o.warmup, true, label.c_str());
    if (!r.ok()) return Report(r.error());
    const double med = Median(r->ms), p99 = Quantile(r->ms, 0.99);
    const double miss = double(r->frames_missing) / double(r->ms.size());
    std::printf("| %s | %s | %d of %zu (%.1f%%) | %d | %.1f | %.1f | %.2f | %.1f |\n",
                c.prefix ? "prefix (v3)" : "whole nodes (v2)", c.prefetch ? "on" : "off",
                r->frames_missing, r->ms.size(), 100 * miss, r->frames_partial, med, p99,
                med > 0 ? p99 / med : 0.0, double(r->disk_bytes) / 1048576.0);
    std::fflush(stdout);
    pre_rows.push_back({{"prefix", c.prefix},
                        {"prefetch", c.prefetch},
                        {"frames", r->ms.size()},
                        {"frames_missing", r->frames_missing},
                        {"frames_partial", r->frames_partial},
                        {"node_misses", r->node_misses},
                        {"frame_ms_median", med},
                        {"frame_ms_p99", p99},
                        {"frame_ms", r->ms},
                        {"mib_read", double(r->disk_bytes) / 1048576.0}});
  }
  j["prefetch"] = pre_rows;
  j["cache_bytes"] = cache;
  j["read_mbps"] = o.read_mbps;
  j["host"] = host;
  if (!o.json.empty()) std::ofstream(o.json) << j.dump(2) << "\n";
  return 0;
}
