// Node spacing and the intensity range (format version 2): the measurement on known point sets,
// its degenerate cases, the round trip through oct-gen and oct-add, version 1 models (opened with
// the estimate, upgraded by oct-add) and oct-verify's checks.
#include <cmath>
#include <cstring>
#include <numeric>
#include <random>

#include <gtest/gtest.h>

#include "core/crc32c.h"
#include "octree/builder.h"
#include "octree/format.h"
#include "octree/input.h"
#include "octree/model.h"
#include "octree/stats.h"
#include "octree/store.h"
#include "octree/verify.h"
#include "test_util.h"

namespace pw::octree {
namespace {

using test::RandomPoints;
using test::SmallOptions;
using test::TempDir;

const double kPoisson = std::sqrt(M_PI / std::log(2.0));

// q records (12 bytes: int32 x, y, z) of the given integer positions, in a shuffled order.
std::vector<uint8_t> Records(std::vector<std::array<int32_t, 3>> q, uint32_t seed) {
  std::mt19937 rng(seed);
  std::shuffle(q.begin(), q.end(), rng);
  std::vector<uint8_t> out(q.size() * 12);
  for (size_t i = 0; i < q.size(); ++i) std::memcpy(out.data() + 12 * i, q[i].data(), 12);
  return out;
}

std::string Problems(const VerifyReport& r) {
  std::string s;
  for (const auto& p : r.problems) s += p + "\n";
  return s;
}

TEST(Spacing, RegularGridGivesItsPitchTimesThePoissonFactor) {
  // A 40 x 40 grid of pitch 7 q units on a tilted plane (z = x): every nearest neighbour is at
  // 7 units along y, so the median is exactly 7 and the spacing 7 * resolution * sqrt(pi/ln 2).
  std::vector<std::array<int32_t, 3>> q;
  for (int32_t i = 0; i < 40; ++i)
    for (int32_t j = 0; j < 40; ++j) q.push_back({100 + 7 * i, 50 + 7 * j, 3 + 7 * i * 2});
  auto recs = Records(q, 1);
  const double s = MeasureSpacing(recs.data(), q.size(), 12, 1e-3, 1.0);
  EXPECT_DOUBLE_EQ(s, 7e-3 * kPoisson);
}

TEST(Spacing, UniformRandomPointsOnAPlaneGiveOneOverRootDensity) {
  // 20000 random points on a 1 m x 1 m square (1 mm steps): density 20000 / m^2, so
  // 1/sqrt(density) = 7.07 mm. Only the first 2048 are measured (scaled by sqrt(2048/20000)).
  std::mt19937 rng(5);
  std::uniform_int_distribution<int32_t> d(0, 999);
  std::vector<std::array<int32_t, 3>> q;
  for (int i = 0; i < 20000; ++i) q.push_back({d(rng), d(rng), 500});
  auto recs = Records(q, 2);
  const double s = MeasureSpacing(recs.data(), q.size(), 12, 1e-3, 1.0);
  EXPECT_NEAR(s, 1.0 / std::sqrt(20000.0), 0.12 / std::sqrt(20000.0));
}

TEST(Spacing, DegenerateCases) {
  EXPECT_EQ(MeasureSpacing(nullptr, 0, 12, 1e-3, 2.0), 0.0);
  // One point: the estimate side / sqrt(n).
  auto one = Records({{1, 2, 3}}, 1);
  EXPECT_EQ(MeasureSpacing(one.data(), 1, 12, 1e-3, 2.0), 2.0);
  // Two points 30 units apart: the median of both distances is 30.
  auto two = Records({{0, 0, 0}, {30, 0, 0}}, 1);
  EXPECT_DOUBLE_EQ(MeasureSpacing(two.data(), 2, 12, 1e-3, 2.0), 0.03 * kPoisson);
  // Coincident points: at least the resolution.
  auto same = Records(std::vector<std::array<int32_t, 3>>(600, {5, 5, 5}), 1);
  EXPECT_EQ(MeasureSpacing(same.data(), 600, 12, 1e-3, 2.0), 1e-3);
  // Neighbours much farther than the search grid (two clusters of one point each in a wide
  // cube are still found: the grid adapts to the points' extent).
  auto far = Records({{0, 0, 0}, {1000000, 0, 0}}, 1);
  EXPECT_DOUBLE_EQ(MeasureSpacing(far.data(), 2, 12, 1e-3, 4096.0), 1000.0 * kPoisson);
  // Version 1's estimate.
  EXPECT_EQ(EstimateSpacing(8.0, 16), 2.0);
  EXPECT_EQ(EstimateSpacing(8.0, 0), 0.0);
}

TEST(IntensityHistogram, BinsCoverEverySixteenBitValueInOrder) {
  int last = -1;
  for (uint32_t v = 0; v <= 65535; ++v) {
    const int b = IntensityHistogram::BinOf(v);
    ASSERT_GE(b, last);
    ASSERT_LE(b, last + 1);
    ASSERT_LT(b, IntensityHistogram::kBins);
    ASSERT_LE(IntensityHistogram::BinLow(b), v);
    if (b != last) {
      ASSERT_EQ(IntensityHistogram::BinLow(b), v);
    }
    // Bins are at most 0.2 % of their value wide.
    ASSERT_LE(v - IntensityHistogram::BinLow(b), v / 500);
    last = b;
  }
  EXPECT_EQ(last, IntensityHistogram::kBins - 1);
  EXPECT_EQ(IntensityHistogram::Quantize(std::nanf("")), 0u);
  EXPECT_EQ(IntensityHistogram::Quantize(2.0f), 65535u);
  EXPECT_EQ(IntensityHistogram::Quantize(-1.0f), 0u);
}

TEST(IntensityHistogram, RangeIsTheFirstAndNinetyNinthPercentile) {
  IntensityHistogram h;
  EXPECT_EQ(h.Range(), std::make_pair(0.0, 0.0));
  // Values 0..999 once each, plus outliers at 65535 (5 of them) and 0 (5 more).
  for (uint32_t v = 0; v < 1000; ++v) h.AddValue(v, 1);
  h.AddValue(65535, 5);
  h.AddValue(0, 5);
  // N = 1010: ranks floor(0.01 * 1009) = 10 and ceil(0.99 * 1009) = 999 of the sorted values
  // 0 x 6, 1, 2, ...: rank 10 is value 5, rank 999 is value 994.
  auto [lo, hi] = h.Range();
  EXPECT_EQ(lo, 5.0 / 65535);
  EXPECT_EQ(hi, 994.0 / 65535);
  IntensityHistogram one;
  one.AddValue(300, 7);
  EXPECT_EQ(one.Range(), std::make_pair(300.0 / 65535, 300.0 / 65535));
}

void DowngradeToVersion1(const std::string& dir) { test::RewriteAsVersion(dir, 1); }

TEST(SpacingModel, RoundTripAndVerify) {
  TempDir t;
  auto r =
      BuildModel({ChunkInput("a", RandomPoints(30000, 0, 20, 3))}, t / "m", SmallOptions(1000));
  ASSERT_TRUE(r.ok()) << r.error().message;
  auto m = Model::Open(t / "m");
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->metadata().version, kFormatVersion);
  const Grid g = Grid::Of(m->metadata());
  size_t checked = 0;
  for (size_t i = 0; i < m->nodes().size(); ++i) {
    const Node& n = m->nodes()[i];
    if (n.point_count == 0) {
      EXPECT_EQ(n.spacing, 0.0);
      continue;
    }
    auto raw = m->ReadNodeRaw(i);
    ASSERT_TRUE(raw.ok());
    EXPECT_EQ(n.spacing,
              NodeSpacing(g, n.key, raw->data(), n.point_count, m->metadata().record_bytes));
    EXPECT_GT(n.spacing, 0.0);
    if (n.parent >= 0 && m->nodes()[size_t(n.parent)].point_count == 1000 &&
        n.point_count == 1000) {
      // Random points in a volume: a child's cube is 8 times smaller with as many points, so
      // its spacing is smaller than its parent's.
      EXPECT_LT(n.spacing, m->nodes()[size_t(n.parent)].spacing) << ToString(n.key);
    }
    ++checked;
  }
  EXPECT_GT(checked, 20u);
  // The intensities of RandomPoints are (i % 1000) / 1000, 30 points each: ranks 299 and 29700
  // of the sorted values are 9 / 1000 and 990 / 1000, the latter in a bin of 64 values.
  EXPECT_TRUE(m->metadata().has_intensity_range);
  using H = IntensityHistogram;
  EXPECT_EQ(m->metadata().intensity_low, H::Quantize(9 / 1000.f) / 65535.0);
  EXPECT_EQ(m->metadata().intensity_high, H::BinLow(H::BinOf(H::Quantize(990 / 1000.f))) / 65535.0);
  EXPECT_EQ(H::BinLow(H::BinOf(H::Quantize(990 / 1000.f))), 64832u);
  VerifyReport v = VerifyModel(t / "m");
  EXPECT_TRUE(v.ok()) << Problems(v);
  // The metadata round trip keeps the intensity fields.
  auto back = ParseMetadata(EncodeMetadata(m->metadata()), "meta");
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->intensity_histogram, m->metadata().intensity_histogram);
  EXPECT_EQ(back->intensity_low, m->metadata().intensity_low);
  EXPECT_EQ(back->intensity_high, m->metadata().intensity_high);
}

TEST(SpacingModel, OctAddMeasuresNewNodesAndMergesTheHistogram) {
  TempDir t;
  auto a = RandomPoints(12000, 0, 10, 4);
  auto b = RandomPoints(8000, 5, 30, 5);
  for (auto& v : b.intensity) v = v * 0.5f + 0.25f;
  ASSERT_TRUE(BuildModel({ChunkInput("a", a)}, t / "m", SmallOptions(800)).ok());
  auto r = AddToModel(t / "m", {ChunkInput("b", b)}, SmallOptions(800));
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_TRUE(
      BuildModel({ChunkInput("a", a), ChunkInput("b", b)}, t / "all", SmallOptions(800)).ok());
  auto added = Model::Open(t / "m");
  auto all = Model::Open(t / "all");
  ASSERT_TRUE(added.ok() && all.ok());
  // The same multiset of intensities: the same histogram and range.
  EXPECT_EQ(added->metadata().intensity_histogram, all->metadata().intensity_histogram);
  EXPECT_EQ(added->metadata().intensity_low, all->metadata().intensity_low);
  EXPECT_EQ(added->metadata().intensity_high, all->metadata().intensity_high);
  VerifyReport v = VerifyModel(t / "m");
  EXPECT_TRUE(v.ok()) << Problems(v);
}

TEST(SpacingModel, VersionOneModelOpensWithTheEstimateAndOctAddUpgradesIt) {
  TempDir t;
  auto a = RandomPoints(9000, 0, 10, 6);
  ASSERT_TRUE(BuildModel({ChunkInput("a", a)}, t / "m", SmallOptions(700)).ok());
  DowngradeToVersion1(t / "m");
  {
    auto m = Model::Open(t / "m");
    ASSERT_TRUE(m.ok()) << m.error().message;
    EXPECT_EQ(m->metadata().version, 1);
    EXPECT_FALSE(m->metadata().has_intensity_range);
    const Grid g = Grid::Of(m->metadata());
    for (const Node& n : m->nodes())
      EXPECT_EQ(n.spacing, double(g.Side(n.key.level)) * g.resolution /
                               std::sqrt(double(std::max<uint64_t>(n.point_count, 1))) *
                               (n.point_count ? 1.0 : 0.0));
    VerifyReport v = VerifyModel(t / "m");
    EXPECT_TRUE(v.ok()) << Problems(v);
  }
  // oct-add writes the current version: every node measured, the histogram of old and new
  // points.
  auto b = RandomPoints(3000, 2, 8, 7);
  auto r = AddToModel(t / "m", {ChunkInput("b", b)}, SmallOptions(700));
  ASSERT_TRUE(r.ok()) << r.error().message;
  auto m = Model::Open(t / "m");
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->metadata().version, kFormatVersion);
  ASSERT_TRUE(m->metadata().has_intensity_range);
  IntensityHistogram h;
  for (float v : a.intensity) h.Add(v);
  for (float v : b.intensity) h.Add(v);
  EXPECT_EQ(m->metadata().intensity_histogram, h.Sparse());
  VerifyReport v = VerifyModel(t / "m");
  EXPECT_TRUE(v.ok()) << Problems(v);
}

TEST(SpacingModel, VerifyFindsAWrongSpacingAndAWrongHistogram) {
  TempDir t;
  ASSERT_TRUE(
      BuildModel({ChunkInput("a", RandomPoints(5000, 0, 10, 8))}, t / "m", SmallOptions(500)).ok());
  Metadata meta;
  std::vector<Node> nodes;
  {
    auto m = Model::Open(t / "m");
    ASSERT_TRUE(m.ok());
    meta = m->metadata();
    nodes = m->nodes();
  }
  // A node's spacing off by one part in 10^9 (hierarchy checksums recomputed).
  nodes[1].spacing *= 1.000000001;
  auto bytes = EncodeHierarchy(nodes, meta.generation);
  ASSERT_TRUE(WriteFileDurable(t / ("m/" + meta.hierarchy_file), bytes.data(), bytes.size()).ok());
  meta.hierarchy_crc = core::Crc32c(bytes.data(), bytes.size());
  // One intensity moved to another bin.
  meta.intensity_histogram.back().second += 1;
  meta.intensity_histogram.front().second -= 1;
  std::string text = EncodeMetadata(meta);
  ASSERT_TRUE(WriteFileDurable(t / "m/model.json", text.data(), text.size()).ok());
  VerifyReport v = VerifyModel(t / "m");
  EXPECT_FALSE(v.ok());
  const std::string all = Problems(v);
  EXPECT_NE(all.find("node " + ToString(nodes[1].key) + ": stored spacing"), std::string::npos)
      << all;
  EXPECT_NE(all.find("intensity_histogram differs"), std::string::npos) << all;
}

TEST(SpacingModel, MetadataRejectsABrokenIntensityRange) {
  TempDir t;
  ASSERT_TRUE(
      BuildModel({ChunkInput("a", RandomPoints(2000, 0, 10, 9))}, t / "m", SmallOptions(500)).ok());
  auto text = ReadWholeFile(t / "m/model.json");
  ASSERT_TRUE(text.ok());
  auto bad = [&](const std::string& from, const std::string& to) {
    std::string s = *text;
    size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) s.replace(at, from.size(), to);
    auto r = ParseMetadata(s, "model.json");
    EXPECT_FALSE(r.ok()) << from << " -> " << to;
    return r.ok() ? std::string() : r.error().message;
  };
  EXPECT_NE(bad("\"intensity_range\": [", "\"intensity_range\": [2.0, ").find("intensity_range"),
            std::string::npos);
  EXPECT_NE(bad("\"intensity_histogram\": [", "\"intensity_histogram\": [[3, 0], ")
                .find("intensity_histogram"),
            std::string::npos);
  EXPECT_NE(bad("\"version\": 3", "\"version\": 4").find("unsupported model version 4"),
            std::string::npos);
}

}  // namespace
}  // namespace pw::octree
