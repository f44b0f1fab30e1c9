// Octree node data draws without conversion (render/node_batch.h).
#include <gtest/gtest.h>

#include "render/backend.h"
#include "render/node_batch.h"

namespace pw::render {
namespace {

TEST(NodeBatch, ViewsNodePointsAndClampsTheCount) {
  octree::NodePoints np;
  np.origin = {500000.0, 5000000.0, 20.0};
  np.local = {{0.5f, 0.25f, -2.0f}, {0.1f, 0.2f, -3.0f}};
  np.color = {{65535, 0, 0}, {0, 65535, 0}};
  np.intensity = {0.5f, 1.0f};
  DrawBatch b = BatchFromNode(np, 17, 99, 3.0f);
  EXPECT_EQ(b.id, 17u);
  EXPECT_EQ(b.origin, np.origin);
  EXPECT_EQ(b.count, 2u);
  EXPECT_EQ(b.local.data(), np.local.data());
  EXPECT_EQ(b.rgb16.data(), np.color.data());
  EXPECT_EQ(b.intensity.size(), 2u);
  EXPECT_TRUE(b.normal.empty());
  EXPECT_EQ(b.point_size, 3.0f);
  // It draws: the first point lands where the same point relative to the eye would.
  auto cpu = CreateCpuBackend({.threads = 1});
  ASSERT_TRUE(cpu.ok());
  core::View v;
  v.position = np.origin;
  ASSERT_TRUE((*cpu)->Begin(MakeFrameParams(v, {-1, 1, -0.75, 0.75, 1, 10}, 160, 120)).ok());
  ASSERT_TRUE((*cpu)->Draw(BatchFromNode(np, 17, 1)).ok());
  ASSERT_TRUE((*cpu)->End().ok());
  IdImage ids = std::move((*cpu)->ReadIds()).value();
  // xw = (0.5 / 2 + 1) * 80 = 100, yw = (0.25 / 2 / 0.75 + 1) * 60 = 70.
  EXPECT_EQ(ids.at(100, 119 - 70), 17u);
  size_t n = 0;
  for (uint32_t id : ids.ids) n += id != 0;
  EXPECT_EQ(n, 1u);
}

}  // namespace
}  // namespace pw::render
