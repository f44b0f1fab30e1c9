// pw-server --standalone: the sequential out-of-core renderer of paper 000 section 6 in one
// process (docs/tools/pw-server.md). Offscreen it renders a camera path (or an orbit) to PNG
// frames with per-frame statistics; with --window it is an interactive walkthrough.
#pragma once

#include <cstdint>
#include <string>

#include "viewer/frame_renderer.h"

namespace CLI {
class App;
}

namespace pw::server {

struct StandaloneOptions {
  std::string model;      // model directory
  std::string soi;        // or: a Sea of Images file (server/soi_view.h)
  std::string path;       // camera path file (docs/formats/camera-path.md)
  int orbit = 0;          // or: N frames circling the model's bounds
  std::string out;        // output directory: frame_NNNNN.png, stats.json
  bool window = false;    // interactive walkthrough (GLFW window)
  int window_frames = 0;  // --window: quit after this many frames (0: run until closed)
  std::string record;     // --window: write the flown path to this file at the end
  double fps = 30;        // path playback rate (frames per second of path time)
  double fov_deg = 60;    // vertical field of view of --orbit and of the walkthrough
  int max_frames = 0;     // render at most this many frames (0: the whole path)
  bool no_png = false;    // statistics only
  bool json = false;      // one-line JSON summary on stdout
  uint64_t cache_mb = 512;
  bool soi_sync = false;     // --soi: update the cut cache on the render thread, no frame clock
  double soi_read_mbps = 0;  // --soi: disk-speed emulation of the frame reads, MB/s (0 = off)
  viewer::RenderSettings render;
};

// Declares every standalone option on `app` (the main adds --standalone itself).
void AddStandaloneOptions(CLI::App& app, StandaloneOptions& o);
// Runs it; prints one-line errors "pw-server: <where>: <what>" and returns the exit code.
int RunStandalone(const StandaloneOptions& o);

}  // namespace pw::server
