#include "client/interactive.h"

#include <vector>

#include "client/playback.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>
#include <thread>

#ifdef PW_HAVE_GFX
#include "gfx/context.h"
#endif
#ifdef PW_HAVE_VIEWER
#include "viewer/camera_path.h"
#include "viewer/frame_renderer.h"
#endif

namespace pw::client {

#ifndef PW_HAVE_GFX
core::Status RunInteractive(const InteractiveOptions&) {
  return core::Fail("--interactive: this build has no graphics context library (common/gfx)");
}
#else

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
#ifdef PW_HAVE_VIEWER
  std::unique_ptr<viewer::FrameRenderer> preview;
  if (!o.preview_model.empty()) {
    viewer::RenderSettings s;
    s.width = ctx->width();
    s.height = ctx->height();
    s.point_budget = 500'000;
    PW_TRY_ASSIGN(preview, viewer::CreateFrameRenderer(o.preview_model, s));
  }
  viewer::PathRecorder recorder;
#endif
  auto clear_color =
      reinterpret_cast<void (*)(float, float, float, float)>(ctx->GetProcAddress("glClearColor"));
  auto clear = reinterpret_cast<void (*)(unsigned)>(ctx->GetProcAddress("glClear"));

  core::View view = o.start;
  // Yaw/pitch from the start orientation's forward axis.
  core::Vec3d fwd = core::Rotate(view.orientation, {0, 0, -1});
  double yaw = std::atan2(-fwd.x, -fwd.z), pitch = std::asin(std::clamp(fwd.y, -1.0, 1.0));
  double speed = 1.0;  // units per second
  std::set<int> held;
  bool dragging = false;
  double mx = 0, my = 0;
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
      using T = gfx::Event::Type;
      if (e.type == T::kClose) run = false;
      if (e.type == T::kKey) {
        if (e.action == 1) held.insert(e.key);
        if (e.action == 0) held.erase(e.key);
        if (e.action == 1 && e.key == gfx::kKeyEscape) run = false;
        if (e.action == 1 && (e.key == '=' || e.key == '+')) speed *= 1.5;
        if (e.action == 1 && e.key == '-') speed /= 1.5;
      }
      if (e.type == T::kMouseButton && e.key == 0) dragging = e.action == 1;
      if (e.type == T::kMouseMove) {
        if (dragging) {
          yaw -= (e.x - mx) * 0.005;
          pitch = std::clamp(pitch - (e.y - my) * 0.005, -1.5, 1.5);
        }
        mx = e.x;
        my = e.y;
      }
      if (e.type == T::kScroll) speed *= e.y > 0 ? 1.25 : 0.8;
    }
    if (held.count(gfx::kKeyLeft)) yaw += 1.5 * dt;
    if (held.count(gfx::kKeyRight)) yaw -= 1.5 * dt;
    if (held.count(gfx::kKeyUp)) pitch = std::min(1.5, pitch + 1.0 * dt);
    if (held.count(gfx::kKeyDown)) pitch = std::max(-1.5, pitch - 1.0 * dt);
    core::Vec3d f{-std::sin(yaw) * std::cos(pitch), std::sin(pitch),
                  -std::cos(yaw) * std::cos(pitch)};
    core::Vec3d right = core::Normalized(core::Cross(f, {0, 1, 0}));
    core::Vec3d move;
    if (held.count('W')) move += f;
    if (held.count('S')) move -= f;
    if (held.count('D')) move += right;
    if (held.count('A')) move -= right;
    if (held.count('E') || held.count(gfx::kKeyPageUp)) move += core::Vec3d{0, 1, 0};
    if (held.count('Q') || held.count(gfx::kKeyPageDown)) move -= core::Vec3d{0, 1, 0};
    view.position += move * (speed * dt);
    view.orientation = core::LookRotation(f, {0, 1, 0});

    double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    PW_TRY(link->Send(net::ViewMessage{++seq, WallClockUs(), view}));
#ifdef PW_HAVE_VIEWER
    recorder.Add(t, view);
    if (preview) {
      core::View pv = view;
      pv.aspect = double(ctx->width()) / ctx->height();
      if (preview->Render(pv, pv.frustum()).ok()) (void)preview->Display(*ctx);
    } else
#endif
    {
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
                   Percentile(latency_ms, 0.5), Percentile(latency_ms, 0.95), speed);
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
#ifdef PW_HAVE_VIEWER
  if (!o.record.empty()) PW_TRY(viewer::WriteCameraPath(o.record, recorder.path()));
#else
  if (!o.record.empty()) return core::Fail(o.record, ": recording needs the viewer library");
#endif
  return core::Ok();
}
#endif

}  // namespace pw::client
