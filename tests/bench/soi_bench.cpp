// Sea of Images benchmark (tests/bench/soi_bench.sh writes docs/benchmarks-soi.md): a textured box
// room rendered analytically along a zig-zag grid of viewpoints (the unit tests' room), then
//  - compression: SOI files at several qualities against flat JPEG q75 of the same images in the
//    same run, the SOI bytes interpolated to the flat files' mean PSNR;
//  - leave-one-out reconstruction at held-back viewpoints: the three-image proxy morph against the
//    nearest image and the unwarped three-image blend;
//  - frame rate of planar 640 x 480 reconstruction from three images (medians).
// Prints markdown sections on stdout.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include "soi/build.h"
#include "soi/delaunay.h"
#include "soi/reconstruct.h"
#include "synthetic_room.h"

using namespace pw;
using namespace pw::soi;

namespace {

std::vector<std::string> verdicts;

std::string Fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// CPU seconds of this thread: the machine is shared, so wall time overstates the work.
double Cpu() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

struct Scene {
  test::Room room;
  std::string effects = "exact images, exact proxy";
  OmniCamera cam;
  std::vector<Pose> poses;
  std::vector<Pixels8> images;
  Proxy proxy;
};

// `noise`: Gaussian sensor noise (standard deviation in 8-bit levels, per sample, fixed seed);
// `proxy_error`: the proxy box's walls moved this far inwards (metres) from the true room.
Scene MakeScene(OmniModel model, int size, int nx, int ny, double step, double noise = 0,
                double proxy_error = 0) {
  Scene s;
  s.cam = {model, size, model == OmniModel::kEquirectangular ? size / 2 : size};
  s.poses = test::GridPoses(nx, ny, 2.0 - 0.5 * step * (nx - 1), 1.5 - 0.5 * step * (ny - 1), step);
  std::mt19937 rng(20261217);
  std::normal_distribution<double> gauss(0.0, noise > 0 ? noise : 1.0);
  for (auto& p : s.poses) {
    Pixels8 img = s.room.Render(s.cam, p);
    if (noise > 0)
      for (auto& v : img.data) v = uint8_t(std::clamp(std::lround(v + gauss(rng)), 0L, 255L));
    s.images.push_back(std::move(img));
  }
  test::Room proxy_room = s.room;
  const core::Vec3d e{proxy_error, proxy_error, proxy_error};
  proxy_room.lo = proxy_room.lo + e;
  proxy_room.hi = proxy_room.hi - e;
  s.proxy = proxy_room.MakeProxy();
  if (noise > 0 || proxy_error > 0) {
    char b[128];
    std::snprintf(b, sizeof b,
                  "sensor noise sigma %.1f levels, proxy walls %.0f cm inside the room", noise,
                  100 * proxy_error);
    s.effects = b;
  }
  return s;
}

void Compression(const Scene& s, bool subsample) {
  std::printf("\n### Compression: %s %dx%d, %zu images, %s chroma, %s\n\n", ModelName(s.cam.model),
              s.cam.width, s.cam.height, s.images.size(), subsample ? "4:2:0" : "4:4:4",
              s.effects.c_str());
  std::printf(
      "| coding | quality | I | P | bytes | mean PSNR (dB) | bytes / flat q75 "
      "|\n|---|---|---|---|---|---|---|\n");
  struct Point {
    double psnr, bytes;
  };
  uint64_t flat_bytes = 0;
  double flat_psnr = 0;
  for (int scale : {2, 1}) {
    std::vector<Point> curve;
    for (int q : {50, 60, 70, 80, 90, 95}) {
      BuildOptions o;
      o.coding.quality = q;
      o.coding.residual_scale = scale;
      o.coding.subsample = subsample;
      SoiIndex index;
      std::vector<std::vector<uint8_t>> frames;
      auto r = EncodeSoi(
          s.cam, s.poses, [&](int v) -> core::Result<Pixels8> { return s.images[size_t(v)]; },
          s.proxy, o, index, frames);
      if (!r) {
        std::fprintf(stderr, "soi_bench: %s\n", r.error().message.c_str());
        std::exit(1);
      }
      // File bytes as WriteSoi lays them out: header, nodes, proxy, frames.
      uint64_t bytes = kSoiHeaderBytes + index.nodes.size() * kSoiNodeBytes + 4 +
                       index.proxy_vertices.size() * 24 + index.proxy_faces.size() * 12 + 4;
      for (const auto& f : frames) bytes += f.size();
      flat_bytes = r->flat_bytes;
      flat_psnr = r->flat_psnr;
      curve.push_back({r->soi_psnr, double(bytes)});
      std::printf("| SOI, residual scale %d | %d | %llu | %llu | %llu | %.2f | %.3f |\n", scale, q,
                  (unsigned long long)r->intra, (unsigned long long)r->predicted,
                  (unsigned long long)bytes, r->soi_psnr, double(bytes) / double(flat_bytes));
      std::fflush(stdout);
    }
    std::sort(curve.begin(), curve.end(),
              [](const Point& a, const Point& b) { return a.psnr < b.psnr; });
    double at = -1;
    for (size_t i = 0; i + 1 < curve.size(); ++i)
      if (curve[i].psnr <= flat_psnr && curve[i + 1].psnr >= flat_psnr) {
        const double t =
            (flat_psnr - curve[i].psnr) / std::max(1e-12, curve[i + 1].psnr - curve[i].psnr);
        at = curve[i].bytes + t * (curve[i + 1].bytes - curve[i].bytes);
      }
    if (at > 0) {
      std::printf(
          "| **SOI, residual scale %d, at the flat PSNR** | interpolated | | | %.0f | %.2f | "
          "**%.3f** |\n",
          scale, at, flat_psnr, at / double(flat_bytes));
      const double ratio = at / double(flat_bytes);
      verdicts.push_back("compression (" + s.effects + "), residual scale " +
                         std::to_string(scale) + ": " + Fmt(ratio) +
                         "x the flat JPEG bytes at equal mean PSNR (target <= 0.55x): " +
                         (ratio <= 0.55 ? "met" : "missed"));
    } else {
      verdicts.push_back("compression (" + s.effects + "), residual scale " +
                         std::to_string(scale) +
                         ": does not reach the flat PSNR (target <= 0.55x): missed");
    }
    if (at <= 0)
      std::printf(
          "| **SOI, residual scale %d** | does not reach the flat PSNR %.2f dB in q50..95 | | | | "
          "| |\n",
          scale, flat_psnr);
  }
  std::printf("| flat JPEG | 75 | | | %llu | %.2f | 1.000 |\n", (unsigned long long)flat_bytes,
              flat_psnr);
}

void LeaveOneOut(const Scene& s, int count) {
  // Held-back views: spread over the interior of the grid.
  std::vector<int> held;
  const int n = int(s.poses.size());
  for (int k = 0; k < count; ++k) held.push_back(int((k + 0.5) * n / count));
  std::vector<double> morph, blend, nearest;
  for (int h : held) {
    Delaunay dt;
    for (int i = 0; i < n; ++i)
      if (i != h) dt.Insert(s.poses[size_t(i)].position.x, s.poses[size_t(i)].position.y, i);
    const Pose& eye = s.poses[size_t(h)];
    const Location loc = dt.Locate(eye.position.x, eye.position.y);
    std::vector<Source> src;
    int best = -1;
    double best_d = 1e300;
    for (int k = 0; k < loc.count; ++k) {
      const int v = loc.id[size_t(k)];
      src.push_back({s.poses[size_t(v)], &s.images[size_t(v)], loc.weight[size_t(k)]});
    }
    for (int i = 0; i < n; ++i) {
      if (i == h) continue;
      const double d = core::Norm(s.poses[size_t(i)].position - eye.position);
      if (d < best_d) {
        best_d = d;
        best = i;
      }
    }
    OutputView view;
    view.kind = OutputView::Kind::kOmni;
    view.omni = s.cam;
    view.pose = eye;
    const Pixels8& truth = s.images[size_t(h)];
    morph.push_back(Psnr(Reconstruct(s.cam, s.proxy, view, src), truth));
    blend.push_back(
        Psnr(Reconstruct(s.cam, s.proxy, view, src, {.mode = WarpMode::kUnwarped}), truth));
    nearest.push_back(Psnr(
        Reconstruct(s.cam, s.proxy, view, {{s.poses[size_t(best)], &s.images[size_t(best)], 1.0}},
                    {.mode = WarpMode::kUnwarped}),
        truth));
  }
  auto mean = [](const std::vector<double>& v) {
    double a = 0;
    for (double x : v) a += x;
    return a / double(v.size());
  };
  std::printf("\n### Leave-one-out reconstruction: %s %dx%d, %zu held-back viewpoints of %d\n\n",
              ModelName(s.cam.model), s.cam.width, s.cam.height, held.size(), n);
  std::printf("| method | mean PSNR (dB) | median PSNR (dB) |\n|---|---|---|\n");
  std::printf("| three-image proxy morph | %.2f | %.2f |\n", mean(morph), Median(morph));
  std::printf("| unwarped three-image blend | %.2f | %.2f |\n", mean(blend), Median(blend));
  std::printf("| nearest image | %.2f | %.2f |\n", mean(nearest), Median(nearest));
  std::printf("\nMorph minus blend: %+.2f dB; morph minus nearest: %+.2f dB.\n",
              mean(morph) - mean(blend), mean(morph) - mean(nearest));
  const double gain = std::min(mean(morph) - mean(blend), mean(morph) - mean(nearest));
  verdicts.push_back(
      "leave-one-out: the proxy morph beats the better of nearest image and unwarped "
      "blend by " +
      Fmt(gain) + " dB (target >= 1 dB): " + (gain >= 1.0 ? "met" : "missed"));
}

// One row per (source size, method): the exact per-pixel mapping (the baseline, cell 1) and the
// grid with its tolerance, on one thread (CPU time) and on two (wall time), in the same run.
void FrameRate(int size, int frames) {
  const test::Room room;
  const OmniCamera cam{OmniModel::kCatadioptric, size, size};
  const Proxy proxy = room.MakeProxy();
  const Pose a{{1.9, 1.4, 1.5}, 0.0}, b{{2.0, 1.4, 1.5}, 0.1}, c{{1.95, 1.5, 1.5}, -0.1};
  const Pixels8 ia = room.Render(cam, a), ib = room.Render(cam, b), ic = room.Render(cam, c);
  const std::vector<Source> src{{a, &ia, 0.4}, {b, &ib, 0.35}, {c, &ic, 0.25}};
  double exact_cpu = 0;
  for (int cell : {1, 8}) {
    std::vector<double> cpu, wall1, wall2, psnr, grid_s, interp_s, exact_s;
    ReconstructStats st;
    for (int f = 0; f < frames; ++f) {
      OutputView view;
      view.pose = {{1.95, 1.43, 1.5}, 0.05 * f};
      double w0 = Now(), t0 = Cpu();
      const Pixels8 out = Reconstruct(cam, proxy, view, src, {.cell = cell}, &st);
      cpu.push_back(Cpu() - t0);
      wall1.push_back(Now() - w0);
      grid_s.push_back(st.grid_seconds);
      interp_s.push_back(st.interpolated_seconds);
      exact_s.push_back(st.exact_seconds);
      w0 = Now();
      const Pixels8 out2 = Reconstruct(cam, proxy, view, src, {.cell = cell, .threads = 2});
      wall2.push_back(Now() - w0);
      if (out2.data != out.data) std::printf("(two threads differ) ");
      if (cell != 1 && f < 3)
        psnr.push_back(Psnr(out, Reconstruct(cam, proxy, view, src, {.cell = 1})));
    }
    const double t = Median(cpu);
    if (cell == 1) exact_cpu = t;
    const double interp = st.cells ? 100.0 * double(st.interpolated_cells) / double(st.cells) : 0.0;
    const std::string interp_text = cell == 1 ? "-" : Fmt(interp) + "%";
    const std::string psnr_text = psnr.empty() ? "-" : Fmt(Median(psnr));
    std::printf(
        "| %dx%d | %s | %.1f | %.1f | %.1f / %.1f / %.1f | %.1f | %.1f | %.2f | %s | %s |\n", size,
        size, cell == 1 ? "exact per pixel" : "grid 8 px, tolerance 0.25 px", 1000 * t, 1.0 / t,
        1000 * Median(grid_s), 1000 * Median(interp_s), 1000 * Median(exact_s),
        1000 * Median(wall1), 1000 * Median(wall2), Median(wall1) / Median(wall2),
        interp_text.c_str(), psnr_text.c_str());
    if (cell != 1) {
      const double target = size >= 1024 ? 15 : 25;
      if (size >= 512)
        verdicts.push_back("frame rate from " + std::to_string(size) +
                           "^2 images: " + Fmt(1.0 / t) +
                           " fps on one thread's CPU time (target >= " + Fmt(target) +
                           " fps): " + (1.0 / t >= target ? "met" : "missed") + "; " +
                           Fmt(exact_cpu / t) + "x the exact mapping's rate");
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string what = argc > 1 ? argv[1] : "all";
  const int loo = argc > 2 ? std::atoi(argv[2]) : 100;
  const int frames = argc > 3 ? std::atoi(argv[3]) : 9;
  if (what == "all" || what == "all444" || what == "compression") {
    const Scene s = MakeScene(OmniModel::kCatadioptric, 256, 24, 20, 0.038);
    Compression(s, true);
    if (what == "all444") Compression(s, false);
    const Scene noisy = MakeScene(OmniModel::kCatadioptric, 256, 24, 20, 0.038, 2.0, 0.05);
    Compression(noisy, true);
  }
  if (what == "all" || what == "all444" || what == "loo") {
    const Scene s = MakeScene(OmniModel::kCatadioptric, 256, 24, 20, 0.038);
    LeaveOneOut(s, loo);
  }
  if (what == "all" || what == "all444" || what == "fps") {
    std::printf(
        "\n### Frame rate: 640x480 planar output from three images (medians of %d frames)\n\n",
        frames);
    std::printf(
        "| source images | mapping | frame CPU, 1 thread (ms) | fps from CPU time | stages: grid / "
        "interpolated cells / exact cells, wall (ms) | frame wall, 1 thread (ms) | frame wall, 2 "
        "threads (ms) | 2-thread wall speed-up | cells interpolated | PSNR against exact (dB) "
        "|\n|---|---|---|---|---|---|---|---|---|---|\n");
    FrameRate(256, frames);
    FrameRate(512, frames);
    FrameRate(1024, frames);
  }
  std::printf("\n### Targets\n\n");
  for (const auto& v : verdicts) std::printf("- %s\n", v.c_str());
  return 0;
}
