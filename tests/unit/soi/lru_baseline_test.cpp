#include "soi/lru_baseline.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>
#include <thread>

#include "small_soi.h"

namespace pw::soi {
namespace {

const uint64_t kImage = uint64_t(test::kSmallCam.width) * test::kSmallCam.height * 3;

// The 3 nearest leaves' owners by brute force over the node table.
std::vector<int> Nearest3(const SoiReader& r, double x, double y) {
  std::vector<std::pair<double, int>> d;
  const auto& nodes = r.index().nodes;
  for (size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].tree.leaf())
      d.push_back({std::hypot(nodes[i].pose.position.x - x, nodes[i].pose.position.y - y),
                   r.Owner(int(i))});
  std::sort(d.begin(), d.end());
  return {d[0].second, d[1].second, d[2].second};
}

TEST(LruBaseline, LoadsTheThreeNearestAndTheirReferencesOnDemand) {
  auto reader = test::MakeSmallSoi(8, 6, "lru");
  LruOptions o;
  o.capacity_bytes = 1ull << 30;
  auto lru = LruBaseline::Create(*reader, o);
  ASSERT_TRUE(lru) << lru.error().message;
  const auto& nodes = reader->index().nodes;
  // A viewpoint whose image is P-coded, so that its I-frame must be read first.
  int leaf = -1;
  for (size_t i = 0; i < nodes.size() && leaf < 0; ++i)
    if (nodes[i].tree.leaf() &&
        nodes[size_t(reader->Owner(int(i)))].tree.kind == FrameKind::kPredicted)
      leaf = int(i);
  ASSERT_GE(leaf, 0);
  const double x = nodes[size_t(leaf)].pose.position.x + 0.01;
  const double y = nodes[size_t(leaf)].pose.position.y + 0.02;
  const std::vector<int> want = Nearest3(*reader, x, y);
  EXPECT_EQ((*lru)->Wanted(x, y), want);

  // Nothing resident yet: the frame is missing and has no images.
  LruFrame f = (*lru)->Use(x, y);
  EXPECT_TRUE(f.missing);
  EXPECT_TRUE(f.images.empty());
  EXPECT_TRUE(std::isinf(f.ratio));

  (*lru)->Request(x, y);
  ASSERT_TRUE((*lru)->Load());
  f = (*lru)->Use(x, y);
  EXPECT_FALSE(f.missing);
  EXPECT_EQ(f.images, want);
  EXPECT_DOUBLE_EQ(f.ratio, 1.0);
  ASSERT_TRUE((*lru)->CheckInvariants());

  // The frames read are the wanted images and the I-frames their P-frames predict from, once.
  std::set<int> frames(want.begin(), want.end());
  std::set<int> refs;
  for (int w : want)
    if (nodes[size_t(w)].tree.kind == FrameKind::kPredicted) {
      const int r = reader->Owner(nodes[size_t(w)].tree.reference);
      frames.insert(r);
      if (!std::count(want.begin(), want.end(), r)) refs.insert(r);
    }
  ASSERT_FALSE(refs.empty());
  uint64_t bytes = 0;
  for (int n : frames) bytes += nodes[size_t(n)].size;
  const LruStats st = (*lru)->Stats();
  EXPECT_EQ(st.bytes_read, bytes);
  EXPECT_EQ(st.frames_read, frames.size());
  EXPECT_EQ(reader->frame_bytes_read(), bytes);
  EXPECT_GE(st.reference_loads, 1u);
  EXPECT_EQ(st.resident, frames.size());
  EXPECT_EQ(st.bytes, frames.size() * kImage);

  // The decoded images are the file's.
  std::vector<Pixels8> decoded(nodes.size());
  ASSERT_TRUE(reader->DecodeAll([&](int n, const Pixels8& img) { decoded[size_t(n)] = img; }));
  ASSERT_EQ(f.pixels.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    ASSERT_TRUE(f.pixels[i]);
    EXPECT_EQ(f.pixels[i]->data, decoded[size_t(f.images[i])].data) << "node " << f.images[i];
  }
}

TEST(LruBaseline, StaysWithinItsCapacityAlongAWalk) {
  auto reader = test::MakeSmallSoi(8, 6, "lru");
  LruOptions o;
  o.capacity_bytes = 6 * kImage;
  auto lru = LruBaseline::Create(*reader, o);
  ASSERT_TRUE(lru);
  for (int step = 0; step <= 60; ++step) {
    const double x = 1.0 + 0.7 * step / 60.0, y = 0.8 + 0.5 * std::sin(step * 0.2);
    (*lru)->Request(x, y);
    ASSERT_TRUE((*lru)->Load());
    const LruFrame f = (*lru)->Use(x, y);
    EXPECT_FALSE(f.missing) << "step " << step;
    EXPECT_DOUBLE_EQ(f.ratio, 1.0);
    const auto inv = (*lru)->CheckInvariants();
    ASSERT_TRUE(inv) << "step " << step << ": " << inv.error().message;
    EXPECT_LE((*lru)->Stats().bytes, o.capacity_bytes);
  }
  EXPECT_GT((*lru)->Stats().evicted, 0u);
}

TEST(LruBaseline, AFrameBeforeItsImagesArriveIsMissingAndFartherAway) {
  auto reader = test::MakeSmallSoi(8, 6, "lru");
  LruOptions o;
  o.capacity_bytes = 1ull << 30;
  auto lru = LruBaseline::Create(*reader, o);
  ASSERT_TRUE(lru);
  (*lru)->Request(1.05, 0.85);
  ASSERT_TRUE((*lru)->Load());
  // Throttled so that the frames the next request needs take about 0.5 s: the frame right
  // after the request cannot have its images.
  const auto& nodes = reader->index().nodes;
  uint64_t need = 0;
  for (int w : Nearest3(*reader, 1.65, 1.25)) {
    need += nodes[size_t(w)].size;
    if (nodes[size_t(w)].tree.kind == FrameKind::kPredicted)
      need += nodes[size_t(reader->Owner(nodes[size_t(w)].tree.reference))].size;
  }
  reader->SetReadBytesPerSecond(std::max<uint64_t>(1, need * 2));
  (*lru)->Start();
  (*lru)->Request(1.65, 1.25);
  const LruFrame early = (*lru)->Use(1.65, 1.25);
  EXPECT_TRUE(early.missing);
  EXPECT_GT(early.ratio, 2.0);  // the resident images are about 0.7 m away, the wanted 0.05 m
  LruFrame late = early;
  for (int i = 0; i < 600 && late.missing; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    late = (*lru)->Use(1.65, 1.25);
  }
  (*lru)->Stop();
  EXPECT_TRUE((*lru)->ThreadStatus());
  EXPECT_FALSE(late.missing);
  EXPECT_DOUBLE_EQ(late.ratio, 1.0);
}

TEST(LruBaseline, RejectsACapacityBelowFourImages) {
  auto reader = test::MakeSmallSoi(8, 6, "lru");
  LruOptions o;
  o.capacity_bytes = 4 * kImage - 1;
  auto lru = LruBaseline::Create(*reader, o);
  ASSERT_FALSE(lru);
  EXPECT_NE(lru.error().message.find("holds fewer than 4 images"), std::string::npos)
      << lru.error().message;
  o.capacity_bytes = 4 * kImage;
  EXPECT_TRUE(LruBaseline::Create(*reader, o));
}

}  // namespace
}  // namespace pw::soi
