// Visibility against time: the frame renderer (--backend, default cpu; --complete, warm cache) on
// the occluded indoor scene of tests/gl/viewer/scene.h (or the rooms scene, or an existing model:
// --model DIR, views from a camera path: --path FILE), from random interior viewpoints. For each
// mode: median frame time over the views (each view rendered `reps` times, best kept), points and
// nodes drawn, cPLP passes, and, measured by the frame renderer against the exact frame of the
// same view (RenderSettings::measure_accuracy, on the last repetition, not timed): the ID-buffer
// accuracy, the surface accuracy (all pixels and foreground) and the colour PSNR.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "octree/model.h"
#include "render/backend.h"
#include "render/node_batch.h"
#include "scene.h"
#include "viewer/camera_path.h"
#include "viewer/frame_renderer.h"
#include "visibility/cells.h"
#include "visibility/culling.h"
#include "visibility/plp.h"
#include "visibility/raster.h"

namespace {

using namespace pw;

// A floor of rooms: nx x ny rooms of 5 x 4 m, 3 m high, walls between them with one door each
// (1 m wide, 2.1 m high), a box in every room. Seen from inside a room, most of the floor is
// hidden: the case cPLP is for. Points spread by area, coloured by room.
io::PointChunk RoomsScene(size_t points, int nx, int ny, uint32_t seed = 9) {
  io::PointChunk c;
  c.attributes = io::kColor;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const double W = 5, D = 4, H = 3, X = nx * W, Y = ny * D;
  struct Quad {
    core::Vec3d o, e1, e2;
    double area;
  };
  std::vector<Quad> quads;
  auto quad = [&](core::Vec3d o, core::Vec3d e1, core::Vec3d e2) {
    quads.push_back({o, e1, e2, core::Norm(core::Cross(e1, e2))});
  };
  quad({0, 0, 0}, {X, 0, 0}, {0, Y, 0});  // floor
  // Walls at x = i W (i = 0..nx) and y = j D, each segment of a room with a door in the middle
  // (the outer walls without).
  for (int i = 0; i <= nx; ++i)
    for (int j = 0; j < ny; ++j) {
      const double x = i * W, y0 = j * D;
      if (i == 0 || i == nx) {
        quad({x, y0, 0}, {0, D, 0}, {0, 0, H});
      } else {
        quad({x, y0, 0}, {0, 1.5, 0}, {0, 0, H});
        quad({x, y0 + 2.5, 0}, {0, 1.5, 0}, {0, 0, H});
        quad({x, y0 + 1.5, 2.1}, {0, 1.0, 0}, {0, 0, H - 2.1});
      }
    }
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double y = j * D, x0 = i * W;
      if (j == 0 || j == ny) {
        quad({x0, y, 0}, {W, 0, 0}, {0, 0, H});
      } else {
        quad({x0, y, 0}, {2.0, 0, 0}, {0, 0, H});
        quad({x0 + 3.0, y, 0}, {2.0, 0, 0}, {0, 0, H});
        quad({x0 + 2.0, y, 2.1}, {1.0, 0, 0}, {0, 0, H - 2.1});
      }
    }
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j) {  // a 1.2 x 0.8 x 1 m box in each room
      const core::Vec3d b{i * W + 1.0 + (i + j) % 3, j * D + 1.0, 0};
      quad(b + core::Vec3d{0, 0, 1}, {1.2, 0, 0}, {0, 0.8, 0});
      quad(b, {1.2, 0, 0}, {0, 0, 1});
      quad(b + core::Vec3d{0, 0.8, 0}, {1.2, 0, 0}, {0, 0, 1});
      quad(b, {0, 0.8, 0}, {0, 0, 1});
      quad(b + core::Vec3d{1.2, 0, 0}, {0, 0.8, 0}, {0, 0, 1});
    }
  double total = 0;
  for (const auto& q : quads) total += q.area;
  for (const auto& q : quads) {
    const size_t n = size_t(double(points) * q.area / total);
    for (size_t k = 0; k < n; ++k) {
      const core::Vec3d p = q.o + q.e1 * u(rng) + q.e2 * u(rng);
      const int room = int(std::min(p.x / W, nx - 1.0)) + nx * int(std::min(p.y / D, ny - 1.0));
      c.position.push_back(p);
      c.color.push_back({uint16_t(9000 * (room % 7)), uint16_t(20000 + 4000 * (room % 9)),
                         uint16_t(60000 - 5000 * (room % 11))});
    }
  }
  return c;
}

double Median(std::vector<double> v);

// Prefetching on a walk: the eye walks through the scene at 1.5 m/s, 30 frames per second in
// real time (each frame waits for its time), PLP with a budget, the cache at `cache_fraction`
// of the model, not --complete (a node not yet loaded is skipped). With and without the
// prefetch thread: frames that missed a visible node, node misses, median and p99 frame time.
int RunPrefetch(const std::string& model, const std::string& scene, const std::string& backend,
                double sx, double sy, int width, int height, double cache_fraction,
                nlohmann::json& out) {
  uint64_t model_bytes = 0;
  for (const auto& e : std::filesystem::directory_iterator(model))
    if (e.path().filename().string().rfind("data-", 0) == 0) model_bytes += e.file_size();
  const uint64_t cache =
      std::max<uint64_t>(1 << 20, uint64_t(double(model_bytes) * cache_fraction));
  // A walk along the long axis and back across, at eye height, looking ahead.
  auto eye_at = [&](double t) {
    const double L = sx - 2, W = sy - 2, d = std::fmod(1.5 * t, 2 * (L + W));
    if (d < L) return core::Vec3d{1 + d, 1 + 0.3 * W, 1.6};
    if (d < L + W) return core::Vec3d{sx - 1, 1 + 0.3 * W + 0.7 * (d - L), 1.6};
    if (d < 2 * L + W) return core::Vec3d{sx - 1 - (d - L - W), sy - 1, 1.6};
    return core::Vec3d{1, sy - 1 - (d - 2 * L - W), 1.6};
  };
  const int frames = 150;
  const double dt = 1.0 / 30;
  std::printf(
      "\nprefetching, %s scene, %s, %dx%d: model %.1f MiB, cache %.1f MiB, %d frames at 30 fps, "
      "walking at 1.5 m/s, PLP budget 100k\n",
      scene.c_str(), backend.c_str(), width, height, double(model_bytes) / 1048576.0,
      double(cache) / 1048576.0, frames);
  std::printf(
      "| prefetch | frames missing a node | node misses | prefetch hits | frame ms median | frame "
      "ms p99 |\n");
  std::printf("|---|---|---|---|---|---|\n");
  for (int prefetch : {1, 0}) {
    viewer::RenderSettings s;
    s.backend = backend;
    s.width = width;
    s.height = height;
    s.visibility = "plp";
    s.point_budget = 100000;  // a frame's nodes fit in the cache (about 4 MB)
    s.cache_bytes = cache;
    s.prefetch_threads = prefetch;
    s.look_ahead_frames = prefetch ? 8 : 0;
    s.frame_dt = dt;
    auto r = viewer::CreateFrameRenderer(model, s);
    if (!r.ok()) {
      std::fprintf(stderr, "viewer_bench: %s\n", r.error().message.c_str());
      return 1;
    }
    std::vector<double> ms;
    int missing_frames = 0;
    uint64_t misses = 0, hits = 0;
    const auto start = std::chrono::steady_clock::now();
    for (int k = 0; k < frames; ++k) {
      const double t = k * dt;
      std::this_thread::sleep_until(start + std::chrono::microseconds(int64_t(t * 1e6)));
      core::View v;
      v.position = eye_at(t);
      const core::Vec3d ahead = eye_at(t + 0.5);
      v.orientation = core::LookRotation(ahead - v.position + core::Vec3d{0, 0, -0.1}, {0, 0, 1});
      v.fov_y = 1.0;
      v.aspect = double(width) / height;
      v.near_plane = 0.05;
      v.far_plane = 100;
      (*r)->SetTime(t);
      auto f = (*r)->Render(v, v.frustum());
      if (!f.ok()) {
        std::fprintf(stderr, "viewer_bench: %s\n", f.error().message.c_str());
        return 1;
      }
      if (k < 2) continue;  // the first frames only start the cache
      ms.push_back(f->frame_ms);
      missing_frames += f->nodes_missing > 0;
      misses += f->nodes_missing;
      hits += f->prefetch_hits;
    }
    std::vector<double> sorted = ms;
    std::sort(sorted.begin(), sorted.end());
    const double p99 =
        sorted[std::min(sorted.size() - 1, size_t(0.99 * double(sorted.size() - 1) + 0.5))];
    std::printf("| %s | %d of %zu (%.1f%%) | %llu | %llu | %.1f | %.1f |\n",
                prefetch ? "on" : "off", missing_frames, ms.size(),
                100.0 * missing_frames / double(ms.size()), (unsigned long long)misses,
                (unsigned long long)hits, Median(ms), p99);
    std::fflush(stdout);
    out.push_back({{"prefetch", prefetch != 0},
                   {"frames", ms.size()},
                   {"frames_missing", missing_frames},
                   {"node_misses", misses},
                   {"prefetch_hits", hits},
                   {"frame_ms_median", Median(ms)},
                   {"frame_ms_p99", p99},
                   {"model_bytes", model_bytes},
                   {"cache_bytes", cache}});
  }
  return 0;
}

struct Mode {
  std::string name, visibility, cplp_method;
  uint64_t budget;
};

// "100000,1000000" -> {100000, 1000000}; empty on a malformed list.
std::vector<uint64_t> ParseList(const std::string& s) {
  std::vector<uint64_t> out;
  size_t i = 0;
  while (i <= s.size()) {
    const size_t j = std::min(s.find(',', i), s.size());
    const std::string item = s.substr(i, j - i);
    char* end = nullptr;
    const unsigned long long v = std::strtoull(item.c_str(), &end, 10);
    if (item.empty() || *end) return {};
    out.push_back(v);
    i = j + 1;
  }
  return out;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int Run(int argc, char** argv) {
  size_t points = 3000000;
  int views = 12, reps = 3, width = 640, height = 480;
  std::string json_out, scene = "indoor", backend = "cpu", model_dir, path_file;
  std::vector<uint64_t> budgets = {10000, 100000, 1000000}, cplp_budgets = {10000, 100000};
  uint64_t cache_mb = 2048;
  bool prefetch_test = false;
  double cache_fraction = 0.1;
  for (int i = 1; i < argc; ++i) {
    auto next = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "viewer_bench: %s needs a value\n", argv[i]);
        std::exit(2);
      }
      return argv[++i];
    };
    if (!std::strcmp(argv[i], "--points"))
      points = size_t(std::atoll(next()));
    else if (!std::strcmp(argv[i], "--views"))
      views = std::atoi(next());
    else if (!std::strcmp(argv[i], "--reps"))
      reps = std::atoi(next());
    else if (!std::strcmp(argv[i], "--width"))
      width = std::atoi(next());
    else if (!std::strcmp(argv[i], "--height"))
      height = std::atoi(next());
    else if (!std::strcmp(argv[i], "--json"))
      json_out = next();
    else if (!std::strcmp(argv[i], "--scene"))
      scene = next();
    else if (!std::strcmp(argv[i], "--backend"))
      backend = next();
    else if (!std::strcmp(argv[i], "--prefetch"))
      prefetch_test = true;
    else if (!std::strcmp(argv[i], "--cache-fraction"))
      cache_fraction = std::atof(next());
    else if (!std::strcmp(argv[i], "--model"))
      model_dir = next();
    else if (!std::strcmp(argv[i], "--path"))
      path_file = next();
    else if (!std::strcmp(argv[i], "--budgets"))
      budgets = ParseList(next());
    else if (!std::strcmp(argv[i], "--cplp-budgets"))
      cplp_budgets = ParseList(next());
    else if (!std::strcmp(argv[i], "--cache-mb"))
      cache_mb = std::strtoull(next(), nullptr, 10);
    else {
      std::printf(
          "usage: viewer_bench [--scene indoor|rooms | --model DIR [--path FILE]] "
          "[--backend cpu|gl-points|gl-compute] [--prefetch [--cache-fraction F]] [--points N] "
          "[--views V] [--reps R] [--width W] [--height H] [--budgets B,B,...] "
          "[--cplp-budgets B,...] [--cache-mb M] [--json FILE]\n"
          "  --model DIR   an existing model instead of a generated scene (views: random inside "
          "its bounds, or the keys of --path)\n"
          "  --path FILE   a camera path (docs/formats/camera-path.md): one view per key\n");
      return std::strcmp(argv[i], "--help") ? 2 : 0;
    }
  }
  if (points < 1000 || views < 1 || reps < 1 || width < 16 || height < 16 ||
      (scene != "indoor" && scene != "rooms") || budgets.empty() || cplp_budgets.empty() ||
      cache_mb < 16 || (!path_file.empty() && model_dir.empty())) {
    std::fprintf(stderr, "viewer_bench: bad arguments\n");
    return 2;
  }
  const int nx = 6, ny = 4;  // rooms of the "rooms" scene: 30 x 16 m
  std::string dir, model;    // model: the directory rendered
  double ox = 0, oy = 0, oz = 0, sx = scene == "indoor" ? 20 : nx * 5.0,
         sy = scene == "indoor" ? 12 : ny * 4.0, sz = 3;
  if (model_dir.empty()) {
    dir = test::TempDir("bench");
    model = dir + "/model";
    std::fprintf(stderr, "viewer_bench: building the %s scene (%zu points, node capacity 4000)\n",
                 scene.c_str(), points);
    auto built = test::BuildScene(
        model, scene == "indoor" ? test::IndoorScene(points) : RoomsScene(points, nx, ny), 4000,
        4096ull << 20);
    if (!built.ok()) {
      std::fprintf(stderr, "viewer_bench: %s\n", built.error().message.c_str());
      return 1;
    }
  } else {
    model = model_dir;
    auto m = octree::Model::Open(model);
    if (!m.ok()) {
      std::fprintf(stderr, "viewer_bench: %s\n", m.error().message.c_str());
      return 1;
    }
    const core::Box3d& b = m->metadata().bounds;
    scene = std::filesystem::path(model).lexically_normal().parent_path().filename().string();
    if (scene.empty()) scene = "model";
    points = size_t(m->metadata().total_points);
    ox = b.min.x, oy = b.min.y, oz = b.min.z;
    sx = b.size().x, sy = b.size().y, sz = b.size().z;
  }
  if (prefetch_test) {
    const double px = scene == "indoor" ? 20 : nx * 5.0, py = scene == "indoor" ? 12 : ny * 4.0;
    nlohmann::json runs = nlohmann::json::array();
    const int rc = RunPrefetch(model, scene, backend, px, py, width, height, cache_fraction, runs);
    if (rc == 0 && !json_out.empty())
      std::ofstream(json_out)
          << nlohmann::json({{"scene", scene}, {"backend", backend}, {"prefetch", runs}}).dump(2)
          << "\n";
    if (!dir.empty()) std::filesystem::remove_all(dir);
    return rc;
  }
  std::vector<core::View> vs;
  if (!path_file.empty()) {
    auto path = viewer::ReadCameraPath(path_file);
    if (!path.ok()) {
      std::fprintf(stderr, "viewer_bench: %s\n", path.error().message.c_str());
      return 1;
    }
    for (const auto& k : path->keys) {
      if (int(vs.size()) == views) break;
      vs.push_back(path->ViewAt(k.time, double(width) / height, 0.05, 100));
    }
  } else {
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> x(ox + 0.5, ox + sx - 0.5), y(oy + 0.5, oy + sy - 0.5),
        z(oz + 0.5, oz + std::min(2.5, sz)), a(0, 2 * std::numbers::pi);
    for (int k = 0; k < views; ++k) {
      core::View v;
      v.position = {x(rng), y(rng), z(rng)};
      const double yaw = a(rng);
      v.orientation = core::LookRotation({std::cos(yaw), std::sin(yaw), -0.2}, {0, 0, 1});
      v.fov_y = 1.0;
      v.aspect = double(width) / height;
      v.near_plane = 0.05;
      v.far_plane = 100;
      vs.push_back(v);
    }
  }
  std::vector<Mode> modes = {{"frustum (exact)", "frustum", "queries", 0}};
  for (uint64_t b : budgets) modes.push_back({"plp", "plp", "queries", b});
  for (const char* method : {"queries", "ids"})
    for (uint64_t b : cplp_budgets)
      modes.push_back({std::string("cplp (") +
                           (std::strcmp(method, "ids") ? "occlusion queries" : "ID buffer") + ")",
                       "cplp", method, b});
  viewer::RenderSettings base;
  base.backend = backend;
  base.width = width;
  base.height = height;
  base.complete = true;
  base.cache_bytes = cache_mb << 20;
  base.look_ahead_frames = 0;
  base.prefetch_threads = 0;
  // The bare backend on the same nodes: every frustum node of each view read beforehand, then
  // only Begin, Draw per node and End timed, against the whole pipeline's exact frame below.
  std::vector<double> bare_ms;
  uint64_t bare_points = 0;
  if (backend == "cpu" && model_dir.empty()) {  // (an existing model may not fit in memory)
    auto bare_model = octree::Model::Open(model);
    auto cells = bare_model.ok() ? visibility::Cells::Build(bare_model->nodes(), model)
                                 : core::Result<visibility::Cells>(bare_model.error());
    auto be = render::CreateCpuBackend({});
    if (!bare_model.ok() || !cells.ok() || !be.ok()) {
      std::fprintf(stderr, "viewer_bench: bare backend: %s\n",
                   !bare_model.ok() ? bare_model.error().message.c_str()
                   : !cells.ok()    ? cells.error().message.c_str()
                                    : be.error().message.c_str());
      return 1;
    }
    for (const auto& v : vs) {
      visibility::FrustumCuller cul(v, v.frustum());
      auto nodes = visibility::NodesOfCells(*cells, visibility::FrustumCells(*cells, cul));
      std::sort(nodes.begin(), nodes.end());
      std::vector<octree::NodePoints> pts;
      std::vector<uint32_t> ids;
      for (int32_t n : nodes) {
        auto r = bare_model->ReadNode(size_t(n));
        if (!r.ok()) {
          std::fprintf(stderr, "viewer_bench: %s\n", r.error().message.c_str());
          return 1;
        }
        if (r->size() == 0) continue;
        pts.push_back(std::move(r).value());
        ids.push_back(uint32_t(n + 1));
      }
      render::DrawSettings ds;
      ds.point_size = 1;
      const render::FrameParams fp = render::MakeFrameParams(v, v.frustum(), width, height, ds);
      double best = 1e300;
      for (int rep = 0; rep < reps; ++rep) {
        const auto t0 = std::chrono::steady_clock::now();
        uint64_t drawn = 0;
        bool ok = (*be)->Begin(fp).ok();
        for (size_t k = 0; k < pts.size() && ok; ++k) {
          ok = (*be)->Draw(render::BatchFromNode(pts[k], ids[k], pts[k].size())).ok();
          drawn += pts[k].size();
        }
        ok = ok && (*be)->End().ok();
        if (!ok) {
          std::fprintf(stderr, "viewer_bench: the bare backend failed\n");
          return 1;
        }
        best = std::min(
            best, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                      .count());
        if (rep == 0) bare_points += drawn;
      }
      bare_ms.push_back(best);
    }
  }
  nlohmann::json rows = nlohmann::json::array();
  std::printf(
      "| visibility | budget | frame ms (median) | points drawn | nodes drawn | cPLP passes | "
      "accuracy | accuracy (foreground) | surface accuracy | surface accuracy (foreground) | "
      "colour PSNR dB | visibility ms | draw ms |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Mode& m : modes) {
    viewer::RenderSettings s = base;
    s.visibility = m.visibility;
    s.cplp_method = m.cplp_method;
    s.point_budget = m.budget ? m.budget : ~0ull;
    auto r = viewer::CreateFrameRenderer(model, s);
    if (!r.ok()) {
      std::fprintf(stderr, "viewer_bench: %s\n", r.error().message.c_str());
      return 1;
    }
    std::vector<double> ms, pts, nodes, passes, acc, accf, surf, surff, psnr, vis_ms, draw_ms;
    for (size_t k = 0; k < vs.size(); ++k) {
      std::fprintf(stderr, "\rviewer_bench: %s %llu, view %zu/%zu   ", m.name.c_str(),
                   (unsigned long long)m.budget, k + 1, vs.size());
      double best = 1e300, best_vis = 0, best_draw = 0;
      viewer::FrameStats last;
      for (int rep = 0; rep < reps; ++rep) {
        // The last repetition also renders the exact frame and compares (after its own time).
        (*r)->mutable_settings()->measure_accuracy = rep == reps - 1;
        auto f = (*r)->Render(vs[k], vs[k].frustum());
        if (!f.ok()) {
          std::fprintf(stderr, "\nviewer_bench: %s\n", f.error().message.c_str());
          return 1;
        }
        if (f->frame_ms < best) {
          best = f->frame_ms;
          best_vis = f->visibility_ms;
          best_draw = f->draw_ms;
        }
        last = *f;
      }
      ms.push_back(best);
      vis_ms.push_back(best_vis);
      draw_ms.push_back(best_draw);
      pts.push_back(double(last.points_drawn));
      nodes.push_back(double(last.nodes_drawn));
      passes.push_back(last.cplp_passes);
      acc.push_back(last.accuracy);
      accf.push_back(last.accuracy_foreground);
      surf.push_back(last.accuracy_surface);
      surff.push_back(last.accuracy_surface_foreground);
      psnr.push_back(last.color_psnr);
    }
    std::fprintf(stderr, "\n");
    const std::string budget = m.visibility == "frustum" ? "-" : std::to_string(m.budget);
    std::printf(
        "| %s | %s | %.1f | %.0f | %.0f | %.0f | %.4f | %.4f | %.4f | %.4f | %.1f | %.1f | %.1f "
        "|\n",
        m.name.c_str(), budget.c_str(), Median(ms), Median(pts), Median(nodes), Median(passes),
        Median(acc), Median(accf), Median(surf), Median(surff), Median(psnr), Median(vis_ms),
        Median(draw_ms));
    std::fflush(stdout);
    rows.push_back({{"mode", m.name},
                    {"visibility", m.visibility},
                    {"cplp_method", m.cplp_method},
                    {"budget", m.budget},
                    {"frame_ms_median", Median(ms)},
                    {"frame_ms", ms},
                    {"points_drawn_median", Median(pts)},
                    {"nodes_drawn_median", Median(nodes)},
                    {"cplp_passes_median", Median(passes)},
                    {"accuracy_median", Median(acc)},
                    {"accuracy_foreground_median", Median(accf)},
                    {"accuracy", acc},
                    {"accuracy_surface_median", Median(surf)},
                    {"accuracy_surface_foreground_median", Median(surff)},
                    {"accuracy_surface", surf},
                    {"color_psnr_median", Median(psnr)},
                    {"visibility_ms_median", Median(vis_ms)},
                    {"draw_ms_median", Median(draw_ms)},
                    {"points_drawn", pts}});
  }
  if (!bare_ms.empty()) {
    double sum = 0;
    for (double m : bare_ms) sum += m;
    const double pipe = rows[0]["frame_ms_median"].get<double>();
    std::printf(
        "\nbare cpu backend on the exact frame's nodes: %.1f ms (median), %.1f M points/s (mean);"
        " the pipeline's exact frame: %.1f ms, %.0f%% of bare\n",
        Median(bare_ms), double(bare_points) / (sum * 1e3), pipe, 100.0 * Median(bare_ms) / pipe);
  }
  if (!json_out.empty()) {
    nlohmann::json j = {{"scene", scene},
                        {"model", model_dir.empty() ? "generated" : model_dir},
                        {"path", path_file},
                        {"machine_threads", std::thread::hardware_concurrency()},
                        {"backend", backend},
                        {"points", points},
                        {"views", views},
                        {"reps", reps},
                        {"width", width},
                        {"height", height},
                        {"rows", rows},
                        {"bare_ms", bare_ms},
                        {"bare_ms_median", Median(bare_ms)},
                        {"bare_points", bare_points}};
    std::ofstream(json_out) << j.dump(2) << "\n";
  }
  if (!dir.empty()) std::filesystem::remove_all(dir);
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return Run(argc, argv); }
