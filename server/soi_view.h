// pw-server --standalone --soi SOI --path P: Sea of Images walkthrough on the cpu (docs/tools/
// pw-server.md): per frame the cut cache follows the path's eye, the Delaunay triangle of the cut
// around it picks three images, and they are warped through the proxy and blended into a planar
// frame (common/soi/reconstruct.h). Frames go to OUT/frame_NNNNN.png with OUT/stats.json.
#pragma once

#include <cstdint>
#include <string>

namespace pw::server {

struct SoiViewOptions {
  std::string soi, path, out;
  int width = 640, height = 480;
  double fps = 30;
  int max_frames = 0;
  uint64_t cache_mb = 512;
  bool no_png = false, json = false;
};

// Prints one-line errors "pw-server: <where>: <what>" and returns the exit code.
int RunSoiView(const SoiViewOptions& o);

}  // namespace pw::server
