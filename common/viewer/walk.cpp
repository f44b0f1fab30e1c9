#include "viewer/walk.h"

#include <algorithm>
#include <cmath>

namespace pw::viewer {

WalkController::WalkController(const core::View& start, double speed)
    : position_(start.position), speed_(speed > 0 && std::isfinite(speed) ? speed : 1.0) {
  const core::Vec3d f = core::Rotate(start.orientation, {0, 0, -1});
  // Straight up or down has no heading: keep yaw 0 there.
  yaw_ = std::hypot(f.x, f.y) > 1e-12 ? std::atan2(f.y, f.x) : 0.0;
  pitch_ = std::clamp(std::asin(std::clamp(f.z, -1.0, 1.0)), -kMaxPitch, kMaxPitch);
}

bool WalkController::Handle(const gfx::Event& e) {
  using T = gfx::Event::Type;
  switch (e.type) {
    case T::kKey:
      if (e.action == 0) {
        held_.erase(e.key);
        return true;
      }
      held_.insert(e.key);
      if (e.action == 1) {
        if (e.key == '=' || e.key == '+') speed_ *= 1.5;
        if (e.key == '-') speed_ /= 1.5;
      }
      return true;
    case T::kMouseButton:
      if (e.key != 0) return false;
      dragging_ = e.action == 1;
      return true;
    case T::kMouseMove:
      if (dragging_ && have_cursor_) {
        yaw_ -= (e.x - mouse_x_) * kDragRadiansPerPixel;
        pitch_ =
            std::clamp(pitch_ - (e.y - mouse_y_) * kDragRadiansPerPixel, -kMaxPitch, kMaxPitch);
      }
      mouse_x_ = e.x;
      mouse_y_ = e.y;
      have_cursor_ = true;
      return true;
    case T::kScroll:
      if (std::isfinite(e.y)) speed_ *= std::pow(1.2, std::clamp(e.y, -10.0, 10.0));
      return true;
    default:
      return false;
  }
}

core::Vec3d WalkController::forward() const {
  return {std::cos(pitch_) * std::cos(yaw_), std::cos(pitch_) * std::sin(yaw_), std::sin(pitch_)};
}

void WalkController::Advance(double dt) {
  if (!(dt > 0)) return;
  dt = std::min(dt, 0.25);
  auto down = [&](int k) { return held_.count(k) > 0; };
  if (down(gfx::kKeyLeft)) yaw_ += kTurnRate * dt;
  if (down(gfx::kKeyRight)) yaw_ -= kTurnRate * dt;
  if (down(gfx::kKeyUp)) pitch_ = std::min(kMaxPitch, pitch_ + kLookRate * dt);
  if (down(gfx::kKeyDown)) pitch_ = std::max(-kMaxPitch, pitch_ - kLookRate * dt);
  const core::Vec3d fwd = forward();
  const core::Vec3d right{std::sin(yaw_), -std::cos(yaw_), 0};
  core::Vec3d move;
  if (down('W')) move += fwd;
  if (down('S')) move -= fwd;
  if (down('D')) move += right;
  if (down('A')) move -= right;
  if (down('E') || down(gfx::kKeyPageUp)) move += core::Vec3d{0, 0, 1};
  if (down('Q') || down(gfx::kKeyPageDown)) move -= core::Vec3d{0, 0, 1};
  position_ += move * (speed_ * dt);
}

core::View WalkController::View(const core::View& base) const {
  core::View v = base;
  v.position = position_;
  v.orientation = core::LookRotation(forward(), {0, 0, 1});
  return v;
}

}  // namespace pw::viewer
