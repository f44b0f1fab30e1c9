// pw-server --standalone --soi SOI --path P: Sea of Images walkthrough on the cpu (docs/tools/
// pw-server.md): the cut cache follows the path's eye on its own thread (or, with `sync`, one
// update per frame on the render thread), the Delaunay triangle of the cut around the eye picks
// three images, and they are warped through the proxy and blended into a planar frame
// (common/soi/reconstruct.h). Frames go to OUT/frame_NNNNN.png with OUT/stats.json.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace pw::server {

struct SoiViewOptions {
  std::string soi, path, out;
  int width = 640, height = 480;
  double fps = 30;
  int max_frames = 0;
  uint64_t cache_mb = 512;
  bool no_png = false, json = false;
  // One cache update per frame on the render thread and no frame clock: frames and statistics
  // depend on the path alone (tests); otherwise the cache thread runs and frames keep to --fps.
  bool sync = false;
  uint64_t read_bytes_per_second = 0;  // disk-speed emulation of the frame reads (0 = off)
  int threads = 0;                     // reconstruction threads (0: the machine's cores)
};

// Prints one-line errors "pw-server: <where>: <what>" and returns the exit code.
int RunSoiView(const SoiViewOptions& o);

}  // namespace pw::server
