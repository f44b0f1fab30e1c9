// The cpu backend's fast point path (SIMD projection, screen-tile bins, worker threads) against a
// straightforward reference that applies the pixel rules of batch.h point by point into one
// framebuffer of keys, and the SIMD kernels against the scalar one, bit for bit.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "core/camera.h"
#include "render/backend.h"
#include "render/cpu_raster.h"
#include "render/raster.h"

namespace pw::render {
namespace {

using detail::Simd;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

uint32_t Bits(float f) { return std::bit_cast<uint32_t>(f); }
// Equal bits, or both NaN (NaN payloads are never used: such points are not kept).
bool SameBits(float a, float b) { return Bits(a) == Bits(b) || (std::isnan(a) && std::isnan(b)); }

// The test camera: at the origin looking down -z, near plane 1, the frustum w/128 by h/128 wide
// there, so that T maps (x, y, -d) to window x = 128 x / d + w / 2 (y alike) exactly: a point
// with x = (X - w/2) d / 128 and d a power of two lies on window x = X.
FrameParams Frame(int w, int h, const DrawSettings& s) {
  core::View v;
  const double hx = w / 256.0, hy = h / 256.0;
  return MakeFrameParams(v, {-hx, hx, -hy, hy, 1, 100}, w, h, s);
}

struct Points {
  std::vector<core::Vec3f> local;
  std::vector<io::Rgb16> rgb;
  std::vector<size_t> batch_end;  // batch k holds points [batch_end[k-1], batch_end[k])
};

// Random points in and around the view, and the hard cases: points exactly on pixel and tile edges
// (x, y window coordinates integral), behind the eye, at the eye, on and just past the near and far
// planes, far outside the view, non-finite coordinates, and repeated points (equal depths on the
// same pixels) at draw indices far apart, so that different worker slices hold them.
Points MakePoints(size_t random, uint32_t seed, int w, int h, size_t batch = 25000) {
  Points p;
  std::mt19937 rng(seed);
  // Random points over 1.2 times the view's width and height at depths 1..6.
  const float hx = float(w) / 256.0f, hy = float(h) / 256.0f;
  std::uniform_real_distribution<float> u(-1.2f, 1.2f), ud(1.0f, 6.0f);
  std::uniform_int_distribution<int> col(0, 65535);
  auto add = [&](core::Vec3f q) {
    p.local.push_back(q);
    p.rgb.push_back({uint16_t(col(rng)), uint16_t(col(rng)), uint16_t(col(rng))});
  };
  auto random_point = [&]() {
    const float d = ud(rng);
    return core::Vec3f{u(rng) * hx * d, u(rng) * hy * d, -d};
  };
  std::vector<core::Vec3f> special;
  std::uniform_int_distribution<int> px(0, w), py(0, h);
  for (float d : {1.0f, 2.0f, 4.0f, 8.0f}) {
    // Window x = X and y = Y exactly (X, Y integers: pixel edges; multiples of 64: tile edges).
    for (int k = 0; k < 300; ++k) {
      int X = k < 40 ? 64 * (k % 5) : px(rng), Y = k < 40 ? 64 * (k / 5 % 4) : py(rng);
      if (k % 7 == 0) X = w;  // the right edge: outside for one-pixel points
      special.push_back({(float(X) - 0.5f * float(w)) / 128.0f * d,
                         (float(Y) - 0.5f * float(h)) / 128.0f * d, -d});
    }
  }
  for (float x : {0.0f, 0.3f, -0.9f}) {
    special.push_back({x, 0.1f, 0.0f});                         // at the eye's plane: w = 0
    special.push_back({x, 0.1f, 0.5f});                         // behind the eye
    special.push_back({x, 0.1f, -1.0f});                        // on the near plane
    special.push_back({x, 0.1f, std::nextafter(-1.0f, 0.0f)});  // just in front of it
    special.push_back({x, 0.1f, std::nextafter(-1.0f, -2.0f)});
    special.push_back({x, 0.1f, -100.0f});  // on the far plane
    special.push_back({x, 0.1f, std::nextafter(-100.0f, -200.0f)});
    special.push_back({x * 1e30f, 0.1f, -2.0f});     // far outside
    special.push_back({x + 1e-30f, 0.1f, -1e-30f});  // nearly at the eye, in front of it
    special.push_back({kNaN, 0.1f, -2.0f});
    special.push_back({x, kInf, -2.0f});
    special.push_back({x, 0.1f, -kInf});
  }
  for (const auto& q : special) add(q);
  p.batch_end.push_back(p.local.size());
  for (size_t i = 0; i < random; ++i) {
    add(random_point());
    if (i % batch == batch - 1) p.batch_end.push_back(p.local.size());
  }
  // The special points again, twice, after more than a worker slice (1 << 15) of points:
  // equal depths on the same pixels, drawn later, must lose.
  for (int rep = 0; rep < 2; ++rep) {
    for (size_t i = 0; i < 40000; ++i) {
      add(random_point());
      if (i % batch == batch - 1) p.batch_end.push_back(p.local.size());
    }
    for (const auto& q : special) add(q);
    p.batch_end.push_back(p.local.size());
  }
  return p;
}

DrawBatch BatchOf(const Points& p, size_t k, double spacing, float point_size) {
  const size_t a = k ? p.batch_end[k - 1] : 0, b = p.batch_end[k];
  DrawBatch d;
  d.id = uint32_t(k + 1);
  d.local = std::span<const core::Vec3f>(p.local).subspan(a, b - a);
  d.rgb16 = std::span<const io::Rgb16>(p.rgb).subspan(a, b - a);
  d.count = b - a;
  d.point_size = point_size;
  if (spacing > 0) d.spacing = spacing * double(1 + k % 4);
  return d;
}

struct Image {
  std::vector<uint32_t> color, ids;
  std::vector<uint32_t> depth_bits;
};

// The rules of batch.h one point at a time into one framebuffer of keys (depth bits << 32 | draw
// index): per covered pixel the minimum key wins, then the winner's colour, id and depth.
Image Reference(const FrameParams& f, const Points& p, double spacing, float point_size) {
  using namespace detail;
  const int w = f.width, h = f.height;
  const bool canvas = HasCanvas(f);
  const int px0 = canvas ? f.canvas_x : 0, py0 = canvas ? f.canvas_y : 0;
  std::vector<uint64_t> keys(size_t(w) * size_t(h), ~uint64_t(0));
  std::vector<DrawBatch> batches;
  std::vector<uint64_t> start;
  uint64_t index = 0;
  for (size_t k = 0; k < p.batch_end.size(); ++k) {
    const DrawBatch b = BatchOf(p, k, spacing, point_size);
    batches.push_back(b);
    start.push_back(index);
    const BatchTransform t = MakeBatchTransform(f, b.origin);
    const int fixed = SplatSize(b.point_size, f.settings.point_size);
    const float scale = b.spacing > 0 ? AdaptiveSplatScale(f, b.spacing) : 0.0f;
    for (size_t i = 0; i < b.count; ++i, ++index) {
      const Projected q = Project(t, b.local[i]);
      if (!q.keep || !std::isfinite(q.xw) || !std::isfinite(q.yw)) continue;
      const int n =
          scale > 0 ? AdaptiveSplatSize(scale, q.inv, MaxAdaptiveSplat(f.settings)) : fixed;
      // Coverage in canvas pixels, then the framebuffer's part of it.
      if (std::fabs(q.xw) > 1e8f || std::fabs(q.yw) > 1e8f) continue;
      const int64_t x0 =
          int64_t(std::floor(n & 1 ? q.xw : q.xw + 0.5f)) - (n & 1 ? (n - 1) / 2 : n / 2);
      const int64_t y0 =
          int64_t(std::floor(n & 1 ? q.yw : q.yw + 0.5f)) - (n & 1 ? (n - 1) / 2 : n / 2);
      for (int j = 0; j < n; ++j)
        for (int i2 = 0; i2 < n; ++i2) {
          const int64_t x = x0 + i2 - px0, y = y0 + j - py0;
          if (x < 0 || y < 0 || x >= w || y >= h) continue;
          if (f.settings.splat_shape == SplatShape::kRound && !RoundSplatCovers(i2, j, n)) continue;
          uint64_t& k2 = keys[size_t(y) * size_t(w) + size_t(x)];
          k2 = std::min(k2, (uint64_t(q.depth_bits) << 32) | index);
        }
    }
  }
  const ColorParams cp = MakeColorParams(f);
  Image img;
  img.color.resize(keys.size());
  img.ids.resize(keys.size());
  img.depth_bits.resize(keys.size());
  const auto& bg = f.settings.background;
  for (size_t px = 0; px < keys.size(); ++px) {
    // Top-down rows, as the backend reads them back.
    const size_t out = (size_t(h) - 1 - px / size_t(w)) * size_t(w) + px % size_t(w);
    if (keys[px] == ~uint64_t(0)) {
      img.color[out] = Pack(bg[0], bg[1], bg[2], bg[3]);
      continue;
    }
    const uint64_t i = keys[px] & 0xFFFFFFFFu;
    size_t r = size_t(std::upper_bound(start.begin(), start.end(), i) - start.begin()) - 1;
    img.color[out] =
        PointColor(cp, MakeElevation(f, batches[r].origin), batches[r], size_t(i - start[r]));
    img.ids[out] = batches[r].id;
    img.depth_bits[out] = uint32_t(keys[px] >> 32);
  }
  return img;
}

Image RenderCpu(int threads, const FrameParams& f, const Points& p, double spacing,
                float point_size) {
  auto b = CreateCpuBackend({.threads = threads});
  EXPECT_TRUE(b.ok());
  EXPECT_TRUE((*b)->Begin(f).ok());
  for (size_t k = 0; k < p.batch_end.size(); ++k)
    EXPECT_TRUE((*b)->Draw(BatchOf(p, k, spacing, point_size)).ok());
  EXPECT_TRUE((*b)->End().ok());
  Image img;
  auto c = (*b)->ReadColor();
  auto i = (*b)->ReadIds();
  auto d = (*b)->ReadDepth();
  EXPECT_TRUE(c.ok() && i.ok() && d.ok());
  if (!c.ok() || !i.ok() || !d.ok()) return img;
  img.color.resize(size_t(f.width) * size_t(f.height));
  std::memcpy(img.color.data(), c->rgba.data(), img.color.size() * 4);
  img.ids = i->ids;
  for (float v : d->data) img.depth_bits.push_back(Bits(v));
  return img;
}

size_t Differences(const Image& a, const Image& b) {
  if (a.color.size() != b.color.size()) return std::max(a.color.size(), b.color.size());
  size_t n = 0;
  for (size_t i = 0; i < a.color.size(); ++i)
    n += a.color[i] != b.color[i] || a.ids[i] != b.ids[i] || a.depth_bits[i] != b.depth_bits[i];
  return n;
}

TEST(CpuRaster, SimdKernelsGiveTheScalarBits) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-4.0f, 4.0f);
  // Random points plus zeros, infinities, NaN, tiny and huge values.
  const float odd[] = {0.0f, -0.0f, kInf, -kInf, kNaN, 1e-38f, -1e-38f, 1e30f, -1e30f, 1.0f, -1.0f};
  std::vector<core::Vec3f> pts(detail::kProjectBlock);
  for (int round = 0; round < 40; ++round) {
    for (size_t i = 0; i < pts.size(); ++i) {
      pts[i] = {u(rng), u(rng), u(rng)};
      if ((i + size_t(round)) % 5 == 0) pts[i].x = odd[(i / 5) % 11];
      if ((i + size_t(round)) % 7 == 0) pts[i].z = odd[(i / 7) % 11];
      if ((i + size_t(round)) % 11 == 0) pts[i] = {0, 0, 0};
    }
    DrawSettings s;
    FrameParams f = Frame(1024, 768, s);
    f.eye = {u(rng) * 0.1, u(rng) * 0.1, u(rng) * 0.1};
    core::View v;
    v.orientation = core::LookRotation({double(u(rng)), double(u(rng)), -5.0}, {0, 1, 0});
    f.view_rotation = core::ViewRotationOnly(v);
    const detail::BatchTransform t = detail::MakeBatchTransform(f, {0.5, -0.25, 1.0});
    // Every length up to a block, so that the kernels' scalar tails run too.
    const size_t n = round == 0 ? pts.size() : size_t(round) * 7 % pts.size() + 1;
    detail::ProjectedBlock want, got;
    detail::ProjectBlock(t, pts.data(), n, Simd::kScalar, want);
    for (size_t i = 0; i < n; ++i) {
      const detail::Projected q = detail::Project(t, pts[i]);  // the rule itself (raster.h)
      ASSERT_EQ(want.keep[i] != 0, q.keep) << i;
      ASSERT_EQ(want.depth_bits[i], q.depth_bits) << i;
      ASSERT_TRUE(SameBits(want.xw[i], q.xw)) << i;
      ASSERT_TRUE(SameBits(want.yw[i], q.yw)) << i;
      ASSERT_TRUE(SameBits(want.inv[i], q.inv)) << i;
    }
    for (Simd simd : {Simd::kSse2, Simd::kAvx2}) {
      if (simd > detail::BestSimd()) continue;
      detail::ProjectBlock(t, pts.data(), n, simd, got);
      for (size_t i = 0; i < n; ++i) {
        SCOPED_TRACE(std::string(detail::ToString(simd)) + " point " + std::to_string(i));
        ASSERT_EQ(got.keep[i], want.keep[i]);
        ASSERT_EQ(got.depth_bits[i], want.depth_bits[i]);
        ASSERT_TRUE(SameBits(got.xw[i], want.xw[i]));
        ASSERT_TRUE(SameBits(got.yw[i], want.yw[i]));
        ASSERT_TRUE(SameBits(got.inv[i], want.inv[i]));
      }
    }
  }
  std::printf("best SIMD kernel on this machine: %s\n", detail::ToString(detail::BestSimd()));
}

TEST(CpuRaster, BinningAndTilesGiveTheSameKeysWithEveryKernel) {
  // BinPoints and DrawTile compiled for each instruction set, on one-pixel points, fixed and
  // adaptive splats, square and round: every tile's keys equal the scalar code's.
  const int w = 200, h = 130;
  const Points p = MakePoints(30000, 5, w, h);
  for (int variant = 0; variant < 4; ++variant) {
    DrawSettings s;
    s.splat_shape = variant == 3 ? SplatShape::kRound : SplatShape::kSquare;
    const FrameParams f = Frame(w, h, s);
    const detail::BatchTransform t = detail::MakeBatchTransform(f, {0, 0, 0});
    detail::PointPass pass;
    pass.transform = &t;
    pass.local = p.local.data();
    pass.splat = variant == 1 ? 5 : 1;
    pass.scale = variant >= 2 ? detail::AdaptiveSplatScale(f, 0.02) : 0.0f;
    pass.max_splat = 16;
    const detail::TileGrid grid = detail::MakeTileGrid(w, h, 0, 0);
    std::vector<std::vector<uint64_t>> keys;
    for (Simd simd : {Simd::kScalar, Simd::kSse2, Simd::kAvx2}) {
      if (simd > detail::BestSimd()) continue;
      std::vector<detail::TileBins> bins(2);
      for (auto& b : bins) b.Reset(grid.tiles());
      detail::BinPoints(pass, 0, p.local.size() / 2, grid, simd, bins[0]);
      detail::BinPoints(pass, p.local.size() / 2, p.local.size(), grid, simd, bins[1]);
      std::vector<uint64_t> k(grid.tiles() * detail::kTileW * detail::kTileH, detail::kEmptyKey);
      for (size_t tile = 0; tile < grid.tiles(); ++tile)
        detail::DrawTile(bins, tile, grid, variant == 3, simd,
                         k.data() + tile * detail::kTileW * detail::kTileH);
      keys.push_back(std::move(k));
    }
    size_t drawn = 0;
    for (uint64_t k : keys[0]) drawn += k != detail::kEmptyKey;
    EXPECT_GT(drawn, size_t(w * h) / 2) << variant;
    for (size_t i = 1; i < keys.size(); ++i) EXPECT_EQ(keys[i], keys[0]) << variant << " " << i;
  }
}

TEST(CpuRaster, EdgePointsLieExactlyOnPixelEdges) {
  // The premise of the edge cases below: MakePoints' edge points project to integral window
  // coordinates, some of them on tile corners.
  const FrameParams f = Frame(256, 192, {});
  const detail::BatchTransform t = detail::MakeBatchTransform(f, {0, 0, 0});
  const Points p = MakePoints(0, 1, 256, 192);
  size_t integral = 0, tile_corners = 0;
  for (size_t i = 0; i < 1200; ++i) {
    const detail::Projected q = detail::Project(t, p.local[i]);
    ASSERT_TRUE(q.keep) << i;
    integral += q.xw == std::floor(q.xw) && q.yw == std::floor(q.yw);
    tile_corners += std::fmod(q.xw, 64.0f) == 0 && std::fmod(q.yw, 64.0f) == 0;
  }
  EXPECT_EQ(integral, 1200u);
  EXPECT_GE(tile_corners, 100u);
}

struct Case {
  const char* name;
  size_t batch;  // points per batch (each batch takes at least one worker slice, so small
                 // batches make frames of several passes)
  int w, h;
  float point_size;  // 0 with spacing > 0: adaptive
  double spacing;
  SplatShape shape;
  int max_point_size;
};

TEST(CpuRaster, FastPathEqualsTheReference) {
  const Case cases[] = {
      {"one pixel", 25000, 256, 192, 1, 0, SplatShape::kSquare, 16},
      {"one pixel, odd size, 1500 batches", 100, 201, 131, 1, 0, SplatShape::kSquare, 16},
      {"two pixels", 25000, 256, 192, 2, 0, SplatShape::kSquare, 16},
      {"three pixels round", 25000, 200, 130, 3, 0, SplatShape::kRound, 16},
      {"sixteen pixels", 25000, 256, 192, 16, 0, SplatShape::kSquare, 16},
      {"adaptive 1..16", 25000, 256, 192, 0, 0.01, SplatShape::kSquare, 16},
      {"adaptive 1..16 round, 600 batches", 250, 193, 97, 0, 0.01, SplatShape::kRound, 16},
      {"adaptive up to 64", 25000, 130, 70, 0, 0.05, SplatShape::kSquare, 64},
  };
  for (const Case& c : cases) {
    DrawSettings s;
    s.point_size = c.point_size > 0 ? c.point_size : 1;
    s.splat_shape = c.shape;
    s.max_point_size = c.max_point_size;
    const FrameParams f = Frame(c.w, c.h, s);
    const Points p = MakePoints(60000, 7, c.w, c.h, c.batch);
    const Image want = Reference(f, p, c.spacing, c.point_size > 0 ? c.point_size : 0);
    size_t drawn = 0;
    for (uint32_t id : want.ids) drawn += id != 0;
    EXPECT_GT(drawn, want.ids.size() / 2) << c.name;  // the case draws something
    for (int threads : {1, 2, 3}) {
      const Image got = RenderCpu(threads, f, p, c.spacing, c.point_size > 0 ? c.point_size : 0);
      EXPECT_EQ(Differences(got, want), 0u) << c.name << ", " << threads << " threads";
    }
  }
}

TEST(CpuRaster, WallTilesEqualTheReference) {
  // A tile of a 256x192 canvas that starts and ends inside screen tiles and in bezels.
  for (float size : {1.0f, 5.0f}) {
    DrawSettings s;
    s.point_size = size;
    FrameParams f = Frame(100, 70, s);
    f.canvas_projection = Frame(256, 192, s).projection;
    f.canvas_width = 256;
    f.canvas_height = 192;
    f.canvas_x = 61;
    f.canvas_y = 64;
    const Points p = MakePoints(40000, 11, 256, 192);
    const Image want = Reference(f, p, 0, size);
    const Image got = RenderCpu(2, f, p, 0, size);
    EXPECT_EQ(Differences(got, want), 0u) << size << " px";
  }
}

TEST(CpuRaster, EqualDepthsGoToTheFirstDrawnPoint) {
  // The same point in three batches and ten times within one batch: the first drawn wins, with
  // any number of threads, also when its copies lie in other worker slices.
  std::vector<core::Vec3f> pts(100000, core::Vec3f{0.25f, 0.125f, -2.0f});
  std::vector<io::Rgb16> rgb(pts.size());
  for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = {uint16_t(i), uint16_t(i >> 16), 7};
  for (int threads : {1, 2, 4}) {
    DrawSettings s;
    s.point_size = 3;
    const FrameParams f = Frame(64, 48, s);
    auto b = CreateCpuBackend({.threads = threads});
    ASSERT_TRUE(b.ok());
    ASSERT_TRUE((*b)->Begin(f).ok());
    // Batch 5 first (ids are not draw order), then 9 and 2.
    DrawBatch a{
        .id = 5, .local = std::span(pts).subspan(0, 10), .rgb16 = std::span(rgb), .count = 10};
    ASSERT_TRUE((*b)->Draw(a).ok());
    DrawBatch c{.id = 9, .local = pts, .rgb16 = rgb, .count = pts.size()};
    ASSERT_TRUE((*b)->Draw(c).ok());
    DrawBatch d{.id = 2, .local = pts, .rgb16 = rgb, .count = pts.size()};
    ASSERT_TRUE((*b)->Draw(d).ok());
    ASSERT_TRUE((*b)->End().ok());
    auto ids = (*b)->ReadIds();
    auto color = (*b)->ReadColor();
    ASSERT_TRUE(ids.ok() && color.ok());
    size_t covered = 0;
    for (size_t i = 0; i < ids->ids.size(); ++i) {
      if (ids->ids[i] == 0) continue;
      ++covered;
      EXPECT_EQ(ids->ids[i], 5u) << threads;
      EXPECT_EQ(color->rgba[4 * i], 0) << threads;  // point 0 of batch 5: colour (0, 0, 7)
    }
    EXPECT_EQ(covered, 9u) << threads;  // one 3x3 splat
  }
}

}  // namespace
}  // namespace pw::render
