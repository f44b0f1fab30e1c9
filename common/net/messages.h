// Versioned binary messages between pw-client and pw-server (docs/formats/protocol.md):
// a 12-byte header (magic "PWMS", version, type, payload size) and a fixed little-endian payload.
// Every message is validated on receipt (sizes, finite numbers, ranges); a bad one is rejected
// with a one-line reason and never trusted.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "core/camera.h"
#include "core/result.h"

namespace pw::net {

inline constexpr uint8_t kMagic[4] = {'P', 'W', 'M', 'S'};
inline constexpr uint16_t kVersion = 3;
inline constexpr size_t kHeaderBytes = 12;
inline constexpr size_t kMaxMessageBytes = 64 * 1024;  // larger messages are dropped unread
// Statistics of this many tiles still fit kMaxMessageBytes (12 + 96 + 900 x 72 + 40 bytes).
inline constexpr uint32_t kMaxTiles = 900;

enum class MessageType : uint16_t { kView = 1, kControl = 2, kStats = 3 };

// A view of the whole canvas with its sequence number (frame coherence is checked against it).
struct ViewMessage {
  uint64_t seq = 0;
  int64_t send_time_us = 0;  // client's clock, echoed back in the statistics
  core::View view;
  bool operator==(const ViewMessage& o) const;
};

enum class Command : uint32_t { kQuit = 1 };

struct ControlMessage {
  uint64_t seq = 0;
  Command command = Command::kQuit;
  bool operator==(const ControlMessage&) const = default;
};

// Accuracy of a frame against the exact frame (pw-server --accuracy; the definitions of
// visibility::CompareIds and visibility::SurfaceAccuracy): fractions in [0, 1], or all three
// -1 when not measured.
struct AccuracyStats {
  double all = -1;         // ID buffer: matching pixels / all pixels
  double foreground = -1;  // ID buffer: matching / pixels where either frame shows a point
  double surface = -1;     // depth-based surface accuracy, all pixels
  bool measured() const { return all >= 0; }
  bool operator==(const AccuracyStats&) const = default;
};

struct TileStats {
  uint32_t rank = 0;
  uint32_t ok = 1;        // 0: the render failed (the tile kept its previous image)
  uint64_t view_seq = 0;  // the view this tile rendered
  double render_ms = 0;   // the rank's own render time, draw finished
  uint64_t points_drawn = 0;
  // Rank 0's wait for this tile beyond its render time: the report's arrival on rank 0 minus
  // the broadcast's start minus render_ms (delivery of the view, the rank's start, the way back).
  double wait_ms = 0;
  AccuracyStats accuracy;
  uint64_t foreground_pixels = 0;  // pixels where either frame shows a point (when measured)
  bool operator==(const TileStats&) const = default;
};

// A Sea of Images wall (pw-server --wall --soi): the figures of rank 0's cut cache after this
// frame's update (every rank's cache follows the same observer in the same steps), and how often
// a tile reconstructed from other images than rank 0's. quality_ratio -1 (and the rest 0): the
// wall renders no SOI.
struct SoiStats {
  double quality_ratio = -1;  // soi::CutCache::QualityRatio at the eye (>= 1 by definition)
  uint64_t cut_nodes = 0;     // images in the cut
  uint64_t cache_bytes = 0;   // decoded bytes the cache holds
  uint64_t fetched = 0;       // images fetched (read and decoded) since start
  // Since start: tiles whose three images or barycentric weights differed from rank 0's.
  uint64_t source_mismatches = 0;
  bool measured() const { return quality_ratio >= 0; }
  bool operator==(const SoiStats&) const = default;
};

struct StatsMessage {
  uint64_t frame = 0;        // server frame counter
  uint64_t view_seq = 0;     // the view broadcast for this frame
  int64_t send_time_us = 0;  // echoed from the view
  double wall_ms = 0;        // broadcast to the end of the barrier, on rank 0
  double slowest_tile_ms = 0;
  uint32_t slowest_rank = 0;
  uint64_t points_drawn = 0;          // all tiles together
  uint64_t coherence_violations = 0;  // since start: tiles that rendered another view
  uint64_t dropped_messages = 0;      // since start: malformed or oversized messages
  // The whole wall: the tiles' pixels together (foreground: their foreground pixels together).
  AccuracyStats accuracy;
  std::vector<TileStats> tiles;
  SoiStats soi;  // after the tiles on the wire
  bool operator==(const StatsMessage&) const = default;
};

using Message = std::variant<ViewMessage, ControlMessage, StatsMessage>;

std::vector<uint8_t> Encode(const Message& m);
// `peer` names the sender in error messages ("tcp://127.0.0.1:5560").
core::Result<Message> Decode(const void* data, size_t size, const std::string& peer);

// The whole wall's accuracy from its tiles (each of `pixels_per_tile` pixels): ID and surface
// accuracy weighted by pixels, foreground accuracy by foreground pixels (1 when no tile has
// any); not measured (-1) unless every tile measured it.
AccuracyStats WallAccuracy(const std::vector<TileStats>& tiles, uint64_t pixels_per_tile);

// FNV-1a (64 bit) of the view's encoding: what a rank reports it rendered, so that rank 0 can
// tell a tile that drew another view even under the same sequence number.
uint64_t ViewFingerprint(const ViewMessage& m);

// Checks a view's numbers: finite, unit quaternion (within 1e-3; normalised on decode),
// 0 < fov_y < pi, 0 < aspect <= 1000, 0 < near < far.
core::Status ValidateView(const core::View& v);

}  // namespace pw::net
