#include "soi/reconstruct.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <tuple>

#include "soi/build.h"
#include "soi/soi_file.h"
#include "synthetic_room.h"

namespace pw::soi {
namespace {

const OmniCamera kCam{OmniModel::kEquirectangular, 128, 64};

TEST(Reconstruct, AtACapturedViewpointItReproducesTheDecodedImage) {
  const test::Room room;
  std::vector<Pose> poses = test::GridPoses(4, 4, 1.2, 1.0, 0.2);
  std::vector<Pixels8> images;
  for (const auto& p : poses) images.push_back(room.Render(kCam, p));
  SoiIndex index;
  std::vector<std::vector<uint8_t>> frames;
  BuildOptions o;
  auto s = EncodeSoi(
      kCam, poses, [&](int v) -> core::Result<Pixels8> { return images[size_t(v)]; },
      room.MakeProxy(), o, index, frames);
  ASSERT_TRUE(s) << s.error().message;
  const auto path = (std::filesystem::temp_directory_path() / "pw_soi_reconstruct.soi").string();
  ASSERT_TRUE(WriteSoi(path, index, frames));
  auto r = SoiReader::Open(path);
  ASSERT_TRUE(r) << r.error().message;
  std::vector<Pixels8> decoded(index.nodes.size());
  ASSERT_TRUE((*r)->DecodeAll([&](int node, const Pixels8& img) { decoded[size_t(node)] = img; }));
  // Everything cached: the cut is the leaves; each leaf's image is its owner's decoded image.
  Delaunay dt;
  for (size_t i = 0; i < (*r)->index().nodes.size(); ++i) {
    const auto& n = (*r)->index().nodes[i];
    if (!n.tree.leaf()) continue;
    ASSERT_TRUE(dt.Insert(n.pose.position.x, n.pose.position.y, int(i)));
  }
  for (int leaf : {0, 5, 11}) {
    const auto& n = (*r)->index().nodes[size_t(leaf)];
    const Location loc = dt.Locate(n.pose.position.x, n.pose.position.y);
    ASSERT_GE(loc.count, 1);
    std::vector<Source> src;
    for (int k = 0; k < loc.count; ++k) {
      const int node = loc.id[size_t(k)];
      src.push_back({(*r)->index().nodes[size_t(node)].pose, &decoded[size_t((*r)->Owner(node))],
                     loc.weight[size_t(k)]});
    }
    OutputView view;
    view.kind = OutputView::Kind::kOmni;
    view.omni = kCam;
    view.pose = n.pose;
    const Pixels8 out = Reconstruct(kCam, (*r)->proxy(), view, src);
    EXPECT_GE(Psnr(out, decoded[size_t((*r)->Owner(leaf))]), 40.0) << "leaf " << leaf;
  }
}

TEST(Reconstruct, ProxyMorphBeatsNearestAndUnwarpedBlendAtAHeldBackViewpoint) {
  const test::Room room;
  const Proxy proxy = room.MakeProxy();
  const Pose a{{1.5, 1.2, 1.5}, 0.0}, b{{2.0, 1.2, 1.5}, 0.3}, c{{1.7, 1.7, 1.5}, -0.2};
  const Pose novel{{1.75, 1.4, 1.5}, 0.1};
  const Pixels8 ia = room.Render(kCam, a), ib = room.Render(kCam, b), ic = room.Render(kCam, c);
  const Pixels8 truth = room.Render(kCam, novel);
  const auto w = Barycentric({1.5, 1.2}, {2.0, 1.2}, {1.7, 1.7}, {1.75, 1.4});
  const std::vector<Source> three{{a, &ia, w[0]}, {b, &ib, w[1]}, {c, &ic, w[2]}};
  OutputView view;
  view.kind = OutputView::Kind::kOmni;
  view.omni = kCam;
  view.pose = novel;
  const double morph = Psnr(Reconstruct(kCam, proxy, view, three), truth);
  const double blend =
      Psnr(Reconstruct(kCam, proxy, view, three, {.mode = WarpMode::kUnwarped}), truth);
  int nearest_i = 0;
  double best = 1e9;
  for (int i = 0; i < 3; ++i) {
    const double d = core::Norm(three[size_t(i)].pose.position - novel.position);
    if (d < best) {
      best = d;
      nearest_i = i;
    }
  }
  Source nearest_src = three[size_t(nearest_i)];
  nearest_src.weight = 1;
  const double nearest =
      Psnr(Reconstruct(kCam, proxy, view, {nearest_src}, {.mode = WarpMode::kUnwarped}), truth);
  EXPECT_GT(morph, blend + 1.0) << morph << " vs " << blend;
  EXPECT_GT(morph, nearest + 1.0) << morph << " vs " << nearest;
}

TEST(Reconstruct, PlanarAndCylindricalRaysLookAlongTheHeading) {
  OutputView v;
  v.width = 64;
  v.height = 48;
  v.pose.heading = 0.5;
  core::Vec3d d;
  ASSERT_TRUE(OutputRay(v, 31, 23, d));  // near the centre
  EXPECT_NEAR(std::atan2(d.y, d.x), 0.5, 0.03);
  EXPECT_NEAR(d.z, 0, 0.03);
  ASSERT_TRUE(OutputRay(v, 0, 24, d));  // left edge: 45 degrees to the left
  EXPECT_NEAR(std::atan2(d.y, d.x), 0.5 + 0.785, 0.03);
  v.kind = OutputView::Kind::kCylindrical;
  v.hfov = 3.0;
  ASSERT_TRUE(OutputRay(v, 0, 24, d));
  EXPECT_NEAR(std::atan2(d.y, d.x), 0.5 + 1.5, 0.03);
}

// A planar and an omni view of the room from three sources, exact (cell 1) and on the grid.
struct GridCase {
  test::Room room;
  Proxy proxy = room.MakeProxy();
  OmniCamera cam{OmniModel::kCatadioptric, 128, 128};
  Pose a{{1.9, 1.4, 1.5}, 0.0}, b{{2.1, 1.4, 1.5}, 0.2}, c{{2.0, 1.6, 1.5}, -0.2};
  Pixels8 ia = room.Render(cam, a), ib = room.Render(cam, b), ic = room.Render(cam, c);
  std::vector<Source> src{{a, &ia, 0.5}, {b, &ib, 0.3}, {c, &ic, 0.2}};
};

int MaxDiff(const Pixels8& x, const Pixels8& y) {
  int m = 0;
  for (size_t i = 0; i < x.data.size(); ++i)
    m = std::max(m, std::abs(int(x.data[i]) - int(y.data[i])));
  return m;
}

TEST(Reconstruct, TheGridInterpolationMatchesTheExactMappingToItsTolerance) {
  const GridCase g;
  OutputView planar;
  planar.width = 160;
  planar.height = 120;
  planar.pose = {{2.0, 1.45, 1.5}, 0.7};  // looks into a corner: the grid must fall back there
  OutputView omni;
  omni.kind = OutputView::Kind::kOmni;
  omni.omni = g.cam;
  omni.pose = planar.pose;
  for (const OutputView& view : {planar, omni}) {
    const Pixels8 exact = Reconstruct(g.cam, g.proxy, view, g.src, {.cell = 1});
    const Pixels8 grid = Reconstruct(g.cam, g.proxy, view, g.src, {.cell = 8});
    ASSERT_EQ(exact.data.size(), grid.data.size());
    EXPECT_GE(Psnr(exact, grid), 40.0);
    // A quarter of a source pixel moves a bilinear lookup by at most a quarter of the largest
    // neighbour difference; the room's texture keeps that well under half the range.
    EXPECT_LE(MaxDiff(exact, grid), 128);
    // Without tolerance every cell falls back to the exact mapping.
    const Pixels8 strict = Reconstruct(g.cam, g.proxy, view, g.src, {.cell = 8, .tolerance = -1});
    EXPECT_EQ(strict.data, exact.data);
  }
}

TEST(Reconstruct, ThreadsGiveTheSameImageAsOneThread) {
  const GridCase g;
  OutputView view;
  view.width = 131;  // not a multiple of the cell
  view.height = 97;
  view.pose = {{2.0, 1.45, 1.5}, -1.0};
  for (int cell : {1, 8}) {
    const Pixels8 one = Reconstruct(g.cam, g.proxy, view, g.src, {.cell = cell, .threads = 1});
    const Pixels8 three = Reconstruct(g.cam, g.proxy, view, g.src, {.cell = cell, .threads = 3});
    EXPECT_EQ(one.data, three.data) << "cell " << cell;
  }
}

TEST(Reconstruct, GridTilesStitchToTheCanvasBitForBit) {
  const GridCase g;
  OutputView canvas;
  canvas.width = 101;
  canvas.height = 75;
  canvas.pose = {{2.0, 1.45, 1.5}, 0.6};  // a room corner in view: some cells fall back
  ReconstructStats st;
  const Pixels8 whole = Reconstruct(g.cam, g.proxy, canvas, g.src, {}, &st);
  ASSERT_GT(st.interpolated_cells, 0u);
  ASSERT_LT(st.interpolated_cells, st.cells);
  // Tiles at offsets that are not multiples of the cell, a one-pixel column and row, the corner
  // pixel, and a tile that leaves bezel pixels of the canvas uncovered.
  struct Tile {
    int x, y, w, h;
  };
  for (const Tile t :
       {Tile{0, 0, 37, 30}, Tile{37, 0, 24, 30}, Tile{61, 30, 40, 45}, Tile{50, 0, 1, 75},
        Tile{0, 74, 101, 1}, Tile{100, 74, 1, 1}, Tile{9, 13, 17, 5}}) {
    OutputView tile = canvas;
    tile.width = t.w;
    tile.height = t.h;
    tile.canvas_width = canvas.width;
    tile.canvas_height = canvas.height;
    tile.canvas_x = t.x;
    tile.canvas_y = t.y;
    const Pixels8 part = Reconstruct(g.cam, g.proxy, tile, g.src);
    int differ = 0;
    for (int y = 0; y < t.h; ++y)
      for (int x = 0; x < t.w; ++x)
        for (int c = 0; c < 3; ++c)
          differ +=
              part.data[(size_t(y) * size_t(t.w) + size_t(x)) * 3 + size_t(c)] !=
              whole
                  .data[(size_t(y + t.y) * size_t(canvas.width) + size_t(x + t.x)) * 3 + size_t(c)];
    EXPECT_EQ(differ, 0) << "tile at " << t.x << "," << t.y << " size " << t.w << "x" << t.h;
  }
}

TEST(Reconstruct, TinyAndEmptyOutputsAndNoSources) {
  const GridCase g;
  OutputView view;
  view.pose = {{2.0, 1.45, 1.5}, 0.0};
  for (auto [w, h] : {std::pair{1, 1}, std::pair{1, 7}, std::pair{9, 1}, std::pair{2, 2}}) {
    view.width = w;
    view.height = h;
    const Pixels8 exact = Reconstruct(g.cam, g.proxy, view, g.src, {.cell = 1});
    const Pixels8 grid = Reconstruct(g.cam, g.proxy, view, g.src);
    EXPECT_EQ(grid.data.size(), size_t(w) * size_t(h) * 3);
    EXPECT_EQ(exact.data, grid.data) << w << "x" << h;  // cells this small are mapped exactly
  }
  view.width = 16;
  view.height = 16;
  const Pixels8 none = Reconstruct(g.cam, g.proxy, view, {});
  EXPECT_EQ(none.data, std::vector<uint8_t>(16 * 16 * 3, 0));
  view.width = 0;
  EXPECT_TRUE(Reconstruct(g.cam, g.proxy, view, g.src).data.empty());
}

TEST(Reconstruct, MoreSourcesThanACellStoresAreBlendedExactly) {
  const GridCase g;
  std::vector<Source> five = g.src;
  five.push_back({g.a, &g.ia, 0.1});
  five.push_back({g.b, &g.ib, 0.1});
  OutputView view;
  view.width = 64;
  view.height = 48;
  view.pose = {{2.0, 1.45, 1.5}, 0.3};
  EXPECT_EQ(Reconstruct(g.cam, g.proxy, view, five).data,
            Reconstruct(g.cam, g.proxy, view, five, {.cell = 1}).data);
}

TEST(Proxy, CoplanarFacesAreTheTrianglesOfOneWall) {
  const test::Room room;
  const Proxy p = room.MakeProxy();
  int coplanar_pairs = 0;
  for (uint32_t i = 0; i < p.faces().size(); ++i) {
    EXPECT_TRUE(p.Coplanar(i, i));
    for (uint32_t j = i + 1; j < p.faces().size(); ++j) coplanar_pairs += p.Coplanar(i, j);
  }
  // Each wall of the box is split into coplanar triangles; no two walls share a plane.
  std::map<std::tuple<long, long, long, long>, int> planes;
  for (uint32_t i = 0; i < p.faces().size(); ++i) {
    const auto& f = p.faces()[i];
    const core::Vec3d n = core::Normalized(core::Cross(p.vertices()[f[1]] - p.vertices()[f[0]],
                                                       p.vertices()[f[2]] - p.vertices()[f[0]]));
    const double off = core::Dot(n, p.vertices()[f[0]]);
    const double s = n.x + n.y + n.z < 0 ? -1 : 1;  // one orientation per plane
    planes[{std::lround(s * n.x * 1e6), std::lround(s * n.y * 1e6), std::lround(s * n.z * 1e6),
            std::lround(s * off * 1e6)}]++;
  }
  int expected = 0;
  for (const auto& [key, count] : planes) expected += count * (count - 1) / 2;
  EXPECT_EQ(coplanar_pairs, expected);
  EXPECT_GE(planes.size(), 6u);
  EXPECT_FALSE(p.Coplanar(0, uint32_t(p.faces().size())));  // out of range
}

TEST(Proxy, IntersectFaceNamesTheFaceItHits) {
  const test::Room room;
  const Proxy p = room.MakeProxy();
  const auto hit = p.IntersectFace({2.0, 1.5, 1.5}, {0, 0, 2});  // up, not unit: t is halved
  ASSERT_TRUE(hit);
  const auto t = p.Intersect({2.0, 1.5, 1.5}, {0, 0, 1});
  ASSERT_TRUE(t);
  EXPECT_NEAR(hit->t * 2, *t, 1e-12);
  const auto& f = p.faces()[hit->face];
  for (uint32_t v : f) EXPECT_NEAR(p.vertices()[v].z, 1.5 + *t, 1e-12);  // the ceiling
}

TEST(Projector, CatadioptricWithoutTrigonometryEqualsTheZenithAngleFormula) {
  const OmniCamera c{OmniModel::kCatadioptric, 200, 160, 1.7};
  const Projector proj(c);
  uint32_t seed = 12345;
  auto rnd = [&] {
    seed = seed * 1664525u + 1013904223u;
    return double(seed >> 8) / double(1u << 24) * 2 - 1;
  };
  int seen = 0;
  for (int i = 0; i < 2000; ++i) {
    const core::Vec3d d{rnd(), rnd(), rnd()};
    if (core::Norm(d) < 1e-3) continue;
    const core::Vec3d u = core::Normalized(d);
    const double theta = std::acos(u.z), lambda = std::atan2(u.y, u.x);
    const double r = 80.0 * std::tan(0.5 * theta) / std::tan(0.5 * c.max_zenith);
    Pixel px;
    const bool ok = proj(d * 3.0, px);
    EXPECT_EQ(ok, theta <= c.max_zenith) << theta;
    if (!ok || std::abs(theta - c.max_zenith) < 1e-9) continue;
    ++seen;
    EXPECT_NEAR(px.u, 100 - r * std::sin(lambda), 1e-9);
    EXPECT_NEAR(px.v, 80 - r * std::cos(lambda), 1e-9);
  }
  EXPECT_GT(seen, 500);
  Pixel px;
  EXPECT_FALSE(proj({0, 0, 0}, px));
  EXPECT_FALSE(proj({std::nan(""), 0, 1}, px));
}

}  // namespace
}  // namespace pw::soi
