// pw-client's headless side: plays a camera path (or an orbit) to the wall, at real time or as
// fast as the wall renders, and collects the statistics the wall sends back.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/result.h"
#include "net/transport.h"

namespace pw::client {

// A view source: the view at time t (seconds) of frame k.
using ViewSource = std::function<core::View(double t, uint64_t k)>;

// Circle of `radius` around `center` at `height` above it (+z up), one turn per `period_s`,
// looking at the centre: viewer::OrbitKey, the orbit every pointwall tool uses.
ViewSource OrbitSource(const core::Vec3d& center, double radius, double height, double period_s,
                       double fov_y, double near_plane, double far_plane);

struct PlaybackOptions {
  std::string view_endpoint, stats_endpoint;
  net::CurveKeys curve;
  bool paced = false;          // wait for each frame's statistics before the next view
  double rate_hz = 30;         // real-time mode: views per second
  uint64_t frames = 100;       // views to send (paced), or rate * duration (real time)
  double duration_s = 0;       // real time: overrides frames when > 0
  double stats_timeout_s = 2;  // paced: resend after this long without the frame's statistics
  int wait_subscribers = 1;    // servers (rank 0s) to wait for before sending
  double connect_timeout_s = 30;
  bool quit_at_end = false;
  double settle_s = 1.0;  // real time: keep collecting statistics this long at the end
};

struct FrameRecord {
  uint64_t seq = 0;
  double send_s = 0;  // since the start of playback
  double t_path = 0;  // path time of the view
  core::View view;
  bool answered = false;  // statistics arrived
  double latency_ms = 0;  // send -> statistics received (frame end + the way back)
  net::StatsMessage stats;
};

struct PlaybackResult {
  std::vector<FrameRecord> frames;
  uint64_t resends = 0;        // paced: views sent again after a stats timeout
  uint64_t stats_dropped = 0;  // malformed statistics messages
  double elapsed_s = 0;
};

core::Result<PlaybackResult> Play(
    const PlaybackOptions& o, const ViewSource& source,
    const std::function<void(uint64_t done, uint64_t total)>& progress = {});

// The client's wall clock in microseconds: the send time stamped into each view, echoed back in
// its statistics (latency = arrival of the statistics - send time, on the client's clock).
int64_t WallClockUs();
// The p-quantile (0..1) of v, nearest rank; 0 for an empty v.
double Percentile(std::vector<double> v, double p);

// Statistics files: one JSON document (summary + frames) or CSV (one line per frame).
std::string SummaryJson(const PlaybackResult& r, bool with_frames);
std::string FramesCsv(const PlaybackResult& r);

}  // namespace pw::client
