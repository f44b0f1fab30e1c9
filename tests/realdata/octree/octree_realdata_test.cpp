// ../shared/data/autzen-las: oct-add of an adjacent tile (just beyond the old root's cube) holding
// 10% of the points keeps the grown levels a fair sample (skipped when the folder is absent).
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "../../unit/octree/test_util.h"
#include "io/reader.h"
#include "octree/builder.h"
#include "octree/verify.h"

namespace pw::octree {
namespace {

const std::string kLas = std::string(PW_SOURCE_DIR) + "/../shared/data/autzen-las/autzen_trim.las";

TEST(OctAddRealData, AdjacentTileGetsItsShareOfTheGrownLevels) {
  if (!std::filesystem::exists(kLas)) GTEST_SKIP() << "real data not present: " << kLas;
  auto reader = io::OpenPointReader(kLas);
  ASSERT_TRUE(reader.ok()) << reader.error().message;
  io::PointChunk all, c;
  all.attributes = (*reader)->info().attributes & io::kIntensity;
  for (;;) {
    auto got = (*reader)->Read(c, 1 << 16);
    ASSERT_TRUE(got.ok()) << got.error().message;
    if (*got == 0) break;
    for (size_t i = 0; i < c.size(); ++i) {
      all.position.push_back(c.position[i]);
      if (all.has(io::kIntensity)) all.intensity.push_back(c.intensity[i]);
    }
  }
  ASSERT_GT(all.size(), 100000u);
  core::Box3d b;
  for (const auto& p : all.position) b.extend(p);
  test::TempDir t;
  BuildOptions o = test::SmallOptions(5000);
  o.resolution = 1e-3;
  ASSERT_TRUE(BuildModel({ChunkInput("autzen", all)}, t / "m", o).ok());
  const core::Box3d cube = test::OpenOrDie(t / "m").metadata().cube;
  // Every ninth point, moved along x to just beyond the old root's cube: 10% of the union.
  io::PointChunk tile;
  tile.attributes = all.attributes;
  const double dx = cube.max.x - b.min.x + 1.0;
  for (size_t i = 0; i < all.size(); i += 9) {
    tile.position.push_back({all.position[i].x + dx, all.position[i].y, all.position[i].z});
    if (tile.has(io::kIntensity)) tile.intensity.push_back(all.intensity[i]);
  }
  auto r = AddToModel(t / "m", {ChunkInput("tile", tile)}, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_GE(r->growth_steps, 1);
  VerifyReport rep = VerifyModel(t / "m");
  EXPECT_TRUE(rep.ok());
  auto m = test::OpenOrDie(t / "m");
  EXPECT_EQ(m.metadata().total_points, all.size() + tile.size());
  const double share = double(tile.size()) / double(all.size() + tile.size());
  auto shares = test::ScanShares(m, 1);
  EXPECT_NEAR(shares[0].OwnFraction(), share, 0.03);
  // Every level above the old root: its points are the tile's share of the union, +- 3 points.
  for (int level = 0; level < r->growth_steps; ++level) {
    uint64_t own = 0, total = 0, sub = 0, sub_total = 0;
    for (size_t i = 0; i < m.nodes().size(); ++i)
      if (m.nodes()[i].key.level == level) {
        own += shares[i].own, total += shares[i].own_total;
        sub += shares[i].sub, sub_total += shares[i].sub_total;
      }
    EXPECT_EQ(total, 5000u) << "level " << level;
    EXPECT_NEAR(double(own) / double(total), share, 0.03) << "level " << level;
  }
  std::printf("autzen: tile share %.3f, root %.3f, %d growth steps\n", share,
              shares[0].OwnFraction(), r->growth_steps);
}

}  // namespace
}  // namespace pw::octree
