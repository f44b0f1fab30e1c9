// COPC export and LAZ compressor 3 read by independent software: a model built with the real
// pw-prep (oct-gen) is exported with export-copc and read by the `copc` npm package under node
// (tests/interop/copc_read.js), which walks the hierarchy and decodes every node with laz-perf;
// every node's points (position, intensity, colour) must be the model node's. A LAS 1.4
// format-7 file converted to LAZ (compressor 3) by `pw-prep convert` is decoded by laz-perf's
// file reader to the LAS file's records, byte for byte. Label: interop. Needs node and npm
// (once, for the packages); missing ones skip, or fail under PW_REQUIRE_TOOLS=1.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

#include "io/writer.h"
#include "octree/model.h"
#include "require.h"
#include "tools.h"

namespace pw::interop {
namespace {

namespace fs = std::filesystem;

using test::HaveTool;
using test::Slurp;

// A tilted, wavy sheet and a ball, at UTM-like coordinates, with intensity and colour.
io::PointChunk Cloud() {
  io::PointChunk c;
  c.attributes = io::kIntensity | io::kColor;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < 24000; ++i) {
    const double x = 40 * u(rng), y = 25 * u(rng);
    c.position.push_back({480000 + x, 5400000 + y, 210 + 0.2 * x + std::sin(y)});
    c.intensity.push_back(float(i % 1000) / 999.f);
    c.color.push_back({uint16_t(x * 1600), uint16_t(y * 2600), uint16_t(i % 65536)});
  }
  for (int i = 0; i < 8000; ++i) {
    const double z = 2 * u(rng) - 1, a = 2 * M_PI * u(rng), r = std::sqrt(1 - z * z);
    c.position.push_back(
        {480030 + 3 * r * std::cos(a), 5400010 + 3 * r * std::sin(a), 220 + 3 * z});
    c.intensity.push_back(0.5f);
    c.color.push_back({60000, 1000, uint16_t(i)});
  }
  return c;
}

TEST(CopcInterop, CopcPackageReadsEveryNodeAndLazPerfDecodesCompressor3) {
  if (!HaveTool("node")) PW_SKIP_UNLESS_REQUIRED("TOOLS", "node not found (deploy/setup.sh)");
  const std::string modules = test::NpmModules();
  if (!test::HaveNpmPackages({"copc", "laz-perf"})) {
    if (!HaveTool("npm")) PW_SKIP_UNLESS_REQUIRED("TOOLS", "npm not found (deploy/setup.sh)");
    ASSERT_EQ(test::InstallNpmPackages(), 0) << "tests/interop/npm_install.sh " << modules;
  }
  const std::string dir =
      (fs::temp_directory_path() / ("pw-copc-interop-" + std::to_string(::getpid()))).string();
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = std::string(PW_BINARY_DIR) + "/bin/";
  const std::string err = dir + "/err.txt";
  auto run = [&](const std::string& cmd) { return std::system((cmd + " 2> " + err).c_str()); };

  io::WriterOptions wo;
  wo.attributes = io::kIntensity | io::kColor;
  {
    auto w = io::CreatePointWriter(dir + "/cloud.ply", wo);
    ASSERT_TRUE(w.ok()) << w.error().message;
    ASSERT_TRUE((*w)->Write(Cloud()).ok());
    ASSERT_TRUE((*w)->Close().ok());
  }
  ASSERT_EQ(run(bin + "pw-prep oct-gen " + dir + "/cloud.ply -o " + dir +
                "/model --capacity 1500 > /dev/null"),
            0)
      << Slurp(err);
  ASSERT_EQ(run(bin + "pw-prep export-copc " + dir + "/model -o " + dir +
                "/cloud.copc.laz --json > " + dir + "/export.json"),
            0)
      << Slurp(err);
  // The LAZ compressor 3 check: PLY -> LAS 1.4 format 7 -> LAZ with the records kept.
  ASSERT_EQ(run(bin + "pw-prep convert " + dir + "/cloud.ply -o " + dir + "/cloud.las > /dev/null"),
            0)
      << Slurp(err);
  ASSERT_EQ(run(bin + "pw-prep convert " + dir + "/cloud.las -o " + dir + "/cloud.laz --json > " +
                dir + "/convert.json"),
            0)
      << Slurp(err);
  const auto conv = nlohmann::json::parse(Slurp(dir + "/convert.json"));
  EXPECT_EQ(conv["laz_compressor"], 3);
  EXPECT_EQ(conv["point_format"], 7);

  ASSERT_EQ(run("node " + std::string(PW_SOURCE_DIR) + "/tests/interop/copc_read.js " + modules +
                " " + dir + "/cloud.copc.laz " + dir + "/read.json " + dir + "/cloud.laz " + dir +
                "/cloud.las"),
            0)
      << Slurp(err);
  const auto ex = nlohmann::json::parse(Slurp(dir + "/export.json"));
  const auto js = nlohmann::json::parse(Slurp(dir + "/read.json"));

  auto model = octree::Model::Open(dir + "/model");
  ASSERT_TRUE(model.ok()) << model.error().message;
  const auto& nodes = model->nodes();
  ASSERT_GT(nodes.size(), 8u);
  EXPECT_EQ(ex["nodes"].get<size_t>(), nodes.size());
  EXPECT_EQ(js["header"]["pointCount"].get<uint64_t>(), model->metadata().total_points);
  EXPECT_EQ(js["header"]["pointDataRecordFormat"].get<int>(), 7);
  // copc's cube is the model's root cube.
  const core::Box3d cube = model->metadata().cube;
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(js["info"]["cube"][a].get<double>(), cube.min[a], 1e-6);
    EXPECT_NEAR(js["info"]["cube"][a + 3].get<double>(), cube.max[a], 1e-6);
  }
  ASSERT_EQ(js["nodes"].size(), nodes.size());
  const double res = model->metadata().resolution;
  uint64_t points = 0;
  for (size_t i = 0; i < nodes.size(); ++i) {
    const octree::Node& n = nodes[i];
    const std::string key = std::to_string(n.key.level) + "-" + std::to_string(n.key.x) + "-" +
                            std::to_string(n.key.y) + "-" + std::to_string(n.key.z);
    ASSERT_TRUE(js["nodes"].contains(key)) << key;
    const auto& jn = js["nodes"][key];
    ASSERT_EQ(jn["pointCount"].get<uint64_t>(), n.point_count) << key;
    auto pts = model->ReadNodeExact(i);
    ASSERT_TRUE(pts.ok()) << pts.error().message;
    ASSERT_EQ(jn["points"].size(), pts->size()) << key;
    for (size_t k = 0; k < pts->size(); ++k) {
      const auto& p = jn["points"][k];
      for (int a = 0; a < 3; ++a)  // copc.js scales in double: exact to far below the resolution
        ASSERT_NEAR(p[a].get<double>(), pts->position[k][a], res * 1e-3) << key << " point " << k;
      ASSERT_EQ(p[3].get<long>(), std::lround(pts->intensity[k] * 65535.0)) << key;
      ASSERT_EQ(p[5].get<int>(), pts->color[k].r) << key;
      ASSERT_EQ(p[6].get<int>(), pts->color[k].g) << key;
      ASSERT_EQ(p[7].get<int>(), pts->color[k].b) << key;
    }
    points += pts->size();
  }
  EXPECT_EQ(points, model->metadata().total_points);
  ASSERT_TRUE(js.contains("lazperf"));
  EXPECT_EQ(js["lazperf"]["points"].get<uint64_t>(), 32000u);
  EXPECT_EQ(js["lazperf"]["recordLength"].get<int>(), 36);
  EXPECT_TRUE(js["lazperf"]["same"].get<bool>())
      << "laz-perf decodes cloud.laz to other records than cloud.las holds";
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pw::interop
