// The one walk controller of pointwall's windows (pw-server --window and pw-client --interactive):
// z is up, as in every model and scene. W/S/A/D move along the view and sideways, Q/E (or
// PageDown/PageUp) move down/up, the arrows or a left-button drag turn and look, +/- or the wheel
// change the speed. Pure state: the caller feeds events and the frame time and reads the view.
#pragma once

#include <set>

#include "core/camera.h"
#include "gfx/context.h"

namespace pw::viewer {

class WalkController {
 public:
  // Starts at `start` (its position, and yaw and pitch of its viewing direction about +z).
  WalkController(const core::View& start, double speed);

  // Keys, mouse buttons, motion and wheel; other events are ignored. Returns true when the
  // event was a navigation input.
  bool Handle(const gfx::Event& e);
  // Moves and turns by what is held, over `dt` seconds (clamped to 0.25 s so a stall does not
  // jump).
  void Advance(double dt);

  // `base` with this controller's position and orientation (its field of view, aspect and
  // clip planes are kept).
  core::View View(const core::View& base) const;
  core::Vec3d position() const { return position_; }
  core::Vec3d forward() const;
  double yaw() const { return yaw_; }      // radians, counter-clockwise about +z from +x
  double pitch() const { return pitch_; }  // radians above the horizon, within +-kMaxPitch
  double speed() const { return speed_; }  // units per second

  static constexpr double kMaxPitch = 1.55;  // just short of straight up: the view stays defined
  static constexpr double kTurnRate = 1.5;   // radians per second on the arrow keys
  static constexpr double kLookRate = 1.0;
  static constexpr double kDragRadiansPerPixel = 0.005;

 private:
  core::Vec3d position_;
  double yaw_ = 0, pitch_ = 0, speed_ = 1;
  std::set<int> held_;
  bool dragging_ = false, have_cursor_ = false;
  double mouse_x_ = 0, mouse_y_ = 0;
};

}  // namespace pw::viewer
