#include "soi/cut_cache.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "soi/build.h"
#include "synthetic_room.h"

namespace pw::soi {
namespace {

const OmniCamera kCam{OmniModel::kEquirectangular, 32, 16};

std::unique_ptr<SoiReader> MakeFile(int nx, int ny) {
  const test::Room room;
  const auto poses = test::GridPoses(nx, ny, 1.0, 0.8, 0.1);
  std::vector<Pixels8> images;
  for (const auto& p : poses) images.push_back(room.Render(kCam, p));
  SoiIndex index;
  std::vector<std::vector<uint8_t>> frames;
  auto s = EncodeSoi(
      kCam, poses, [&](int v) -> core::Result<Pixels8> { return images[size_t(v)]; },
      room.MakeProxy(), BuildOptions{}, index, frames);
  EXPECT_TRUE(s);
  const auto path = (std::filesystem::temp_directory_path() /
                     ("pw_soi_cut_" + std::to_string(nx) + "x" + std::to_string(ny) + ".soi"))
                        .string();
  EXPECT_TRUE(WriteSoi(path, index, frames));
  auto r = SoiReader::Open(path);
  EXPECT_TRUE(r);
  return std::move(r).value();
}

TEST(CutCache, InvariantsHoldAfterEveryUpdateAlongAWalk) {
  auto reader = MakeFile(12, 10);
  const uint64_t image = uint64_t(kCam.width) * kCam.height * 3;
  CutCacheOptions o;
  o.capacity_bytes = 20 * image;  // a sixth of the 120 images
  o.sigma = 0.3;
  o.max_fetches_per_update = 4;
  auto cache = CutCache::Create(*reader, o);
  ASSERT_TRUE(cache) << cache.error().message;
  ASSERT_TRUE((*cache)->CheckInvariants());
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  Observer obs{{1.0, 0.8, 1.5}, {0.4, 0.3, 0}, {1, 0, 0}};
  uint64_t evicted = 0;
  for (int step = 0; step < 200; ++step) {
    obs.position += obs.velocity * 0.05;
    if (obs.position.x < 1.0 || obs.position.x > 2.1) obs.velocity.x = -obs.velocity.x;
    if (obs.position.y < 0.8 || obs.position.y > 1.7) obs.velocity.y = -obs.velocity.y;
    obs.view = {std::cos(step * 0.1), std::sin(step * 0.1), 0};
    obs.velocity.x += 0.05 * u(rng);
    (*cache)->SetObserver(obs);
    ASSERT_TRUE((*cache)->Update());
    const auto inv = (*cache)->CheckInvariants();
    ASSERT_TRUE(inv) << "step " << step << ": " << inv.error().message;
    EXPECT_LE((*cache)->Stats().bytes, o.capacity_bytes);
    evicted = (*cache)->Stats().evicted;
    EXPECT_GE((*cache)->QualityRatio(obs.position.x, obs.position.y), 1.0 - 1e-12);
  }
  EXPECT_GT(evicted, 0u);  // the walk moved the cut around
}

TEST(CutCache, EverythingCachedGivesRatioOne) {
  auto reader = MakeFile(6, 5);
  CutCacheOptions o;
  o.capacity_bytes = 1ull << 30;
  auto cache = CutCache::Create(*reader, o);
  ASSERT_TRUE(cache);
  for (int i = 0; i < 20; ++i) ASSERT_TRUE((*cache)->Update());
  ASSERT_TRUE((*cache)->CheckInvariants());
  EXPECT_EQ((*cache)->Stats().cached, reader->index().nodes.size());
  EXPECT_EQ((*cache)->Cut().size(), 30u);
  // The cut images are the decoded images.
  std::vector<Pixels8> decoded(reader->index().nodes.size());
  ASSERT_TRUE(reader->DecodeAll([&](int n, const Pixels8& img) { decoded[size_t(n)] = img; }));
  for (const auto& e : (*cache)->Cut())
    EXPECT_EQ(e.image->data, decoded[size_t(reader->Owner(e.node))].data);
  for (double x : {1.0, 1.23, 1.5, 3.0})
    for (double y : {0.8, 1.01, 1.2, -1.0}) EXPECT_DOUBLE_EQ((*cache)->QualityRatio(x, y), 1.0);
}

TEST(CutCache, RunsOnItsOwnThread) {
  auto reader = MakeFile(6, 5);
  CutCacheOptions o;
  o.capacity_bytes = 1ull << 30;
  o.rate_hz = 200;
  auto cache = CutCache::Create(*reader, o);
  ASSERT_TRUE(cache);
  (*cache)->SetObserver({{1.2, 1.0, 1.5}, {}, {1, 0, 0}});
  (*cache)->Start();
  for (int i = 0; i < 400 && (*cache)->Stats().cached < reader->index().nodes.size(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  (*cache)->Stop();
  EXPECT_EQ((*cache)->Stats().cached, reader->index().nodes.size());
  EXPECT_TRUE((*cache)->CheckInvariants());
}

}  // namespace
}  // namespace pw::soi
