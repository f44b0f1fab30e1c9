// Visibility: culling, level of detail, cells and adjacency, PLP and cPLP
// (docs/algorithms.md section 4 test cases), ID encoding and accuracy.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <set>

#include "synthetic_model.h"
#include "visibility/cells.h"
#include "visibility/culling.h"
#include "visibility/lod.h"
#include "visibility/plp.h"
#include "visibility/raster.h"

namespace pw::visibility {
namespace {

using core::Box3d;
using core::Vec3d;

core::View MakeView(Vec3d eye, Vec3d target, double fov_deg = 60, double aspect = 4.0 / 3.0,
                    Vec3d up = {0, 0, 1}) {
  core::View v;
  v.position = eye;
  v.orientation = core::LookRotation(target - eye, up);
  v.fov_y = fov_deg * std::numbers::pi / 180;
  v.aspect = aspect;
  v.near_plane = 0.05;
  v.far_plane = 1000;
  return v;
}

// ID buffer of the given nodes (ID = node index + 1, all points).
DepthIdBuffer RenderNodes(const test::SyntheticModel& m, const std::vector<int32_t>& nodes,
                          const Projector& proj) {
  DepthIdBuffer buf(proj.width(), proj.height());
  for (int32_t n : nodes) SplatPoints(proj, m.points[size_t(n)], SIZE_MAX, uint32_t(n + 1), buf);
  return buf;
}

Plp::DrawNodeFn DepthDrawer(const test::SyntheticModel& m, const Projector& proj) {
  return [&m, &proj](int32_t n, DepthIdBuffer& d) {
    SplatPoints(proj, m.points[size_t(n)], SIZE_MAX, uint32_t(n + 1), d);
  };
}

uint64_t TotalPoints(const test::SyntheticModel& m) {
  uint64_t t = 0;
  for (const auto& n : m.nodes) t += n.point_count;
  return t;
}

// ---------------------------------------------------------------- culling and level of detail

TEST(Culling, NearPlaneAndEyeInside) {
  core::View v = MakeView({0, 0, 0}, {1, 0, 0});
  FrustumCuller c(v, v.frustum());
  EXPECT_TRUE(c.Visible(Box3d({-1, -1, -1}, {1, 1, 1})));                       // contains the eye
  EXPECT_TRUE(c.Visible(Box3d({0.01, -0.001, -0.001}, {0.02, 0.001, 0.001})));  // before near
  EXPECT_FALSE(c.Visible(Box3d({-3, -1, -1}, {-2, 1, 1})));                     // behind the eye
  EXPECT_FALSE(c.Visible(Box3d({5, 50, -1}, {6, 51, 1})));                      // far to the left
  EXPECT_FALSE(c.Visible(Box3d({2000, -1, -1}, {2001, 1, 1})));                 // beyond far
  EXPECT_EQ(c.Test(Box3d({10, -0.1, -0.1}, {11, 0.1, 0.1})), Containment::kInside);
  EXPECT_EQ(c.Test(Box3d({0.5, -5, -5}, {1, 5, 5})), Containment::kIntersects);
}

TEST(Lod, SnapPrefixSplatAndSpeed) {
  EXPECT_EQ(SnapLod(1), 1);
  EXPECT_EQ(SnapLod(0.5), 0.5);
  EXPECT_EQ(SnapLod(0.3), 0.25);
  EXPECT_EQ(SnapLod(1e-9), kMinLod);
  EXPECT_EQ(SnapLod(std::nan("")), 1);
  EXPECT_EQ(LodPoints(1000, 0.25), 250u);
  EXPECT_EQ(LodPoints(3, 0.5), 2u);  // ceil
  EXPECT_EQ(LodPoints(5, 1e-9), 1u);
  EXPECT_EQ(LodPoints(0, 0.5), 0u);
  EXPECT_DOUBLE_EQ(LodSplatScale(0.25), 2.0);
  AdaptiveLodOptions o;
  o.reference_speed = 1;
  EXPECT_EQ(AdaptiveLod(1, 0, o), 1);
  EXPECT_EQ(AdaptiveLod(1, 0.9, o), 1);
  EXPECT_EQ(AdaptiveLod(1, 1, o), 0.5);
  EXPECT_EQ(AdaptiveLod(0.5, 3, o), 0.125);
  EXPECT_EQ(AdaptiveLod(1, 1e30, o), kMinLod);
  double prev = 1;
  for (double s = 0; s < 100; s += 0.5) {
    double l = AdaptiveLod(1, s, o);
    EXPECT_LE(l, prev);
    prev = l;
  }
}

// ---------------------------------------------------------------- cells

test::SyntheticModel Grid(int depth, int pts_per_cell, uint32_t seed = 3) {
  int n = 1 << depth;
  std::mt19937_64 rng(seed);
  std::vector<Vec3d> pts;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x)
        test::AddRandomPoints(pts, Box3d({x + 0.1, y + 0.1, z + 0.1}, {x + 0.9, y + 0.9, z + 0.9}),
                              size_t(pts_per_cell), rng);
  return test::BuildSyntheticModel(Box3d({0, 0, 0}, {double(n), double(n), double(n)}), pts, depth,
                                   0.0, seed);
}

TEST(Cells, GridAdjacencyAndLocate) {
  auto m = Grid(2, 2);
  auto cells = Cells::Build(m.nodes);
  ASSERT_TRUE(cells.ok()) << cells.error().message;
  ASSERT_EQ(cells->size(), 64u);
  for (size_t c = 0; c < cells->size(); ++c) {
    const Cell& cell = cells->cells()[c];
    Vec3d ctr = cell.box.center();
    int boundary = 0;
    for (int a = 0; a < 3; ++a) boundary += (ctr[a] < 1 || ctr[a] > 3) ? 1 : 0;
    EXPECT_EQ(cells->neighbors(c).size(), size_t(6 - boundary)) << c;
    EXPECT_EQ(cells->Locate(ctr), int32_t(c));
    for (int32_t nb : cells->neighbors(c)) {
      Vec3d d = cells->cells()[size_t(nb)].box.center() - ctr;
      EXPECT_DOUBLE_EQ(std::abs(d.x) + std::abs(d.y) + std::abs(d.z), 1.0);
    }
    EXPECT_EQ(cells->chain(c).size(), 1u);  // internal nodes hold no points here
  }
  EXPECT_EQ(cells->Locate({4, 4, 4}), cells->Locate({3.5, 3.5, 3.5}));  // root max inclusive
  EXPECT_EQ(cells->Locate({4.01, 0, 0}), -1);
}

TEST(Cells, MixedLevelsAndEmptyOctantsAreSymmetricAndTessellate) {
  std::mt19937_64 rng(5);
  std::vector<Vec3d> pts;
  test::AddRandomPoints(pts, Box3d({0, 0, 0}, {1, 1, 1}), 400, rng);  // dense corner
  test::AddRandomPoints(pts, Box3d({6, 6, 6}, {8, 8, 8}), 20, rng);
  test::AddRandomPoints(pts, Box3d({0, 6, 0}, {8, 8, 1}), 60, rng);
  auto m = test::BuildSyntheticModel(Box3d({0, 0, 0}, {8, 8, 8}), pts, 4, 0.1);
  auto cells = Cells::Build(m.nodes);
  ASSERT_TRUE(cells.ok()) << cells.error().message;
  double vol = 0;
  int empty = 0;
  for (size_t c = 0; c < cells->size(); ++c) {
    const Cell& cell = cells->cells()[c];
    Vec3d s = cell.box.size();
    vol += s.x * s.y * s.z;
    empty += cell.node < 0;
    for (int32_t nb : cells->neighbors(c)) {
      auto back = cells->neighbors(size_t(nb));
      EXPECT_TRUE(std::find(back.begin(), back.end(), int32_t(c)) != back.end()) << c << " " << nb;
      const Box3d& o = cells->cells()[size_t(nb)].box;
      // Face neighbours share a face: touching on one axis, overlapping on the two others.
      int touch = 0, overlap = 0;
      for (int a = 0; a < 3; ++a) {
        if (cell.box.max[a] == o.min[a] || o.max[a] == cell.box.min[a])
          ++touch;
        else if (cell.box.min[a] < o.max[a] && o.min[a] < cell.box.max[a])
          ++overlap;
      }
      EXPECT_EQ(touch, 1);
      EXPECT_EQ(overlap, 2);
    }
  }
  EXPECT_DOUBLE_EQ(vol, 512.0);
  EXPECT_GT(empty, 0);
  // Every random point locates to a cell whose box contains it.
  std::uniform_real_distribution<double> u(0, 8);
  for (int i = 0; i < 1000; ++i) {
    Vec3d p{u(rng), u(rng), u(rng)};
    int32_t c = cells->Locate(p);
    ASSERT_GE(c, 0);
    EXPECT_TRUE(cells->cells()[size_t(c)].box.contains_closed(p));
  }
  // Expected points of the cells add up to the model's points.
  double sum = 0;
  for (const Cell& c : cells->cells()) sum += c.points;
  EXPECT_NEAR(sum, double(TotalPoints(m)), 1e-6 * double(TotalPoints(m)) + 1);
}

// An internal node's subsample may lie where it has no child (all points of that octant were
// kept in the node itself): that octant's cell is not empty, and projecting it draws the node.
TEST(Cells, AncestorPointsInMissingOctants) {
  test::SyntheticModel m;
  octree::Node root;
  root.box = Box3d({0, 0, 0}, {2, 2, 2});
  root.point_count = 10;
  root.subtree_points = 30;
  root.tight = Box3d({1.2, 1.2, 1.2}, {1.8, 1.8, 1.8});  // inside octant 7 only
  root.children[0] = 1;
  root.child_mask = 1;
  octree::Node leaf;
  leaf.box = Box3d({0, 0, 0}, {1, 1, 1});
  leaf.parent = 0;
  leaf.point_count = 20;
  leaf.subtree_points = 20;
  leaf.tight = Box3d({0.1, 0.1, 0.1}, {0.9, 0.9, 0.9});
  m.nodes = {root, leaf};
  auto cells = Cells::Build(m.nodes);
  ASSERT_TRUE(cells.ok());
  int32_t c7 = cells->Locate({1.5, 1.5, 1.5}), c0 = cells->Locate({0.5, 0.5, 0.5});
  int32_t c3 = cells->Locate({1.5, 1.5, 0.5});
  EXPECT_FALSE(cells->cells()[size_t(c7)].empty());
  EXPECT_EQ(std::vector<int32_t>(cells->chain(size_t(c7)).begin(), cells->chain(size_t(c7)).end()),
            std::vector<int32_t>{0});
  EXPECT_EQ(cells->chain(size_t(c0)).size(), 1u);  // the root's points do not reach octant 0
  EXPECT_TRUE(cells->cells()[size_t(c3)].empty());
  Plp plp(*cells);
  auto v = MakeView({1.5, 1.5, 5}, {1.5, 1.5, 0}, 5, 1.0, {0, 1, 0});
  plp.Run(v, v.frustum(), {~0ull, 1.0, Priority::kSolidity});
  EXPECT_EQ(plp.draw_nodes(), std::vector<int32_t>{0});
}

TEST(Cells, RejectsBrokenHierarchies) {
  auto m = Grid(1, 1);
  {
    auto bad = m.nodes;
    bad[0].child_mask &= uint8_t(~1u);
    auto r = Cells::Build(bad, "h.bin");
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find("h.bin: node 0: child mask"), std::string::npos)
        << r.error().message;
  }
  {
    auto bad = m.nodes;
    bad[0].children[3] = 99;
    EXPECT_FALSE(Cells::Build(bad).ok());
  }
  {
    auto bad = m.nodes;
    bad[0].children[3] = bad[0].children[2];  // a node reached twice
    EXPECT_FALSE(Cells::Build(bad).ok());
  }
  {
    auto bad = m.nodes;
    bad[0].box = Box3d();
    EXPECT_FALSE(Cells::Build(bad).ok());
  }
  EXPECT_FALSE(Cells::Build({}).ok());
}

// ---------------------------------------------------------------- PLP test cases

// Case 1: B >= total -> all non-empty cells in the frustum, and a 100% ID image.
TEST(Plp, InfiniteBudgetEqualsFrustumAndExactImage) {
  auto m = Grid(3, 20);
  auto cells = Cells::Build(m.nodes).value();
  Plp plp(cells);
  for (auto v : {MakeView({4, 4, 4}, {8, 7, 6}), MakeView({0.5, 0.5, 0.5}, {8, 8, 8}, 90),
                 MakeView({1, 7, 2}, {1, 0, 2}, 40)}) {
    plp.Run(v, v.frustum(), {~0ull, 1.0, Priority::kSolidity});
    FrustumCuller cul(v, v.frustum());
    auto want = FrustumCells(cells, cul);
    auto got = plp.visible();
    std::sort(got.begin(), got.end());
    EXPECT_EQ(got, want);
    EXPECT_TRUE(plp.front().empty());
    Projector proj(v, v.frustum(), 160, 120);
    auto a = RenderNodes(m, plp.draw_nodes(), proj);
    auto b = RenderNodes(m, NodesOfCells(cells, want), proj);
    Accuracy acc = CompareIds(a.id, b.id);
    EXPECT_EQ(acc.wrong, 0u);
    EXPECT_EQ(acc.all, 1.0);
  }
}

// Case 2: B = 0 -> exactly one node (the cell around the eye) is projected.
TEST(Plp, ZeroBudgetProjectsOneCell) {
  auto m = Grid(3, 20);
  auto cells = Cells::Build(m.nodes).value();
  Plp plp(cells);
  auto v = MakeView({2.5, 3.5, 4.5}, {8, 8, 8});
  plp.Run(v, v.frustum(), {0, 1.0, Priority::kSolidity});
  ASSERT_EQ(plp.projected().size(), 1u);
  EXPECT_EQ(plp.projected()[0], cells.Locate(v.position));
  EXPECT_FALSE(plp.front().empty());  // its neighbours were pushed before stopping
}

// Case 3: 4x4x4 grid, eye in a corner cell, PM_LAYER: order non-decreasing in graph distance.
TEST(Plp, LayerOrderIsBreadthFirst) {
  auto m = Grid(2, 3);
  auto cells = Cells::Build(m.nodes).value();
  Plp plp(cells);
  auto v = MakeView({0.5, 0.5, 0.5}, {4, 4, 4}, 120, 1.0);
  plp.Run(v, v.frustum(), {~0ull, 1.0, Priority::kLayer});
  ASSERT_EQ(plp.projected().size(), 64u);
  int prev = -1;
  for (int32_t c : plp.projected()) {
    Vec3d p = cells.cells()[size_t(c)].box.min;
    int manhattan = int(p.x + p.y + p.z);
    EXPECT_EQ(plp.layer(c), manhattan);
    EXPECT_GE(manhattan, prev);
    prev = manhattan;
  }
}

// A budget bounds the points of the frame (up to one cell's chain past it).
TEST(Plp, BudgetBoundsCost) {
  auto m = Grid(3, 50);
  auto cells = Cells::Build(m.nodes).value();
  Plp plp(cells);
  auto v = MakeView({0.2, 0.3, 0.4}, {8, 8, 8}, 90);
  uint64_t prev_cost = 0;
  for (uint64_t b : {0ull, 100ull, 1000ull, 5000ull, 20000ull}) {
    plp.Run(v, v.frustum(), {b, 1.0, Priority::kSolidity});
    uint64_t drawn = 0;
    for (int32_t n : plp.draw_nodes()) drawn += m.nodes[size_t(n)].point_count;
    EXPECT_EQ(drawn, plp.cost());
    EXPECT_LE(plp.cost(), b + 50);
    EXPECT_GE(plp.cost(), prev_cost);
    prev_cost = plp.cost();
  }
  plp.Run(v, v.frustum(), {1000, 0.25, Priority::kSolidity});
  uint64_t drawn = 0;
  for (int32_t n : plp.draw_nodes()) drawn += LodPoints(m.nodes[size_t(n)].point_count, 0.25);
  EXPECT_EQ(drawn, plp.cost());
  EXPECT_GT(plp.visible().size(), 20u);  // 1/4 lod: about four times the cells of budget 1000
}

// Case 4: a wall with 100 cells behind it, B = the wall's points: cPLP adds no cell behind the
// wall, and its ID image equals brute force.
TEST(Plp, WallHidesCellsBehindIt) {
  std::mt19937_64 rng(9);
  std::vector<Vec3d> pts;
  // Wall: a dense sheet at x = 2.5 over y, z in [4, 12) (cells of size 1 at depth 4).
  for (int iy = 0; iy < 8 * 48; ++iy)
    for (int iz = 0; iz < 8 * 48; ++iz)
      pts.push_back({2.5, 4 + (iy + 0.5) / 48, 4 + (iz + 0.5) / 48});
  uint64_t wall_points = pts.size();
  // 100 cells behind it: x index 8, y and z index 3..12.
  for (int y = 3; y < 13; ++y)
    for (int z = 3; z < 13; ++z)
      test::AddRandomPoints(pts, Box3d({8.2, y + 0.2, z + 0.2}, {8.8, y + 0.8, z + 0.8}), 10, rng);
  auto m = test::BuildSyntheticModel(Box3d({0, 0, 0}, {16, 16, 16}), pts, 4, 0.0);
  auto cells = Cells::Build(m.nodes).value();
  auto behind = [&](int32_t c) { return cells.cells()[size_t(c)].box.min.x >= 8; };
  int n_behind = 0;
  for (size_t c = 0; c < cells.size(); ++c)
    n_behind += !cells.cells()[c].empty() && behind(int32_t(c));
  ASSERT_EQ(n_behind, 100);

  auto v = MakeView({0.5, 8, 8}, {10, 8, 8}, 70);
  Projector proj(v, v.frustum(), 64, 48);
  FrustumCuller cul(v, v.frustum());
  auto all = FrustumCells(cells, cul);
  ASSERT_GT(std::count_if(all.begin(), all.end(), behind), 50);  // they are in the frustum
  // B = the points of the wall cells inside the frustum.
  uint64_t budget = 0;
  for (int32_t c : all)
    if (cells.cells()[size_t(c)].box.min.x < 3)
      budget += m.nodes[size_t(cells.cells()[size_t(c)].node)].point_count;
  ASSERT_LT(budget, wall_points);
  for (CplpMethod method : {CplpMethod::kQueries, CplpMethod::kIdBuffer}) {
    Plp plp(cells);
    plp.Run(v, v.frustum(), {budget, 1.0, Priority::kSolidity});
    ASSERT_FALSE(plp.front().empty());
    std::set<int32_t> before(plp.projected().begin(), plp.projected().end());
    DepthIdBuffer depth;
    CplpStats st = plp.Conservative(proj, 1, depth, DepthDrawer(m, proj), method);
    for (int32_t c : plp.projected())
      if (!before.count(c)) {
        EXPECT_FALSE(behind(c) && !cells.cells()[size_t(c)].empty()) << c;
      }
    EXPECT_GE(st.passes, 1);
    auto exact = RenderNodes(m, NodesOfCells(cells, all), proj);
    auto mine = RenderNodes(m, plp.draw_nodes(), proj);
    EXPECT_EQ(mine.id, exact.id);
    // And the wall really covers the view: no background pixel.
    EXPECT_EQ(std::count(exact.id.begin(), exact.id.end(), 0u), 0);
  }
}

// Case 5: more than 256 front cells decode uniquely.
TEST(Plp, ManyFrontCellsDecodeUniquely) {
  for (uint32_t id = 0; id <= kMaxId; id += 1) {
    uint8_t px[4];
    EncodeId(id, px);
    if (DecodeId(px) != id) FAIL() << id;
  }
  // 1200 small boxes side by side facing the camera, nothing drawn yet: all IDs come back.
  core::View v = MakeView({0, 0, 0}, {1, 0, 0}, 90, 1.0);
  Projector proj(v, v.frustum(), 512, 512);
  std::vector<Box3d> boxes;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 30; ++j) {
      double y = -9 + i * 0.45, z = -6.75 + j * 0.45;
      boxes.push_back(Box3d({10, y, z}, {10.1, y + 0.2, z + 0.2}));
    }
  DepthIdBuffer depth(512, 512);
  TileMask tiles(512, 512);
  image::Image ids;
  DrawBoxIds(proj, boxes, 0, depth, tiles, ids);
  auto seen = ReadBackIds(ids, tiles);
  ASSERT_EQ(seen.size(), boxes.size());
  for (size_t k = 0; k < seen.size(); ++k) EXPECT_EQ(seen[k], k + 1);
  // And through cPLP with no geometry: a front of hundreds of cells ends fully projected.
  auto m = Grid(4, 1);
  auto cells = Cells::Build(m.nodes).value();
  for (CplpMethod method : {CplpMethod::kQueries, CplpMethod::kIdBuffer}) {
    Plp plp(cells);
    auto w = MakeView({0.5, 0.5, 0.5}, {16, 16, 16}, 100, 1.0);
    plp.Run(w, w.frustum(), {0, 1.0, Priority::kSolidity});
    DepthIdBuffer empty_depth;
    Projector p2(w, w.frustum(), 256, 256);
    plp.Conservative(
        p2, 1, empty_depth, [](int32_t, DepthIdBuffer&) {}, method);
    FrustumCuller cul(w, w.frustum());
    auto want = FrustumCells(cells, cul);
    auto got = plp.visible();
    std::sort(got.begin(), got.end());
    EXPECT_GT(want.size(), 256u);
    EXPECT_EQ(got, want);
  }
}

// The occlusion query of a rectangle against the depth pyramid equals brute force over its
// pixels, whatever the rectangle (inside, on block and tile borders, clipped by the image).
TEST(Plp, DepthMaxQueriesEqualBruteForce) {
  std::mt19937_64 rng(17);
  const int w = 203, h = 141;  // not multiples of 8 or 64
  DepthIdBuffer d(w, h);
  std::uniform_real_distribution<float> u(1, 10);
  std::uniform_int_distribution<int> px(0, w - 1), py(0, h - 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if ((x / 13 + y / 7) % 11 != 0) d.Put(x, y, u(rng), 1);  // inf (empty) stripes elsewhere
  DepthMax dm;
  dm.Build(d);
  int yes = 0, no = 0;
  for (int t = 0; t < 20000; ++t) {
    Projector::Rect r;
    r.x0 = px(rng);
    r.y0 = py(rng);
    r.x1 = std::min(w - 1, r.x0 + int(rng() % 40));
    r.y1 = std::min(h - 1, r.y0 + int(rng() % 40));
    r.depth = t % 3 == 0 ? 9.9f : u(rng);
    bool want = false;
    for (int y = r.y0; y <= r.y1 && !want; ++y)
      for (int x = r.x0; x <= r.x1; ++x)
        if (r.depth <= d.depth[size_t(y) * size_t(w) + size_t(x)]) want = true;
    ASSERT_EQ(dm.RectVisible(r), want)
        << r.x0 << "," << r.y0 << " " << r.x1 << "," << r.y1 << " at " << r.depth;
    (want ? yes : no)++;
  }
  EXPECT_GT(yes, 1000);  // both answers are exercised
  EXPECT_GT(no, 1000);
  Projector::Rect empty;
  EXPECT_FALSE(dm.RectVisible(empty));
}

// Case 6: one wrong pixel in 1024x768.
TEST(Accuracy, OneWrongPixel) {
  image::Image a(1024, 768), b(1024, 768);
  for (int y = 0; y < 768; ++y)
    for (int x = 0; x < 1024; ++x)
      if (x < 512) {
        EncodeId(uint32_t(1 + x + y), a.at(x, y));
        EncodeId(uint32_t(1 + x + y), b.at(x, y));
      }
  EncodeId(77, b.at(700, 300));  // background in a, an ID in b
  auto acc = CompareIdImages(a, b);
  ASSERT_TRUE(acc.ok());
  EXPECT_EQ(acc->wrong, 1u);
  EXPECT_DOUBLE_EQ(acc->all, 1.0 - 1.0 / 786432.0);
  EXPECT_DOUBLE_EQ(acc->foreground, 1.0 - 1.0 / (512.0 * 768 + 1));
  auto self = CompareIdImages(a, a);
  EXPECT_EQ(self->all, 1.0);
  EXPECT_EQ(self->foreground, 1.0);
  EXPECT_FALSE(CompareIdImages(a, image::Image(10, 10)).ok());
}

// Case: the eye outside the root box.
TEST(Plp, EyeOutsideRoot) {
  auto m = Grid(3, 10);
  auto cells = Cells::Build(m.nodes).value();
  Plp plp(cells);
  auto v = MakeView({-5, 3, 12}, {4, 4, 4});
  FrustumCuller cul(v, v.frustum());
  int32_t s = StartCell(cells, cul);
  ASSERT_GE(s, 0);
  double ds = DistanceToBox(v.position, cells.cells()[size_t(s)].box);
  for (size_t c = 0; c < cells.size(); ++c)
    if (cul.Visible(cells.cells()[c].box)) {
      EXPECT_LE(ds, DistanceToBox(v.position, cells.cells()[c].box));
    }
  plp.Run(v, v.frustum(), {0, 1.0, Priority::kSolidity});
  ASSERT_EQ(plp.projected().size(), 1u);
  EXPECT_EQ(plp.projected()[0], s);
  plp.Run(v, v.frustum(), {~0ull, 1.0, Priority::kSolidity});
  auto got = plp.visible();
  std::sort(got.begin(), got.end());
  EXPECT_EQ(got, FrustumCells(cells, cul));
  EXPECT_FALSE(got.empty());
  // Looking away from the model: nothing.
  auto away = MakeView({-5, 3, 12}, {-10, 3, 12});
  plp.Run(away, away.frustum(), {~0ull, 1.0, Priority::kSolidity});
  EXPECT_TRUE(plp.projected().empty());
}

// Case 7: random viewpoints, cPLP ID buffer equals brute force bit for bit.
TEST(Plp, ConservativeEqualsBruteForceOnRandomViews) {
  std::mt19937_64 rng(21);
  std::vector<Vec3d> pts;
  // An occluded indoor-like scene: floor, walls with a door, boxes, scattered clutter.
  for (int i = 0; i < 60000; ++i) {
    std::uniform_real_distribution<double> u(0, 16);
    pts.push_back({u(rng), u(rng), 0.05});
  }
  for (int i = 0; i < 40000; ++i) {
    std::uniform_real_distribution<double> u(0, 16), h(0, 4);
    double y = u(rng), z = h(rng);
    if (y > 7 && y < 9 && z < 2.5) continue;  // door
    pts.push_back({8.0, y, z});
  }
  for (int k = 0; k < 12; ++k) {
    std::uniform_real_distribution<double> u(1, 14);
    double x = u(rng), y = u(rng);
    test::AddRandomPoints(pts, Box3d({x, y, 0}, {x + 1, y + 1, 1.5}), 3000, rng);
  }
  auto m = test::BuildSyntheticModel(Box3d({0, 0, 0}, {16, 16, 16}), pts, 6, 0.05);
  auto cells = Cells::Build(m.nodes).value();
  Plp plp(cells);
  std::uniform_real_distribution<double> ux(0.5, 15.5), uz(0.5, 3.0), ua(0, 2 * std::numbers::pi);
  for (CplpMethod method : {CplpMethod::kQueries, CplpMethod::kIdBuffer}) {
    int saved = 0;
    DepthIdBuffer depth;  // reused across frames, as a renderer does
    std::mt19937_64 vrng(22);
    for (int t = 0; t < 12; ++t) {
      Vec3d eye{ux(vrng), ux(vrng), uz(vrng)};
      if (t % 4 == 3) eye = {-6.0 + t, -4.0, 2.0};  // outside the root
      double a = ua(vrng);
      auto v = MakeView(eye, eye + Vec3d{std::cos(a), std::sin(a), -0.15}, 70);
      if (t % 4 == 3) v = MakeView(eye, {8, 8, 1}, 70);
      Projector proj(v, v.frustum(), 128, 96);
      plp.Run(v, v.frustum(), {2000, 1.0, Priority::kSolidity});
      plp.Conservative(proj, 1, depth, DepthDrawer(m, proj), method);
      FrustumCuller cul(v, v.frustum());
      auto all = FrustumCells(cells, cul);
      auto exact = RenderNodes(m, NodesOfCells(cells, all), proj);
      auto mine = RenderNodes(m, plp.draw_nodes(), proj);
      ASSERT_EQ(mine.id, exact.id) << "view " << t << " method " << int(method);
      saved += int(all.size()) - int(plp.visible().size());
    }
    EXPECT_GT(saved, 0) << int(method);  // cPLP did skip hidden cells somewhere
  }
}

// A Plp object reused across frames (only the cells the last frame touched are reset) gives
// exactly what a fresh one gives for each view, whatever ran before (other views, budgets, cPLP).
TEST(Plp, RunDependsOnlyOnItsView) {
  auto m = Grid(3, 20);
  auto cells = Cells::Build(m.nodes).value();
  struct Frame {
    core::View view;
    uint64_t budget;
    bool cplp;
  };
  const std::vector<Frame> frames = {{MakeView({4, 4, 4}, {8, 7, 6}), 3000, false},
                                     {MakeView({0.5, 0.5, 0.5}, {8, 8, 8}, 90), ~0ull, false},
                                     {MakeView({1, 7, 2}, {1, 0, 2}, 40), 500, true},
                                     {MakeView({-3, -2, 4}, {4, 4, 4}), 2000, false},
                                     {MakeView({4, 4, 4}, {8, 7, 6}), 3000, false},
                                     {MakeView({1, 7, 2}, {1, 0, 2}, 40), 500, true}};
  Plp reused(cells);
  for (size_t k = 0; k < frames.size(); ++k) {
    const Frame& f = frames[k];
    Plp fresh(cells);
    Projector proj(f.view, f.view.frustum(), 96, 72);
    DepthIdBuffer d1, d2;
    for (Plp* p : {&fresh, &reused}) {
      p->Run(f.view, f.view.frustum(), {f.budget, 1.0, Priority::kSolidity});
      if (f.cplp) p->Conservative(proj, 1, p == &fresh ? d1 : d2, DepthDrawer(m, proj));
    }
    EXPECT_EQ(reused.projected(), fresh.projected()) << k;
    EXPECT_EQ(reused.draw_nodes(), fresh.draw_nodes()) << k;
    EXPECT_EQ(reused.front(), fresh.front()) << k;
    EXPECT_EQ(reused.cost(), fresh.cost()) << k;
    for (int32_t c : fresh.projected()) EXPECT_EQ(reused.layer(c), fresh.layer(c)) << k;
    EXPECT_FALSE(fresh.projected().empty()) << k;
  }
}

// DrawSpacing: exact frames take every node's SubtreeSpacing; partial frames keep a node's own
// (coarser) spacing where one of its visible children is not drawn, in whatever order the
// drawn nodes come.
TEST(Lod, DrawSpacingOfPartialFrames) {
  std::mt19937_64 rng(4);
  std::vector<Vec3d> pts;
  test::AddRandomPoints(pts, Box3d({0, 0, 0}, {8, 8, 8}), 20000, rng);
  auto m = test::BuildSyntheticModel(Box3d({0, 0, 0}, {8, 8, 8}), pts, 2, 0.2);
  for (auto& n : m.nodes) n.spacing = n.box.size().x / 20;
  const auto sub = SubtreeSpacing(m.nodes, 1.0);
  // The root, one of its children with all of that child's children, and another child alone.
  const int32_t a = m.nodes[0].children[0], b = m.nodes[0].children[7];
  ASSERT_GE(a, 0);
  ASSERT_GE(b, 0);
  std::vector<DrawnNode> drawn;
  for (int32_t c : m.nodes[size_t(a)].children)
    if (c >= 0) drawn.push_back({c, m.nodes[size_t(c)].point_count});
  drawn.push_back({b, m.nodes[size_t(b)].point_count});
  drawn.push_back({a, m.nodes[size_t(a)].point_count});
  drawn.push_back({0, m.nodes[0].point_count});
  const auto v = MakeView({4, 4, 20}, {4, 4, 0}, 90, 1.0);  // sees the whole cube
  FrustumCuller cul(v, v.frustum());
  const auto exact = DrawSpacing(m.nodes, sub, drawn, false, cul);
  const auto partial = DrawSpacing(m.nodes, sub, drawn, true, cul);
  ASSERT_EQ(exact.size(), drawn.size());
  for (size_t k = 0; k < drawn.size(); ++k) {
    const int32_t n = drawn[k].node;
    EXPECT_EQ(exact[k], sub[size_t(n)]) << n;
    // Own spacing (all points drawn: the node's spacing) for the root (children 1..6 missing)
    // and for b (its children missing); the subtree value for a (all children drawn) and the
    // leaves.
    const double want = (n == 0 || n == b) ? m.nodes[size_t(n)].spacing : sub[size_t(n)];
    EXPECT_EQ(partial[k], want) << n;
  }
  EXPECT_LT(sub[0], m.nodes[0].spacing);  // the two differ where it matters
}

// Surface accuracy over all pixels and the foreground, and the colour PSNR.
TEST(Accuracy, SurfaceAccuraciesAndColorPsnr) {
  std::vector<octree::Node> nodes(2);
  nodes[0].spacing = 0.01;
  nodes[1].spacing = 0.1;
  // Pixels: background in both; the same surface (node 1's spacing: 0.2 tolerance); another
  // surface 0.5 behind; a point where the exact frame shows background.
  const std::vector<uint32_t> ids = {0, 1, 1, 2}, exact_ids = {0, 2, 1, 0};
  const std::vector<float> depth = {0, 3.15f, 3.6f, 2}, exact_depth = {0, 3.0f, 3.0f, 0};
  Accuracy acc = SurfaceAccuracies(ids, depth, exact_ids, exact_depth, nodes);
  EXPECT_EQ(acc.pixels, 4u);
  EXPECT_EQ(acc.foreground_pixels, 3u);
  EXPECT_EQ(acc.wrong, 2u);
  EXPECT_DOUBLE_EQ(acc.all, 0.5);
  EXPECT_DOUBLE_EQ(acc.foreground, 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(SurfaceAccuracy(ids, depth, exact_ids, exact_depth, nodes), 0.5);
  image::Image a(2, 1), b(2, 1);
  EXPECT_EQ(ColorPsnr(a, b), 100.0);  // identical: the cap
  b.rgba[4] = 255;                    // one channel of six off by 255: MSE = 255^2 / 6
  EXPECT_NEAR(ColorPsnr(a, b), 10 * std::log10(6.0), 1e-12);
  b.rgba[3] = 17;  // alpha is ignored
  EXPECT_NEAR(ColorPsnr(a, b), 10 * std::log10(6.0), 1e-12);
  EXPECT_EQ(ColorPsnr(a, image::Image(1, 2)), -1);
}

// A wall sampled at 0.1 m seen from 2 m at 256x192 (7 px between points): its 1-pixel depth
// leaves holes and cPLP adds the cells behind it; with the frame's adaptive splats (the same
// Splat as the frame's) it occludes them, and the frame still equals the exact one.
TEST(Plp, AdaptiveDepthSplatsLetASparseWallOcclude) {
  std::mt19937_64 rng(9);
  std::vector<Vec3d> pts;
  for (int iy = 0; iy < 80; ++iy)
    for (int iz = 0; iz < 80; ++iz) pts.push_back({2.5, 4 + (iy + 0.5) / 10, 4 + (iz + 0.5) / 10});
  for (int y = 3; y < 13; ++y)
    for (int z = 3; z < 13; ++z)
      test::AddRandomPoints(pts, Box3d({8.2, y + 0.2, z + 0.2}, {8.8, y + 0.8, z + 0.8}), 10, rng);
  auto m = test::BuildSyntheticModel(Box3d({0, 0, 0}, {16, 16, 16}), pts, 4, 0.0);
  auto cells = Cells::Build(m.nodes).value();
  auto behind = [&](int32_t c) {
    return cells.cells()[size_t(c)].box.min.x >= 8 && !cells.cells()[size_t(c)].empty();
  };
  auto v = MakeView({0.5, 8, 8}, {10, 8, 8}, 70);
  Projector proj(v, v.frustum(), 256, 192);
  FrustumCuller cul(v, v.frustum());
  auto all = FrustumCells(cells, cul);
  ASSERT_GT(std::count_if(all.begin(), all.end(), behind), 50);
  uint64_t budget = 0;
  for (int32_t c : all)
    if (cells.cells()[size_t(c)].box.min.x < 3)
      budget += m.nodes[size_t(cells.cells()[size_t(c)].node)].point_count;
  Splat splat;
  splat.spacing = 0.1;
  splat.max_size = 16;
  auto draw = [&](const Splat& sp) -> Plp::DrawNodeFn {
    return [&m, &proj, sp](int32_t n, DepthIdBuffer& d) {
      SplatPoints(proj, m.points[size_t(n)], SIZE_MAX, uint32_t(n + 1), d, sp);
    };
  };
  auto render = [&](const std::vector<int32_t>& nodes) {
    DepthIdBuffer buf(proj.width(), proj.height());
    for (int32_t n : nodes) draw(splat)(n, buf);
    return buf;
  };
  const auto exact = render(NodesOfCells(cells, all));
  EXPECT_EQ(std::count(exact.id.begin(), exact.id.end(), 0u), 0);  // a closed wall
  for (CplpMethod method : {CplpMethod::kQueries, CplpMethod::kIdBuffer}) {
    int added_behind[2] = {0, 0};
    for (int adaptive = 0; adaptive < 2; ++adaptive) {
      Plp plp(cells);
      plp.Run(v, v.frustum(), {budget, 1.0, Priority::kSolidity});
      std::set<int32_t> before(plp.projected().begin(), plp.projected().end());
      DepthIdBuffer depth;
      plp.Conservative(proj, 9, depth, draw(adaptive ? splat : Splat{}), method);
      for (int32_t c : plp.projected()) added_behind[adaptive] += !before.count(c) && behind(c);
      EXPECT_EQ(render(plp.draw_nodes()).id, exact.id) << adaptive << " " << int(method);
    }
    EXPECT_GT(added_behind[0], 20) << int(method);  // 1-pixel depth: the holes let them in
    EXPECT_EQ(added_behind[1], 0) << int(method);
  }
}

// cPLP after a PLP that finished the frustum (empty front) draws no depth and runs no pass;
// with a front left it draws the visible set first.
TEST(Plp, ConservativeWithoutFrontDrawsNothing) {
  auto m = Grid(3, 20);
  auto cells = Cells::Build(m.nodes).value();
  Plp plp(cells);
  auto v = MakeView({4, 4, 4}, {8, 7, 6});
  Projector proj(v, v.frustum(), 64, 48);
  int drawn = 0;
  auto count = [&](int32_t, DepthIdBuffer&) { ++drawn; };
  DepthIdBuffer depth;
  plp.Run(v, v.frustum(), {~0ull, 1.0, Priority::kSolidity});
  ASSERT_TRUE(plp.front().empty());
  const auto nodes = plp.draw_nodes();
  CplpStats st = plp.Conservative(proj, 1, depth, count);
  EXPECT_EQ(st.passes, 0);
  EXPECT_EQ(drawn, 0);
  EXPECT_EQ(plp.draw_nodes(), nodes);
  EXPECT_EQ(depth.width, 64);  // cleared to the frame's size all the same
  plp.Run(v, v.frustum(), {200, 1.0, Priority::kSolidity});
  ASSERT_FALSE(plp.front().empty());
  st = plp.Conservative(proj, 1, depth, count);
  EXPECT_GE(st.passes, 1);
  EXPECT_EQ(drawn, int(plp.draw_nodes().size()));
}

}  // namespace
}  // namespace pw::visibility
