#include "soi/cut_cache.h"

#include <gtest/gtest.h>

#include <chrono>
#include <random>
#include <thread>

#include "small_soi.h"

namespace pw::soi {
namespace {

const OmniCamera kCam = test::kSmallCam;

std::unique_ptr<SoiReader> MakeFile(int nx, int ny) { return test::MakeSmallSoi(nx, ny, "cut"); }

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

TEST(CutCache, ThrottledReadsTakeAtLeastTheirBytesOverTheRate) {
  auto reader = MakeFile(6, 5);
  uint64_t total = 0;
  for (const auto& n : reader->index().nodes) total += n.size;
  ASSERT_GT(total, 0u);
  // 0.2 s for the whole file: a lower bound from sleep_until, not a timing of the machine.
  reader->SetReadBytesPerSecond(total * 5);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(reader->DecodeAll(nullptr));
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(s, 0.2 - 1e-3);
  EXPECT_EQ(reader->frame_bytes_read(), total);
}

TEST(CutCache, InvariantsHoldWhileItsThreadFetchesThrottled) {
  auto reader = MakeFile(12, 10);
  uint64_t total = 0;
  for (const auto& n : reader->index().nodes) total += n.size;
  // About 2 s to read every frame once: the thread is mid-read most of the time.
  reader->SetReadBytesPerSecond(total / 2);
  const uint64_t image = uint64_t(kCam.width) * kCam.height * 3;
  CutCacheOptions o;
  o.capacity_bytes = 20 * image;
  o.sigma = 0.3;
  o.rate_hz = 50;
  o.max_fetches_per_update = 4;
  auto cache = CutCache::Create(*reader, o);
  ASSERT_TRUE(cache) << cache.error().message;
  Observer obs{{1.0, 0.8, 1.5}, {0.8, 0.6, 0}, {1, 0, 0}};
  (*cache)->SetObserver(obs);
  (*cache)->Start();
  for (int step = 0; step < 150; ++step) {
    obs.position += obs.velocity * 0.01;
    if (obs.position.x < 1.0 || obs.position.x > 2.1) obs.velocity.x = -obs.velocity.x;
    if (obs.position.y < 0.8 || obs.position.y > 1.7) obs.velocity.y = -obs.velocity.y;
    (*cache)->SetObserver(obs);
    const auto inv = (*cache)->CheckInvariants();
    ASSERT_TRUE(inv) << "step " << step << ": " << inv.error().message;
    const auto cut = (*cache)->Cut();
    for (const auto& e : cut) ASSERT_TRUE(e.image) << "node " << e.node;
    EXPECT_LE((*cache)->Stats().bytes, o.capacity_bytes);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  (*cache)->Stop();
  EXPECT_TRUE((*cache)->ThreadStatus());
  EXPECT_TRUE((*cache)->CheckInvariants());
  const CutStats st = (*cache)->Stats();
  EXPECT_GT(st.fetched, 1u);
  EXPECT_GT(st.evicted, 0u);
  // Every frame read went through this cache (and the root's at Create).
  EXPECT_EQ(st.bytes_read, reader->frame_bytes_read());
  // Stop() returns with the thread gone: nothing changes afterwards.
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ((*cache)->Stats().fetched, st.fetched);
}

TEST(CutCache, FillLoadsUntilNothingIsWorthFetching) {
  auto reader = MakeFile(6, 5);
  CutCacheOptions o;
  o.capacity_bytes = 1ull << 30;
  o.max_fetches_per_update = 3;  // several updates are needed
  auto cache = CutCache::Create(*reader, o);
  ASSERT_TRUE(cache);
  ASSERT_TRUE((*cache)->Fill());
  EXPECT_EQ((*cache)->Stats().cached, reader->index().nodes.size());
  EXPECT_GT((*cache)->Stats().updates, 1u);
}

}  // namespace
}  // namespace pw::soi
