// Views and off-axis frustums in double (render, visibility and wall code share these).
// Camera frame convention (OpenGL): the camera looks down its local -z axis, +y is up, +x right.
#pragma once

#include <array>

#include "core/vec.h"

namespace pw::core {

struct Quat {
  double w = 1, x = 0, y = 0, z = 0;
  bool operator==(const Quat&) const = default;
};

Quat Normalized(const Quat& q);
Quat Multiply(const Quat& a, const Quat& b);
Vec3d Rotate(const Quat& q, const Vec3d& v);
Quat FromAxisAngle(const Vec3d& axis, double radians);
// Orientation whose -z axis points along `forward` with +y as close to `up` as possible.
Quat LookRotation(const Vec3d& forward, const Vec3d& up);
// Spherical interpolation that takes the short way, and stays stable for nearly identical
// (falls back to normalised lerp) and opposite (q and -q are the same rotation) quaternions.
Quat Slerp(Quat a, Quat b, double t);

// Column-major 4x4 matrix in double (the same layout as OpenGL).
using Mat4d = std::array<double, 16>;
Mat4d Identity();
Mat4d Mul(const Mat4d& a, const Mat4d& b);
Vec3d TransformPoint(const Mat4d& m, const Vec3d& p);  // with perspective divide

// An off-axis frustum at the near plane, as glFrustum(l, r, b, t, n, f).
struct Frustum {
  double l = -1, r = 1, b = -1, t = 1, n = 0.1, f = 1000;
  bool operator==(const Frustum&) const = default;
};
Frustum SymmetricFrustum(double fov_y_radians, double aspect, double n, double f);
Mat4d ProjectionMatrix(const Frustum& fr);

// What the client broadcasts: where the eye is and which way it looks, with the global frustum
// of the whole canvas (the wall's tiles derive their own frustums from it).
struct View {
  Vec3d position;
  Quat orientation;
  double fov_y = 1.0;  // radians, of the whole canvas
  double aspect = 4.0 / 3.0;
  double near_plane = 0.1, far_plane = 1000.0;
  Frustum frustum() const { return SymmetricFrustum(fov_y, aspect, near_plane, far_plane); }
};

// World -> camera, with the translation applied relative to `eye_origin` (camera-relative
// rendering: pass the eye position and subtract it from node offsets in double before float).
Mat4d ViewMatrix(const View& v);
Mat4d ViewRotationOnly(const View& v);

// The six planes of a frustum in world space (a*x+b*y+c*z+d >= 0 inside), for culling.
struct Plane {
  Vec3d n;
  double d = 0;
};
std::array<Plane, 6> FrustumPlanes(const View& v, const Frustum& fr);

}  // namespace pw::core
