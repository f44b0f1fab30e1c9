#include "core/camera.h"

#include <cmath>

namespace pw::core {

Quat Normalized(const Quat& q) {
  double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  return {q.w / n, q.x / n, q.y / n, q.z / n};
}

Quat Multiply(const Quat& a, const Quat& b) {
  return {
      a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
      a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

Vec3d Rotate(const Quat& q, const Vec3d& v) {
  Vec3d u{q.x, q.y, q.z};
  Vec3d t = 2.0 * Cross(u, v);
  return v + q.w * t + Cross(u, t);
}

Quat FromAxisAngle(const Vec3d& axis, double radians) {
  Vec3d a = Normalized(axis);
  double s = std::sin(radians / 2);
  return {std::cos(radians / 2), a.x * s, a.y * s, a.z * s};
}

Quat LookRotation(const Vec3d& forward, const Vec3d& up) {
  Vec3d zc = Normalized(-forward);  // camera +z points backwards
  Vec3d xc = Cross(up, zc);
  if (Norm(xc) < 1e-12) xc = Cross(Vec3d{1, 0, 0}, zc);
  if (Norm(xc) < 1e-12) xc = Cross(Vec3d{0, 1, 0}, zc);
  xc = Normalized(xc);
  Vec3d yc = Cross(zc, xc);
  // Rotation matrix with columns xc, yc, zc -> quaternion (Shepperd's method).
  double m00 = xc.x, m01 = yc.x, m02 = zc.x;
  double m10 = xc.y, m11 = yc.y, m12 = zc.y;
  double m20 = xc.z, m21 = yc.z, m22 = zc.z;
  double tr = m00 + m11 + m22;
  Quat q;
  if (tr > 0 && tr >= m00 && tr >= m11 && tr >= m22) {
    double s = std::sqrt(tr + 1.0) * 2;
    q = {0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s};
  } else if (m00 >= m11 && m00 >= m22) {
    double s = std::sqrt(1.0 + m00 - m11 - m22) * 2;
    q = {(m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s};
  } else if (m11 >= m22) {
    double s = std::sqrt(1.0 + m11 - m00 - m22) * 2;
    q = {(m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s};
  } else {
    double s = std::sqrt(1.0 + m22 - m00 - m11) * 2;
    q = {(m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s};
  }
  return Normalized(q);
}

Quat Slerp(Quat a, Quat b, double t) {
  a = Normalized(a);
  b = Normalized(b);
  double d = a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z;
  if (d < 0) {  // q and -q are the same rotation: take the short way
    b = {-b.w, -b.x, -b.y, -b.z};
    d = -d;
  }
  if (d > 0.9995) {  // nearly identical: normalised lerp avoids dividing by sin(~0)
    return Normalized({a.w + t * (b.w - a.w), a.x + t * (b.x - a.x), a.y + t * (b.y - a.y),
                       a.z + t * (b.z - a.z)});
  }
  double theta = std::acos(d);
  double s = std::sin(theta);
  double wa = std::sin((1 - t) * theta) / s, wb = std::sin(t * theta) / s;
  return Normalized(
      {wa * a.w + wb * b.w, wa * a.x + wb * b.x, wa * a.y + wb * b.y, wa * a.z + wb * b.z});
}

Mat4d Identity() { return {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}; }

Mat4d Mul(const Mat4d& a, const Mat4d& b) {
  Mat4d r{};
  for (int c = 0; c < 4; ++c)
    for (int rr = 0; rr < 4; ++rr) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += a[k * 4 + rr] * b[c * 4 + k];
      r[c * 4 + rr] = s;
    }
  return r;
}

Vec3d TransformPoint(const Mat4d& m, const Vec3d& p) {
  double x = m[0] * p.x + m[4] * p.y + m[8] * p.z + m[12];
  double y = m[1] * p.x + m[5] * p.y + m[9] * p.z + m[13];
  double z = m[2] * p.x + m[6] * p.y + m[10] * p.z + m[14];
  double w = m[3] * p.x + m[7] * p.y + m[11] * p.z + m[15];
  return {x / w, y / w, z / w};
}

Frustum SymmetricFrustum(double fov_y, double aspect, double n, double f) {
  double t = n * std::tan(fov_y / 2);
  double r = t * aspect;
  return {-r, r, -t, t, n, f};
}

Mat4d ProjectionMatrix(const Frustum& fr) {
  Mat4d m{};
  m[0] = 2 * fr.n / (fr.r - fr.l);
  m[5] = 2 * fr.n / (fr.t - fr.b);
  m[8] = (fr.r + fr.l) / (fr.r - fr.l);
  m[9] = (fr.t + fr.b) / (fr.t - fr.b);
  m[10] = -(fr.f + fr.n) / (fr.f - fr.n);
  m[11] = -1;
  m[14] = -2 * fr.f * fr.n / (fr.f - fr.n);
  return m;
}

Mat4d ViewRotationOnly(const View& v) {
  Quat inv{v.orientation.w, -v.orientation.x, -v.orientation.y, -v.orientation.z};
  Vec3d c0 = Rotate(inv, {1, 0, 0}), c1 = Rotate(inv, {0, 1, 0}), c2 = Rotate(inv, {0, 0, 1});
  return {c0.x, c0.y, c0.z, 0, c1.x, c1.y, c1.z, 0, c2.x, c2.y, c2.z, 0, 0, 0, 0, 1};
}

Mat4d ViewMatrix(const View& v) {
  Mat4d r = ViewRotationOnly(v);
  Vec3d t = TransformPoint(r, -v.position);
  r[12] = t.x;
  r[13] = t.y;
  r[14] = t.z;
  return r;
}

std::array<Plane, 6> FrustumPlanes(const View& v, const Frustum& fr) {
  // Planes in camera space through the eye and the near-rectangle edges, then to world.
  auto to_world_dir = [&](const Vec3d& d) { return Rotate(v.orientation, d); };
  Vec3d e = v.position;
  auto make = [&](const Vec3d& n_cam, double d_cam_offset) {
    Vec3d n = Normalized(to_world_dir(n_cam));
    return Plane{n, -Dot(n, e) + d_cam_offset};
  };
  std::array<Plane, 6> p;
  p[0] = make(Normalized(Vec3d{fr.n, 0, fr.l}), 0);    // left:  points with x/-z >= l/n
  p[1] = make(Normalized(Vec3d{-fr.n, 0, -fr.r}), 0);  // right
  p[2] = make(Normalized(Vec3d{0, fr.n, fr.b}), 0);    // bottom
  p[3] = make(Normalized(Vec3d{0, -fr.n, -fr.t}), 0);  // top
  p[4] = make(Vec3d{0, 0, -1}, -fr.n);                 // near: -z >= n
  p[5] = make(Vec3d{0, 0, 1}, fr.f);                   // far:  -z <= f
  return p;
}

}  // namespace pw::core
