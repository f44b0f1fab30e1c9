// export-copc (pw::export, docs/formats/copc.md): the COPC file read back by our own reader
// (io::ReadCopcHierarchy and the LAZ decoder) holds one hierarchy entry per model node with the
// node's voxel key, and each entry's chunk decodes to exactly the node's points and attributes;
// the COPC info describes the model's root cube; bad input and damaged files are clear errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "export/copc.h"
#include "export_model.h"
#include "io/copc.h"
#include "io/reader.h"
#include "octree/builder.h"
#include "octree/format.h"
#include "octree/input.h"
#include "octree/model.h"
#include "tools.h"

namespace pw::exporter {
namespace {

namespace fs = std::filesystem;

// The shared scaffolding (tests/support), under the names these tests use.
class TempDir : public ::pw::test::TempDir {
 public:
  TempDir() : ::pw::test::TempDir("pw-copc-test") {}
};

io::PointChunk Points(size_t n, uint32_t attributes, uint32_t seed) {
  return ::pw::test::UtmPoints(n, attributes, seed);
}

octree::Model Build(const TempDir& t, io::PointChunk c, uint32_t capacity) {
  return ::pw::test::BuildTestModel(t, std::move(c), capacity);
}

void ExpectRoundTrip(uint32_t attributes, size_t n, uint32_t capacity) {
  TempDir t;
  const octree::Model model = Build(t, Points(n, attributes, 3 + attributes), capacity);
  const std::string path = t / "m.copc.laz";
  auto sum = ExportCopc(model, path);
  ASSERT_TRUE(sum.ok()) << sum.error().message;
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  const auto& nodes = model.nodes();
  EXPECT_EQ(sum->points, n);
  EXPECT_EQ(sum->nodes, nodes.size());
  const bool color = attributes & io::kColor;
  EXPECT_EQ(sum->point_format, color ? 7 : 6);

  auto file = io::ReadCopcHierarchy(path);
  ASSERT_TRUE(file.ok()) << file.error().message;
  EXPECT_EQ(file->points, n);
  EXPECT_EQ(file->point_format, color ? 7 : 6);
  ASSERT_EQ(file->nodes.size(), nodes.size());
  // The info's cube is the model's root cube.
  const core::Box3d cube = model.metadata().cube;
  for (int a = 0; a < 3; ++a) {
    EXPECT_DOUBLE_EQ(file->info.center[a] - file->info.halfsize, cube.min[a]);
    EXPECT_DOUBLE_EQ(file->info.center[a] + file->info.halfsize, cube.max[a]);
  }
  EXPECT_GT(file->info.spacing, 0);

  // All points through the LAZ reader, in file order (the chunks follow the entries).
  auto reader = io::OpenPointReader(path);
  ASSERT_TRUE(reader.ok()) << reader.error().message;
  io::PointChunk all;
  ASSERT_TRUE((*reader)->Read(all, n + 1).ok());
  ASSERT_EQ(all.size(), n);
  size_t at = 0;
  uint64_t expect_offset = 0;
  for (size_t i = 0; i < nodes.size(); ++i) {
    const io::CopcEntry& e = file->nodes[i];
    const octree::Node& nd = nodes[i];
    EXPECT_EQ(e.key,
              (io::CopcKey{nd.key.level, int32_t(nd.key.x), int32_t(nd.key.y), int32_t(nd.key.z)}));
    ASSERT_EQ(uint64_t(e.point_count), nd.point_count);
    if (expect_offset) {
      EXPECT_EQ(e.offset, expect_offset);  // chunks back to back
    }
    expect_offset = e.offset + uint64_t(e.bytes);
    auto pts = model.ReadNodeExact(i);
    ASSERT_TRUE(pts.ok()) << pts.error().message;
    for (size_t k = 0; k < pts->size(); ++k, ++at) {
      ASSERT_EQ(all.position[at], pts->position[k]) << "node " << i << " point " << k;
      if (attributes & io::kIntensity) {
        ASSERT_EQ(std::lround(all.intensity[at] * 65535.0),
                  std::lround(pts->intensity[k] * 65535.0));
      }
      if (color) {
        ASSERT_EQ(all.color[at].r, pts->color[k].r);
        ASSERT_EQ(all.color[at].g, pts->color[k].g);
        ASSERT_EQ(all.color[at].b, pts->color[k].b);
      }
      // The point lies in its voxel's cube (closed at the root's max faces).
      const core::Box3d b = nd.box;
      for (int a = 0; a < 3; ++a) {
        ASSERT_GE(all.position[at][a], b.min[a]);
        ASSERT_LE(all.position[at][a], b.max[a]);
      }
    }
  }
  EXPECT_EQ(at, n);
}

TEST(CopcExport, ColourAndIntensityRoundTrip) {
  ExpectRoundTrip(io::kIntensity | io::kColor, 30000, 2000);
}
TEST(CopcExport, IntensityOnlyIsFormat6) { ExpectRoundTrip(io::kIntensity, 8000, 1000); }
TEST(CopcExport, OneNodeModel) { ExpectRoundTrip(io::kColor, 500, 10000); }

using ::pw::test::Slurp;
void Spill(const std::string& p, const std::string& b) { std::ofstream(p, std::ios::binary) << b; }

TEST(CopcExport, DamagedFilesAreOneLineErrors) {
  TempDir t;
  const octree::Model model = Build(t, Points(6000, io::kColor, 9), 1000);
  const std::string path = t / "m.copc.laz";
  ASSERT_TRUE(ExportCopc(model, path).ok());
  const std::string good = Slurp(path);
  auto info = io::ReadCopcHierarchy(path);
  ASSERT_TRUE(info.ok());
  const size_t hier = size_t(info->info.root_hier_offset);
  auto expect_error = [&](const std::string& bytes, const std::string& what) {
    const std::string bad = t / "bad.copc.laz";
    Spill(bad, bytes);
    auto r = io::ReadCopcHierarchy(bad);
    ASSERT_FALSE(r.ok()) << what;
    EXPECT_NE(r.error().message.find(bad), std::string::npos) << r.error().message;
    EXPECT_EQ(r.error().message.find('\n'), std::string::npos) << r.error().message;
  };
  expect_error(good.substr(0, 300), "truncated header");
  expect_error(good.substr(0, hier + 40), "truncated hierarchy");
  std::string b = good;
  b[375 + 2] = 'x';  // not the COPC info VLR
  expect_error(b, "info VLR");
  b = good;
  int32_t level = 40;
  std::memcpy(&b[hier], &level, 4);
  expect_error(b, "voxel key level");
  b = good;
  int32_t count = -2;
  std::memcpy(&b[hier + 28], &count, 4);
  expect_error(b, "point count");
  b = good;
  uint64_t off = good.size() + 10;
  std::memcpy(&b[hier + 16], &off, 8);
  expect_error(b, "chunk offset");
  b = good;
  b[104] = 10;  // numbers in messages are written as digits (10 is not a line feed)
  expect_error(b, "point format");
  auto r = io::ReadCopcHierarchy(t / "bad.copc.laz");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("(byte is 10)"), std::string::npos) << r.error().message;
  b = good;
  level = 2;
  int32_t x = 9;  // outside level 2
  std::memcpy(&b[hier], &level, 4);
  std::memcpy(&b[hier + 4], &x, 4);
  Spill(t / "bad.copc.laz", b);
  r = io::ReadCopcHierarchy(t / "bad.copc.laz");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("invalid voxel key 2-9-0-0"), std::string::npos)
      << r.error().message;
}

TEST(CopcWriter, RejectsBadKeysAndMissingRoot) {
  TempDir t;
  io::CopcParams p;
  p.point_format = 6;
  p.record_length = 30;
  p.halfsize = 1;
  auto w = io::CopcWriter::Create(t / "a.copc.laz", p);
  ASSERT_TRUE(w.ok()) << w.error().message;
  uint8_t rec[30] = {};
  EXPECT_FALSE((*w)->AddNode({1, 2, 0, 0}, rec, 1).ok());   // x outside level 1
  EXPECT_FALSE((*w)->AddNode({32, 0, 0, 0}, rec, 1).ok());  // too deep
  EXPECT_TRUE((*w)->AddNode({1, 1, 0, 1}, rec, 1).ok());
  EXPECT_FALSE((*w)->AddNode({1, 1, 0, 1}, rec, 1).ok());  // twice
  auto f = (*w)->Finish();
  ASSERT_FALSE(f.ok());
  EXPECT_NE(f.error().message.find("root"), std::string::npos) << f.error().message;
  EXPECT_FALSE(fs::exists(t / "a.copc.laz"));  // nothing half-written left at the path
  p.point_format = 3;
  EXPECT_FALSE(io::CopcWriter::Create(t / "b.copc.laz", p).ok());
}

TEST(CopcFormat, PageAndInfoRoundTrip) {
  std::vector<io::CopcEntry> e = {
      {{0, 0, 0, 0}, 1234, 99, 10}, {{3, 7, 0, 5}, 0, 0, 0}, {{1, 1, 1, 1}, 555, 64, -1}};
  auto b = io::EncodeCopcPage(e);
  ASSERT_EQ(b.size(), 3 * io::kCopcEntryBytes);
  auto back = io::ParseCopcPage(b.data(), b.size(), "page");
  ASSERT_TRUE(back.ok()) << back.error().message;
  for (size_t i = 0; i < e.size(); ++i) {
    EXPECT_EQ((*back)[i].key, e[i].key);
    EXPECT_EQ((*back)[i].offset, e[i].offset);
    EXPECT_EQ((*back)[i].bytes, e[i].bytes);
    EXPECT_EQ((*back)[i].point_count, e[i].point_count);
  }
  EXPECT_FALSE(io::ParseCopcPage(b.data(), b.size() - 1, "page").ok());
  io::CopcInfo i;
  i.center[0] = 1.5;
  i.center[2] = -3;
  i.halfsize = 8;
  i.spacing = 0.25;
  i.root_hier_offset = 77;
  i.root_hier_size = 64;
  i.gpstime_max = 9;
  auto ib = io::EncodeCopcInfo(i);
  auto ip = io::ParseCopcInfo(ib.data(), ib.size(), "info");
  ASSERT_TRUE(ip.ok());
  EXPECT_EQ(ip->center[0], 1.5);
  EXPECT_EQ(ip->center[2], -3);
  EXPECT_EQ(ip->halfsize, 8);
  EXPECT_EQ(ip->spacing, 0.25);
  EXPECT_EQ(ip->root_hier_offset, 77u);
  EXPECT_EQ(ip->root_hier_size, 64u);
  EXPECT_EQ(ip->gpstime_max, 9);
  i.halfsize = NAN;
  ib = io::EncodeCopcInfo(i);
  EXPECT_FALSE(io::ParseCopcInfo(ib.data(), ib.size(), "info").ok());
}

}  // namespace
}  // namespace pw::exporter
