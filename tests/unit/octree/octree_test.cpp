// Model format, builder, update and verifier: the hard cases of docs/algorithms.md section 5.
#include <fcntl.h>
#include <malloc.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <numeric>

#include <gtest/gtest.h>

#include "core/crc32c.h"
#include "octree/builder.h"
#include "octree/format.h"
#include "octree/input.h"
#include "octree/model.h"
#include "octree/store.h"
#include "octree/verify.h"
#include "test_util.h"

namespace pw::octree {
namespace {

using test::Contents;
using test::RandomPoints;
using test::SmallOptions;
using test::TempDir;

std::string Problems(const VerifyReport& r) {
  std::string s;
  for (const auto& p : r.problems) s += p + "\n";
  return s;
}

void ExpectVerifies(const std::string& dir) {
  VerifyReport r = VerifyModel(dir);
  EXPECT_TRUE(r.ok()) << Problems(r);
}

TEST(Crc32c, KnownVectorsAndContinuation) {
  EXPECT_EQ(core::Crc32c("123456789", 9), 0xE3069283u);
  EXPECT_EQ(core::Crc32c("", 0), 0u);
  std::string s(1000, 'x');
  for (size_t i = 0; i < s.size(); ++i) s[i] = char(i * 7);
  EXPECT_EQ(core::Crc32c(s.data() + 300, 700, core::Crc32c(s.data(), 300)),
            core::Crc32c(s.data(), s.size()));
}

TEST(OctGen, OneSplitAtCapacityPlusOne) {
  TempDir t;
  auto pts = RandomPoints(501, 0, 10, 1);
  auto r = BuildModel({ChunkInput("a", pts)}, t / "m", SmallOptions(500));
  ASSERT_TRUE(r.ok()) << r.error().message;
  auto m = Model::Open(t / "m");
  ASSERT_TRUE(m.ok()) << m.error().message;
  const auto& nodes = m->nodes();
  ASSERT_EQ(nodes.size(), 2u);  // the root split once; the one remaining point makes one leaf
  EXPECT_FALSE(nodes[0].is_leaf());
  EXPECT_EQ(nodes[0].point_count, 500u);
  EXPECT_EQ(nodes[0].subtree_points, 501u);
  EXPECT_TRUE(nodes[1].is_leaf());
  EXPECT_EQ(nodes[1].point_count, 1u);
  EXPECT_EQ(nodes[1].key.level, 1);
  EXPECT_EQ(m->metadata().total_points, 501u);
  EXPECT_EQ(Contents(*m), Contents(pts));
  ExpectVerifies(t / "m");

  auto r500 =
      BuildModel({ChunkInput("a", RandomPoints(500, 0, 10, 1))}, t / "m500", SmallOptions(500));
  ASSERT_TRUE(r500.ok());
  auto m500 = Model::Open(t / "m500");
  ASSERT_TRUE(m500.ok());
  EXPECT_EQ(m500->nodes().size(), 1u);  // exactly at capacity: no split
}

io::PointChunk Identical(size_t n, core::Vec3d p) {
  io::PointChunk c;
  for (size_t i = 0; i < n; ++i) c.position.push_back(p);
  return c;
}

TEST(OctGen, SixHundredIdenticalPointsTerminateWithAllKept) {
  TempDir t;
  // Derived grid: the bounds have no extent, so the root is one step wide (the depth cap).
  auto r =
      BuildModel({ChunkInput("same", Identical(600, {1.5, 2.5, 3.5}))}, t / "a", SmallOptions(500));
  ASSERT_TRUE(r.ok()) << r.error().message;
  auto a = Model::Open(t / "a");
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->metadata().total_points, 600u);
  EXPECT_EQ(a->nodes().size(), 1u);
  EXPECT_EQ(a->nodes()[0].point_count, 600u);  // an overfull leaf at the depth cap
  ExpectVerifies(t / "a");

  // On a 2^10-step grid: the root keeps 500, one child the other 100.
  BuildOptions o = SmallOptions(500);
  o.grid = GridSpec{{0, 0, 0}, {0, 0, 0}, 10};
  o.resolution = 1.0 / 1024;
  auto r2 = BuildModel({ChunkInput("same", Identical(600, {0.3, 0.3, 0.3}))}, t / "b", o);
  ASSERT_TRUE(r2.ok()) << r2.error().message;
  auto b = Model::Open(t / "b");
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->metadata().total_points, 600u);
  ASSERT_EQ(b->nodes().size(), 2u);
  ExpectVerifies(t / "b");

  // Many identical points: a chain down to the one-step cell, which keeps the rest.
  o.grid = GridSpec{{0, 0, 0}, {0, 0, 0}, 4};
  o.resolution = 1.0 / 16;
  auto r3 = BuildModel({ChunkInput("same", Identical(10000, {0.3, 0.3, 0.3}))}, t / "c", o);
  ASSERT_TRUE(r3.ok()) << r3.error().message;
  auto c = Model::Open(t / "c");
  ASSERT_TRUE(c.ok());
  ASSERT_EQ(c->nodes().size(), 5u);  // levels 0..4
  EXPECT_EQ(c->nodes().back().key.level, 4);
  EXPECT_EQ(c->nodes().back().point_count, 10000u - 4 * 500);
  EXPECT_EQ(c->metadata().total_points, 10000u);
  ExpectVerifies(t / "c");
}

TEST(Grid, SplitPlaneGoesUpAndRootMaxCornerIsInside) {
  Grid g;
  g.origin = {0, 0, 0};
  g.resolution = 1.0 / 1024;
  g.cube_min = {0, 0, 0};
  g.log2 = 10;
  IVec3 centre = g.Quantize({0.5, 0.5, 0.5});
  EXPECT_EQ(g.Octant(NodeKey{}, centre), 7);
  EXPECT_EQ(g.KeyOf(centre, 1), (NodeKey{1, 1, 1, 1}));
  IVec3 corner = g.Quantize({1.0, 1.0, 1.0});
  EXPECT_TRUE(g.Contains(NodeKey{}, corner));
  EXPECT_EQ(g.KeyOf(corner, 10), (NodeKey{10, 1023, 1023, 1023}));
  EXPECT_EQ(g.Octant(NodeKey{}, corner), 7);
  EXPECT_FALSE(g.Contains(NodeKey{}, g.Quantize({1.0 + 1.0 / 1024, 0.5, 0.5})));
  IVec3 just_below = g.Quantize({0.5 - 1.0 / 1024, 0.5, 0.5});
  EXPECT_EQ(g.Octant(NodeKey{}, just_below), 6);

  // The same rule in a build: capacity 1 forces every point to its own node.
  TempDir t;
  io::PointChunk c;
  c.position = {{0.5, 0.5, 0.5}, {1.0, 1.0, 1.0}, {0.25, 0.25, 0.25}, {0.5, 0.25, 0.75}};
  BuildOptions o = SmallOptions(1);
  o.grid = GridSpec{{0, 0, 0}, {0, 0, 0}, 10};
  o.resolution = 1.0 / 1024;
  auto r = BuildModel({ChunkInput("planes", c)}, t / "m", o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  auto m = Model::Open(t / "m");
  ASSERT_TRUE(m.ok());
  int found = 0;
  for (size_t i = 0; i < m->nodes().size(); ++i) {
    auto pts = m->ReadNodeExact(i);
    ASSERT_TRUE(pts.ok());
    const Node& n = m->nodes()[i];
    for (const auto& p : pts->position) {
      if (n.key.level == 0) continue;  // the root holds one of them, chosen at random
      uint32_t top = n.key.x >> (n.key.level - 1);
      if (p == core::Vec3d{0.5, 0.5, 0.5} || p == core::Vec3d{1.0, 1.0, 1.0}) {
        EXPECT_EQ(top, 1u);  // upper child in x (and by symmetry y, z)
        EXPECT_EQ(n.key.y >> (n.key.level - 1), 1u);
        EXPECT_EQ(n.key.z >> (n.key.level - 1), 1u);
        ++found;
      }
      if (p == core::Vec3d{0.5, 0.25, 0.75}) {
        EXPECT_EQ(top, 1u);
        EXPECT_EQ(n.key.y >> (n.key.level - 1), 0u);
        EXPECT_EQ(n.key.z >> (n.key.level - 1), 1u);
      }
    }
  }
  EXPECT_GE(found, 1);
  EXPECT_EQ(m->metadata().total_points, 4u);
  ExpectVerifies(t / "m");
}

TEST(OctGen, UtmCoordinatesRoundTripWithinHalfResolution) {
  TempDir t;
  io::PointChunk c;
  c.attributes = io::kColor;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> d(-60, 60);
  c.position.push_back({500000.123456, 5000000.654321, 10.5});
  c.color.push_back({1, 2, 3});
  for (int i = 0; i < 5000; ++i) {
    c.position.push_back({500000.123456 + d(rng), 5000000.654321 + d(rng), 10.5 + d(rng) / 10});
    c.color.push_back({uint16_t(i), uint16_t(i * 3), uint16_t(65535 - i)});
  }
  auto r = BuildModel({ChunkInput("utm", c)}, t / "m", SmallOptions(1000));
  ASSERT_TRUE(r.ok()) << r.error().message;
  auto m = Model::Open(t / "m");
  ASSERT_TRUE(m.ok());
  double res = m->metadata().resolution;
  EXPECT_DOUBLE_EQ(res, 1e-4);
  // Exact reads: every input point is found within resolution/2 (matched by colour).
  std::map<std::array<uint16_t, 3>, core::Vec3d> want;
  for (size_t i = 0; i < c.size(); ++i)
    want[{c.color[i].r, c.color[i].g, c.color[i].b}] = c.position[i];
  size_t seen = 0;
  double worst = 0, worst_float = 0;
  for (size_t i = 0; i < m->nodes().size(); ++i) {
    auto e = m->ReadNodeExact(i);
    auto f = m->ReadNode(i);
    ASSERT_TRUE(e.ok() && f.ok());
    ASSERT_EQ(e->size(), f->size());
    for (size_t k = 0; k < e->size(); ++k) {
      auto it = want.find({e->color[k].r, e->color[k].g, e->color[k].b});
      ASSERT_NE(it, want.end());
      for (int a = 0; a < 3; ++a) {
        worst = std::max(worst, std::abs(e->position[k][a] - it->second[a]));
        double fl = a == 0 ? f->local[k].x : a == 1 ? f->local[k].y : f->local[k].z;
        worst_float = std::max(worst_float, std::abs(f->origin[a] + fl - it->second[a]));
      }
      ++seen;
    }
  }
  EXPECT_EQ(seen, c.size());
  EXPECT_LE(worst, res / 2 + 1e-9);
  // Node-local float32 (nodes here are at most 128 m wide): within 1e-5 m of the exact value.
  EXPECT_LE(worst_float, res / 2 + 1e-5);
}

TEST(OctGen, ShuffledPrefixIsAUniformSample) {
  TempDir t;
  // Input sorted along x: an unshuffled node's first half would have a far smaller mean.
  auto pts = RandomPoints(40000, 0, 100, 9);
  std::vector<size_t> order(pts.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return pts.position[a].x < pts.position[b].x; });
  io::PointChunk sorted;
  sorted.attributes = pts.attributes;
  for (size_t i : order) sorted.append_from(pts, i);
  auto r = BuildModel({ChunkInput("sorted", sorted)}, t / "m", SmallOptions(8000));
  ASSERT_TRUE(r.ok()) << r.error().message;
  auto m = Model::Open(t / "m");
  ASSERT_TRUE(m.ok());
  int tested = 0;
  for (size_t i = 0; i < m->nodes().size(); ++i) {
    auto e = m->ReadNodeExact(i);
    ASSERT_TRUE(e.ok());
    size_t n = e->size();
    if (n < 2000) continue;
    for (int a = 0; a < 3; ++a) {
      double mean = 0, mean_half = 0, var = 0;
      for (size_t k = 0; k < n; ++k) mean += e->position[k][a];
      mean /= double(n);
      for (size_t k = 0; k < n; ++k) var += (e->position[k][a] - mean) * (e->position[k][a] - mean);
      double sigma = std::sqrt(var / double(n));
      for (size_t k = 0; k < n / 2; ++k) mean_half += e->position[k][a];
      mean_half /= double(n / 2);
      EXPECT_LE(std::abs(mean_half - mean), 3 * sigma / std::sqrt(double(n) / 2))
          << "node " << ToString(m->nodes()[i].key) << " axis " << a;
    }
    // The prefix read returns exactly those first points.
    auto prefix = m->ReadNode(i, 10);
    ASSERT_TRUE(prefix.ok());
    ASSERT_EQ(prefix->size(), 10u);
    EXPECT_NEAR(prefix->origin.x + prefix->local[3].x, e->position[3].x, 1e-4);
    ++tested;
  }
  EXPECT_GE(tested, 2);
}

TEST(Format, HierarchyRoundTrip) {
  TempDir t;
  auto r = BuildModel({ChunkInput("a", RandomPoints(20000, 0, 50, 2))}, t / "m", SmallOptions(300));
  ASSERT_TRUE(r.ok()) << r.error().message;
  auto m = Model::Open(t / "m");
  ASSERT_TRUE(m.ok());
  const auto& nodes = m->nodes();
  ASSERT_GT(nodes.size(), 20u);
  auto bytes = EncodeHierarchy(nodes, 7);
  uint64_t blocks = 0;
  for (const Node& n : nodes) blocks += n.block_crc.size();
  EXPECT_EQ(bytes.size(), HierarchyBytes(nodes.size(), blocks));
  uint64_t gen = 0;
  auto back = ParseHierarchy(bytes.data(), bytes.size(), "x", &gen);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(gen, 7u);
  auto problems = LinkHierarchy(*back, Grid::Of(m->metadata()));
  EXPECT_TRUE(problems.empty());
  ASSERT_EQ(back->size(), nodes.size());
  for (size_t i = 0; i < nodes.size(); ++i) {
    const Node &a = nodes[i], &b = (*back)[i];
    EXPECT_EQ(a.key, b.key);
    EXPECT_EQ(a.box, b.box);
    EXPECT_EQ(a.tight, b.tight);
    EXPECT_EQ(a.parent, b.parent);
    EXPECT_EQ(a.children, b.children);
    EXPECT_EQ(a.child_mask, b.child_mask);
    EXPECT_EQ(a.point_count, b.point_count);
    EXPECT_EQ(a.subtree_points, b.subtree_points);
    EXPECT_EQ(a.spacing, b.spacing);
    EXPECT_EQ(a.file, b.file);
    EXPECT_EQ(a.offset, b.offset);
    EXPECT_EQ(a.bytes, b.bytes);
    EXPECT_EQ(a.checksum, b.checksum);
    EXPECT_EQ(a.block_crc, b.block_crc);
  }
  // The file on disk is exactly header + records + block checksums.
  EXPECT_EQ(std::filesystem::file_size(t / ("m/" + m->metadata().hierarchy_file)),
            HierarchyBytes(nodes.size(), blocks));
  // Metadata round trip.
  auto meta = ParseMetadata(EncodeMetadata(m->metadata()), "meta");
  ASSERT_TRUE(meta.ok()) << meta.error().message;
  EXPECT_EQ(EncodeMetadata(*meta), EncodeMetadata(m->metadata()));
  EXPECT_EQ(meta->origin, m->metadata().origin);
  EXPECT_EQ(meta->bounds, m->metadata().bounds);
  EXPECT_EQ(meta->packs, m->metadata().packs);
}

TEST(OctAdd, SameMultisetAsBuildingEverything) {
  TempDir t;
  auto a = RandomPoints(6000, 0, 10, 3);
  auto b = RandomPoints(4000, 5, 30, 4);  // partly outside A's bounds: the root grows
  auto o = SmallOptions(200);
  ASSERT_TRUE(BuildModel({ChunkInput("a", a), ChunkInput("b", b)}, t / "ab", o).ok());
  ASSERT_TRUE(BuildModel({ChunkInput("a", a)}, t / "inc", o).ok());
  auto add = AddToModel(t / "inc", {ChunkInput("b", b)}, o);
  ASSERT_TRUE(add.ok()) << add.error().message;
  EXPECT_GE(add->growth_steps, 1);
  auto all = Model::Open(t / "ab");
  auto inc = Model::Open(t / "inc");
  ASSERT_TRUE(all.ok() && inc.ok());
  EXPECT_EQ(inc->metadata().total_points, 10000u);
  EXPECT_EQ(inc->metadata().scans.size(), 2u);
  EXPECT_EQ(Contents(*inc), Contents(*all));
  EXPECT_EQ(Contents(*inc), Contents(test::Concat(a, b)));
  for (const auto& n : inc->nodes())
    if (n.key.level < inc->metadata().cube_log2) {
      EXPECT_LE(n.point_count, 200u) << ToString(n.key);
    }
  ExpectVerifies(t / "inc");
  ExpectVerifies(t / "ab");

  // A second add, inside the bounds, and a compaction.
  auto c = RandomPoints(3000, 1, 9, 5);
  auto add2 = AddToModel(t / "inc", {ChunkInput("c", c)}, o);
  ASSERT_TRUE(add2.ok()) << add2.error().message;
  EXPECT_EQ(add2->growth_steps, 0);
  BuildOptions oc = o;
  oc.compact = true;
  auto add3 = AddToModel(t / "inc", {ChunkInput("none", io::PointChunk{})}, oc);
  ASSERT_TRUE(add3.ok()) << add3.error().message;
  EXPECT_TRUE(add3->compacted);
  auto inc2 = Model::Open(t / "inc");
  ASSERT_TRUE(inc2.ok());
  EXPECT_EQ(inc2->metadata().packs.size(), 1u);
  EXPECT_EQ(inc2->metadata().garbage_bytes, 0u);
  EXPECT_EQ(inc2->metadata().generation, 4u);
  auto want = Contents(test::Concat(test::Concat(a, b), c));
  EXPECT_EQ(Contents(*inc2), want);
  ExpectVerifies(t / "inc");
  // Leftovers of old generations are gone.
  EXPECT_TRUE(ListLeftovers(t / "inc", inc2->metadata()).empty());
}

// World box of a node as a comparable key (keys change when the root grows).
std::array<double, 4> BoxKey(const Node& n) {
  return {n.box.min.x, n.box.min.y, n.box.min.z, n.box.size().x};
}

// An adjacent tile of 10% of the points grows the root once: the new root is a fair sample of
// the union (10% of its points from the tile), not the tile's first points.
TEST(OctAdd, GrownRootHoldsTheNewScansShare) {
  TempDir t;
  auto a = RandomPoints(90000, 0, 20, 31);
  auto tile = RandomPoints(10000, 0, 20, 32, {28, 0, 0});
  auto o = SmallOptions(1000);
  ASSERT_TRUE(BuildModel({ChunkInput("a", a)}, t / "m", o).ok());
  auto r = AddToModel(t / "m", {ChunkInput("tile", tile)}, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->growth_steps, 1);
  ExpectVerifies(t / "m");
  auto m = test::OpenOrDie(t / "m");
  EXPECT_EQ(Contents(m), Contents(test::Concat(a, tile)));
  auto shares = test::ScanShares(m, 1);
  EXPECT_EQ(shares[0].own_total, 1000u);
  EXPECT_NEAR(shares[0].OwnFraction(), 0.10, 0.03);
  EXPECT_EQ(shares[0].sub, 10000u);
}

// A far scan grows the root several times: every grown node's share of the far scan is that of
// its subtree (+- 3 points), and every level above the old root holds what a full build would.
TEST(OctAdd, GrownLevelsAreAFairSampleOfTheirSubtrees) {
  TempDir t;
  auto a = RandomPoints(45000, 0, 10, 33);
  auto far = RandomPoints(5000, 0, 10, 34, {100, -50, 40});
  auto o = SmallOptions(500);
  ASSERT_TRUE(BuildModel({ChunkInput("a", a)}, t / "m", o).ok());
  auto r = AddToModel(t / "m", {ChunkInput("far", far)}, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_GE(r->growth_steps, 3);
  ExpectVerifies(t / "m");
  auto m = test::OpenOrDie(t / "m");
  EXPECT_EQ(Contents(m), Contents(test::Concat(a, far)));
  auto shares = test::ScanShares(m, 1);
  size_t grown = 0;
  for (size_t i = 0; i < m.nodes().size(); ++i) {
    if (m.nodes()[i].key.level >= r->growth_steps) continue;
    ++grown;
    const auto& s = shares[i];
    EXPECT_EQ(s.own_total, std::min<uint64_t>(500, s.sub_total)) << ToString(m.nodes()[i].key);
    EXPECT_NEAR(s.OwnFraction(), s.SubFraction(), 0.03) << ToString(m.nodes()[i].key);
  }
  EXPECT_GE(grown, size_t(r->growth_steps));
  EXPECT_NEAR(shares[0].OwnFraction(), 0.10, 0.03);
}

TEST(OctAdd, GrowthLeavesUntouchedNodesByteIdentical) {
  TempDir t;
  auto a = RandomPoints(20000, 0, 10, 6);
  auto o = SmallOptions(300);
  ASSERT_TRUE(BuildModel({ChunkInput("a", a)}, t / "m", o).ok());
  std::map<std::array<double, 4>, std::vector<uint8_t>> before;
  size_t old_nodes = 0;
  {
    auto m = Model::Open(t / "m");
    ASSERT_TRUE(m.ok());
    old_nodes = m->nodes().size();
    for (size_t i = 0; i < m->nodes().size(); ++i)
      before[BoxKey(m->nodes()[i])] = *m->ReadNodeRaw(i);
  }
  // Far outside: the root doubles several times; no old node receives a point. The grown
  // levels draw their share of old points from the top of the old tree (at most two levels
  // below the old root change); every deeper node keeps its bytes.
  auto far = RandomPoints(3000, 0, 10, 7, {100, -50, 40});
  auto r = AddToModel(t / "m", {ChunkInput("far", far)}, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_GE(r->growth_steps, 3);
  auto m = Model::Open(t / "m");
  ASSERT_TRUE(m.ok());
  size_t matched = 0, deep = 0;
  for (size_t i = 0; i < m->nodes().size(); ++i) {
    auto it = before.find(BoxKey(m->nodes()[i]));
    if (it == before.end()) continue;
    ++matched;
    if (m->nodes()[i].key.level <= r->growth_steps + 2) continue;
    EXPECT_EQ(*m->ReadNodeRaw(i), it->second) << ToString(m->nodes()[i].key);
    ++deep;
  }
  EXPECT_EQ(matched, old_nodes);
  EXPECT_GT(deep, old_nodes / 2);
  ExpectVerifies(t / "m");

  // Inside the bounds, in one small corner: nodes whose box misses that corner keep their bytes.
  auto corner = RandomPoints(2000, 0.1, 1.1, 8);
  core::Box3d cb;
  for (const auto& p : corner.position) cb.extend(p);
  std::map<std::array<double, 4>, std::pair<std::vector<uint8_t>, core::Box3d>> mid;
  for (size_t i = 0; i < m->nodes().size(); ++i)
    mid[BoxKey(m->nodes()[i])] = {*m->ReadNodeRaw(i), m->nodes()[i].box};
  auto r2 = AddToModel(t / "m", {ChunkInput("corner", corner)}, o);
  ASSERT_TRUE(r2.ok()) << r2.error().message;
  auto m2 = Model::Open(t / "m");
  ASSERT_TRUE(m2.ok());
  size_t untouched = 0;
  for (size_t i = 0; i < m2->nodes().size(); ++i) {
    auto it = mid.find(BoxKey(m2->nodes()[i]));
    if (it == mid.end() || it->second.second.intersects(cb)) continue;
    EXPECT_EQ(*m2->ReadNodeRaw(i), it->second.first) << ToString(m2->nodes()[i].key);
    ++untouched;
  }
  EXPECT_GT(untouched, old_nodes / 2);
  EXPECT_LT(r2->nodes_written, m2->nodes().size() / 4);
  ExpectVerifies(t / "m");
}

// Flips one byte of a file in place.
void FlipByte(const std::string& path, uint64_t offset) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekg(static_cast<std::streamoff>(offset));
  char c;
  f.read(&c, 1);
  c = static_cast<char>(c ^ 0x20);
  f.seekp(static_cast<std::streamoff>(offset));
  f.write(&c, 1);
}

bool Mentions(const VerifyReport& r, const std::string& what) {
  for (const auto& p : r.problems)
    if (p.find(what) != std::string::npos) return true;
  return false;
}

TEST(OctVerify, DetectsCorruption) {
  TempDir t;
  ASSERT_TRUE(
      BuildModel({ChunkInput("a", RandomPoints(5000, 0, 10, 10))}, t / "m", SmallOptions(500))
          .ok());
  ExpectVerifies(t / "m");
  auto copy = [&](const std::string& name) {
    std::filesystem::copy(t / "m", t / name, std::filesystem::copy_options::recursive);
    return t / name;
  };
  Metadata meta;
  std::vector<Node> nodes;
  {
    auto m = Model::Open(t / "m");
    ASSERT_TRUE(m.ok());
    meta = m->metadata();
    nodes = m->nodes();
  }
  // 1. A flipped byte in node data.
  std::string d1 = copy("flip");
  FlipByte(d1 + "/" + PackName(nodes[3].file), nodes[3].offset + 5);
  auto r1 = VerifyModel(d1);
  EXPECT_FALSE(r1.ok());
  EXPECT_TRUE(Mentions(
      r1, PackName(nodes[3].file) + ": node " + ToString(nodes[3].key) + ": block 0 (records 0.."))
      << Problems(r1);
  EXPECT_TRUE(Mentions(r1, "checksum mismatch")) << Problems(r1);
  auto m1 = Model::Open(d1);
  ASSERT_TRUE(m1.ok());  // opening reads only the hierarchy
  auto bad = m1->ReadNodeExact(3);
  EXPECT_FALSE(bad.ok());
  // 2. A wrong count in the metadata.
  std::string d2 = copy("count");
  {
    Metadata m2 = meta;
    m2.total_points += 1;
    std::string text = EncodeMetadata(m2);
    ASSERT_TRUE(WriteFileDurable(d2 + "/model.json", text.data(), text.size()).ok());
  }
  auto r2 = VerifyModel(d2);
  EXPECT_FALSE(r2.ok());
  EXPECT_TRUE(Mentions(r2, "says " + std::to_string(meta.total_points + 1))) << Problems(r2);
  EXPECT_FALSE(Model::Open(d2).ok());
  // 3. A wrong count inside the hierarchy (checksums recomputed so that only the count is off).
  std::string d3 = copy("nodecount");
  {
    std::vector<Node> n3 = nodes;
    n3[2].point_count += 1;
    auto bytes = EncodeHierarchy(n3, meta.generation);
    Metadata m3 = meta;
    m3.hierarchy_crc = core::Crc32c(bytes.data(), bytes.size());
    ASSERT_TRUE(WriteFileDurable(d3 + "/" + meta.hierarchy_file, bytes.data(), bytes.size()).ok());
    std::string text = EncodeMetadata(m3);
    ASSERT_TRUE(WriteFileDurable(d3 + "/model.json", text.data(), text.size()).ok());
  }
  auto r3 = VerifyModel(d3);
  EXPECT_FALSE(r3.ok());
  EXPECT_TRUE(Mentions(r3, "node " + ToString(nodes[2].key) + ": claims")) << Problems(r3);
  // 4. A truncated hierarchy.
  std::string d4 = copy("trunc");
  std::filesystem::resize_file(d4 + "/" + meta.hierarchy_file, meta.hierarchy_bytes - 100);
  auto r4 = VerifyModel(d4);
  EXPECT_FALSE(r4.ok());
  EXPECT_TRUE(Mentions(r4, "bytes")) << Problems(r4);
  EXPECT_FALSE(Model::Open(d4).ok());
  // 5. A point moved out of its node's box (records rewritten with a valid checksum).
  std::string d5 = copy("move");
  {
    size_t leaf = 0;
    for (size_t i = 0; i < nodes.size(); ++i)
      if (nodes[i].key.level >= 2 && nodes[i].point_count > 0) leaf = i;
    ASSERT_GT(leaf, 0u);
    auto m5 = Model::Open(d5);
    ASSERT_TRUE(m5.ok());
    auto raw = *m5->ReadNodeRaw(leaf);
    int32_t x;
    std::memcpy(&x, raw.data(), 4);
    x += int32_t(Grid::Of(meta).Side(nodes[leaf].key.level));
    std::memcpy(raw.data(), &x, 4);
    std::vector<Node> n5 = nodes;
    n5[leaf].checksum = core::Crc32c(raw.data(), raw.size());
    n5[leaf].block_crc = BlockChecksums::Of(raw.data(), n5[leaf].point_count, meta.record_bytes);
    int fd = ::open((d5 + "/" + PackName(nodes[leaf].file)).c_str(), O_WRONLY);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(::pwrite(fd, raw.data(), raw.size(), off_t(nodes[leaf].offset)), ssize_t(raw.size()));
    ::close(fd);
    auto bytes = EncodeHierarchy(n5, meta.generation);
    Metadata mm = meta;
    mm.hierarchy_crc = core::Crc32c(bytes.data(), bytes.size());
    ASSERT_TRUE(WriteFileDurable(d5 + "/" + meta.hierarchy_file, bytes.data(), bytes.size()).ok());
    std::string text = EncodeMetadata(mm);
    ASSERT_TRUE(WriteFileDurable(d5 + "/model.json", text.data(), text.size()).ok());
    auto r5 = VerifyModel(d5);
    EXPECT_FALSE(r5.ok());
    EXPECT_TRUE(Mentions(r5, "outside the node's box")) << Problems(r5);
  }
  // 6. Wrong magic and unknown version.
  std::string d6 = copy("magic");
  FlipByte(d6 + "/" + meta.hierarchy_file, 0);
  EXPECT_TRUE(Mentions(VerifyModel(d6), "magic") || Mentions(VerifyModel(d6), "checksum"));
  auto v4 =
      ParseMetadata(std::string(EncodeMetadata(meta))
                        .replace(EncodeMetadata(meta).find("\"version\": 3"), 12, "\"version\": 4"),
                    "m.json");
  ASSERT_FALSE(v4.ok());
  EXPECT_NE(v4.error().message.find("unsupported model version 4"), std::string::npos);
}

TEST(OctGen, RejectsNonFiniteInputWithFileAndIndex) {
  TempDir t;
  auto pts = RandomPoints(100, 0, 1, 11);
  pts.position[37].y = std::nan("");
  auto r = BuildModel({ChunkInput("cloud.ply", pts)}, t / "m", SmallOptions(10));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("cloud.ply: point 37"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("not finite"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(t / "m"));
  // oct-add rejects it too and leaves the model as it was.
  ASSERT_TRUE(
      BuildModel({ChunkInput("a", RandomPoints(100, 0, 1, 12))}, t / "ok", SmallOptions(10)).ok());
  auto add = AddToModel(t / "ok", {ChunkInput("bad", pts)}, SmallOptions(10));
  ASSERT_FALSE(add.ok());
  EXPECT_NE(add.error().message.find("bad: point 37"), std::string::npos);
  auto m = Model::Open(t / "ok");
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->metadata().total_points, 100u);
  EXPECT_EQ(m->metadata().generation, 1u);
}

TEST(OctGen, OutOfCoreBuildWithTinyMemoryMatchesInMemoryBuild) {
  TempDir t;
  auto pts = RandomPoints(60000, 0, 200, 13);
  // Concentrated cluster too: forces a chunk larger than the budget to be split again.
  auto cluster = RandomPoints(30000, 10, 11, 14);
  auto all = test::Concat(pts, cluster);
  BuildOptions small = SmallOptions(500);
  small.memory = 1500ull << 10;
  auto r = BuildModel({ChunkInput("a", all)}, t / "ooc", small);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_GT(r->spill_chunks, 1u);
  EXPECT_GE(r->respilled, 1u);
  auto big = SmallOptions(500);
  ASSERT_TRUE(BuildModel({ChunkInput("a", all)}, t / "mem", big).ok());
  auto a = Model::Open(t / "ooc");
  auto b = Model::Open(t / "mem");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(Contents(*a), Contents(*b));
  EXPECT_EQ(Contents(*a), Contents(all));
  ExpectVerifies(t / "ooc");
}

TEST(ModelReader, ExportsEveryPointWithItsScan) {
  TempDir t;
  auto a = RandomPoints(3000, 0, 5, 15);
  auto b = RandomPoints(2000, 0, 5, 16);
  ASSERT_TRUE(
      BuildModel({ChunkInput("a", a), ChunkInput("b", b)}, t / "m", SmallOptions(100)).ok());
  auto reader = OpenModelReader(t / "m");
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ((*reader)->info().format, "model");
  EXPECT_EQ((*reader)->info().declared_points, 5000u);
  io::PointChunk all, c;
  all.attributes = (*reader)->info().attributes;
  size_t from_b = 0;
  for (;;) {
    auto got = (*reader)->Read(c, 777);
    ASSERT_TRUE(got.ok());
    if (*got == 0) break;
    for (size_t i = 0; i < c.size(); ++i) {
      all.append_from(c, i);
      from_b += c.scan[i] == 1;
    }
  }
  EXPECT_EQ(from_b, 2000u);
  EXPECT_EQ(Contents(all), Contents(test::Concat(a, b)));
  // A model as the input of another model.
  ASSERT_TRUE(BuildModel({FileInput(t / "m")}, t / "m2", SmallOptions(300)).ok());
  auto m2 = Model::Open(t / "m2");
  ASSERT_TRUE(m2.ok());
  EXPECT_EQ(Contents(*m2), Contents(all));
  EXPECT_EQ(m2->metadata().scans.size(), 2u);
}

TEST(OctAdd, RefusesAConcurrentWriter) {
  TempDir t;
  ASSERT_TRUE(
      BuildModel({ChunkInput("a", RandomPoints(100, 0, 1, 17))}, t / "m", SmallOptions(10)).ok());
  auto lock = ModelLock::Acquire(t / "m");
  ASSERT_TRUE(lock.ok());
  // flock locks are per open file description: a second open in this process conflicts too.
  auto r = AddToModel(t / "m", {ChunkInput("b", RandomPoints(10, 0, 1, 18))}, SmallOptions(10));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("another process"), std::string::npos);
}

// Same input, seed and options: the same nodes with the same records in the same order
// (checksums), however the worker threads interleave; in memory, whatever the thread count.
TEST(OctGen, SameInputAndSeedGiveTheSameModel) {
  TempDir t;
  auto all = test::Concat(RandomPoints(60000, 0, 200, 21), RandomPoints(30000, 10, 11, 22));
  auto build = [&](const std::string& name, int threads, uint64_t memory) {
    BuildOptions o = SmallOptions(500);
    o.threads = threads;
    o.memory = memory;
    auto r = BuildModel({ChunkInput("a", all)}, t / name, o);
    EXPECT_TRUE(r.ok()) << r.error().message;
    return r.ok() ? *r : BuildSummary{};
  };
  build("one", 1, 64ull << 20);
  build("two", 2, 64ull << 20);
  BuildSummary spilled = build("spilled", 2, 1500ull << 10);
  EXPECT_GE(spilled.respilled, 1u);
  build("spilled-again", 2, 1500ull << 10);
  auto nodes = [&](const std::string& name) {
    std::vector<std::tuple<int, uint32_t, uint32_t, uint32_t, uint64_t, uint32_t>> out;
    Model m = test::OpenOrDie(t / name);
    for (const auto& n : m.nodes())
      out.emplace_back(n.key.level, n.key.x, n.key.y, n.key.z, n.point_count, n.checksum);
    return out;
  };
  auto one = nodes("one");
  EXPECT_GT(one.size(), 10u);
  EXPECT_EQ(one, nodes("two"));
  // A small budget samples the coarse levels another way (by priority instead of a shuffle,
  // in chunks sized by the budget per thread), just as reproducibly.
  auto spilled_nodes = nodes("spilled");
  EXPECT_GT(spilled_nodes.size(), 10u);
  EXPECT_EQ(spilled_nodes, nodes("spilled-again"));
}

// A streamed input of n points on a 2 km x 2 km x 10 m slab, generated as it is read; the first
// `same` of them all at one position.
class SlabReader : public io::PointReader {
 public:
  explicit SlabReader(uint64_t n, uint64_t same = 0) : n_(n), same_(same) {
    info_.path = "slab";
    info_.format = "memory";
    info_.declared_points = n;
    info_.count_known = true;
    info_.declared_bounds = core::Box3d({0, 0, 0}, {2000, 2000, 10});
    info_.attributes = io::kIntensity;
  }
  const io::ScanInfo& info() const override { return info_; }
  core::Result<size_t> Read(io::PointChunk& out, size_t max_points) override {
    out.clear();
    out.attributes = info_.attributes;
    size_t take = static_cast<size_t>(std::min<uint64_t>(max_points, n_ - done_));
    for (size_t k = 0; k < take; ++k) {
      auto next = [&] {
        state_ = state_ * 6364136223846793005ull + 1442695040888963407ull;
        return double(state_ >> 11) / 9007199254740992.0;
      };
      double x = next() * 2000, y = next() * 2000, z = next() * 10;
      if (done_ + k < same_) x = 1000.5, y = 1000.5, z = 5.5;
      out.position.push_back({x, y, z});
      out.intensity.push_back(float(next()));
    }
    done_ += take;
    return take;
  }

 private:
  uint64_t n_, same_, done_ = 0, state_ = 5;
  io::ScanInfo info_;
};

uint64_t StatusKiB(const char* field) {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind(field, 0) == 0) return std::stoull(line.substr(std::strlen(field)));
  return 0;
}

// Resident memory under AddressSanitizer counts its shadow memory and quarantine: the memory
// budget tests skip there (deploy/test.sh leaves the older two out by name).
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kUnderAsan = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kUnderAsan = true;
#else
constexpr bool kUnderAsan = false;
#endif
#else
constexpr bool kUnderAsan = false;
#endif

// A forked child starts with its parent's heap, free memory included. That is returned to the
// system first, so that the build cannot hide what it allocates in memory that earlier tests
// freed (how much it could depended on those tests and on which threads had freed it); then the
// peak (VmHWM, set at the fork) is reset to the resident memory now.
uint64_t ResidentKiBAfterTrim() {
  ::malloc_trim(0);
  std::ofstream("/proc/self/clear_refs") << "5";
  return StatusKiB("VmRSS:");
}

// What oct-gen allocates (reading, spill buffers, coarse samples, chunks, scratch) stays within
// --memory: peak resident memory of a child process while it builds, minus what it held before.
TEST(OctGen, PeakMemoryStaysWithinTheBudget) {
  TempDir t;
  const uint64_t points = 3000000;  // 66 MB of spill records: 2 to 4 times each budget
  // Then with a million identical points: one leaf at the depth cap far larger than memory.
  for (auto [budget, same] :
       {std::pair{16ull << 20, uint64_t{0}}, std::pair{32ull << 20, uint64_t{0}},
        std::pair{16ull << 20, uint64_t{1000000}}}) {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(fds[0]);
      BuildOptions o;
      o.threads = 2;
      o.memory = budget;
      InputSpec in{
          "slab", [points, same]() -> core::Result<std::unique_ptr<io::PointReader>> {
            return std::unique_ptr<io::PointReader>(std::make_unique<SlabReader>(points, same));
          }};
      uint64_t before = ResidentKiBAfterTrim();
      auto r = BuildModel({in}, t / ("m" + std::to_string(budget) + "-" + std::to_string(same)), o);
      uint64_t peak = StatusKiB("VmHWM:");
      uint64_t msg[3] = {r.ok() ? 1u : 0u, peak > before ? (peak - before) << 10 : 0,
                         r.ok() ? r->spill_chunks : 0};
      (void)!::write(fds[1], msg, sizeof msg);
      ::_exit(0);
    }
    ::close(fds[1]);
    uint64_t msg[3] = {};
    ASSERT_EQ(::read(fds[0], msg, sizeof msg), ssize_t(sizeof msg));
    ::close(fds[0]);
    int status = 0;
    ::waitpid(pid, &status, 0);
    ASSERT_EQ(msg[0], 1u) << "the build failed";
    EXPECT_GT(msg[2], 1u);
    EXPECT_LE(msg[1], budget) << "budget " << (budget >> 20) << " MiB: the build added "
                              << (msg[1] >> 20) << " MiB";
    std::printf("budget %llu MiB, %llu identical points: peak growth %.1f MiB, %llu chunks\n",
                (unsigned long long)(budget >> 20), (unsigned long long)same,
                double(msg[1]) / 1048576.0, (unsigned long long)msg[2]);
    std::string dir = t / ("m" + std::to_string(budget) + "-" + std::to_string(same));
    ExpectVerifies(dir);
    if (same > 0) {
      Model m = test::OpenOrDie(dir);
      uint64_t biggest = 0;
      for (const auto& n : m.nodes()) biggest = std::max(biggest, n.point_count);
      // Its ancestors keep their samples of it; the leaf at the depth cap keeps the rest.
      EXPECT_GT(biggest, same / 2);
      EXPECT_EQ(m.metadata().total_points, points);
    }
  }
}

// A leaf at the depth cap holding more points than a worker's share of the budget: built out
// of core (from spill files) or in pieces (in memory), all points kept, in random order.
// oct-add into a leaf at the depth cap that is larger than --memory: the leaf is merged by
// streaming (peak memory of the child process within the budget), every point is kept and the
// merged leaf's prefix is a uniform mix of old and new points.
TEST(OctAdd, DepthCapLeafLargerThanTheBudgetStaysWithinMemory) {
  TempDir t;
  const uint64_t old_points = 2000000, new_points = 200000;  // a 36 MB leaf, 16 MiB budget
  auto slab = [](uint64_t n) {
    return InputSpec{"slab", [n]() -> core::Result<std::unique_ptr<io::PointReader>> {
                       return std::unique_ptr<io::PointReader>(std::make_unique<SlabReader>(n, n));
                     }};
  };
  BuildOptions o;
  o.threads = 2;
  o.memory = 64ull << 20;
  ASSERT_TRUE(BuildModel({slab(old_points)}, t / "m", o).ok());
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  const uint64_t budget = 16ull << 20;
  if (pid == 0) {
    ::close(fds[0]);
    BuildOptions a;
    a.threads = 2;
    a.memory = budget;
    uint64_t before = ResidentKiBAfterTrim();
    auto r = AddToModel(t / "m", {slab(new_points)}, a);
    uint64_t peak = StatusKiB("VmHWM:");
    uint64_t msg[2] = {r.ok() ? 1u : 0u, peak > before ? (peak - before) << 10 : 0};
    (void)!::write(fds[1], msg, sizeof msg);
    ::_exit(0);
  }
  ::close(fds[1]);
  uint64_t msg[2] = {};
  ASSERT_EQ(::read(fds[0], msg, sizeof msg), ssize_t(sizeof msg));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_EQ(msg[0], 1u) << "the add failed";
  EXPECT_LE(msg[1], budget) << "the add grew by " << (msg[1] >> 20) << " MiB";
  std::printf("oct-add into a %.0f MB depth-cap leaf: peak growth %.1f MiB (budget %llu MiB)\n",
              double(old_points * 18) / 1e6, double(msg[1]) / 1048576.0,
              (unsigned long long)(budget >> 20));
  ExpectVerifies(t / "m");
  auto m = test::OpenOrDie(t / "m");
  EXPECT_EQ(m.metadata().total_points, old_points + new_points);
  const RecordLayout l = RecordLayout::For(m.metadata().attributes);
  size_t leaf = 0;
  for (size_t i = 0; i < m.nodes().size(); ++i)
    if (m.nodes()[i].point_count > m.nodes()[leaf].point_count) leaf = i;
  // The chain above it holds a capacity each; the leaf holds the rest, twice the budget.
  EXPECT_GT(m.nodes()[leaf].point_count * l.bytes, 2 * budget);
  auto raw = m.ReadNodeRaw(leaf);
  ASSERT_TRUE(raw.ok());
  const size_t n = size_t(m.nodes()[leaf].point_count), prefix = n / 10;
  uint64_t fresh_prefix = 0, fresh = 0;
  for (size_t k = 0; k < n; ++k) {
    uint16_t scan = 0;
    std::memcpy(&scan, raw->data() + k * l.bytes + l.scan, 2);
    fresh += scan == 1;
    if (k < prefix) fresh_prefix += scan == 1;
  }
  EXPECT_EQ(fresh, new_points);  // every new point reached the leaf
  EXPECT_NEAR(double(fresh_prefix) / double(prefix), double(fresh) / double(n), 0.005);
}

// oct-add of a far scan grows the root above a depth-cap leaf larger than the budget; the fill
// of the grown levels draws its share from that leaf without reading it whole (its last stored
// records, a uniform sample), within --memory, and keeps every point. (The fill also holds each
// node of the column of 25 levels above the leaf; a small capacity keeps those few.)
TEST(OctAdd, FillOfGrownLevelsFromADepthCapLeafStaysWithinMemory) {
  if (kUnderAsan) GTEST_SKIP() << "resident memory under AddressSanitizer is not the build's";
  TempDir t;
  const uint64_t same = 1000000;  // an 18 MB leaf, 16 MiB budget
  BuildOptions o;
  o.capacity = 2000;
  o.threads = 2;
  o.memory = 64ull << 20;
  ASSERT_TRUE(BuildModel({InputSpec{"slab",
                                    [same]() -> core::Result<std::unique_ptr<io::PointReader>> {
                                      return std::unique_ptr<io::PointReader>(
                                          std::make_unique<SlabReader>(same, same));
                                    }}},
                         t / "m", o)
                  .ok());
  const auto far = RandomPoints(50000, 5000, 5100, 91);  // outside the root: it grows
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  const uint64_t budget = 16ull << 20;
  if (pid == 0) {
    ::close(fds[0]);
    BuildOptions a;
    a.threads = 2;
    a.memory = budget;
    uint64_t before = ResidentKiBAfterTrim();
    auto r = AddToModel(t / "m", {ChunkInput("far", far)}, a);
    uint64_t peak = StatusKiB("VmHWM:");
    uint64_t msg[3] = {r.ok() ? 1u : 0u, peak > before ? (peak - before) << 10 : 0,
                       r.ok() ? uint64_t(r->growth_steps) : 0};
    (void)!::write(fds[1], msg, sizeof msg);
    ::_exit(0);
  }
  ::close(fds[1]);
  uint64_t msg[3] = {};
  ASSERT_EQ(::read(fds[0], msg, sizeof msg), ssize_t(sizeof msg));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_EQ(msg[0], 1u) << "the add failed";
  EXPECT_GT(msg[2], 0u) << "the root did not grow";
  EXPECT_LE(msg[1], budget) << "the add grew by " << (msg[1] >> 20) << " MiB";
  std::printf(
      "oct-add growing the root above an 18 MB depth-cap leaf: peak growth %.1f MiB "
      "(budget %llu MiB)\n",
      double(msg[1]) / 1048576.0, (unsigned long long)(budget >> 20));
  ExpectVerifies(t / "m");
  Model m = test::OpenOrDie(t / "m");
  EXPECT_EQ(m.metadata().total_points, same + far.size());
  // The root is a fair sample of everything: the far scan's share of it is its share of all.
  auto shares = test::ScanShares(m, 1);
  EXPECT_NEAR(shares[0].OwnFraction(), double(far.size()) / double(same + far.size()), 0.03);
}

// oct-rebalance of a model whose depth-cap leaf is larger than the budget: the model is read as
// input in pieces of whole blocks, so the rebuild stays within --memory like oct-gen (the leaf
// was read whole, as 1M points in double, before).
TEST(OctRebalance, DepthCapLeafLargerThanTheBudgetStaysWithinMemory) {
  if (kUnderAsan) GTEST_SKIP() << "resident memory under AddressSanitizer is not the build's";
  TempDir t;
  const uint64_t points = 1000000;  // an 18 MB leaf, 16 MiB budget
  BuildOptions o;
  o.threads = 2;
  o.memory = 64ull << 20;
  ASSERT_TRUE(BuildModel({InputSpec{"slab",
                                    [points]() -> core::Result<std::unique_ptr<io::PointReader>> {
                                      return std::unique_ptr<io::PointReader>(
                                          std::make_unique<SlabReader>(points, points));
                                    }}},
                         t / "m", o)
                  .ok());
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  const uint64_t budget = 16ull << 20;
  if (pid == 0) {
    ::close(fds[0]);
    BuildOptions a;
    a.threads = 2;
    a.memory = budget;
    uint64_t before = ResidentKiBAfterTrim();
    auto r = RebalanceModel(t / "m", a);
    uint64_t peak = StatusKiB("VmHWM:");
    uint64_t msg[2] = {r.ok() ? 1u : 0u, peak > before ? (peak - before) << 10 : 0};
    (void)!::write(fds[1], msg, sizeof msg);
    ::_exit(0);
  }
  ::close(fds[1]);
  uint64_t msg[2] = {};
  ASSERT_EQ(::read(fds[0], msg, sizeof msg), ssize_t(sizeof msg));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_EQ(msg[0], 1u) << "the rebalance failed";
  EXPECT_LE(msg[1], budget) << "the rebalance grew by " << (msg[1] >> 20) << " MiB";
  std::printf(
      "oct-rebalance of a model with an 18 MB depth-cap leaf: peak growth %.1f MiB "
      "(budget %llu MiB)\n",
      double(msg[1]) / 1048576.0, (unsigned long long)(budget >> 20));
  ExpectVerifies(t / "m");
  Model m = test::OpenOrDie(t / "m");
  EXPECT_EQ(m.metadata().total_points, points);
  EXPECT_EQ(m.metadata().generation, 2u);
}

TEST(OctGen, DepthCapLeafLargerThanTheBudget) {
  TempDir t;
  const size_t same = 150000;
  io::PointChunk c;
  c.attributes = io::kIntensity;
  for (size_t i = 0; i < same; ++i) {
    c.position.push_back({5.0002, 5.0002, 5.0002});
    c.intensity.push_back(float(i) / float(same));  // input order, to see that it is shuffled
  }
  c = test::Concat(c, RandomPoints(20000, 0, 10, 31));
  // 2 MiB: spilled to files; 24 MiB: in memory, but still above the chunk limit.
  for (uint64_t memory : {2ull << 20, 24ull << 20}) {
    BuildOptions o = SmallOptions(500);
    o.memory = memory;
    std::string dir = t / ("m" + std::to_string(memory));
    auto r = BuildModel({ChunkInput("a", c)}, dir, o);
    ASSERT_TRUE(r.ok()) << r.error().message;
    ExpectVerifies(dir);
    Model m = test::OpenOrDie(dir);
    EXPECT_EQ(Contents(m), Contents(c));
    size_t leaf = m.nodes().size();
    for (size_t i = 0; i < m.nodes().size(); ++i)
      if (m.nodes()[i].key.level == m.metadata().cube_log2 && m.nodes()[i].point_count > 100000)
        leaf = i;
    ASSERT_LT(leaf, m.nodes().size()) << "memory " << memory;
    auto e = m.ReadNodeExact(leaf);
    ASSERT_TRUE(e.ok());
    // Intensity was the input position: every tenth of the node has a mean near 0.5.
    size_t n = e->size(), tenth = n / 10;
    for (size_t part = 0; part < 10; ++part) {
      double mean = 0;
      for (size_t k = part * tenth; k < (part + 1) * tenth; ++k) mean += e->intensity[k];
      mean /= double(tenth);
      EXPECT_NEAR(mean, 0.5, 0.01) << "memory " << memory << " part " << part;
    }
  }
}

// Most points in one small cluster while everything fits in memory: the cluster's chunk is
// larger than a worker's share and is split again from memory.
TEST(OctGen, ClusterLargerThanAChunkInMemory) {
  TempDir t;
  auto all = test::Concat(RandomPoints(200000, 10, 11, 41), RandomPoints(20000, 0, 200, 42));
  BuildOptions o = SmallOptions(500);
  o.memory = 24ull << 20;
  auto r = BuildModel({ChunkInput("a", all)}, t / "m", o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_GE(r->respilled, 1u);
  ExpectVerifies(t / "m");
  EXPECT_EQ(Contents(test::OpenOrDie(t / "m")), Contents(all));
}

TEST(OctGen, RefusesABudgetTooSmallForTheCapacity) {
  TempDir t;
  BuildOptions o = SmallOptions(100000);
  o.memory = 1ull << 20;
  auto r = BuildModel({ChunkInput("a", RandomPoints(1000, 0, 1, 51))}, t / "m", o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("too small for --capacity 100000"), std::string::npos)
      << r.error().message;
}

}  // namespace
}  // namespace pw::octree
