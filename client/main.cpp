// pw-client: drives the display wall. Headless playback of a camera path or an orbit, at real
// time or paced by the wall, with per-frame statistics saved as JSON/CSV.
#include <unistd.h>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include <CLI/CLI.hpp>

#include "client/interactive.h"
#include "client/playback.h"
#include "core/progress.h"
#include "core/version.h"
#include "viewer/camera_path.h"
#include "wall/wall_config.h"

namespace {

int Fail(const std::string& msg) {
  std::fprintf(stderr, "pw-client: %s\n", msg.c_str());
  return 1;
}

bool WriteFile(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  return bool(f);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "pw-client: sends views to the display wall (pw-server) over ZeroMQ and collects its frame "
      "statistics. Headless: plays a camera path or an orbit at real time (--rate) or as fast as "
      "the wall renders (--paced)."};
  app.set_version_flag("--version", std::string("pw-client ") + pw::core::Version());
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  std::string config, view_ep, stats_ep, path_file, record, stats_json, stats_csv;
  pw::client::PlaybackOptions o;
  std::vector<double> center{0, 0, 0};
  double radius = 3, height = 0.5, period = 0, fov_deg = 60, near_plane = 0.05, far_plane = 1000;
  bool json = false, interactive = false;
  std::string keygen_dir, curve_secret;
  app.add_option("--config", config, "Wall configuration: endpoints and CURVE keys")
      ->check(CLI::ExistingFile);
  app.add_option("--view-endpoint", view_ep,
                 "Bind views here (default: config or tcp://127.0.0.1:5560)");
  app.add_option("--stats-endpoint", stats_ep,
                 "Bind statistics here (default: config or tcp://127.0.0.1:5561)");
  app.add_option("--path", path_file, "Camera path file to play (docs/formats/camera-path.md)");
  app.add_option("--orbit-center", center, "Orbit centre x y z")->expected(3);
  app.add_option("--orbit-radius", radius, "Orbit radius")->capture_default_str();
  app.add_option("--orbit-height", height, "Orbit height above the centre (+z up)")
      ->capture_default_str();
  app.add_option("--orbit-period", period, "Seconds per turn (default: the whole run)");
  app.add_option("--fov", fov_deg, "Vertical field of view in degrees (the wall may override)")
      ->check(CLI::Range(0.1, 179.0))
      ->capture_default_str();
  app.add_option("--near", near_plane, "Near plane")->capture_default_str();
  app.add_option("--far", far_plane, "Far plane")->capture_default_str();
  app.add_flag("--paced", o.paced, "As fast as the wall renders: each view waits for its frame");
  app.add_option("--rate", o.rate_hz, "Views per second (real time), path frame rate (paced)")
      ->check(CLI::Range(0.01, 10000.0))
      ->capture_default_str();
  app.add_option("--frames", o.frames, "Views to send")->capture_default_str();
  app.add_option("--duration", o.duration_s, "Real time: seconds to play (overrides --frames)");
  app.add_option("--stats-timeout", o.stats_timeout_s,
                 "Paced: resend a view after this many seconds")
      ->capture_default_str();
  app.add_option("--wait-servers", o.wait_subscribers,
                 "Wait for this many subscribed walls (0: none)")
      ->capture_default_str();
  app.add_option("--connect-timeout", o.connect_timeout_s,
                 "Seconds to wait for the wall (and for a busy endpoint to be released)")
      ->capture_default_str();
  app.add_flag("--quit", o.quit_at_end, "Tell the wall to quit at the end");
  app.add_option("--stats-json", stats_json, "Save the summary and per-frame statistics as JSON");
  app.add_option("--stats-csv", stats_csv, "Save per-frame statistics as CSV");
  app.add_option("--record", record, "Save the views sent as a camera path");
  app.add_flag("--json", json, "Print the summary as JSON on stdout");
  app.add_option("--curve-keygen", keygen_dir,
                 "Make two key pairs: write DIR/server.secret (for the wall's rank 0 host) and "
                 "DIR/client.secret (for this client only), print the [curve] section for the "
                 "wall config and exit");
  app.add_option("--curve-secret", curve_secret,
                 "The client's CURVE secret key file (needed when the config has [curve]; "
                 "never on the render hosts)");
  app.add_flag("--interactive", interactive,
               "GLFW window: W/S/A/D move, Q/E down/up, arrows or left-drag look, +/- or wheel "
               "speed, Escape quits; views are published at --rate");
  std::string preview;
  uint64_t window_frames = 0;
  app.add_option("--preview", preview,
                 "Interactive: model directory for a local preview in the window");
  app.add_option("--window-frames", window_frames, "Interactive: close after N frames (scripts)");
  CLI11_PARSE(app, argc, argv);

  if (!keygen_dir.empty()) {
    auto s = pw::net::CurveKeyPair();
    if (!s.ok()) return Fail(s.error().message);
    auto c = pw::net::CurveKeyPair();
    if (!c.ok()) return Fail(c.error().message);
    const std::string server_file = keygen_dir + "/server.secret";
    const std::string client_file = keygen_dir + "/client.secret";
    if (auto st = pw::net::WriteCurveSecret(server_file, s->second); !st.ok())
      return Fail(st.error().message);
    if (auto st = pw::net::WriteCurveSecret(client_file, c->second); !st.ok())
      return Fail(st.error().message);
    std::printf(
        "# %s: copy to rank 0's host only; %s: keep with pw-client (--curve-secret)\n"
        "[curve]\nserver_public = \"%s\"\nclient_public = \"%s\"\n"
        "server_secret_file = \"%s\"\n",
        server_file.c_str(), client_file.c_str(), s->first.c_str(), c->first.c_str(),
        server_file.c_str());
    return 0;
  }

  o.view_endpoint = "tcp://127.0.0.1:5560";
  o.stats_endpoint = "tcp://127.0.0.1:5561";
  if (!config.empty()) {
    auto c = pw::wall::LoadWallConfig(config);
    if (!c.ok()) return Fail(c.error().message);
    o.view_endpoint = c->view_endpoint;
    o.stats_endpoint = c->stats_endpoint;
    if (c->curve.enabled()) {
      if (curve_secret.empty())
        return Fail(config +
                    ": the wall uses CURVE keys: give the client's secret key file with "
                    "--curve-secret FILE");
      auto secret = pw::net::ReadCurveSecret(curve_secret);
      if (!secret.ok()) return Fail(secret.error().message);
      // The client holds its own secret and the wall's public key, never the wall's secret.
      o.curve = {c->curve.server_public, "", c->curve.client_public, *secret};
    }
    // The client binds: a host name in the config is where the servers find us; bind all.
    for (std::string* e : {&o.view_endpoint, &o.stats_endpoint})
      if (e->rfind("tcp://", 0) == 0 && e->find("127.0.0.1") == std::string::npos &&
          e->find("localhost") == std::string::npos)
        *e = "tcp://*" + e->substr(e->rfind(':'));
  }
  if (!curve_secret.empty() && !o.curve.enabled())
    return Fail("--curve-secret needs --config with a wall config that has a [curve] section");
  if (!view_ep.empty()) o.view_endpoint = view_ep;
  if (!stats_ep.empty()) o.stats_endpoint = stats_ep;

  const double fov = fov_deg * M_PI / 180;
  if (interactive) {
    pw::client::InteractiveOptions io;
    io.view_endpoint = o.view_endpoint;
    io.stats_endpoint = o.stats_endpoint;
    io.curve = o.curve;
    io.rate_hz = o.rate_hz;
    io.start = pw::client::OrbitSource({center[0], center[1], center[2]}, radius, height, 1.0, fov,
                                       near_plane, far_plane)(0, 0);
    io.preview_model = preview;
    io.max_frames = window_frames;
    io.record = record;
    io.connect_timeout_s = o.connect_timeout_s;
    io.quit_at_end = o.quit_at_end;
    if (auto st = pw::client::RunInteractive(io); !st.ok()) return Fail(st.error().message);
    return 0;
  }
  pw::client::ViewSource source;
  if (!path_file.empty()) {
    auto p = pw::viewer::ReadCameraPath(path_file);
    if (!p.ok()) return Fail(p.error().message);
    auto path = std::make_shared<pw::viewer::CameraPath>(std::move(*p));
    double t0 = path->keys.front().time;
    source = [path, t0, near_plane, far_plane](double t, uint64_t) {
      return path->ViewAt(t0 + t, 4.0 / 3.0, near_plane, far_plane);
    };
    if (o.duration_s <= 0 && !app.count("--frames")) o.frames = path->FrameTimes(o.rate_hz).size();
  } else {
    if (period <= 0) period = o.duration_s > 0 ? o.duration_s : double(o.frames) / o.rate_hz;
    source = pw::client::OrbitSource({center[0], center[1], center[2]}, radius, height, period, fov,
                                     near_plane, far_plane);
  }

  pw::core::ProgressLine line;
  auto r = pw::client::Play(o, source, [&](uint64_t done, uint64_t total) {
    line({"frames", done, total, "frames"});
  });
  line.Finish();
  if (!r.ok()) return Fail(r.error().message);
  if (!stats_json.empty() && !WriteFile(stats_json, pw::client::SummaryJson(*r, true)))
    return Fail(stats_json + ": cannot write");
  if (!stats_csv.empty() && !WriteFile(stats_csv, pw::client::FramesCsv(*r)))
    return Fail(stats_csv + ": cannot write");
  if (!record.empty()) {
    pw::viewer::PathRecorder rec;
    for (const auto& f : r->frames) rec.Add(f.t_path, f.view);
    if (auto st = pw::viewer::WriteCameraPath(record, rec.path()); !st.ok())
      return Fail(st.error().message);
  }
  if (json)
    std::printf("%s\n", pw::client::SummaryJson(*r, false).c_str());
  else {
    uint64_t answered = 0;
    for (const auto& f : r->frames) answered += f.answered;
    std::fprintf(stderr, "pw-client: %zu views sent, %llu frames answered in %.2f s\n",
                 r->frames.size(), (unsigned long long)answered, r->elapsed_s);
  }
  return 0;
}
