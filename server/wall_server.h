// pw-server's display-wall mode: one MPI rank per tile (paper 000 section 7;
// docs/algorithms.md section 6).
// Rank 0 takes the newest view from the client and sends it to every rank; every rank renders
// its tile with its own off-axis frustum and reports to rank 0, whose receipt of all reports ends
// the frame (with windows a barrier before the swap, so that all tiles change together); then
// tiles are presented or written; rank 0 sends the frame's statistics back to the client.
#pragma once

#include <cstdint>
#include <string>

#include "server/test_renderer.h"
#include "viewer/frame_renderer.h"

namespace pw::server {

struct WallServerOptions {
  std::string wall_config;
  std::string renderer = "model";  // "model" (viewer::CreateFrameRenderer) or "test"
  // A Sea of Images file instead of a model (server/wall_soi.h): every rank opens this path and
  // reconstructs its tile; the cut cache holds render.cache_bytes of decoded images per rank.
  std::string soi;
  viewer::RenderSettings render;  // width/height come from the wall config
  TestSceneOptions test_scene;
  std::string view_endpoint, stats_endpoint;  // override the config when set
  std::string write_tiles;                    // directory: each rank writes its tile per frame
  std::string write_wall;                     // directory: rank 0 writes the stitched canvas
  uint64_t max_frames = 0;                    // 0: until a quit message
  int poll_ms = 50;                           // idle heartbeat between broadcasts
  // cpu backend draw threads per rank; 0: the host's cores shared among the ranks on that host
  // (at least 1), so that ranks on one machine do not oversubscribe its cores.
  int cpu_threads = 0;
  // A collective waiting longer than max(hang_timeout_s, hang_factor x the median slowest tile
  // time of recent frames) ends the job, naming the rank that is missing.
  double hang_timeout_s = 20;
  double hang_factor = 10;
  bool check_model = true;
  std::string status_dir;  // each rank writes rank<r>.pid there (tests)
  bool json = false;       // summary as one JSON line on rank 0
  // Tiles in windows (GLFW on the tile's display): "auto" = windows when the config says
  // fullscreen and a window system is reachable, else offscreen; "window" (windowed at the
  // tile's window_x/y, or fullscreen per the config); "offscreen" (EGL/cpu, the default for tests).
  std::string present = "auto";
};

// Runs the whole MPI job for this process (MPI_Init .. MPI_Finalize); returns the exit code.
int RunWallServer(int argc, char** argv, const WallServerOptions& o);

}  // namespace pw::server
