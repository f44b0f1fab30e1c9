#include "soi/tree.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "soi/delaunay.h"

namespace pw::soi {
namespace {

TEST(Delaunay, BarycentricWeights) {
  const std::array<double, 2> a{0, 0}, b{2, 0}, c{0, 2};
  auto w = Barycentric(a, b, c, a);
  EXPECT_EQ(w[0], 1.0);
  EXPECT_EQ(w[1], 0.0);
  EXPECT_EQ(w[2], 0.0);
  w = Barycentric(a, b, c, {2.0 / 3.0, 2.0 / 3.0});
  for (double x : w) EXPECT_NEAR(x, 1.0 / 3.0, 1e-15);
  w = Barycentric(a, b, c, {0.7, 0});  // on edge ab
  EXPECT_EQ(w[2], 0.0);
  EXPECT_NEAR(w[1], 0.35, 1e-15);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 3);
  for (int i = 0; i < 1000; ++i) {
    w = Barycentric(a, b, c, {u(rng), u(rng)});
    EXPECT_GE(w[0], 0);
    EXPECT_GE(w[1], 0);
    EXPECT_GE(w[2], 0);
    EXPECT_NEAR(w[0] + w[1] + w[2], 1.0, 1e-12);
  }
}

TEST(Delaunay, LocateInsideOnAndOutsideTheHull) {
  Delaunay dt;
  ASSERT_TRUE(dt.Insert(0, 0, 10));
  ASSERT_TRUE(dt.Insert(2, 0, 11));
  ASSERT_TRUE(dt.Insert(0, 2, 12));
  EXPECT_FALSE(dt.Insert(0, 0, 13));  // duplicate position
  EXPECT_FALSE(dt.Insert(5, 5, 10));  // duplicate id
  EXPECT_EQ(dt.size(), 3u);
  auto l = dt.Locate(0.5, 0.5);
  ASSERT_EQ(l.count, 3);
  EXPECT_FALSE(l.clamped);
  double sum = 0;
  for (int i = 0; i < 3; ++i) {
    sum += l.weight[size_t(i)];
    if (l.id[size_t(i)] == 10) {
      EXPECT_NEAR(l.weight[size_t(i)], 0.5, 1e-15);
    }
  }
  EXPECT_NEAR(sum, 1, 1e-12);
  l = dt.Locate(1, -3);  // below edge 10-11: clamped to (1, 0)
  EXPECT_TRUE(l.clamped);
  ASSERT_EQ(l.count, 2);
  EXPECT_NEAR(l.weight[0], 0.5, 1e-15);
  l = dt.Locate(-1, -1);  // beyond the corner: the corner site alone
  ASSERT_EQ(l.count, 1);
  EXPECT_EQ(l.id[0], 10);
  l = dt.Locate(std::nan(""), 0);
  EXPECT_GE(l.count, 1);
  EXPECT_TRUE(l.clamped);
}

TEST(Delaunay, CollinearSitesLocateOnTheSegment) {
  Delaunay dt;
  for (int i = 0; i < 6; ++i) ASSERT_TRUE(dt.Insert(i * 0.5, 1.0, i));
  EXPECT_EQ(dt.dimension(), 1);
  EXPECT_EQ(dt.Edges().size(), 5u);
  const auto l = dt.Locate(1.1, 4.0);
  ASSERT_EQ(l.count, 2);
  EXPECT_TRUE(l.clamped);
  EXPECT_EQ(std::min(l.id[0], l.id[1]), 2);
  EXPECT_NEAR(l.weight[0] + l.weight[1], 1, 1e-12);
}

std::vector<Point2> Plus() { return {{0, 0}, {1, 0}, {-1, 0}, {0, 1}, {0, -1}}; }

TEST(Tree, PlusShapeGivesNineNodesRootAtAViewpoint) {
  auto t = BuildTree(Plus(), {});
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_EQ(t->nodes.size(), 9u);
  ASSERT_TRUE(CheckTree(*t)) << CheckTree(*t).error().message;
  const int root_view = t->nodes[size_t(t->root)].view;
  EXPECT_GE(root_view, 0);
  EXPECT_LT(root_view, 5);
  // Every edge has length 1 and the centre touches them all: it keeps its viewpoint up the tree.
  EXPECT_EQ(root_view, 0);
  int coded = 0;
  for (const auto& n : t->nodes) coded += n.kind != FrameKind::kReference;
  EXPECT_EQ(coded, 5);  // each image coded once
}

TEST(Tree, DuplicateViewpointsCollapseToOneLeaf) {
  std::vector<Point2> p = Plus();
  p.push_back({0, 0});
  p.push_back({1, 0});
  p.push_back({1 + 1e-12, 0});
  auto t = BuildTree(p, {});
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_EQ(t->distinct.size(), 5u);
  EXPECT_EQ(t->nodes.size(), 9u);
  EXPECT_EQ(t->duplicate_of[5], 0);
  EXPECT_EQ(t->duplicate_of[6], 1);
  EXPECT_EQ(t->duplicate_of[7], 1);
  EXPECT_TRUE(CheckTree(*t));
}

TEST(Tree, CollinearAndCocircularViewpoints) {
  std::vector<Point2> row;
  for (int i = 0; i < 40; ++i) row.push_back({i * 0.04, 2.0 + 1e-15 * (i % 3)});
  auto t = BuildTree(row, {});
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_EQ(t->nodes.size(), 79u);
  EXPECT_TRUE(CheckTree(*t));
  std::vector<Point2> grid;  // every 4 neighbours co-circular
  for (int j = 0; j < 12; ++j)
    for (int i = 0; i < 12; ++i) grid.push_back({i * 0.04, j * 0.04});
  t = BuildTree(grid, {});
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_EQ(t->nodes.size(), 2 * 144u - 1);
  EXPECT_TRUE(CheckTree(*t)) << CheckTree(*t).error().message;
  auto one = BuildTree({{3, 4}}, {});
  ASSERT_TRUE(one);
  EXPECT_EQ(one->nodes.size(), 1u);
  EXPECT_EQ(one->nodes[0].kind, FrameKind::kIntra);
}

TEST(Tree, BadInputIsAnError) {
  EXPECT_FALSE(BuildTree({}, {}));
  EXPECT_FALSE(BuildTree({{0, 0}, {std::nan(""), 1}}, {}));
  TreeOptions o;
  o.priority = Priority::kEnergy;  // without a function
  EXPECT_FALSE(BuildTree(Plus(), o));
}

TEST(Tree, IFramesAtDepthsKLAndPFramesPredictFromThem) {
  std::vector<Point2> grid;
  for (int j = 0; j < 24; ++j)
    for (int i = 0; i < 24; ++i) grid.push_back({i * 0.04 + 0.013 * (j % 2), j * 0.04});
  auto t = BuildTree(grid, {});
  ASSERT_TRUE(t) << t.error().message;
  ASSERT_TRUE(CheckTree(*t)) << CheckTree(*t).error().message;
  int intra = 0, predicted = 0, deep = 0;
  std::set<int> intra_depths;
  for (const auto& n : t->nodes) {
    if (n.kind == FrameKind::kIntra) {
      ++intra;
      intra_depths.insert(n.depth);
    }
    if (n.kind != FrameKind::kPredicted) continue;
    ++predicted;
    const auto& ref = t->nodes[size_t(n.reference)];
    EXPECT_EQ(ref.depth, 5 * ((n.depth - 1) / 5));
    if (n.depth == 7) {
      EXPECT_EQ(ref.depth, 5);
      ++deep;
    }
  }
  EXPECT_GT(deep, 0);
  EXPECT_EQ(intra + predicted, int(grid.size()));
  // At most 1/8 of the coded images are I-frames on a regular grid.
  EXPECT_LE(8 * intra, int(grid.size())) << intra << " I-frames";
  // The root is an I-frame; owners of I-frames sit at or above a depth-kL node of their image.
  EXPECT_EQ(t->nodes[size_t(t->root)].kind, FrameKind::kIntra);
}

TEST(Tree, EnergyPriorityCollapsesTheCheapestPairFirst) {
  // Energy says views 3 and 4 are nearly identical although they are the farthest apart.
  TreeOptions o;
  o.priority = Priority::kEnergy;
  o.energy = [](int a, int b) {
    return (std::min(a, b) == 3 && std::max(a, b) == 4) ? 0.0 : 1.0 + a + b;
  };
  std::vector<Point2> p{{0, 0}, {1, 0}, {2, 0.1}, {3, 1}, {3.2, 1.1}};
  auto t = BuildTree(p, o);
  ASSERT_TRUE(t) << t.error().message;
  const auto& first = t->nodes[5];  // the first parent made
  EXPECT_EQ(std::min(t->nodes[size_t(first.child[0])].view, t->nodes[size_t(first.child[1])].view),
            3);
  EXPECT_TRUE(CheckTree(*t));
}

}  // namespace
}  // namespace pw::soi
