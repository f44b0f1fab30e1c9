// Draw-backend throughput: points per second per backend at 1024x768 for N random points
// (default 5M, in 50 batches of 100k, one-pixel points, rgb colour), median over F frames after
// one warm-up frame (which also uploads the GPU buffers). Prints a table, or JSON with --json:
// wall-clock frame time (what M points/s is computed from) and the process CPU time per frame
// (all threads, llvmpipe's included), which shows how far a shared, loaded machine slowed it.
//   render_bench [--points N] [--frames F] [--width W] [--height H] [--backends a,b]
//                [--threads T (cpu)] [--json]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include "gfx/context.h"
#include "render/backend.h"

namespace {

double ProcessCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

struct Options {
  size_t points = 5'000'000;
  int frames = 7, width = 1024, height = 768, batch = 100'000;
  std::vector<std::string> backends = {"cpu", "gl-compute", "gl-points"};
  bool json = false;
  int threads = 0;
};

int Usage(const char* argv0) {
  std::fprintf(stderr,
               "usage: %s [--points N] [--frames F] [--width W] [--height H] [--batch B] "
               "[--backends cpu,gl-compute,gl-points] [--threads T] [--json]\n",
               argv0);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace pw;
  Options o;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    const char* v = nullptr;
    if (a == "--json") {
      o.json = true;
    } else if (a == "--help" || a == "-h") {
      Usage(argv[0]);
      return 0;
    } else if (a == "--threads" && (v = next())) {
      o.threads = std::atoi(v);
    } else if ((a == "--points" || a == "--frames" || a == "--width" || a == "--height" ||
                a == "--batch" || a == "--backends") &&
               (v = next())) {
      if (a == "--backends") {
        o.backends.clear();
        std::string s = v;
        for (size_t p = 0; p <= s.size();) {
          size_t q = s.find(',', p);
          if (q == std::string::npos) q = s.size();
          if (q > p) o.backends.push_back(s.substr(p, q - p));
          p = q + 1;
        }
        continue;
      }
      long long n = std::atoll(v);
      if (n <= 0) return Usage(argv[0]);
      if (a == "--points") o.points = size_t(n);
      if (a == "--frames") o.frames = int(n);
      if (a == "--width") o.width = int(n);
      if (a == "--height") o.height = int(n);
      if (a == "--batch") o.batch = int(n);
    } else {
      return Usage(argv[0]);
    }
  }

  // Random points filling the view: x, y in the frustum at depths 2..10.
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), ud(2.0f, 10.0f);
  std::uniform_int_distribution<int> c(0, 65535);
  std::vector<core::Vec3f> pos(o.points);
  std::vector<io::Rgb16> col(o.points);
  for (size_t i = 0; i < o.points; ++i) {
    float d = ud(rng);
    pos[i] = {u(rng) * d * 0.5f, u(rng) * d * 0.375f, -d};
    col[i] = {uint16_t(c(rng)), uint16_t(c(rng)), uint16_t(c(rng))};
  }
  core::View view;
  render::FrameParams frame =
      render::MakeFrameParams(view, {-0.5, 0.5, -0.375, 0.375, 1, 100}, o.width, o.height);

  std::unique_ptr<gfx::Context> ctx;
  std::string ctx_error;
  {
    auto r = gfx::CreateContext({});
    if (r.ok())
      ctx = std::move(r).value();
    else
      ctx_error = r.error().message;
  }
  if (o.json)
    std::printf("{\"width\": %d, \"height\": %d, \"points\": %zu, \"results\": [", o.width,
                o.height, o.points);
  else {
    std::printf("render_bench: %zu points, %dx%d, median of %d frames%s%s\n", o.points, o.width,
                o.height, o.frames, ctx ? ", GL: " : "",
                ctx ? ctx->info().gl_renderer.c_str() : "");
    std::printf("%-12s %10s %10s %12s %s\n", "backend", "frame ms", "cpu ms", "M points/s", "path");
  }
  bool first = true;
  int rc = 0;
  for (const std::string& name : o.backends) {
    if (name != "cpu" && !ctx) {
      std::fprintf(stderr, "render_bench: %s: skipped, no GL context (%s)\n", name.c_str(),
                   ctx_error.c_str());
      continue;
    }
    render::BackendOptions bo;
    bo.threads = o.threads;
    auto b = render::CreateBackend(name, ctx.get(), bo);
    if (!b.ok()) {
      std::fprintf(stderr, "render_bench: %s: %s\n", name.c_str(), b.error().message.c_str());
      rc = 1;
      continue;
    }
    std::vector<double> ms, cpu_ms;
    for (int f = 0; f <= o.frames; ++f) {
      auto t0 = std::chrono::steady_clock::now();
      double c0 = ProcessCpuMs();
      if (!(*b)->Begin(frame).ok()) return 1;
      for (size_t s = 0; s < o.points; s += size_t(o.batch)) {
        size_t n = std::min(size_t(o.batch), o.points - s);
        render::DrawBatch batch;
        batch.id = uint32_t(s / size_t(o.batch) + 1);
        batch.local = std::span<const core::Vec3f>(pos).subspan(s, n);
        batch.rgb16 = std::span<const io::Rgb16>(col).subspan(s, n);
        batch.count = n;
        auto st = (*b)->Draw(batch);
        if (!st.ok()) {
          std::fprintf(stderr, "render_bench: %s\n", st.error().message.c_str());
          return 1;
        }
      }
      auto c2 = (*b)->End();
      if (!c2.ok()) {
        std::fprintf(stderr, "render_bench: %s\n", c2.error().message.c_str());
        return 1;
      }
      double t =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (f > 0) {  // frame 0 warms up (and uploads)
        ms.push_back(t);
        cpu_ms.push_back(ProcessCpuMs() - c0);
      }
    }
    std::sort(ms.begin(), ms.end());
    std::sort(cpu_ms.begin(), cpu_ms.end());
    double med = ms[ms.size() / 2], cpu_med = cpu_ms[cpu_ms.size() / 2];
    double mps = double(o.points) / (med / 1000.0) / 1e6;
    if (o.json) {
      std::printf(
          "%s{\"backend\": \"%s\", \"frame_ms\": %.3f, \"process_cpu_ms\": %.3f, "
          "\"mpoints_per_s\": %.2f, \"path\": \"%s\"}",
          first ? "" : ", ", name.c_str(), med, cpu_med, mps, (*b)->description().c_str());
    } else {
      std::printf("%-12s %10.2f %10.2f %12.1f %s\n", name.c_str(), med, cpu_med, mps,
                  (*b)->description().c_str());
    }
    std::fflush(stdout);
    first = false;
  }
  if (o.json) std::printf("]}\n");
  return rc;
}
