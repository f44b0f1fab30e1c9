#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "net/messages.h"

namespace pw::net {
namespace {

ViewMessage SampleView() {
  ViewMessage v;
  v.seq = 0x0102030405060708ull;
  v.send_time_us = -12345;
  v.view.position = {1.5, -2.25, 1e6};
  v.view.orientation = core::Normalized(core::Quat{0.9, 0.1, -0.3, 0.2});
  v.view.fov_y = 0.8;
  v.view.aspect = 4216.0 / 3162.0;
  v.view.near_plane = 0.05;
  v.view.far_plane = 5000;
  return v;
}

StatsMessage SampleStats() {
  StatsMessage s;
  s.frame = 77;
  s.view_seq = 99;
  s.send_time_us = 1234567;
  s.wall_ms = 20.5;
  s.slowest_tile_ms = 19.25;
  s.slowest_rank = 2;
  s.points_drawn = 1'000'000;
  s.coherence_violations = 0;
  s.dropped_messages = 3;
  for (uint32_t r = 0; r < 4; ++r) {
    TileStats t;
    t.rank = r;
    t.view_seq = 99;
    t.render_ms = 10.0 + r;
    t.points_drawn = 250'000 + r;
    t.wait_ms = 0.5 * r;
    t.accuracy = {0.9 + 0.01 * r, 0.8 + 0.02 * r, 0.95};
    t.foreground_pixels = 1000 * (r + 1);
    s.tiles.push_back(t);
  }
  s.accuracy = WallAccuracy(s.tiles, 4000);
  return s;
}

core::Result<Message> Dec(const std::vector<uint8_t>& b) {
  return Decode(b.data(), b.size(), "peer");
}

TEST(Messages, RoundTrip) {
  ViewMessage v = SampleView();
  auto dv = Dec(Encode(v));
  ASSERT_TRUE(dv.ok()) << dv.error().message;
  EXPECT_TRUE(std::get<ViewMessage>(*dv) == v);
  EXPECT_EQ(Encode(v).size(), kHeaderBytes + 104);

  ControlMessage c{42, Command::kQuit};
  auto dc = Dec(Encode(c));
  ASSERT_TRUE(dc.ok()) << dc.error().message;
  EXPECT_EQ(std::get<ControlMessage>(*dc), c);

  StatsMessage s = SampleStats();
  auto ds = Dec(Encode(s));
  ASSERT_TRUE(ds.ok()) << ds.error().message;
  EXPECT_EQ(std::get<StatsMessage>(*ds), s);
  s.tiles.clear();
  s.slowest_rank = 0;
  auto de = Dec(Encode(s));
  ASSERT_TRUE(de.ok()) << de.error().message;
  EXPECT_EQ(std::get<StatsMessage>(*de), s);
  // A SOI wall's block: after the tiles, five 8-byte fields at the offsets of protocol.md.
  s = SampleStats();
  s.soi = {1.375, 21, 7 << 20, 39, 1};
  const auto bytes = Encode(s);
  ASSERT_EQ(bytes.size(), kHeaderBytes + 96 + 4 * 72 + 40);
  const size_t o = kHeaderBytes + 96 + 4 * 72;
  double ratio = 0;
  uint64_t cut = 0, mism = 0;
  std::memcpy(&ratio, bytes.data() + o, 8);
  std::memcpy(&cut, bytes.data() + o + 8, 8);
  std::memcpy(&mism, bytes.data() + o + 32, 8);
  EXPECT_EQ(ratio, 1.375);
  EXPECT_EQ(cut, 21u);
  EXPECT_EQ(mism, 1u);
  auto dsoi = Dec(bytes);
  ASSERT_TRUE(dsoi.ok()) << dsoi.error().message;
  EXPECT_EQ(std::get<StatsMessage>(*dsoi), s);
  EXPECT_TRUE(std::get<StatsMessage>(*dsoi).soi.measured());
  EXPECT_FALSE(SampleStats().soi.measured());
}

TEST(Messages, HeaderLayoutIsPinned) {
  auto b = Encode(ControlMessage{1, Command::kQuit});
  ASSERT_EQ(b.size(), 24u);
  const uint8_t expect[] = {'P', 'W', 'M', 'S', 3, 0, 2, 0, 12, 0, 0, 0,
                            1,   0,   0,   0,   0, 0, 0, 0, 1,  0, 0, 0};
  EXPECT_EQ(std::memcmp(b.data(), expect, 24), 0);
}

void ExpectRejected(const std::vector<uint8_t>& b, const std::string& needle) {
  auto d = Dec(b);
  ASSERT_FALSE(d.ok()) << "accepted, expected: " << needle;
  EXPECT_NE(d.error().message.find(needle), std::string::npos) << d.error().message;
  EXPECT_EQ(d.error().message.rfind("peer: offset ", 0), 0u) << d.error().message;
}

TEST(Messages, RejectsGarbageTruncatedAndOversized) {
  ExpectRejected({}, "truncated header: 0 of 12 bytes");
  ExpectRejected({'P', 'W'}, "truncated header");
  ExpectRejected(std::vector<uint8_t>(40, 0xAB), "bad magic");
  auto v = Encode(SampleView());
  for (size_t n = 0; n < v.size(); ++n) {  // every truncation
    std::vector<uint8_t> t(v.begin(), v.begin() + long(n));
    EXPECT_FALSE(Dec(t).ok()) << n;
  }
  ExpectRejected(std::vector<uint8_t>(v.begin(), v.end() - 1),
                 "payload size field says 104 bytes but 103 follow");
  auto longer = v;
  longer.push_back(0);
  ExpectRejected(longer, "but 105 follow");
  auto ver = v;
  ver[4] = 1;  // the previous versions (statistics without accuracy, without the SOI block)
  ExpectRejected(ver, "protocol version 1, expected 3");  // are rejected, not misread
  ver[4] = 2;
  ExpectRejected(ver, "protocol version 2, expected 3");
  auto type = v;
  type[6] = 9;
  ExpectRejected(type, "unknown message type 9");
  std::vector<uint8_t> big(kMaxMessageBytes + 1, 0);
  std::memcpy(big.data(), kMagic, 4);
  ExpectRejected(big, "exceeds the limit of 65536");
  auto ctl = Encode(ControlMessage{1, Command::kQuit});
  ctl[20] = 7;
  ExpectRejected(ctl, "unknown control command 7");
  // A view-sized payload labelled as control.
  auto mis = v;
  mis[6] = 2;
  ExpectRejected(mis, "control payload of 104 bytes, expected 12");
}

TEST(Messages, RejectsNonFiniteAndOutOfRangeViews) {
  const double kNaN = std::numeric_limits<double>::quiet_NaN();
  const double kInf = std::numeric_limits<double>::infinity();
  for (int field = 0; field < 11; ++field)
    for (double bad : {kNaN, kInf, -kInf}) {
      auto b = Encode(SampleView());
      std::memcpy(b.data() + kHeaderBytes + 16 + 8 * field, &bad, 8);
      ExpectRejected(b, "is not finite");
    }
  auto mod = [](auto f) {
    ViewMessage v = SampleView();
    f(v.view);
    return Encode(v);
  };
  ExpectRejected(mod([](core::View& x) { x.orientation = {2, 0, 0, 0}; }), "not a unit quaternion");
  ExpectRejected(mod([](core::View& x) { x.orientation = {0, 0, 0, 0}; }), "not a unit quaternion");
  ExpectRejected(mod([](core::View& x) { x.fov_y = 0; }), "fov_y 0 is outside");
  ExpectRejected(mod([](core::View& x) { x.fov_y = 3.5; }), "fov_y 3.5 is outside");
  ExpectRejected(mod([](core::View& x) { x.aspect = -1; }), "aspect -1 is outside");
  ExpectRejected(mod([](core::View& x) { x.near_plane = 0; }), "0 < near < far");
  ExpectRejected(mod([](core::View& x) { x.far_plane = 0.01; }), "0 < near < far");
  ExpectRejected(mod([](core::View& x) { x.position.y = 1e13; }), "beyond 1e12");
  // A slightly denormalised quaternion is accepted and normalised.
  ViewMessage v = SampleView();
  v.view.orientation = {1.0004, 0, 0, 0};
  auto d = Dec(Encode(v));
  ASSERT_TRUE(d.ok()) << d.error().message;
  EXPECT_DOUBLE_EQ(std::get<ViewMessage>(*d).view.orientation.w, 1.0);
}

// The drop log names the byte offset of the field that is wrong, for every field of a view
// and of the statistics header (the wire layout of docs/formats/protocol.md).
TEST(Messages, RejectionsNameTheTrueFieldOffset) {
  auto at = [](const std::vector<uint8_t>& b) {
    auto d = Dec(b);
    EXPECT_FALSE(d.ok());
    return d.ok() ? std::string() : d.error().message;
  };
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
  const size_t offsets[] = {28, 36, 44, 52, 60, 68, 76, 84, 92, 100, 108};
  for (int field = 0; field < 11; ++field) {
    auto b = Encode(SampleView());
    double nan = std::numeric_limits<double>::quiet_NaN();
    std::memcpy(b.data() + offsets[field], &nan, 8);
    std::string msg = at(b);
    EXPECT_EQ(msg.rfind("peer: offset " + std::to_string(offsets[field]) + ": view " +
                            names[field] + " is not finite",
                        0),
              0u)
        << msg;
  }
  auto mod = [](auto f) {
    ViewMessage v = SampleView();
    f(v.view);
    return Encode(v);
  };
  EXPECT_EQ(at(mod([](core::View& x) {
              x.orientation = {2, 0, 0, 0};
            })).rfind("peer: offset 52: ", 0),
            0u);
  EXPECT_EQ(at(mod([](core::View& x) { x.fov_y = 0; })).rfind("peer: offset 84: ", 0), 0u);
  EXPECT_EQ(at(mod([](core::View& x) { x.aspect = 0; })).rfind("peer: offset 92: ", 0), 0u);
  EXPECT_EQ(at(mod([](core::View& x) { x.near_plane = -1; })).rfind("peer: offset 100: ", 0), 0u);
  EXPECT_EQ(at(mod([](core::View& x) { x.far_plane = 0.01; })).rfind("peer: offset 108: ", 0), 0u);
  EXPECT_EQ(at(mod([](core::View& x) {
              x.position.z = -1e13;
            })).rfind("peer: offset 44: view position.z is beyond 1e12", 0),
            0u);
  StatsMessage s = SampleStats();
  s.wall_ms = -1;
  EXPECT_EQ(at(Encode(s)).rfind("peer: offset 36: ", 0), 0u);
  s = SampleStats();
  s.slowest_tile_ms = std::numeric_limits<double>::infinity();
  EXPECT_EQ(at(Encode(s)).rfind("peer: offset 44: ", 0), 0u);
  s = SampleStats();
  s.slowest_rank = 9;
  EXPECT_EQ(at(Encode(s)).rfind("peer: offset 52: ", 0), 0u);
  s = SampleStats();
  s.tiles[2].ok = 3;  // tile 2 starts at 12 + 96 + 2 * 72 = 252; ok at +4
  EXPECT_EQ(at(Encode(s)).rfind("peer: offset 256: tile 2: ok flag", 0), 0u);
  s = SampleStats();
  s.tiles[3].render_ms = -2;  // tile 3 at 324, render_ms at +16
  EXPECT_EQ(at(Encode(s)).rfind("peer: offset 340: tile 3: render time", 0), 0u);
  s = SampleStats();
  s.tiles[3].wait_ms = std::nan("");  // wait_ms at +32
  EXPECT_EQ(at(Encode(s)).rfind("peer: offset 356: tile 3: wait time", 0), 0u);
  s = SampleStats();
  s.tiles[1].accuracy.surface = 1.5;  // tile 1 at 180, surface accuracy at +56
  EXPECT_EQ(at(Encode(s)).rfind("peer: offset 236: tile 1: accuracy", 0), 0u);
  s = SampleStats();
  s.accuracy.foreground = -0.5;  // whole-wall accuracy at 80, 88, 96
  EXPECT_EQ(at(Encode(s)).rfind("peer: offset 88: wall accuracy", 0), 0u);
}

TEST(Messages, RejectsBadStats) {
  auto s = SampleStats();
  auto b = Encode(s);
  uint32_t n = 5000;
  auto too_many = b;
  std::memcpy(too_many.data() + kHeaderBytes + 92, &n, 4);
  ExpectRejected(too_many, "tile count 5000 exceeds 900");
  n = 5;
  auto wrong = b;
  std::memcpy(wrong.data() + kHeaderBytes + 92, &n, 4);
  ExpectRejected(wrong, "does not hold 5 tiles");
  s.wall_ms = std::nan("");
  ExpectRejected(Encode(s), "frame times must be finite");
  s = SampleStats();
  s.tiles[1].render_ms = -1;
  ExpectRejected(Encode(s), "tile 1: render time");
  s = SampleStats();
  s.slowest_rank = 4;
  ExpectRejected(Encode(s), "slowest rank 4 is not among the 4 tiles");
  // Accuracy: three fractions in [0, 1], or three -1; never a mix, NaN or out of range.
  for (double bad : {std::nan(""), -0.25, 1.0 + 1e-9, -1.0}) {
    s = SampleStats();
    s.tiles[0].accuracy.foreground = bad;
    ExpectRejected(Encode(s), "tile 0: accuracy must be three fractions");
  }
  s = SampleStats();
  s.accuracy = {-1, -1, 0.5};
  ExpectRejected(Encode(s), "wall accuracy must be three fractions");
  // The SOI block after the tiles: -1 and zeros (no SOI), or a finite ratio >= 0.
  s = SampleStats();
  s.soi.quality_ratio = std::nan("");
  ExpectRejected(Encode(s), "soi quality ratio must be finite");
  s.soi.quality_ratio = -0.5;
  ExpectRejected(Encode(s), "soi quality ratio must be finite");
  s = SampleStats();
  s.soi.fetched = 3;
  EXPECT_EQ(Dec(Encode(s)).error().message,
            "peer: offset " + std::to_string(kHeaderBytes + 96 + 4 * 72 + 8) +
                ": soi figures without a quality ratio (it is -1: no soi)");
  // The largest wall that fits the message limit round-trips; one tile more is rejected.
  s = SampleStats();
  s.soi = {1.25, 17, 123456, 40, 2};
  s.tiles.assign(kMaxTiles, s.tiles[0]);
  auto full = Encode(s);
  EXPECT_LE(full.size(), kMaxMessageBytes);
  EXPECT_TRUE(Dec(full).ok());
}

// Whole-wall accuracy: ID and surface accuracy weighted by the tiles' pixels, foreground by
// their foreground pixels; pinned on hand-computed values and the degenerate cases.
TEST(Messages, WallAccuracyCombinesTilesByPixels) {
  std::vector<TileStats> t(2);
  t[0].accuracy = {1.0, 1.0, 1.0};
  t[0].foreground_pixels = 300;      // of 400 pixels, all right
  t[1].accuracy = {0.5, 0.2, 0.75};  // 200 of 400 pixels wrong, of 250 foreground pixels
  t[1].foreground_pixels = 250;      // (50 right: 0.2)
  AccuracyStats a = WallAccuracy(t, 400);
  EXPECT_DOUBLE_EQ(a.all, 0.75);
  EXPECT_DOUBLE_EQ(a.surface, 0.875);
  EXPECT_DOUBLE_EQ(a.foreground, (300.0 + 50.0) / 550.0);
  // No foreground anywhere: every pixel is background in both frames, so foreground is 1.
  t[0].foreground_pixels = t[1].foreground_pixels = 0;
  EXPECT_DOUBLE_EQ(WallAccuracy(t, 400).foreground, 1.0);
  // A tile that did not measure makes the wall unmeasured; so does an empty wall.
  t[1].accuracy = {};
  EXPECT_FALSE(WallAccuracy(t, 400).measured());
  EXPECT_FALSE(WallAccuracy({}, 400).measured());
  // Default statistics carry "not measured" and round-trip as such.
  StatsMessage s;
  s.tiles.resize(1);
  auto d = Dec(Encode(s));
  ASSERT_TRUE(d.ok()) << d.error().message;
  EXPECT_FALSE(std::get<StatsMessage>(*d).accuracy.measured());
  EXPECT_FALSE(std::get<StatsMessage>(*d).tiles[0].accuracy.measured());
}

// What a rank reports it rendered: equal views give equal fingerprints, any field differs.
TEST(Messages, ViewFingerprintTellsEveryFieldApart) {
  const ViewMessage v = SampleView();
  EXPECT_EQ(ViewFingerprint(v), ViewFingerprint(v));
  auto d = Dec(Encode(v));  // what a rank decodes from the broadcast
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(ViewFingerprint(std::get<ViewMessage>(*d)), ViewFingerprint(v));
  std::vector<ViewMessage> others(13, v);
  others[0].seq += 1;
  others[1].send_time_us += 1;
  others[2].view.position.x = std::nextafter(v.view.position.x, 1e9);
  others[3].view.position.y += 1;
  others[4].view.position.z += 1;
  others[5].view.orientation.w += 1e-9;
  others[6].view.orientation.x += 1e-9;
  others[7].view.orientation.y += 1e-9;
  others[8].view.orientation.z += 1e-9;
  others[9].view.fov_y += 1e-9;
  others[10].view.aspect += 1e-9;
  others[11].view.near_plane += 1e-9;
  others[12].view.far_plane += 1e-9;
  for (size_t k = 0; k < others.size(); ++k) {
    EXPECT_NE(ViewFingerprint(others[k]), ViewFingerprint(v)) << "field " << k;
    for (size_t m = 0; m < k; ++m)
      EXPECT_NE(ViewFingerprint(others[k]), ViewFingerprint(others[m]));
  }
}

TEST(Messages, RandomBytesNeverCrash) {
  std::mt19937_64 rng(5);
  auto good = Encode(SampleStats());
  int accepted = 0;
  for (int k = 0; k < 20000; ++k) {
    std::vector<uint8_t> b = good;
    int flips = 1 + int(rng() % 4);
    for (int f = 0; f < flips; ++f) b[rng() % b.size()] = uint8_t(rng());
    if (rng() % 3 == 0) b.resize(rng() % b.size());
    accepted += Dec(b).ok();
  }
  EXPECT_LT(accepted, 20000);  // most mutations are caught; none crash (ASan in the fuzz build)
}

}  // namespace
}  // namespace pw::net
