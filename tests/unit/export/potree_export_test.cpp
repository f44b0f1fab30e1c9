// export-potree (pw::export, docs/formats/potree.md): the export read back by a reader written
// from the format's description gives every point of every model node, exact to the scale, in
// Potree's node of the same cube, with its attributes; the hierarchy's chunks and proxies resolve.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "export/potree.h"
#include "export_model.h"
#include "octree/builder.h"
#include "octree/input.h"
#include "octree/model.h"
#include "potree_reader.h"

namespace pw::exporter {
namespace {

namespace fs = std::filesystem;

// The shared scaffolding (tests/support), under the names these tests use.
class TempDir : public ::pw::test::TempDir {
 public:
  TempDir() : ::pw::test::TempDir("pw-potree-test") {}
};

io::PointChunk Points(size_t n, uint32_t attributes, uint32_t seed) {
  return ::pw::test::UtmPoints(n, attributes, seed);
}

octree::Model Build(const TempDir& t, io::PointChunk c, uint32_t capacity) {
  return ::pw::test::BuildTestModel(t, std::move(c), capacity);
}

// The model node of a Potree node name ("r" + child indices, x << 2 | y << 1 | z).
int64_t ModelNodeOf(const octree::Model& m, const std::string& name) {
  octree::NodeKey k;
  for (size_t i = 1; i < name.size(); ++i) {
    const int c = name[i] - '0';
    k.level = uint8_t(k.level + 1);
    k.x = 2 * k.x + uint32_t((c >> 2) & 1);
    k.y = 2 * k.y + uint32_t((c >> 1) & 1);
    k.z = 2 * k.z + uint32_t(c & 1);
  }
  return m.Find(k);
}

// Every model node comes back as the Potree node of the same cube, with the same points in the
// same order, positions exact (the stored integers and their world values), attributes kept.
void ExpectSameCloud(const octree::Model& m, const test::PotreeCloud& p) {
  ASSERT_TRUE(p.error.empty()) << p.error;
  ASSERT_EQ(p.nodes.size(), m.nodes().size());
  EXPECT_EQ(p.metadata["points"].get<uint64_t>(), m.metadata().total_points);
  const double scale = p.metadata["scale"][0];
  EXPECT_EQ(scale, m.metadata().resolution);
  uint64_t total = 0;
  for (const auto& [name, n] : p.nodes) {
    const int64_t i = ModelNodeOf(m, name);
    ASSERT_GE(i, 0) << name;
    const octree::Node& mn = m.nodes()[size_t(i)];
    EXPECT_EQ(n.type, mn.is_leaf() ? 1 : 0) << name;
    // Potree's halved box is the model node's cube (to rounding of the halving).
    const double tol = 1e-9 * (std::abs(mn.box.max.x) + 1);
    EXPECT_NEAR(n.min[0], mn.box.min.x, tol) << name;
    EXPECT_NEAR(n.min[1], mn.box.min.y, tol) << name;
    EXPECT_NEAR(n.min[2], mn.box.min.z, tol) << name;
    EXPECT_NEAR(n.max[0], mn.box.max.x, tol) << name;
    EXPECT_NEAR(n.max[2], mn.box.max.z, tol) << name;
    auto exact = m.ReadNodeExact(size_t(i));
    ASSERT_TRUE(exact.ok()) << exact.error().message;
    ASSERT_EQ(n.points.size(), exact->size()) << name;
    const auto& md = m.metadata();
    for (size_t k = 0; k < n.points.size(); ++k) {
      const auto& pt = n.points[k];
      const core::Vec3d w = exact->position[k];
      // Exact to the scale: the stored integer is the model's quantised position.
      EXPECT_EQ(pt.q[0], std::llround((w.x - md.origin.x) / md.resolution)) << name << " " << k;
      EXPECT_EQ(pt.q[1], std::llround((w.y - md.origin.y) / md.resolution)) << name << " " << k;
      EXPECT_EQ(pt.q[2], std::llround((w.z - md.origin.z) / md.resolution)) << name << " " << k;
      EXPECT_NEAR(pt.world[0], w.x, md.resolution * 1e-3);
      EXPECT_NEAR(pt.world[1], w.y, md.resolution * 1e-3);
      EXPECT_NEAR(pt.world[2], w.z, md.resolution * 1e-3);
      // Inside the node's box, so Potree's culling and level of detail see it where it is.
      for (int a = 0; a < 3; ++a) {
        EXPECT_GE(pt.world[size_t(a)], n.min[size_t(a)] - tol) << name;
        EXPECT_LE(pt.world[size_t(a)], n.max[size_t(a)] + tol) << name;
      }
      if (exact->has(io::kIntensity)) {
        EXPECT_EQ(pt.intensity, uint16_t(std::lround(double(exact->intensity[k]) * 65535.0)));
      }
      if (exact->has(io::kColor)) {
        EXPECT_EQ(pt.rgb[0], exact->color[k].r);
        EXPECT_EQ(pt.rgb[1], exact->color[k].g);
        EXPECT_EQ(pt.rgb[2], exact->color[k].b);
      }
      if (exact->has(io::kScanIndex)) {
        EXPECT_EQ(pt.source, exact->scan[k]);
      }
    }
    total += n.points.size();
  }
  EXPECT_EQ(total, m.metadata().total_points);
}

std::vector<std::string> Names(const test::PotreeCloud& p) {
  std::vector<std::string> v;
  for (const auto& a : p.attributes) v.push_back(a.name);
  return v;
}

TEST(PotreeExport, ChildIndexSwapsTheXAndZBits) {
  EXPECT_EQ(PotreeChildIndex(0), 0);
  EXPECT_EQ(PotreeChildIndex(1), 4);  // x
  EXPECT_EQ(PotreeChildIndex(2), 2);  // y
  EXPECT_EQ(PotreeChildIndex(4), 1);  // z
  EXPECT_EQ(PotreeChildIndex(3), 6);
  for (int o = 0; o < 8; ++o) EXPECT_EQ(PotreeChildIndex(PotreeChildIndex(o)), o);
}

TEST(PotreeExport, EveryPointBackExactWithIntensityAndColour) {
  TempDir t;
  auto m = Build(t, Points(30000, io::kIntensity | io::kColor, 1), 300);
  ASSERT_GE(m.nodes().size(), 20u);
  auto s = ExportPotree(m, t / "potree");
  ASSERT_TRUE(s.ok()) << s.error().message;
  auto p = test::ReadPotree(t / "potree");
  ExpectSameCloud(m, p);
  EXPECT_EQ(Names(p),
            (std::vector<std::string>{"position", "intensity", "point source id", "rgb"}));
  EXPECT_EQ(p.point_bytes, 22);
  EXPECT_EQ(s->points, 30000u);
  EXPECT_EQ(s->nodes, m.nodes().size());
  EXPECT_EQ(s->octree_bytes, fs::file_size(t / "potree/octree.bin"));
  EXPECT_EQ(s->hierarchy_bytes, fs::file_size(t / "potree/hierarchy.bin"));
  // Metadata that Potree's level of detail uses: a cubic root box holding the bounds, spacing.
  const auto& md = p.metadata;
  const double side =
      md["boundingBox"]["max"][0].get<double>() - md["boundingBox"]["min"][0].get<double>();
  EXPECT_NEAR(md["boundingBox"]["max"][1].get<double>() - md["boundingBox"]["min"][1].get<double>(),
              side, 1e-9);
  EXPECT_NEAR(md["boundingBox"]["max"][2].get<double>() - md["boundingBox"]["min"][2].get<double>(),
              side, 1e-9);
  for (int a = 0; a < 3; ++a) {
    EXPECT_LE(md["boundingBox"]["min"][a].get<double>(),
              md["attributes"][0]["min"][a].get<double>());
    EXPECT_GE(md["boundingBox"]["max"][a].get<double>(),
              md["attributes"][0]["max"][a].get<double>());
  }
  EXPECT_GT(md["spacing"].get<double>(), 0);
  EXPECT_LT(md["spacing"].get<double>(), side);
  EXPECT_EQ(md["hierarchy"]["depth"].get<int>(), s->depth);
  EXPECT_EQ(md["attributes"][1]["max"][0].get<int>(), 65535);  // intensity 1.0
  EXPECT_FALSE(fs::exists(t / "potree/octree.bin.tmp"));
}

TEST(PotreeExport, HierarchyChunksAndProxiesResolveAtEveryStep) {
  TempDir t;
  auto m = Build(t, Points(20000, io::kIntensity, 2), 100);
  int depth = 0;
  for (const auto& n : m.nodes()) depth = std::max(depth, int(n.key.level));
  ASSERT_GE(depth, 3);
  for (int step : {1, 2, 4}) {
    PotreeOptions o;
    o.hierarchy_step = step;
    const std::string dir = t / ("potree-" + std::to_string(step));
    auto s = ExportPotree(m, dir, o);
    ASSERT_TRUE(s.ok()) << s.error().message;
    auto p = test::ReadPotree(dir);
    ExpectSameCloud(m, p);
    EXPECT_EQ(uint64_t(p.proxies_resolved) + 1, s->hierarchy_chunks) << step;
    if (step < depth) {
      EXPECT_GT(s->hierarchy_chunks, 1u) << step;
    }
    EXPECT_EQ(p.metadata["hierarchy"]["stepSize"].get<int>(), step);
    // The first chunk holds the root and at most `step` levels below it.
    EXPECT_LE(p.metadata["hierarchy"]["firstChunkSize"].get<uint64_t>(),
              fs::file_size(dir + "/hierarchy.bin"));
  }
}

TEST(PotreeExport, OnePointModelIsARootLeaf) {
  TempDir t;
  auto m = Build(t, Points(1, 0, 3), 10);
  auto s = ExportPotree(m, t / "potree");
  ASSERT_TRUE(s.ok()) << s.error().message;
  auto p = test::ReadPotree(t / "potree");
  ExpectSameCloud(m, p);
  ASSERT_EQ(p.nodes.size(), 1u);
  EXPECT_EQ(p.nodes.at("r").type, 1);
  EXPECT_EQ(fs::file_size(t / "potree/hierarchy.bin"), 22u);
  EXPECT_EQ(Names(p), (std::vector<std::string>{"position", "point source id"}));
}

TEST(PotreeExport, IdenticalPointsInOneDeepLeaf) {
  TempDir t;
  io::PointChunk c = Points(50, io::kIntensity, 4);
  for (int i = 0; i < 500; ++i) c.append_from(c, 0);  // 501 copies of one point
  auto m = Build(t, std::move(c), 20);
  auto s = ExportPotree(m, t / "potree");
  ASSERT_TRUE(s.ok()) << s.error().message;
  ExpectSameCloud(m, test::ReadPotree(t / "potree"));
}

TEST(PotreeExport, UnwritableOutputIsAOneLineError) {
  TempDir t;
  auto m = Build(t, Points(100, 0, 5), 10);
  { std::ofstream(t / "file") << "x"; }
  auto s = ExportPotree(m, t / "file");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("file"), std::string::npos) << s.error().message;
  EXPECT_EQ(s.error().message.find('\n'), std::string::npos);
}

}  // namespace
}  // namespace pw::exporter
