// A stress model: a multi-storey office building of furnished rooms (walls with doors, a corridor
// per floor, floors and ceilings, a stair shaft with flights of steps, tables, shelves and boxes)
// sampled like a scanner grid and streamed into a LAS file with bounded memory. Deterministic
// for a seed. The benchmark of the renderer at scale (tests/bench/scale_bench.sh) builds its
// 100 M point model with it; docs/tools/building_gen.md describes the layout and the options.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/camera.h"
#include "core/version.h"
#include "io/writer.h"
#include "viewer/camera_path.h"

namespace {

using namespace pw;
using pw::core::Vec3d;

struct Options {
  std::string out;
  int floors = 4;
  int rooms = 208;          // at least; rounded up to two equal rows per floor
  double spacing = 0.0175;  // grid step on every surface, metres
  uint64_t seed = 1;
  bool json = false, dry_run = false, progress = true;
  int views = 0;  // interior views written to views_path (a camera path, one key a second)
  std::string views_path;
};

// One sampled surface: the parallelogram o + s e1 + t e2 (s, t in [0, 1]) with its colour and
// intensity.
struct Quad {
  Vec3d o, e1, e2;
  pw::io::Rgb16 color;
  float intensity;
};

// The building's dimensions (metres): rooms of kRoomW x kRoomD along a corridor of width
// kCorridor, storeys of kStorey (slab kSlab thick), walls kWall thick, doors kDoorW x kDoorH;
// the stair shaft of length kShaft closes the corridor's east end.
constexpr double kRoomW = 4.0, kRoomD = 5.0, kCorridor = 2.0, kStorey = 3.2, kSlab = 0.2,
                 kWall = 0.12, kDoorW = 0.9, kDoorH = 2.1, kShaft = 4.0;
constexpr int kSteps = 16;  // per flight: risers of kStorey / 16, treads of 0.28 m

pw::io::Rgb16 Rgb8(int r, int g, int b) {
  return {uint16_t(257 * std::clamp(r, 0, 255)), uint16_t(257 * std::clamp(g, 0, 255)),
          uint16_t(257 * std::clamp(b, 0, 255))};
}

class Builder {
 public:
  std::vector<Quad> quads;

  void Add(Vec3d o, Vec3d e1, Vec3d e2, pw::io::Rgb16 c, float in) {
    if (pw::core::Norm(e1) > 1e-9 && pw::core::Norm(e2) > 1e-9) quads.push_back({o, e1, e2, c, in});
  }
  // An axis-aligned rectangle in the plane z = z (floors, ceilings, treads).
  void Horizontal(double x0, double y0, double x1, double y1, double z, pw::io::Rgb16 c, float in) {
    Add({x0, y0, z}, {x1 - x0, 0, 0}, {0, y1 - y0, 0}, c, in);
  }
  // A horizontal rectangle minus a hole (clipped to it): up to four pieces.
  void HorizontalWithHole(double x0, double y0, double x1, double y1, double hx0, double hy0,
                          double hx1, double hy1, double z, pw::io::Rgb16 c, float in) {
    hx0 = std::clamp(hx0, x0, x1), hx1 = std::clamp(hx1, x0, x1);
    hy0 = std::clamp(hy0, y0, y1), hy1 = std::clamp(hy1, y0, y1);
    if (hx1 <= hx0 || hy1 <= hy0) return Horizontal(x0, y0, x1, y1, z, c, in);
    Horizontal(x0, y0, x1, hy0, z, c, in);
    Horizontal(x0, hy1, x1, y1, z, c, in);
    Horizontal(x0, hy0, hx0, hy1, z, c, in);
    Horizontal(hx1, hy0, x1, hy1, z, c, in);
  }
  // An axis-aligned box's faces (no bottom when it stands on the floor).
  void Box(Vec3d lo, Vec3d hi, pw::io::Rgb16 c, float in, bool bottom = false) {
    const Vec3d d = hi - lo;
    Add({lo.x, lo.y, hi.z}, {d.x, 0, 0}, {0, d.y, 0}, c, in);
    if (bottom) Add(lo, {d.x, 0, 0}, {0, d.y, 0}, c, in);
    Add(lo, {d.x, 0, 0}, {0, 0, d.z}, c, in);
    Add({lo.x, hi.y, lo.z}, {d.x, 0, 0}, {0, 0, d.z}, c, in);
    Add(lo, {0, d.y, 0}, {0, 0, d.z}, c, in);
    Add({hi.x, lo.y, lo.z}, {0, d.y, 0}, {0, 0, d.z}, c, in);
  }
  // A wall of thickness kWall centred on the plane (axis 0: x = c, running along y; axis 1:
  // y = c, running along x) from u0 to u1, z0 to z0 + h, both faces (`front`/`back` colours:
  // the face at c - kWall/2 and at c + kWall/2), with door openings [d, d + kDoorW) along u
  // (reveals and lintel underside included).
  void Wall(int axis, double c, double u0, double u1, double z0, double h,
            std::vector<double> doors, pw::io::Rgb16 front, pw::io::Rgb16 back, float in) {
    std::sort(doors.begin(), doors.end());
    auto face = [&](double w, double a, double b, double za, double zb, pw::io::Rgb16 col) {
      if (axis == 0)
        Add({w, a, za}, {0, b - a, 0}, {0, 0, zb - za}, col, in);
      else
        Add({a, w, za}, {b - a, 0, 0}, {0, 0, zb - za}, col, in);
    };
    const double lo = c - kWall / 2, hi = c + kWall / 2, top = z0 + h, dh = z0 + kDoorH;
    for (double w : {lo, hi}) {
      const pw::io::Rgb16 col = w == lo ? front : back;
      double u = u0;
      for (double d : doors) {
        face(w, u, d, z0, top, col);
        face(w, d, d + kDoorW, dh, top, col);  // above the door
        u = d + kDoorW;
      }
      face(w, u, u1, z0, top, col);
    }
    for (double d : doors)  // reveals: both jambs and the lintel's underside
      if (axis == 0) {
        Add({lo, d, z0}, {kWall, 0, 0}, {0, 0, kDoorH}, front, in);
        Add({lo, d + kDoorW, z0}, {kWall, 0, 0}, {0, 0, kDoorH}, front, in);
        Add({lo, d, dh}, {kWall, 0, 0}, {0, kDoorW, 0}, front, in);
      } else {
        Add({d, lo, z0}, {0, kWall, 0}, {0, 0, kDoorH}, front, in);
        Add({d + kDoorW, lo, z0}, {0, kWall, 0}, {0, 0, kDoorH}, front, in);
        Add({d, lo, dh}, {0, kWall, 0}, {kDoorW, 0, 0}, front, in);
      }
  }
};

// The furniture of one room [x0, x0 + kRoomW] x [y0, y0 + kRoomD] on the floor at z: a table
// (top and legs), a shelf against the back wall (sides, back, boards) and 2-4 boxes, placed by
// the room's own random stream.
void Furnish(Builder& b, double x0, double y0, double z, bool north, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  const pw::io::Rgb16 wood = Rgb8(140 + int(40 * u(rng)), 95 + int(30 * u(rng)), 55);
  // Table: 1.4 x 0.8 m, top at 0.75 m, in the room's middle part.
  const double tx = x0 + 0.6 + 1.6 * u(rng), ty = y0 + 1.4 + 1.4 * u(rng);
  b.Box({tx, ty, z + 0.72}, {tx + 1.4, ty + 0.8, z + 0.75}, wood, 0.55f, true);
  for (double lx : {tx + 0.03, tx + 1.32})
    for (double ly : {ty + 0.03, ty + 0.72})
      b.Box({lx, ly, z}, {lx + 0.05, ly + 0.05, z + 0.72}, Rgb8(60, 60, 65), 0.3f);
  // Shelf: 1.2 wide, 0.4 deep, 1.8 high, open towards the room, against the outer wall.
  const double sx = x0 + 0.3 + 2.2 * u(rng);
  const double wy = north ? y0 + kRoomD - kWall / 2 - 0.4 : y0 + kWall / 2;  // back at the wall
  const pw::io::Rgb16 shelf = Rgb8(200, 200, 190);
  const double sy0 = wy, sy1 = wy + 0.4;
  b.Box({sx, sy0, z}, {sx + 0.02, sy1, z + 1.8}, shelf, 0.6f);
  b.Box({sx + 1.18, sy0, z}, {sx + 1.2, sy1, z + 1.8}, shelf, 0.6f);
  const double back = north ? sy1 - 0.02 : sy0;
  b.Box({sx, back, z}, {sx + 1.2, back + 0.02, z + 1.8}, shelf, 0.6f);
  for (int k = 0; k < 5; ++k) {
    const double h = z + 0.02 + k * 0.44;
    b.Box({sx + 0.02, sy0, h - 0.02}, {sx + 1.18, sy1, h}, shelf, 0.6f, true);
  }
  // Boxes on the floor.
  const int boxes = 2 + int(3 * u(rng));
  for (int k = 0; k < boxes; ++k) {
    const double w = 0.3 + 0.4 * u(rng), d = 0.3 + 0.4 * u(rng), h = 0.2 + 0.5 * u(rng);
    const double bx = x0 + 0.3 + (kRoomW - 0.6 - w) * u(rng);
    const double by = north ? y0 + kRoomD - 0.5 - d - 1.0 * u(rng) : y0 + 0.5 + 1.0 * u(rng);
    b.Box({bx, by, z}, {bx + w, by + d, z + h},
          Rgb8(170 + int(30 * u(rng)), 130 + int(30 * u(rng)), 80 + int(20 * u(rng))), 0.5f);
  }
}

struct Layout {
  int floors = 0, per_row = 0;
  double length = 0, width = 0, height = 0;
};

Layout MakeLayout(const Options& o) {
  Layout l;
  l.floors = o.floors;
  l.per_row = (o.rooms + 2 * o.floors - 1) / (2 * o.floors);
  l.length = l.per_row * kRoomW + kShaft;
  l.width = 2 * kRoomD + kCorridor;
  l.height = o.floors * kStorey;
  return l;
}

// Every surface of the building. Rooms south (y in [0, D]) and north (y in [D + C, 2D + C]) of
// the corridor; room i of a row spans x in [i W, (i + 1) W]; the stair shaft spans the whole
// width at the east end, one flight per storey along y with openings in the slabs above.
std::vector<Quad> BuildQuads(const Options& o, const Layout& l) {
  Builder b;
  std::mt19937_64 rng(o.seed);
  const double X = l.per_row * kRoomW, L = l.length, Wd = l.width, yc0 = kRoomD,
               yc1 = kRoomD + kCorridor;
  const double sx0 = X + 0.5, sx1 = X + 1.7;  // flights' x extent
  const double run = kSteps * 0.28, fy0 = 1.5, fy1 = fy0 + run;
  const pw::io::Rgb16 ceiling = Rgb8(236, 236, 230), outside = Rgb8(180, 175, 165),
                      corridor = Rgb8(190, 195, 200), stair = Rgb8(150, 150, 150);
  for (int f = 0; f < l.floors; ++f) {
    const double z = f * kStorey, h = kStorey - kSlab, zc = z + h;
    const pw::io::Rgb16 floor = Rgb8(120 + 20 * (f % 3), 90 + 10 * (f % 4), 60);
    // Floor and ceiling over the whole storey; the stair shaft's slabs have the flight openings
    // (the floor above flight f - 1, the ceiling above flight f).
    b.Horizontal(0, 0, X, Wd, z, floor, 0.4f);
    b.Horizontal(0, 0, X, Wd, zc, ceiling, 0.8f);
    if (f > 0)
      b.HorizontalWithHole(X, 0, L, Wd, sx0, fy0, sx1, fy1, z, stair, 0.4f);
    else
      b.Horizontal(X, 0, L, Wd, z, stair, 0.4f);
    if (f + 1 < l.floors)
      b.HorizontalWithHole(X, 0, L, Wd, sx0, fy0, sx1, fy1, zc, ceiling, 0.8f);
    else
      b.Horizontal(X, 0, L, Wd, zc, ceiling, 0.8f);
    // Outer walls (outside faces in the facade colour).
    b.Wall(1, 0, 0, L, z, h, {}, outside, corridor, 0.5f);
    b.Wall(1, Wd, 0, L, z, h, {}, corridor, outside, 0.5f);
    b.Wall(0, 0, 0, Wd, z, h, {}, outside, corridor, 0.5f);
    b.Wall(0, L, 0, Wd, z, h, {}, corridor, outside, 0.5f);
    // Room colours and the corridor walls with one door per room.
    std::vector<pw::io::Rgb16> south(size_t(l.per_row)), north(size_t(l.per_row));
    std::uniform_int_distribution<int> tint(-40, 40);
    for (int i = 0; i < l.per_row; ++i) {
      south[size_t(i)] = Rgb8(200 + tint(rng), 190 + tint(rng), 170 + tint(rng));
      north[size_t(i)] = Rgb8(170 + tint(rng), 190 + tint(rng), 200 + tint(rng));
    }
    for (int i = 0; i < l.per_row; ++i) {
      const double x0 = i * kRoomW, d = x0 + 0.4 + (kRoomW - 0.8 - kDoorW) * ((i * 7 + f) % 5) / 4;
      b.Wall(1, yc0, x0, x0 + kRoomW, z, h, {d}, south[size_t(i)], corridor, 0.5f);
      b.Wall(1, yc1, x0, x0 + kRoomW, z, h, {d}, corridor, north[size_t(i)], 0.5f);
    }
    // Walls between rooms (and the last rooms' walls to the shaft); the corridor runs on into
    // the stair shaft.
    for (int i = 1; i <= l.per_row; ++i) {
      const double x = i * kRoomW;
      const pw::io::Rgb16 sw = south[size_t(i - 1)], nw = north[size_t(i - 1)];
      const pw::io::Rgb16 se = i < l.per_row ? south[size_t(i)] : stair;
      const pw::io::Rgb16 ne = i < l.per_row ? north[size_t(i)] : stair;
      b.Wall(0, x, 0, yc0, z, h, {}, sw, se, 0.5f);
      b.Wall(0, x, yc1, Wd, z, h, {}, nw, ne, 0.5f);
    }
    for (int i = 0; i < l.per_row; ++i) {
      Furnish(b, i * kRoomW, 0, z, false, rng);
      Furnish(b, i * kRoomW, yc1, z, true, rng);
    }
    // The flight from this storey up to the next: treads and risers, and both stringers.
    if (f + 1 < l.floors) {
      const double rise = kStorey / kSteps;
      for (int k = 0; k < kSteps; ++k) {
        const double y = fy0 + k * 0.28, zt = z + (k + 1) * rise;
        b.Add({sx0, y, zt - rise}, {sx1 - sx0, 0, 0}, {0, 0, rise}, stair, 0.45f);
        b.Horizontal(sx0, y, sx1, y + 0.28, zt, stair, 0.45f);
      }
      for (double x : {sx0, sx1})
        b.Add({x, fy0, z}, {0, run, kStorey}, {0, 0, 0.3}, Rgb8(90, 90, 95), 0.35f);
    }
  }
  // The roof.
  b.Horizontal(0, 0, L, Wd, l.height, Rgb8(110, 110, 115), 0.3f);
  return b.quads;
}

// `count` views from inside random rooms (docs/tools/building_gen.md): the eye 1.3-1.8 m above
// the floor, clear of the furniture's tops and of the shelves, looking level (slightly down) in
// a random direction, 1 s apart, vertical field of view 1 rad.
viewer::CameraPath InteriorViews(const Options& o, const Layout& l, int count) {
  viewer::CameraPath path;
  std::mt19937_64 rng(o.seed * 7919 + 17);
  std::uniform_real_distribution<double> u(0, 1);
  for (int k = 0; k < count; ++k) {
    const int f = int(u(rng) * l.floors) % l.floors, i = int(u(rng) * l.per_row) % l.per_row;
    const bool north = u(rng) < 0.5;
    const double x0 = i * kRoomW, y0 = north ? kRoomD + kCorridor : 0.0;
    const Vec3d eye{x0 + 0.8 + (kRoomW - 1.6) * u(rng), y0 + 1.0 + (kRoomD - 2.0) * u(rng),
                    f * kStorey + 1.3 + 0.5 * u(rng)};
    const double yaw = 2 * 3.14159265358979323846 * u(rng);
    viewer::PathKey key;
    key.time = k;
    key.position = eye;
    key.orientation = core::LookRotation({std::cos(yaw), std::sin(yaw), -0.15}, {0, 0, 1});
    key.fov_y = 1.0;
    path.keys.push_back(key);
  }
  return path;
}

// A quad's grid: n1 x n2 cells of at most `spacing`, one sample per cell.
void Grid(const Quad& q, double spacing, uint64_t& n1, uint64_t& n2) {
  n1 = std::max<uint64_t>(1, uint64_t(std::ceil(pw::core::Norm(q.e1) / spacing)));
  n2 = std::max<uint64_t>(1, uint64_t(std::ceil(pw::core::Norm(q.e2) / spacing)));
}

int Usage(FILE* f) {
  std::fprintf(
      f,
      "building_gen: writes a furnished multi-storey building as a LAS file (a stress model).\n"
      "usage: building_gen OUT.las [--floors F] [--rooms N] [--spacing M] [--seed S] [--json]\n"
      "                    [--views N FILE] [--dry-run] [--no-progress] [--help] [--version]\n"
      "  --floors F     storeys (default 4)\n"
      "  --rooms N      rooms in all, at least (rounded up to two equal rows per floor; default "
      "208)\n"
      "  --spacing M    sample grid step on every surface in metres (default 0.0175: 105 M "
      "points)\n"
      "  --seed S       seed of the furniture, colours and sample jitter (default 1)\n"
      "  --json         print a JSON summary on stdout\n"
      "  --views N FILE also write N views from inside random rooms as a camera path\n"
      "                 (docs/formats/camera-path.md; viewer_bench --path FILE)\n"
      "  --dry-run      count the points and print the summary without writing\n"
      "  --no-progress  no progress line on stderr\n");
  return f == stdout ? 0 : 2;
}

int Run(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "building_gen: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    auto number = [&](const char* s) {
      char* end = nullptr;
      const double v = std::strtod(s, &end);
      if (end == s || *end || !std::isfinite(v)) {
        std::fprintf(stderr, "building_gen: %s: not a number: '%s'\n", a.c_str(), s);
        std::exit(2);
      }
      return v;
    };
    if (a == "--help" || a == "-h") return Usage(stdout);
    if (a == "--version") {
      std::printf("building_gen %s\n", pw::core::Version());
      return 0;
    }
    if (a == "--floors") {
      o.floors = int(number(value()));
    } else if (a == "--rooms") {
      o.rooms = int(number(value()));
    } else if (a == "--spacing") {
      o.spacing = number(value());
    } else if (a == "--seed") {
      o.seed = uint64_t(number(value()));
    } else if (a == "--json") {
      o.json = true;
    } else if (a == "--views") {
      o.views = int(number(value()));
      o.views_path = value();
    } else if (a == "--dry-run") {
      o.dry_run = true;
    } else if (a == "--no-progress") {
      o.progress = false;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "building_gen: unknown option %s (see --help)\n", a.c_str());
      return 2;
    } else if (o.out.empty()) {
      o.out = a;
    } else {
      std::fprintf(stderr, "building_gen: one output file only (%s)\n", a.c_str());
      return 2;
    }
  }
  if (o.out.empty() && !o.dry_run) {
    std::fprintf(stderr, "building_gen: no output file (see --help)\n");
    return 2;
  }
  if (o.floors < 1 || o.floors > 100 || o.rooms < 2 || o.rooms > 100000 ||
      !(o.spacing >= 0.001 && o.spacing <= 1) || o.views < 0 || o.views > 100000) {
    std::fprintf(stderr,
                 "building_gen: --floors must be 1-100, --rooms 2-100000, --spacing "
                 "0.001-1 m, --views 0-100000\n");
    return 2;
  }
  const Layout l = MakeLayout(o);
  const std::vector<Quad> quads = BuildQuads(o, l);
  uint64_t total = 0;
  for (const Quad& q : quads) {
    uint64_t n1, n2;
    Grid(q, o.spacing, n1, n2);
    total += n1 * n2;
  }
  if (o.views > 0) {
    if (auto st = viewer::WriteCameraPath(o.views_path, InteriorViews(o, l, o.views)); !st.ok()) {
      std::fprintf(stderr, "building_gen: %s\n", st.error().message.c_str());
      return 1;
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  uint64_t done = 0;
  if (!o.dry_run) {
    pw::io::WriterOptions w;
    w.attributes = pw::io::kIntensity | pw::io::kColor;
    w.bounds = pw::core::Box3d({-1, -1, -1}, {l.length + 1, l.width + 1, l.height + 1});
    w.las_scale = 1e-4;
    auto writer = pw::io::CreatePointWriter(o.out, w);
    if (!writer.ok()) {
      std::fprintf(stderr, "building_gen: %s\n", writer.error().message.c_str());
      return 1;
    }
    pw::io::PointChunk c;
    c.attributes = w.attributes;
    const size_t chunk = 1 << 20;
    c.reserve(chunk);
    auto flush = [&]() -> bool {
      auto st = (*writer)->Write(c);
      if (!st.ok()) {
        std::fprintf(stderr, "building_gen: %s\n", st.error().message.c_str());
        return false;
      }
      done += c.size();
      c.clear();
      if (o.progress)
        std::fprintf(stderr, "\rbuilding_gen: %.1f of %.1f M points (%.0f%%)", double(done) / 1e6,
                     double(total) / 1e6, 100.0 * double(done) / double(total));
      return true;
    };
    std::uniform_real_distribution<double> jitter(-0.3, 0.3);
    std::normal_distribution<double> noise(0, 0.0015);
    std::uniform_int_distribution<int> shade(-1200, 1200);
    for (size_t k = 0; k < quads.size(); ++k) {
      const Quad& q = quads[k];
      // Each surface has its own stream: the file does not depend on the chunking.
      std::mt19937_64 rng(o.seed * 0x9E3779B97F4A7C15ull + k);
      uint64_t n1, n2;
      Grid(q, o.spacing, n1, n2);
      Vec3d nrm = pw::core::Cross(q.e1, q.e2);
      nrm = nrm * (1.0 / pw::core::Norm(nrm));
      for (uint64_t i = 0; i < n1; ++i)
        for (uint64_t j = 0; j < n2; ++j) {
          // A scanner-like grid: one sample per cell, jittered by up to 0.3 cell (no holes).
          const double s = (double(i) + 0.5 + jitter(rng)) / double(n1);
          const double t = (double(j) + 0.5 + jitter(rng)) / double(n2);
          c.position.push_back(q.o + q.e1 * s + q.e2 * t + nrm * noise(rng));
          const int d = shade(rng);
          c.color.push_back({uint16_t(std::clamp(int(q.color.r) + d, 0, 65535)),
                             uint16_t(std::clamp(int(q.color.g) + d, 0, 65535)),
                             uint16_t(std::clamp(int(q.color.b) + d, 0, 65535))});
          c.intensity.push_back(std::clamp(q.intensity + float(d) * 2e-5f, 0.f, 1.f));
          if (c.size() == chunk && !flush()) return 1;
        }
    }
    if (!c.empty() && !flush()) return 1;
    if (auto st = (*writer)->Close(); !st.ok()) {
      std::fprintf(stderr, "\nbuilding_gen: %s\n", st.error().message.c_str());
      return 1;
    }
    if (o.progress) std::fprintf(stderr, "\n");
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const int rooms = 2 * l.per_row * l.floors;
  Vec3d lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};  // of the surfaces (noise aside)
  for (const Quad& q : quads)
    for (const Vec3d& p : {q.o, q.o + q.e1, q.o + q.e2, q.o + q.e1 + q.e2})
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], p[a]);
        hi[a] = std::max(hi[a], p[a]);
      }
  if (o.json) {
    nlohmann::json j = {{"file", o.out},
                        {"format", "las"},
                        {"points", total},
                        {"written", done},
                        {"floors", l.floors},
                        {"rooms", rooms},
                        {"surfaces", quads.size()},
                        {"spacing", o.spacing},
                        {"seed", o.seed},
                        {"bounds_min", {lo.x, lo.y, lo.z}},
                        {"bounds_max", {hi.x, hi.y, hi.z}},
                        {"views", o.views},
                        {"seconds", secs}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("building_gen: %s: %llu points, %d floors, %d rooms, %zu surfaces, %.1f s\n",
                o.dry_run ? "(dry run)" : o.out.c_str(), (unsigned long long)total, l.floors, rooms,
                quads.size(), secs);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return Run(argc, argv); }
