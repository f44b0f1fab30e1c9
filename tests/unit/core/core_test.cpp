#include <gtest/gtest.h>

#include "core/box.h"
#include "core/result.h"

namespace pw::core {
namespace {

Result<int> Half(int x) {
  if (x % 2) return Fail("half: ", std::to_string(x), " is odd");
  return x / 2;
}

Result<int> Quarter(int x) {
  PW_TRY_ASSIGN(int h, Half(x));
  PW_TRY_ASSIGN(int q, Half(h));
  return q;
}

TEST(Result, PropagatesTheFirstError) {
  EXPECT_EQ(*Quarter(8), 2);
  auto r = Quarter(6);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "half: 3 is odd");
}

TEST(Box, EmptyUntilExtended) {
  Box3d b;
  EXPECT_TRUE(b.empty());
  b.extend(Vec3d{1, 2, 3});
  EXPECT_FALSE(b.empty());
  EXPECT_EQ(b.size(), (Vec3d{0, 0, 0}));
  b.extend(Vec3d{-1, 0, 5});
  EXPECT_EQ(b.min, (Vec3d{-1, 0, 3}));
  EXPECT_EQ(b.max, (Vec3d{1, 2, 5}));
  EXPECT_TRUE(b.contains_closed({1, 2, 5}));
  EXPECT_FALSE(b.contains_closed({1, 2, 5.0000001}));
}

}  // namespace
}  // namespace pw::core
