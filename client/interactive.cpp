#include "client/interactive.h"

#include <vector>

#include "client/playback.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>
#include <thread>

#include "gfx/context.h"
#include "viewer/camera_path.h"
#include "viewer/frame_renderer.h"
#include "viewer/walk.h"

namespace pw::client {

core::Status RunInteractive(const InteractiveOptions& o) {
  if (!gfx::WindowSystemAvailable())
    return core::Fail("--interactive: no window system (DISPLAY unset; xvfb-run works)");
  gfx::ContextOptions co;
  co.backend = "glfw";
  co.width = o.width;
  co.height = o.height;
  co.title = "pw-client";
  PW_TRY_ASSIGN(auto ctx, gfx::CreateContext(co));
  PW_TRY_ASSIGN(auto link, net::ClientLink::Create(o.view_endpoint, o.stats_endpoint, o.curve,
                                                   o.connect_timeout_s));
  std::unique_ptr<viewer::FrameRenderer> preview;
  if (!o.preview_model.empty()) {
    viewer::RenderSettings s;
    s.width = ctx->width();
    s.height = ctx->height();
    s.point_budget = 500'000;
    PW_TRY_ASSIGN(preview, viewer::CreateFrameRenderer(o.preview_model, s));
  }
  viewer::PathRecorder recorder;
  auto clear_color =
      reinterpret_cast<void (*)(float, float, float, float)>(ctx->GetProcAddress("glClearColor"));
  auto clear = reinterpret_cast<void (*)(unsigned)>(ctx->GetProcAddress("glClear"));

  // The same controls and up axis (+z) as pw-server --window (viewer::WalkController).
  viewer::WalkController walk(o.start, 1.0);
  core::View view = o.start;
  uint64_t seq = 0, frames = 0, answered = 0;
  double last_wall_ms = 0;
  // Latency of each answered view: its statistics' arrival minus the send time stamped into it
  // (both on this client's wall clock; the wall echoes the stamp).
  std::vector<double> latency_ms;
  const auto start = std::chrono::steady_clock::now();
  auto last_print = start;
  const double dt = 1.0 / o.rate_hz;
  auto next = start;
  bool run = true;
  while (run && !ctx->ShouldClose()) {
    for (const gfx::Event& e : ctx->PollEvents()) {
      if (e.type == gfx::Event::Type::kClose) run = false;
      if (e.type == gfx::Event::Type::kKey && e.action == 1 && e.key == gfx::kKeyEscape)
        run = false;
      walk.Handle(e);
    }
    walk.Advance(dt);
    view = walk.View(view);

    double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    PW_TRY(link->Send(net::ViewMessage{++seq, WallClockUs(), view}));
    recorder.Add(t, view);
    if (preview) {
      core::View pv = view;
      pv.aspect = double(ctx->width()) / ctx->height();
      if (preview->Render(pv, pv.frustum()).ok()) (void)preview->Display(*ctx);
    } else {
      if (clear_color && clear) {
        clear_color(0.05f, 0.05f, 0.08f, 1.0f);
        clear(0x00004000);  // GL_COLOR_BUFFER_BIT
      }
    }
    (void)ctx->Present();
    ++frames;
    auto now = std::chrono::steady_clock::now();
    if (now - last_print > std::chrono::seconds(1)) {
      std::fprintf(stderr,
                   "\rpw-client: %llu views sent, %llu frames answered, wall %.1f ms, latency "
                   "median %.1f ms p95 %.1f ms, speed %.2f   ",
                   (unsigned long long)seq, (unsigned long long)answered, last_wall_ms,
                   Percentile(latency_ms, 0.5), Percentile(latency_ms, 0.95), walk.speed());
      last_print = now;
    }
    if (o.max_frames && frames >= o.max_frames) run = false;
    next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(dt));
    // Until the next view is due, take statistics as they arrive (so that their latency is
    // measured on arrival, not at the next frame).
    while (true) {
      auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          next - std::chrono::steady_clock::now());
      auto s = link->ReceiveStats(int(std::max<int64_t>(left.count(), 0)));
      if (!s.ok()) return s.error();
      if (s->has_value()) {
        ++answered;
        last_wall_ms = (*s)->wall_ms;
        if ((*s)->send_time_us > 0)
          latency_ms.push_back(double(WallClockUs() - (*s)->send_time_us) / 1000);
      }
      if (std::chrono::steady_clock::now() >= next) break;
    }
  }
  std::fprintf(stderr,
               "\npw-client: %llu views sent, %llu frames answered; latency (publish to "
               "statistics received) median %.2f ms, p95 %.2f ms over %zu frames\n",
               (unsigned long long)seq, (unsigned long long)answered, Percentile(latency_ms, 0.5),
               Percentile(latency_ms, 0.95), latency_ms.size());
  if (o.quit_at_end) PW_TRY(link->Send(net::ControlMessage{++seq, net::Command::kQuit}));
  if (!o.record.empty()) PW_TRY(viewer::WriteCameraPath(o.record, recorder.path()));
  return core::Ok();
}

}  // namespace pw::client
