// pw-client's window mode: keyboard/mouse navigation in a GLFW window (pw::gfx), publishing views
// at a fixed rate, optionally with a small local preview of the model (pw::viewer).
#pragma once

#include <string>

#include "core/camera.h"
#include "core/result.h"
#include "net/transport.h"

namespace pw::client {

struct InteractiveOptions {
  std::string view_endpoint, stats_endpoint;
  net::CurveKeys curve;
  double rate_hz = 30;
  core::View start;           // initial view
  std::string preview_model;  // empty: no preview (the window shows the frame rate only)
  int width = 640, height = 480;
  uint64_t max_frames = 0;  // close after this many frames (scripts, tests); 0 = until Escape
  std::string record;       // write the flown path here at the end
  bool quit_at_end = false;
  double connect_timeout_s = 30;  // also how long a busy endpoint is waited for
};

// Returns an error when no window system is reachable or the build lacks pw::gfx.
core::Status RunInteractive(const InteractiveOptions& o);

}  // namespace pw::client
