#include "net/messages.h"

#include <bit>
#include <cmath>
#include <cstring>

#include "core/format.h"

namespace pw::net {

using core::Fail;

static_assert(std::endian::native == std::endian::little,
              "the wire format is little-endian; add byte swapping for this platform");

bool ViewMessage::operator==(const ViewMessage& o) const {
  const core::View &a = view, &b = o.view;
  return seq == o.seq && send_time_us == o.send_time_us && a.position == b.position &&
         a.orientation == b.orientation && a.fov_y == b.fov_y && a.aspect == b.aspect &&
         a.near_plane == b.near_plane && a.far_plane == b.far_plane;
}

namespace {

constexpr size_t kViewPayload = 8 + 8 + 3 * 8 + 4 * 8 + 4 * 8;     // 104
constexpr size_t kControlPayload = 8 + 4;                          // 12
constexpr size_t kStatsFixed = 8 * 4 + 8 + 4 + 8 * 3 + 8 * 3 + 4;  // 96
constexpr size_t kTileBytes = 4 + 4 + 8 + 8 + 8 + 8 + 8 * 3 + 8;   // 72
constexpr size_t kSoiBytes = 8 * 5;                                // 40, after the tiles
constexpr size_t kStatsAccuracyOffset = kHeaderBytes + 68;         // whole-wall accuracy
constexpr size_t kViewFieldsOffset = kHeaderBytes + 16;            // position.x, then 10 doubles

class Writer {
 public:
  template <class T>
  void Put(T v) {
    uint8_t b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    out.insert(out.end(), b, b + sizeof(T));
  }
  std::vector<uint8_t> out;
};

class Reader {
 public:
  explicit Reader(const uint8_t* p) : p_(p) {}
  template <class T>
  T Get() {  // callers check sizes first
    T v;
    std::memcpy(&v, p_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  size_t pos() const { return pos_; }

 private:
  const uint8_t* p_;
  size_t pos_ = 0;
};

void PutHeader(Writer& w, MessageType t, size_t payload) {
  for (uint8_t c : kMagic) w.Put<uint8_t>(c);
  w.Put<uint16_t>(kVersion);
  w.Put<uint16_t>(uint16_t(t));
  w.Put<uint32_t>(uint32_t(payload));
}

// Checks a view; on failure `field` is the index of the offending double in wire order
// (position x y z, orientation w x y z, fov_y, aspect, near, far).
core::Status CheckView(const core::View& v, int& field) {
  const double nums[] = {v.position.x,    v.position.y,    v.position.z,    v.orientation.w,
                         v.orientation.x, v.orientation.y, v.orientation.z, v.fov_y,
                         v.aspect,        v.near_plane,    v.far_plane};
  const char* names[] = {"position.x",
                         "position.y",
                         "position.z",
                         "orientation.w",
                         "orientation.x",
                         "orientation.y",
                         "orientation.z",
                         "fov_y",
                         "aspect",
                         "near",
                         "far"};
  for (field = 0; field < 11; ++field)
    if (!std::isfinite(nums[field])) return Fail("view ", names[field], " is not finite");
  const core::Quat& q = v.orientation;
  double qn = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  field = 3;
  if (std::abs(qn - 1) > 1e-3)
    return Fail("view orientation is not a unit quaternion (norm ", core::FormatNumber(qn), ")");
  field = 7;
  if (!(v.fov_y > 0 && v.fov_y < M_PI))
    return Fail("view fov_y ", core::FormatNumber(v.fov_y), " is outside (0, pi)");
  field = 8;
  if (!(v.aspect > 0 && v.aspect <= 1000))
    return Fail("view aspect ", core::FormatNumber(v.aspect), " is outside (0, 1000]");
  field = v.near_plane > 0 ? 10 : 9;
  if (!(v.near_plane > 0 && v.far_plane > v.near_plane))
    return Fail("view near ", core::FormatNumber(v.near_plane), " / far ",
                core::FormatNumber(v.far_plane), " are not 0 < near < far");
  for (field = 0; field < 3; ++field)
    if (std::abs(nums[field]) > 1e12) return Fail("view ", names[field], " is beyond 1e12");
  field = -1;
  return core::Ok();
}

void PutAccuracy(Writer& w, const AccuracyStats& a) {
  w.Put(a.all);
  w.Put(a.foreground);
  w.Put(a.surface);
}

AccuracyStats GetAccuracy(Reader& r) {
  AccuracyStats a;
  a.all = r.Get<double>();
  a.foreground = r.Get<double>();
  a.surface = r.Get<double>();
  return a;
}

// Either all three are -1 (not measured) or all three are in [0, 1]; `bad_field` is the index
// of the offending one.
bool AccuracyValid(const AccuracyStats& a, int& bad_field) {
  const double v[] = {a.all, a.foreground, a.surface};
  const bool unmeasured = v[0] == -1;
  for (bad_field = 0; bad_field < 3; ++bad_field) {
    const double x = v[bad_field];
    if (unmeasured ? x != -1 : !(x >= 0 && x <= 1)) return false;
  }
  bad_field = -1;
  return true;
}

}  // namespace

AccuracyStats WallAccuracy(const std::vector<TileStats>& tiles, uint64_t pixels_per_tile) {
  AccuracyStats a;
  if (tiles.empty()) return a;
  double all = 0, surface = 0, fg_right = 0, pixels = 0, fg = 0;
  for (const TileStats& t : tiles) {
    if (!t.accuracy.measured()) return {};
    all += t.accuracy.all * double(pixels_per_tile);
    surface += t.accuracy.surface * double(pixels_per_tile);
    fg_right += t.accuracy.foreground * double(t.foreground_pixels);
    fg += double(t.foreground_pixels);
    pixels += double(pixels_per_tile);
  }
  a.all = pixels > 0 ? all / pixels : 1.0;
  a.surface = pixels > 0 ? surface / pixels : 1.0;
  a.foreground = fg > 0 ? fg_right / fg : 1.0;
  return a;
}

core::Status ValidateView(const core::View& v) {
  int field = -1;
  return CheckView(v, field);
}

std::vector<uint8_t> Encode(const Message& m) {
  Writer w;
  if (auto* v = std::get_if<ViewMessage>(&m)) {
    PutHeader(w, MessageType::kView, kViewPayload);
    w.Put(v->seq);
    w.Put(v->send_time_us);
    const core::View& x = v->view;
    for (double d :
         {x.position.x, x.position.y, x.position.z, x.orientation.w, x.orientation.x,
          x.orientation.y, x.orientation.z, x.fov_y, x.aspect, x.near_plane, x.far_plane})
      w.Put(d);
  } else if (auto* c = std::get_if<ControlMessage>(&m)) {
    PutHeader(w, MessageType::kControl, kControlPayload);
    w.Put(c->seq);
    w.Put(uint32_t(c->command));
  } else {
    const auto& s = std::get<StatsMessage>(m);
    PutHeader(w, MessageType::kStats, kStatsFixed + kTileBytes * s.tiles.size() + kSoiBytes);
    w.Put(s.frame);
    w.Put(s.view_seq);
    w.Put(s.send_time_us);
    w.Put(s.wall_ms);
    w.Put(s.slowest_tile_ms);
    w.Put(s.slowest_rank);
    w.Put(s.points_drawn);
    w.Put(s.coherence_violations);
    w.Put(s.dropped_messages);
    PutAccuracy(w, s.accuracy);
    w.Put(uint32_t(s.tiles.size()));
    for (const TileStats& t : s.tiles) {
      w.Put(t.rank);
      w.Put(t.ok);
      w.Put(t.view_seq);
      w.Put(t.render_ms);
      w.Put(t.points_drawn);
      w.Put(t.wait_ms);
      PutAccuracy(w, t.accuracy);
      w.Put(t.foreground_pixels);
    }
    w.Put(s.soi.quality_ratio);
    w.Put(s.soi.cut_nodes);
    w.Put(s.soi.cache_bytes);
    w.Put(s.soi.fetched);
    w.Put(s.soi.source_mismatches);
  }
  return std::move(w.out);
}

uint64_t ViewFingerprint(const ViewMessage& m) {
  uint64_t h = 14695981039346656037ull;
  for (uint8_t b : Encode(m)) h = (h ^ b) * 1099511628211ull;
  return h;
}

core::Result<Message> Decode(const void* data, size_t size, const std::string& peer) {
  const auto* p = static_cast<const uint8_t*>(data);
  auto bad = [&](size_t offset, const std::string& what) {
    return Fail(peer, ": offset ", std::to_string(offset), ": ", what);
  };
  if (size > kMaxMessageBytes)
    return bad(0, "message of " + std::to_string(size) + " bytes exceeds the limit of " +
                      std::to_string(kMaxMessageBytes));
  if (size < kHeaderBytes)
    return bad(0, "truncated header: " + std::to_string(size) + " of " +
                      std::to_string(kHeaderBytes) + " bytes");
  if (std::memcmp(p, kMagic, 4) != 0) return bad(0, "bad magic (not a pointwall message)");
  Reader r(p + 4);
  uint16_t version = r.Get<uint16_t>();
  uint16_t type = r.Get<uint16_t>();
  uint32_t payload = r.Get<uint32_t>();
  if (version != kVersion)
    return bad(4, "protocol version " + std::to_string(version) + ", expected " +
                      std::to_string(kVersion));
  if (size_t(payload) != size - kHeaderBytes)
    return bad(8, "payload size field says " + std::to_string(payload) + " bytes but " +
                      std::to_string(size - kHeaderBytes) + " follow");
  Reader b(p + kHeaderBytes);
  switch (MessageType(type)) {
    case MessageType::kView: {
      if (payload != kViewPayload)
        return bad(8, "view payload of " + std::to_string(payload) + " bytes, expected " +
                          std::to_string(kViewPayload));
      ViewMessage v;
      v.seq = b.Get<uint64_t>();
      v.send_time_us = b.Get<int64_t>();
      core::View& x = v.view;
      x.position.x = b.Get<double>();
      x.position.y = b.Get<double>();
      x.position.z = b.Get<double>();
      x.orientation.w = b.Get<double>();
      x.orientation.x = b.Get<double>();
      x.orientation.y = b.Get<double>();
      x.orientation.z = b.Get<double>();
      x.fov_y = b.Get<double>();
      x.aspect = b.Get<double>();
      x.near_plane = b.Get<double>();
      x.far_plane = b.Get<double>();
      int field = -1;
      if (auto st = CheckView(x, field); !st.ok())
        return bad(kViewFieldsOffset + 8 * size_t(field), st.error().message);
      x.orientation = core::Normalized(x.orientation);
      return Message(v);
    }
    case MessageType::kControl: {
      if (payload != kControlPayload)
        return bad(8, "control payload of " + std::to_string(payload) + " bytes, expected " +
                          std::to_string(kControlPayload));
      ControlMessage c;
      c.seq = b.Get<uint64_t>();
      uint32_t cmd = b.Get<uint32_t>();
      if (cmd != uint32_t(Command::kQuit))
        return bad(kHeaderBytes + 8, "unknown control command " + std::to_string(cmd));
      c.command = Command(cmd);
      return Message(c);
    }
    case MessageType::kStats: {
      if (payload < kStatsFixed + kSoiBytes)
        return bad(8, "stats payload of " + std::to_string(payload) + " bytes is shorter than " +
                          std::to_string(kStatsFixed + kSoiBytes));
      StatsMessage s;
      s.frame = b.Get<uint64_t>();
      s.view_seq = b.Get<uint64_t>();
      s.send_time_us = b.Get<int64_t>();
      s.wall_ms = b.Get<double>();
      s.slowest_tile_ms = b.Get<double>();
      s.slowest_rank = b.Get<uint32_t>();
      s.points_drawn = b.Get<uint64_t>();
      s.coherence_violations = b.Get<uint64_t>();
      s.dropped_messages = b.Get<uint64_t>();
      s.accuracy = GetAccuracy(b);
      uint32_t n = b.Get<uint32_t>();
      if (n > kMaxTiles)
        return bad(kHeaderBytes + kStatsFixed - 4,
                   "tile count " + std::to_string(n) + " exceeds " + std::to_string(kMaxTiles));
      if (payload != kStatsFixed + size_t(n) * kTileBytes + kSoiBytes)
        return bad(8, "stats payload of " + std::to_string(payload) + " bytes does not hold " +
                          std::to_string(n) + " tiles (" +
                          std::to_string(kStatsFixed + size_t(n) * kTileBytes + kSoiBytes) +
                          " bytes)");
      if (!std::isfinite(s.wall_ms) || s.wall_ms < 0)
        return bad(kHeaderBytes + 24, "frame times must be finite and non-negative (wall_ms)");
      if (!std::isfinite(s.slowest_tile_ms) || s.slowest_tile_ms < 0)
        return bad(kHeaderBytes + 32,
                   "frame times must be finite and non-negative (slowest_tile_ms)");
      if (n > 0 && s.slowest_rank >= n)
        return bad(kHeaderBytes + 40, "slowest rank " + std::to_string(s.slowest_rank) +
                                          " is not among the " + std::to_string(n) + " tiles");
      if (int f = -1; !AccuracyValid(s.accuracy, f))
        return bad(kStatsAccuracyOffset + 8 * size_t(f),
                   "wall accuracy must be three fractions in [0, 1] or three -1 (not measured)");
      s.tiles.resize(n);
      for (uint32_t k = 0; k < n; ++k) {
        TileStats& t = s.tiles[k];
        size_t off = kHeaderBytes + b.pos();
        t.rank = b.Get<uint32_t>();
        t.ok = b.Get<uint32_t>();
        t.view_seq = b.Get<uint64_t>();
        t.render_ms = b.Get<double>();
        t.points_drawn = b.Get<uint64_t>();
        t.wait_ms = b.Get<double>();
        t.accuracy = GetAccuracy(b);
        t.foreground_pixels = b.Get<uint64_t>();
        if (t.ok > 1) return bad(off + 4, "tile " + std::to_string(k) + ": ok flag must be 0 or 1");
        if (!std::isfinite(t.render_ms) || t.render_ms < 0)
          return bad(off + 16,
                     "tile " + std::to_string(k) + ": render time must be finite and non-negative");
        if (!std::isfinite(t.wait_ms) || t.wait_ms < 0)
          return bad(off + 32,
                     "tile " + std::to_string(k) + ": wait time must be finite and non-negative");
        if (int f = -1; !AccuracyValid(t.accuracy, f))
          return bad(off + 40 + 8 * size_t(f),
                     "tile " + std::to_string(k) +
                         ": accuracy must be three fractions in [0, 1] or three -1 (not measured)");
      }
      const size_t soi_off = kHeaderBytes + b.pos();
      s.soi.quality_ratio = b.Get<double>();
      s.soi.cut_nodes = b.Get<uint64_t>();
      s.soi.cache_bytes = b.Get<uint64_t>();
      s.soi.fetched = b.Get<uint64_t>();
      s.soi.source_mismatches = b.Get<uint64_t>();
      if (s.soi.quality_ratio == -1) {
        if (s.soi.cut_nodes || s.soi.cache_bytes || s.soi.fetched || s.soi.source_mismatches)
          return bad(soi_off + 8, "soi figures without a quality ratio (it is -1: no soi)");
      } else if (!std::isfinite(s.soi.quality_ratio) || s.soi.quality_ratio < 0) {
        return bad(soi_off, "soi quality ratio must be finite and >= 0, or -1 (no soi)");
      }
      return Message(std::move(s));
    }
  }
  return bad(6, "unknown message type " + std::to_string(type));
}

}  // namespace pw::net
