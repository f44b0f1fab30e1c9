// Draw-backend throughput at 1024x768 on N random points (default 5M, in 50 batches of 100k, rgb
// colour), median over F frames after one warm-up frame, each mode's frames interleaved with the
// others' (round r draws frame r of every mode), so that the load of a shared machine falls on all
// modes alike. Modes:
//   naive           the baseline: one thread, one loop over the points (project, depth test,
//                   write colour, id and depth), one-pixel points
//   cpu             the cpu backend, one-pixel points (--threads T, default all cores)
//   cpu1            the cpu backend on one thread
//   pipeline        the viewer's frame renderer with the cpu backend on a model built from the
//                   same points (frustum visibility, complete frames, one-pixel points)
//   cpu-nodes       the cpu backend drawing that model's nodes (read beforehand), one batch per
//                   node: the pipeline's draw without visibility and cache
//   naive-adaptive  the naive loop with adaptive splats of 1..16 pixels (batch k: spacing
//                   0.002 (1 + k % 16), 1 to 16 pixels at depth 2, 1 to 3 at depth 10)
//   cpu-adaptive    the cpu backend with the same splats
//   gl-compute, gl-points (only when asked for)
// Every naive frame is compared with the cpu backend's frame of the same points (colour, id and
// depth of every pixel); a difference fails the run. Prints a table (or --markdown, --json) with
// the wall-clock frame time (what M points/s is computed from) and the process CPU time per frame
// (all threads), and the ratios of the targets (cpu / naive, pipeline / cpu).
//   render_bench [--points N] [--frames F] [--width W] [--height H] [--batch B] [--threads T]
//                [--modes a,b,...] [--json | --markdown]
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "gfx/context.h"
#include "octree/model.h"
#include "render/backend.h"
#include "render/node_batch.h"
#include "render/raster.h"
#include "scene.h"
#include "viewer/frame_renderer.h"

namespace {

using namespace pw;

double ProcessCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

struct Options {
  size_t points = 5'000'000;
  int frames = 7, width = 1024, height = 768, batch = 100'000;
  std::vector<std::string> modes = {
      "naive", "cpu", "cpu1", "pipeline", "cpu-nodes", "naive-adaptive", "cpu-adaptive"};
  bool json = false, markdown = false;
  int threads = 0;
};

int Usage(const char* argv0, int rc) {
  std::fprintf(
      rc ? stderr : stdout,
      "usage: %s [--points N] [--frames F] [--width W] [--height H] [--batch B] "
      "[--threads T] [--modes naive,cpu,cpu1,pipeline,cpu-nodes,naive-adaptive,cpu-adaptive,"
      "gl-compute,gl-points] [--json | --markdown]\n",
      argv0);
  return rc;
}

// The frame's points: random positions filling the view at depths 2..10, random colours.
struct Scene {
  std::vector<core::Vec3f> pos;
  std::vector<io::Rgb16> col;
  int batch = 100'000;
  size_t batches() const { return (pos.size() + size_t(batch) - 1) / size_t(batch); }
  render::DrawBatch Batch(size_t k, bool adaptive) const {
    const size_t s = k * size_t(batch), n = std::min(size_t(batch), pos.size() - s);
    render::DrawBatch b;
    b.id = uint32_t(k + 1);
    b.local = std::span<const core::Vec3f>(pos).subspan(s, n);
    b.rgb16 = std::span<const io::Rgb16>(col).subspan(s, n);
    b.count = n;
    if (adaptive) b.spacing = 0.002 * double(1 + k % 16);
    return b;
  }
};

// The frame as both loops leave it: bottom-up rows.
struct Image {
  std::vector<uint32_t> color, ids;
  std::vector<float> depth;
};

// The baseline: the straightforward point loop of a z-buffer renderer on one thread. Per point
// rule 1 (project), 2 (clip) and 3 (splat), then per covered pixel the depth test (rule 4: strictly
// nearer wins, so on equal depth the first drawn stays) and the write of depth, id and colour
// (rule 5).
void NaiveDraw(const render::FrameParams& f, const Scene& scene, bool adaptive, Image& img) {
  using namespace render::detail;
  const int w = f.width, h = f.height;
  const size_t px = size_t(w) * size_t(h);
  img.depth.assign(px, std::numeric_limits<float>::infinity());
  img.color.assign(px, Pack(f.settings.background[0], f.settings.background[1],
                            f.settings.background[2], f.settings.background[3]));
  img.ids.assign(px, 0);
  const ColorParams cp = MakeColorParams(f);
  const bool round = f.settings.splat_shape == render::SplatShape::kRound;
  const int max_splat = MaxAdaptiveSplat(f.settings);
  for (size_t k = 0; k < scene.batches(); ++k) {
    const render::DrawBatch b = scene.Batch(k, adaptive);
    const BatchTransform t = MakeBatchTransform(f, b.origin);
    const ElevationAB e = MakeElevation(f, b.origin);
    const int fixed = SplatSize(b.point_size, f.settings.point_size);
    const float scale = b.spacing > 0 ? AdaptiveSplatScale(f, b.spacing) : 0.0f;
    for (size_t i = 0; i < b.count; ++i) {
      const Projected q = Project(t, b.local[i]);
      if (!q.keep) continue;
      const float d = std::bit_cast<float>(q.depth_bits);
      if (fixed == 1 && scale == 0) {
        if (!(q.xw >= 0.0f && q.xw < float(w) && q.yw >= 0.0f && q.yw < float(h))) continue;
        const size_t p = size_t(int(q.yw)) * size_t(w) + size_t(int(q.xw));
        if (d < img.depth[p]) {
          img.depth[p] = d;
          img.ids[p] = b.id;
          img.color[p] = PointColor(cp, e, b, i);
        }
        continue;
      }
      const int n = scale > 0 ? AdaptiveSplatSize(scale, q.inv, max_splat) : fixed;
      const float fn = float(n);
      if (!(q.xw > -fn && q.xw < float(w) + fn && q.yw > -fn && q.yw < float(h) + fn)) continue;
      const int x0 = SplatStart(q.xw, n), y0 = SplatStart(q.yw, n);
      for (int y = std::max(y0, 0); y < std::min(y0 + n, h); ++y)
        for (int x = std::max(x0, 0); x < std::min(x0 + n, w); ++x) {
          if (round && !RoundSplatCovers(x - x0, y - y0, n)) continue;
          const size_t p = size_t(y) * size_t(w) + size_t(x);
          if (d < img.depth[p]) {
            img.depth[p] = d;
            img.ids[p] = b.id;
            img.color[p] = PointColor(cp, e, b, i);
          }
        }
    }
  }
  for (float& d : img.depth)
    if (d == std::numeric_limits<float>::infinity()) d = 0;
}

// The backend's frame, bottom-up like NaiveDraw's.
core::Result<Image> ReadBack(render::Backend& b, int w, int h) {
  auto c = b.ReadColor();
  auto i = b.ReadIds();
  auto d = b.ReadDepth();
  if (!c.ok()) return c.error();
  if (!i.ok()) return i.error();
  if (!d.ok()) return d.error();
  Image img;
  img.color.resize(size_t(w) * size_t(h));
  img.ids.resize(img.color.size());
  img.depth.resize(img.color.size());
  for (int y = 0; y < h; ++y) {
    const size_t dst = size_t(y) * size_t(w), src = size_t(h - 1 - y) * size_t(w);
    std::memcpy(&img.color[dst], c->at(0, h - 1 - y), size_t(w) * 4);
    std::memcpy(&img.ids[dst], &i->ids[src], size_t(w) * 4);
    std::memcpy(&img.depth[dst], &d->data[src], size_t(w) * 4);
  }
  return img;
}

// Pixels where the two frames differ in colour, id or depth bits.
size_t Differences(const Image& a, const Image& b) {
  size_t n = 0;
  for (size_t p = 0; p < a.color.size(); ++p)
    n += a.color[p] != b.color[p] || a.ids[p] != b.ids[p] ||
         std::bit_cast<uint32_t>(a.depth[p]) != std::bit_cast<uint32_t>(b.depth[p]);
  return n;
}

struct Mode {
  std::string name, path;
  std::unique_ptr<render::Backend> backend;
  std::unique_ptr<viewer::FrameRenderer> pipeline;
  bool naive = false, adaptive = false;
  std::vector<octree::NodePoints> nodes;  // cpu-nodes: the model's nodes
  std::vector<uint32_t> node_ids;
  std::vector<double> ms, cpu_ms;
  Image last;  // naive modes: the last frame
  uint64_t points = 0;
};

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    const char* v = nullptr;
    if (a == "--json") {
      o.json = true;
    } else if (a == "--markdown") {
      o.markdown = true;
    } else if (a == "--help" || a == "-h") {
      return Usage(argv[0], 0);
    } else if ((a == "--modes" || a == "--backends") && (v = next())) {
      o.modes.clear();
      std::string s = v;
      for (size_t p = 0; p <= s.size();) {
        size_t q = s.find(',', p);
        if (q == std::string::npos) q = s.size();
        if (q > p) o.modes.push_back(s.substr(p, q - p));
        p = q + 1;
      }
    } else if ((a == "--points" || a == "--frames" || a == "--width" || a == "--height" ||
                a == "--batch" || a == "--threads") &&
               (v = next())) {
      long long n = std::atoll(v);
      if (n <= 0) return Usage(argv[0], 2);
      if (a == "--points") o.points = size_t(n);
      if (a == "--frames") o.frames = int(n);
      if (a == "--width") o.width = int(n);
      if (a == "--height") o.height = int(n);
      if (a == "--batch") o.batch = int(n);
      if (a == "--threads") o.threads = int(n);
    } else {
      return Usage(argv[0], 2);
    }
  }

  // Random points filling the view: x, y in the frustum at depths 2..10.
  Scene scene;
  scene.batch = o.batch;
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), ud(2.0f, 10.0f);
  std::uniform_int_distribution<int> c(0, 65535);
  scene.pos.resize(o.points);
  scene.col.resize(o.points);
  for (size_t i = 0; i < o.points; ++i) {
    float d = ud(rng);
    scene.pos[i] = {u(rng) * d * 0.5f, u(rng) * d * 0.375f, -d};
    scene.col[i] = {uint16_t(c(rng)), uint16_t(c(rng)), uint16_t(c(rng))};
  }
  core::View view;
  view.fov_y = 2 * std::atan(0.375);
  view.aspect = double(o.width) / o.height;
  view.near_plane = 1;
  view.far_plane = 100;
  const core::Frustum frustum{-0.5, 0.5, -0.375, 0.375, 1, 100};
  render::DrawSettings one_pixel;
  one_pixel.point_size = 1;
  const render::FrameParams frame =
      render::MakeFrameParams(view, frustum, o.width, o.height, one_pixel);
  render::DrawSettings splats;
  splats.max_point_size = 16;
  const render::FrameParams splat_frame =
      render::MakeFrameParams(view, frustum, o.width, o.height, splats);

  std::unique_ptr<gfx::Context> ctx;
  std::string ctx_error;
  std::string model_dir;
  std::vector<Mode> modes;
  for (const std::string& name : o.modes) {
    Mode m;
    m.name = name;
    m.points = o.points;
    if (name == "naive" || name == "naive-adaptive") {
      m.naive = true;
      m.adaptive = name == "naive-adaptive";
      m.path = "one thread, project, depth test, write";
    } else if (name == "cpu" || name == "cpu1" || name == "cpu-adaptive" || name == "gl-compute" ||
               name == "gl-points") {
      if (name.rfind("gl-", 0) == 0 && !ctx && ctx_error.empty()) {
        auto r = gfx::CreateContext({});
        if (r.ok())
          ctx = std::move(r).value();
        else
          ctx_error = r.error().message;
      }
      if (name.rfind("gl-", 0) == 0 && !ctx) {
        std::fprintf(stderr, "render_bench: %s: skipped, no GL context (%s)\n", name.c_str(),
                     ctx_error.c_str());
        continue;
      }
      render::BackendOptions bo;
      bo.threads = name == "cpu1" ? 1 : o.threads;
      auto b = render::CreateBackend(name.rfind("cpu", 0) == 0 ? "cpu" : name, ctx.get(), bo);
      if (!b.ok()) {
        std::fprintf(stderr, "render_bench: %s: %s\n", name.c_str(), b.error().message.c_str());
        return 1;
      }
      m.backend = std::move(b).value();
      m.adaptive = name == "cpu-adaptive";
      m.path = m.backend->description();
    } else if (name == "pipeline" || name == "cpu-nodes") {
      if (model_dir.empty()) {
        model_dir = test::TempDir("render_bench");
        std::fprintf(stderr, "render_bench: building a model of the %zu points\n", o.points);
        io::PointChunk chunk;
        chunk.attributes = io::kColor;
        chunk.position.reserve(o.points);
        for (const auto& p : scene.pos) chunk.position.push_back({p.x, p.y, p.z});
        chunk.color = scene.col;
        auto built = test::BuildScene(model_dir + "/model", std::move(chunk), 20000, 1024ull << 20);
        if (!built.ok()) {
          std::fprintf(stderr, "render_bench: %s\n", built.error().message.c_str());
          return 1;
        }
      }
    } else {
      std::fprintf(stderr, "render_bench: unknown mode \"%s\"\n", name.c_str());
      return Usage(argv[0], 2);
    }
    if (name == "cpu-nodes") {
      auto model = octree::Model::Open(model_dir + "/model");
      if (!model.ok()) {
        std::fprintf(stderr, "render_bench: %s\n", model.error().message.c_str());
        return 1;
      }
      for (size_t n = 0; n < model->nodes().size(); ++n) {
        auto r = model->ReadNode(n);
        if (!r.ok()) {
          std::fprintf(stderr, "render_bench: %s\n", r.error().message.c_str());
          return 1;
        }
        if (r->size() == 0) continue;
        m.nodes.push_back(std::move(r).value());
        m.node_ids.push_back(uint32_t(n + 1));
      }
      auto b = render::CreateBackend("cpu", nullptr, {.threads = o.threads});
      if (!b.ok()) {
        std::fprintf(stderr, "render_bench: %s\n", b.error().message.c_str());
        return 1;
      }
      m.backend = std::move(b).value();
      m.points = 0;
      for (const auto& n : m.nodes) m.points += n.size();
      m.path = m.backend->description() + ", " + std::to_string(m.nodes.size()) + " nodes";
    } else if (name == "pipeline") {
      viewer::RenderSettings s;
      s.backend = "cpu";
      s.width = o.width;
      s.height = o.height;
      s.visibility = "frustum";
      s.complete = true;
      s.point_budget = ~0ull;
      s.cache_bytes = 2048ull << 20;
      s.color_mode = "rgb";
      s.point_size = 1;
      s.look_ahead_frames = 0;
      s.prefetch_threads = 0;
      s.cpu_threads = o.threads;  // the bare backend's threads
      auto r = viewer::CreateFrameRenderer(model_dir + "/model", s);
      if (!r.ok()) {
        std::fprintf(stderr, "render_bench: %s\n", r.error().message.c_str());
        return 1;
      }
      m.pipeline = std::move(r).value();
      m.path = "frame renderer, cpu backend, frustum visibility";
    }
    modes.push_back(std::move(m));
  }

  // Round 0 warms up (caches, uploads, the model's nodes); rounds 1..F are measured.
  for (int f = 0; f <= o.frames; ++f) {
    if (!o.json) std::fprintf(stderr, "\rrender_bench: round %d/%d   ", f, o.frames);
    for (Mode& m : modes) {
      const render::FrameParams& fp = m.adaptive ? splat_frame : frame;
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = ProcessCpuMs();
      if (m.naive) {
        NaiveDraw(fp, scene, m.adaptive, m.last);
      } else if (m.pipeline) {
        auto st = m.pipeline->Render(view, frustum);
        if (!st.ok()) {
          std::fprintf(stderr, "\nrender_bench: pipeline: %s\n", st.error().message.c_str());
          return 1;
        }
        m.points = st->points_drawn;
      } else {
        render::Backend& b = *m.backend;
        if (auto st = b.Begin(fp); !st.ok()) {
          std::fprintf(stderr, "\nrender_bench: %s: %s\n", m.name.c_str(),
                       st.error().message.c_str());
          return 1;
        }
        for (size_t k = 0; k < m.nodes.size(); ++k) {
          const auto& n = m.nodes[k];
          if (auto st = b.Draw(render::BatchFromNode(n, m.node_ids[k], n.size())); !st.ok()) {
            std::fprintf(stderr, "\nrender_bench: %s\n", st.error().message.c_str());
            return 1;
          }
        }
        for (size_t k = 0; m.nodes.empty() && k < scene.batches(); ++k) {
          if (auto st = b.Draw(scene.Batch(k, m.adaptive)); !st.ok()) {
            std::fprintf(stderr, "\nrender_bench: %s\n", st.error().message.c_str());
            return 1;
          }
        }
        if (auto st = b.End(); !st.ok()) {
          std::fprintf(stderr, "\nrender_bench: %s\n", st.error().message.c_str());
          return 1;
        }
      }
      const double t =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (f > 0) {
        m.ms.push_back(t);
        m.cpu_ms.push_back(ProcessCpuMs() - c0);
      }
    }
  }
  if (!o.json) std::fprintf(stderr, "\n");
  if (!model_dir.empty()) std::filesystem::remove_all(model_dir);

  // The naive frames against the cpu backend's frames of the same points.
  int rc = 0;
  std::map<std::string, std::string> checked;
  for (const Mode& n : modes) {
    if (!n.naive) continue;
    for (const Mode& m : modes) {
      if (!m.backend || std::string(m.backend->name()) != "cpu" || m.adaptive != n.adaptive ||
          !m.nodes.empty())
        continue;
      auto img = ReadBack(*m.backend, o.width, o.height);
      if (!img.ok()) {
        std::fprintf(stderr, "render_bench: %s: %s\n", m.name.c_str(), img.error().message.c_str());
        return 1;
      }
      const size_t diff = Differences(n.last, *img);
      if (diff) {
        std::fprintf(stderr, "render_bench: %s and %s differ on %zu pixels\n", n.name.c_str(),
                     m.name.c_str(), diff);
        rc = 1;
      }
      checked[m.name] = diff ? "differs from " + n.name : "equals " + n.name;
    }
  }

  std::map<std::string, double> med, med_cpu;
  for (const Mode& m : modes) {
    med[m.name] = Median(m.ms);
    med_cpu[m.name] = Median(m.cpu_ms);
  }
  auto ratio = [&](const char* a, const char* b) {
    return med.count(a) && med.count(b) && med[a] > 0 ? med[b] / med[a] : 0.0;
  };
  // The same ratio of the process CPU times per frame (less sensitive to the machine's load).
  auto cpu_ratio = [&](const char* a, const char* b) {
    return med_cpu.count(a) && med_cpu.count(b) && med_cpu[a] > 0 ? med_cpu[b] / med_cpu[a] : 0.0;
  };
  const double cpu_vs_naive = ratio("cpu", "naive"), cpu1_vs_naive = ratio("cpu1", "naive");
  const double pipeline_vs_cpu = ratio("pipeline", "cpu");
  const double pipeline_vs_nodes = ratio("pipeline", "cpu-nodes");
  const double adaptive_vs_naive = ratio("cpu-adaptive", "naive-adaptive");
  if (o.json) {
    std::printf("{\"width\": %d, \"height\": %d, \"points\": %zu, \"frames\": %d, \"results\": [",
                o.width, o.height, o.points, o.frames);
    for (size_t k = 0; k < modes.size(); ++k) {
      const Mode& m = modes[k];
      std::printf(
          "%s{\"mode\": \"%s\", \"frame_ms\": %.3f, \"process_cpu_ms\": %.3f, \"points\": %llu, "
          "\"mpoints_per_s\": %.2f, \"path\": \"%s\", \"check\": \"%s\"}",
          k ? ", " : "", m.name.c_str(), med[m.name], Median(m.cpu_ms),
          (unsigned long long)m.points, double(m.points) / (med[m.name] / 1000.0) / 1e6,
          m.path.c_str(), checked.count(m.name) ? checked[m.name].c_str() : "");
    }
    std::printf(
        "], \"cpu_over_naive\": %.3f, \"cpu1_over_naive\": %.3f, \"pipeline_over_cpu\": %.3f, "
        "\"pipeline_over_cpu_nodes\": %.3f, \"cpu_adaptive_over_naive_adaptive\": %.3f}\n",
        cpu_vs_naive, cpu1_vs_naive, pipeline_vs_cpu, pipeline_vs_nodes, adaptive_vs_naive);
    return rc;
  }
  if (o.markdown) {
    std::printf("| mode | frame ms | process CPU ms/frame | M points/s (wall) | path | check |\n");
    std::printf("|---|---:|---:|---:|---|---|\n");
  } else {
    std::printf("render_bench: %zu points, %dx%d, median of %d interleaved frames\n", o.points,
                o.width, o.height, o.frames);
    std::printf("%-15s %10s %10s %12s  %s\n", "mode", "frame ms", "cpu ms", "M points/s", "path");
  }
  for (const Mode& m : modes) {
    const double mps = double(m.points) / (med[m.name] / 1000.0) / 1e6;
    const std::string chk = checked.count(m.name) ? checked[m.name] : "";
    if (o.markdown)
      std::printf("| %s | %.1f | %.1f | %.1f | %s | %s |\n", m.name.c_str(), med[m.name],
                  Median(m.cpu_ms), mps, m.path.c_str(), chk.c_str());
    else
      std::printf("%-15s %10.2f %10.2f %12.1f  %s%s%s\n", m.name.c_str(), med[m.name],
                  Median(m.cpu_ms), mps, m.path.c_str(), chk.empty() ? "" : "; ", chk.c_str());
  }
  const char* sep = o.markdown ? "\n" : "";
  std::printf("%s", sep);
  const char* dash = o.markdown ? "- " : "";
  auto line = [&](const char* what, const char* a, const char* b, const char* target) {
    const double r = ratio(a, b);
    if (r > 0)
      std::printf("%s%s: %.2f%s (process CPU time per frame: %.2f)\n", dash, what, r, target,
                  cpu_ratio(a, b));
  };
  line("cpu / naive", "cpu", "naive", " (target >= 1.5)");
  line("cpu on one thread / naive", "cpu1", "naive", "");
  line("pipeline / cpu", "pipeline", "cpu", " (target >= 0.80)");
  line("pipeline / cpu-nodes (the same batches)", "pipeline", "cpu-nodes", "");
  line("cpu-adaptive / naive-adaptive", "cpu-adaptive", "naive-adaptive", "");
  if (ctx)
    std::printf("%sGL renderer: %s\n", o.markdown ? "- " : "", ctx->info().gl_renderer.c_str());
  return rc;
}
