// viewer::WalkController: the navigation of pw-server --window and pw-client --interactive.
#include "viewer/walk.h"

#include <gtest/gtest.h>

#include <cmath>

#include "viewer/camera_path.h"

namespace pw::viewer {
namespace {

using gfx::Event;

Event Key(int key, int action) {
  Event e;
  e.type = Event::Type::kKey;
  e.key = key;
  e.action = action;
  return e;
}

core::View LevelView(const core::Vec3d& eye, double yaw) {
  core::View v;
  v.position = eye;
  v.orientation = core::LookRotation({std::cos(yaw), std::sin(yaw), 0}, {0, 0, 1});
  return v;
}

TEST(WalkController, StartsFromTheViewItIsGiven) {
  const PathKey k = OrbitKey({1, 2, 3}, 4, 1, 0.7, 1.0);
  core::View start;
  start.position = k.position;
  start.orientation = k.orientation;
  WalkController w(start, 2.0);
  EXPECT_EQ(w.position(), k.position);
  const core::Vec3d want = core::Normalized(core::Vec3d{1, 2, 3} - k.position);
  EXPECT_NEAR(core::Norm(w.forward() - want), 0.0, 1e-12);
  const core::View v = w.View(start);
  const core::Vec3d f = core::Rotate(v.orientation, {0, 0, -1});
  EXPECT_NEAR(core::Norm(f - want), 0.0, 1e-12);
  // +y of the camera stays on the +z side: z is up.
  EXPECT_GT(core::Rotate(v.orientation, {0, 1, 0}).z, 0.0);
}

TEST(WalkController, KeysMoveAlongTheViewAndUpIsZ) {
  WalkController w(LevelView({0, 0, 1.7}, M_PI / 2), 2.0);  // looking along +y
  ASSERT_TRUE(w.Handle(Key('W', 1)));
  w.Advance(0.25);
  EXPECT_NEAR(w.position().x, 0.0, 1e-12);
  EXPECT_NEAR(w.position().y, 0.5, 1e-12);
  w.Handle(Key('W', 0));
  w.Advance(0.25);  // released: no more motion
  EXPECT_NEAR(w.position().y, 0.5, 1e-12);
  w.Handle(Key('D', 1));  // right of +y is +x
  w.Advance(0.1);
  w.Handle(Key('D', 0));
  EXPECT_NEAR(w.position().x, 0.2, 1e-12);
  w.Handle(Key('E', 1));
  w.Advance(0.1);
  w.Handle(Key('E', 0));
  EXPECT_NEAR(w.position().z, 1.9, 1e-12);
  w.Handle(Key(gfx::kKeyPageDown, 1));
  w.Advance(0.1);
  EXPECT_NEAR(w.position().z, 1.7, 1e-12);
}

TEST(WalkController, TurningAndLooking) {
  WalkController w(LevelView({0, 0, 0}, 0), 1.0);
  w.Handle(Key(gfx::kKeyLeft, 1));
  w.Advance(0.2);
  EXPECT_NEAR(w.yaw(), WalkController::kTurnRate * 0.2, 1e-12);  // left is counter-clockwise
  w.Handle(Key(gfx::kKeyLeft, 0));
  // A long drag upwards clamps the pitch short of the zenith; the view stays finite.
  Event b;
  b.type = Event::Type::kMouseButton;
  b.key = 0;
  b.action = 1;
  w.Handle(b);
  Event m;
  m.type = Event::Type::kMouseMove;
  m.x = 100;
  m.y = 500;
  w.Handle(m);
  m.y = -5000;
  w.Handle(m);
  EXPECT_DOUBLE_EQ(w.pitch(), WalkController::kMaxPitch);
  const core::View v = w.View(core::View{});
  EXPECT_TRUE(core::IsFinite(core::Rotate(v.orientation, {0, 0, -1})));
}

TEST(WalkController, SpeedFrameTimeAndDegenerateStarts) {
  WalkController w(LevelView({0, 0, 0}, 0), 1.0);
  w.Handle(Key('=', 1));
  w.Handle(Key('=', 0));
  EXPECT_DOUBLE_EQ(w.speed(), 1.5);
  Event s;
  s.type = Event::Type::kScroll;
  s.y = NAN;
  w.Handle(s);
  EXPECT_DOUBLE_EQ(w.speed(), 1.5);
  // A stalled frame moves at most a quarter second.
  w.Handle(Key('W', 1));
  w.Advance(10.0);
  EXPECT_NEAR(w.position().x, 1.5 * 0.25, 1e-12);
  // Looking straight up has no heading: yaw 0, pitch clamped, no NaN.
  core::View up;
  up.orientation = core::LookRotation({0, 0, 1}, {0, 1, 0});
  WalkController u(up, 0.0);
  EXPECT_DOUBLE_EQ(u.yaw(), 0.0);
  EXPECT_DOUBLE_EQ(u.pitch(), WalkController::kMaxPitch);
  EXPECT_DOUBLE_EQ(u.speed(), 1.0);  // a non-positive speed falls back to 1
}

}  // namespace
}  // namespace pw::viewer
