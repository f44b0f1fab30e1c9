#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "wall/hang_timeout.h"

namespace pw::wall {
namespace {

TEST(HangTimeout, IsTheMinimumUntilFramesAreSlow) {
  HangTimeout h(20, 10);
  EXPECT_EQ(h.frames(), 0u);
  EXPECT_DOUBLE_EQ(h.median_ms(), 0);
  EXPECT_DOUBLE_EQ(h.seconds(), 20);  // before the first frame
  for (int k = 0; k < 50; ++k) h.AddFrame(16.0);
  EXPECT_DOUBLE_EQ(h.median_ms(), 16);
  EXPECT_DOUBLE_EQ(h.seconds(), 20);  // 10 x 16 ms is far below the minimum
}

TEST(HangTimeout, FollowsTheMedianOfRecentFrames) {
  HangTimeout h(1, 10, 5);
  for (double ms : {3000.0, 100.0, 2000.0, 2500.0}) h.AddFrame(ms);
  EXPECT_DOUBLE_EQ(h.median_ms(), 2250);  // even count: mean of the middle two
  EXPECT_DOUBLE_EQ(h.seconds(), 22.5);
  h.AddFrame(1e9);  // one frame that hangs almost for ever does not move the median far
  EXPECT_DOUBLE_EQ(h.median_ms(), 2500);
  EXPECT_DOUBLE_EQ(h.seconds(), 25);
  // The window forgets: five fast frames bring it back to the minimum.
  for (int k = 0; k < 5; ++k) h.AddFrame(10);
  EXPECT_EQ(h.frames(), 5u);
  EXPECT_DOUBLE_EQ(h.median_ms(), 10);
  EXPECT_DOUBLE_EQ(h.seconds(), 1);
}

TEST(HangTimeout, IgnoresNonFiniteAndNegativeTimes) {
  HangTimeout h(2, 10);
  h.AddFrame(std::numeric_limits<double>::quiet_NaN());
  h.AddFrame(std::numeric_limits<double>::infinity());
  h.AddFrame(-5);
  EXPECT_EQ(h.frames(), 0u);
  EXPECT_DOUBLE_EQ(h.seconds(), 2);
  h.AddFrame(0);
  EXPECT_EQ(h.frames(), 1u);
  EXPECT_DOUBLE_EQ(h.seconds(), 2);
}

}  // namespace
}  // namespace pw::wall
