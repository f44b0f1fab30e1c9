// Prefix reads (format version 3, docs/formats/model.md): block checksums written by oct-gen,
// oct-add and oct-rebalance, reads of a node's first points that touch only their blocks, a
// prefix grown by reading the rest, a damaged block named by file, node and block, the
// hierarchy's block table round trip and its damage, version 2 models read whole and upgraded
// by oct-add, and the random order within nodes that makes a prefix a uniform subsample.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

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

using test::RandomPoints;
using test::SmallOptions;
using test::TempDir;

std::string Problems(const VerifyReport& r) {
  std::string s;
  for (const auto& p : r.problems) s += p + "\n";
  return s;
}

void FlipByte(const std::string& path, uint64_t offset) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  ASSERT_TRUE(f.good()) << path;
  f.seekg(std::streamoff(offset));
  char c;
  f.read(&c, 1);
  c = char(c ^ 0x10);
  f.seekp(std::streamoff(offset));
  f.write(&c, 1);
}

// A model whose root holds 5000 points (20 blocks of 256: 19 x 256 + 136).
void BuildFiveBlockModel(const std::string& dir) {
  auto r = BuildModel({ChunkInput("a", RandomPoints(20000, 0, 10, 21))}, dir, SmallOptions(5000));
  ASSERT_TRUE(r.ok()) << r.error().message;
}

bool SamePoints(const NodePoints& a, const NodePoints& b, size_t n) {
  if (a.size() < n || b.size() < n) return false;
  for (size_t k = 0; k < n; ++k)
    if (std::memcmp(&a.local[k], &b.local[k], sizeof a.local[k]) != 0 ||
        a.intensity[k] != b.intensity[k])
      return false;
  return true;
}

TEST(PrefixReads, WritersStoreOneChecksumPerBlock) {
  TempDir t;
  BuildFiveBlockModel(t / "m");
  Model m = test::OpenOrDie(t / "m");
  EXPECT_EQ(m.metadata().version, 3);
  EXPECT_EQ(m.metadata().block_records, kBlockRecords);
  for (size_t i = 0; i < m.nodes().size(); ++i) {
    const Node& n = m.nodes()[i];
    ASSERT_EQ(n.block_crc.size(), BlockCount(n.point_count, kBlockRecords)) << ToString(n.key);
    auto raw = m.ReadNodeRaw(i);
    ASSERT_TRUE(raw.ok());
    const size_t R = m.metadata().record_bytes;
    for (size_t b = 0; b < n.block_crc.size(); ++b) {
      const size_t at = b * kBlockRecords * R;
      const size_t len = std::min<size_t>(kBlockRecords * R, raw->size() - at);
      EXPECT_EQ(n.block_crc[b], core::Crc32c(raw->data() + at, len)) << ToString(n.key) << b;
    }
  }
  ASSERT_EQ(m.nodes()[0].point_count, 5000u);
  EXPECT_EQ(m.nodes()[0].block_crc.size(), 20u);
}

TEST(PrefixReads, APrefixReadsOnlyItsBlocks) {
  TempDir t;
  BuildFiveBlockModel(t / "m");
  Model m = test::OpenOrDie(t / "m");
  const uint64_t R = m.metadata().record_bytes, B = kBlockRecords;
  auto whole = m.ReadNode(0);
  ASSERT_TRUE(whole.ok());
  EXPECT_EQ(m.bytes_read(), 5000 * R);
  struct Case {
    uint64_t k, blocks_bytes;
  };
  for (Case c : {Case{1, B * R}, Case{B, B * R}, Case{B + 1, 2 * B * R}, Case{1000, 4 * B * R},
                 Case{19 * B + 1, 5000 * R}, Case{5000, 5000 * R}, Case{99999, 5000 * R}}) {
    const uint64_t before = m.bytes_read();
    uint64_t read = 0;
    auto p = m.ReadNodeRange(0, 0, c.k, &read);
    ASSERT_TRUE(p.ok()) << p.error().message;
    EXPECT_EQ(read, c.blocks_bytes) << c.k;
    EXPECT_EQ(m.bytes_read() - before, c.blocks_bytes) << c.k;
    EXPECT_EQ(p->size(), std::min<uint64_t>(c.k, 5000));
    EXPECT_TRUE(SamePoints(*p, *whole, p->size())) << c.k;
    EXPECT_EQ(m.VerifiedPrefix(0, c.k), std::min<uint64_t>(5000, c.blocks_bytes / R));
  }
  EXPECT_EQ(m.VerifiedPrefix(0, 0), 0u);
}

TEST(PrefixReads, APrefixGrowsByReadingTheRest) {
  TempDir t;
  BuildFiveBlockModel(t / "m");
  Model m = test::OpenOrDie(t / "m");
  const uint64_t R = m.metadata().record_bytes, B = kBlockRecords;
  auto whole = m.ReadNode(0);
  ASSERT_TRUE(whole.ok());
  const uint64_t start = m.bytes_read();
  auto p = m.ReadNodeRange(0, 0, B);
  ASSERT_TRUE(p.ok());
  NodePoints grown = std::move(p).value();
  for (uint64_t to : {2 * B, 7 * B, uint64_t{5000}}) {
    auto tail = m.ReadNodeRange(0, grown.size(), to - grown.size());
    ASSERT_TRUE(tail.ok()) << tail.error().message;
    grown.Append(*tail);
    ASSERT_EQ(grown.size(), to);
    EXPECT_TRUE(SamePoints(grown, *whole, to));
  }
  EXPECT_EQ(grown.origin, whole->origin);
  EXPECT_EQ(m.bytes_read() - start, 5000 * R);  // every record read exactly once
  // A range that starts inside a block reads that whole block.
  uint64_t read = 0;
  auto mid = m.ReadNodeRange(0, 1500, 10, &read);
  ASSERT_TRUE(mid.ok());
  EXPECT_EQ(read, (1510 / B == 1500 / B ? 1 : 2) * B * R);
  ASSERT_EQ(mid->size(), 10u);
  for (size_t k = 0; k < 10; ++k)
    EXPECT_EQ(std::memcmp(&mid->local[k], &whole->local[1500 + k], sizeof mid->local[k]), 0);
  // Past the end: nothing, and nothing read.
  auto none = m.ReadNodeRange(0, 5000, 10, &read);
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->size(), 0u);
  EXPECT_EQ(read, 0u);
}

TEST(PrefixReads, ADamagedBlockIsNamedByFileNodeAndBlock) {
  TempDir t;
  BuildFiveBlockModel(t / "m");
  Metadata meta;
  Node root;
  {
    Model m = test::OpenOrDie(t / "m");
    meta = m.metadata();
    root = m.nodes()[0];
  }
  const uint64_t R = meta.record_bytes, B = kBlockRecords;
  const std::string pack = t / ("m/" + PackName(root.file));
  FlipByte(pack, root.offset + 2 * B * R + 7);  // in block 2
  const std::string named = "node 0-0-0-0: block 2 (records " + std::to_string(2 * B) + ".." +
                            std::to_string(3 * B - 1) + "): checksum mismatch";
  Model m = test::OpenOrDie(t / "m");
  EXPECT_TRUE(m.ReadNode(0, 2 * B).ok());  // blocks 0 and 1 are sound
  auto bad = m.ReadNode(0, 2 * B + 1);
  ASSERT_FALSE(bad.ok());
  const std::string& e = bad.error().message;
  EXPECT_NE(e.find(pack), std::string::npos) << e;
  EXPECT_NE(e.find(named), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  EXPECT_FALSE(m.ReadNode(0).ok());
  EXPECT_FALSE(m.ReadNodeExact(0).ok());
  auto tail = m.ReadNodeRange(0, 3 * B, 5000);  // the blocks after it
  EXPECT_TRUE(tail.ok());
  VerifyReport v = VerifyModel(t / "m");
  EXPECT_FALSE(v.ok());
  bool found = false;
  for (const auto& p : v.problems) found |= p.find(pack + ": " + named) != std::string::npos;
  EXPECT_TRUE(found) << Problems(v);
}

TEST(PrefixReads, TheLastShortBlockIsChecked) {
  TempDir t;
  BuildFiveBlockModel(t / "m");
  Node root;
  uint64_t R = 0;
  {
    Model m = test::OpenOrDie(t / "m");
    root = m.nodes()[0];
    R = m.metadata().record_bytes;
  }
  FlipByte(t / ("m/" + PackName(root.file)), root.offset + 5000 * R - 1);  // the last byte
  Model m = test::OpenOrDie(t / "m");
  const uint64_t B = kBlockRecords, last = 4999 / B;
  EXPECT_TRUE(m.ReadNode(0, last * B).ok());
  auto bad = m.ReadNode(0, last * B + 1);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("block " + std::to_string(last) + " (records " +
                                     std::to_string(last * B) + "..4999)"),
            std::string::npos)
      << bad.error().message;
}

TEST(HierarchyV3, BlockTableRoundTripsAndDamageIsRejected) {
  TempDir t;
  BuildFiveBlockModel(t / "m");
  Model m = test::OpenOrDie(t / "m");
  std::vector<Node> nodes = m.nodes();
  std::vector<uint8_t> h = EncodeHierarchy(nodes, 7);
  uint64_t blocks = 0;
  for (const Node& n : nodes) blocks += n.block_crc.size();
  EXPECT_EQ(h.size(), HierarchyBytes(nodes.size(), blocks));
  uint64_t gen = 0;
  int version = 0;
  uint32_t block_records = 0;
  auto back = ParseHierarchy(h.data(), h.size(), "h.bin", &gen, &version, &block_records);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(gen, 7u);
  EXPECT_EQ(version, 3);
  EXPECT_EQ(block_records, kBlockRecords);
  ASSERT_EQ(back->size(), nodes.size());
  for (size_t i = 0; i < nodes.size(); ++i) EXPECT_EQ((*back)[i].block_crc, nodes[i].block_crc);
  // Re-encodes to the same bytes.
  EXPECT_EQ(EncodeHierarchy(*back, 7), h);
  auto reseal = [](std::vector<uint8_t> b) {
    uint32_t crc = core::Crc32c(b.data() + kHierarchyHeaderBytes, b.size() - kHierarchyHeaderBytes);
    std::memcpy(b.data() + 40, &crc, 4);
    crc = core::Crc32c(b.data(), 44);
    std::memcpy(b.data() + 44, &crc, 4);
    return b;
  };
  auto fails = [&](const std::vector<uint8_t>& b, const std::string& what) {
    auto r = ParseHierarchy(b.data(), b.size(), "h.bin");
    EXPECT_FALSE(r.ok()) << what;
    return r.ok() ? std::string() : r.error().message;
  };
  {  // block size 0
    auto b = h;
    std::memset(b.data() + 20, 0, 4);
    EXPECT_NE(fails(reseal(b), "size 0").find("offset 20"), std::string::npos);
  }
  {  // a table count that disagrees with the file size
    auto b = h;
    uint64_t more = blocks + 1;
    std::memcpy(b.data() + 48, &more, 8);
    EXPECT_NE(fails(reseal(b), "count").find("block checksums"), std::string::npos);
  }
  {  // a table one entry short (the file shortened with it): the nodes need more blocks
    auto b = h;
    b.resize(b.size() - 4);
    uint64_t fewer = blocks - 1;
    std::memcpy(b.data() + 48, &fewer, 8);
    EXPECT_NE(fails(reseal(b), "short").find("block"), std::string::npos);
  }
  {  // a point count whose blocks run past the table
    std::vector<Node> n2 = nodes;
    n2[0].point_count += 2000;
    auto b = EncodeHierarchy(n2, 7);
    EXPECT_NE(fails(b, "past").find("past the table"), std::string::npos);
  }
  {  // a flipped table byte: the records checksum
    auto b = h;
    b[b.size() - 2] ^= 1;
    EXPECT_NE(fails(b, "crc").find("checksum"), std::string::npos);
  }
  // model.json's hierarchy.bytes of a version 3 model counts the table.
  auto text = ReadWholeFile(t / "m/model.json");
  ASSERT_TRUE(text.ok());
  EXPECT_NE(text->find("\"bytes\": " + std::to_string(HierarchyBytes(nodes.size(), blocks))),
            std::string::npos);
}

TEST(PrefixReads, VersionTwoModelsAreReadWholeAndOctAddUpgradesThem) {
  TempDir t;
  BuildFiveBlockModel(t / "m");
  test::RewriteAsVersion(t / "m", 2);
  const auto before = test::Contents(test::OpenOrDie(t / "m"));
  {
    Model m = test::OpenOrDie(t / "m");
    EXPECT_EQ(m.metadata().version, 2);
    EXPECT_EQ(m.metadata().block_records, 0u);
    for (const Node& n : m.nodes()) EXPECT_TRUE(n.block_crc.empty());
    const uint64_t R = m.metadata().record_bytes;
    uint64_t read = 0;
    auto p = m.ReadNodeRange(0, 0, 10, &read);
    ASSERT_TRUE(p.ok()) << p.error().message;
    EXPECT_EQ(p->size(), 10u);
    EXPECT_EQ(read, 5000 * R);  // the whole node: its one checksum is verified
    EXPECT_EQ(m.VerifiedPrefix(0, 10), 5000u);
    VerifyReport v = VerifyModel(t / "m");
    EXPECT_TRUE(v.ok()) << Problems(v);
  }
  // Damage in a version 2 node is found by its whole-node checksum, also on a prefix read.
  {
    TempDir t2;
    std::filesystem::copy(t / "m", t2 / "m", std::filesystem::copy_options::recursive);
    Model m = test::OpenOrDie(t2 / "m");
    const Node root = m.nodes()[0];
    FlipByte(t2 / ("m/" + PackName(root.file)), root.offset + 4000 * m.metadata().record_bytes);
    Model again = test::OpenOrDie(t2 / "m");
    auto bad = again.ReadNode(0, 10);
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.error().message.find("node 0-0-0-0: checksum mismatch"), std::string::npos)
        << bad.error().message;
  }
  auto r = AddToModel(t / "m", {ChunkInput("b", RandomPoints(3000, 1, 9, 22))}, SmallOptions(5000));
  ASSERT_TRUE(r.ok()) << r.error().message;
  Model m = test::OpenOrDie(t / "m");
  EXPECT_EQ(m.metadata().version, 3);
  for (const Node& n : m.nodes())
    EXPECT_EQ(n.block_crc.size(), BlockCount(n.point_count, kBlockRecords)) << ToString(n.key);
  EXPECT_EQ(m.metadata().total_points, 23000u);
  VerifyReport v = VerifyModel(t / "m");
  EXPECT_TRUE(v.ok()) << Problems(v);
  // The old points are all still there.
  const auto after = test::Contents(m);
  EXPECT_TRUE(std::includes(after.begin(), after.end(), before.begin(), before.end()));
}

TEST(PrefixReads, OctRebalanceWritesVersionThree) {
  TempDir t;
  BuildFiveBlockModel(t / "m");
  test::RewriteAsVersion(t / "m", 2);
  BuildOptions o = SmallOptions(5000);
  auto r = RebalanceModel(t / "m", o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  Model m = test::OpenOrDie(t / "m");
  EXPECT_EQ(m.metadata().version, 3);
  for (const Node& n : m.nodes())
    EXPECT_EQ(n.block_crc.size(), BlockCount(n.point_count, kBlockRecords));
  VerifyReport v = VerifyModel(t / "m");
  EXPECT_TRUE(v.ok()) << Problems(v);
}

// Points in scan order (sorted along x, intensity = position in the input): every node's first
// tenth must be a uniform subsample of the node, not its first scan lines. For each node of at
// least 2000 points, the prefix's mean input position is within 5 standard errors of the
// node's own mean (a prefix in input order would be many standard errors off).
void ExpectUniformPrefixes(const Model& m, size_t* nodes_checked) {
  for (size_t i = 0; i < m.nodes().size(); ++i) {
    if (m.nodes()[i].point_count < 2000) continue;
    auto c = m.ReadNodeExact(i);
    ASSERT_TRUE(c.ok());
    const size_t n = c->size(), k = n / 10;
    double mean = 0, var = 0, pre = 0;
    for (size_t j = 0; j < n; ++j) mean += c->intensity[j];
    mean /= double(n);
    for (size_t j = 0; j < n; ++j) var += (c->intensity[j] - mean) * (c->intensity[j] - mean);
    var /= double(n - 1);
    for (size_t j = 0; j < k; ++j) pre += c->intensity[j];
    pre /= double(k);
    // Sampling without replacement: the standard error of a mean of k of n.
    const double se = std::sqrt(var / double(k) * double(n - k) / double(n - 1));
    EXPECT_LT(std::abs(pre - mean), 5 * se) << ToString(m.nodes()[i].key);
    ++*nodes_checked;
  }
}

io::PointChunk ScanOrdered(size_t n, double x0, double x1, uint32_t seed) {
  io::PointChunk c = RandomPoints(n, 0, 1, seed);
  std::sort(c.position.begin(), c.position.end(),
            [](const core::Vec3d& a, const core::Vec3d& b) { return a.x < b.x; });
  for (size_t i = 0; i < n; ++i) {
    c.position[i].x = x0 + (x1 - x0) * c.position[i].x;
    c.intensity[i] = float(double(i) / double(n));
  }
  return c;
}

TEST(PrefixOrder, EveryNodesPrefixIsAUniformSubsample) {
  TempDir t;
  auto r = BuildModel({ChunkInput("a", ScanOrdered(60000, 0, 4, 23))}, t / "m", SmallOptions(4000));
  ASSERT_TRUE(r.ok()) << r.error().message;
  size_t checked = 0;
  ExpectUniformPrefixes(test::OpenOrDie(t / "m"), &checked);
  EXPECT_GE(checked, 3u);
  // oct-add merges new points into existing nodes: shuffled again.
  auto a = AddToModel(t / "m", {ChunkInput("b", ScanOrdered(30000, 0, 4, 24))}, SmallOptions(4000));
  ASSERT_TRUE(a.ok()) << a.error().message;
  checked = 0;
  ExpectUniformPrefixes(test::OpenOrDie(t / "m"), &checked);
  EXPECT_GE(checked, 3u);
}

TEST(PrefixOrder, ADepthCapLeafMergedByOctAddStaysShuffled) {
  // 12000 identical points in a model 32 steps wide: its five coarse levels keep at most 5000
  // of them, the leaf at the depth cap the rest; oct-add merges 12000 more into that leaf
  // (streamed and interleaved at random). Intensity = input position.
  auto same = [](size_t n, double base) {
    io::PointChunk c;
    c.attributes = io::kIntensity;
    for (size_t i = 0; i < n; ++i) {
      c.position.push_back({1.0102, 1.0102, 1.0102});
      c.intensity.push_back(float(base + 0.5 * double(i) / double(n)));
    }
    return c;
  };
  TempDir t;
  BuildOptions o = SmallOptions(1000);
  o.resolution = 1e-3;
  ASSERT_TRUE(BuildModel({ChunkInput("a", same(12000, 0.0)),
                          ChunkInput("x", RandomPoints(300, 1.0, 1.03, 25))},
                         t / "m", o)
                  .ok());
  ASSERT_TRUE(AddToModel(t / "m", {ChunkInput("b", same(12000, 0.5))}, o).ok());
  Model m = test::OpenOrDie(t / "m");
  size_t checked = 0;
  ExpectUniformPrefixes(m, &checked);
  EXPECT_GE(checked, 1u);
  VerifyReport v = VerifyModel(t / "m");
  EXPECT_TRUE(v.ok()) << Problems(v);
}

}  // namespace
}  // namespace pw::octree
