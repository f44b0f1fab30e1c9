#include "wall/geometry.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace pw::wall {

using core::Fail;

core::Status ValidateGeometry(const WallGeometry& g) {
  auto s = [](long v) { return std::to_string(v); };
  if (g.columns < 1 || g.rows < 1 || g.columns > 256 || g.rows > 256)
    return Fail("grid ", s(g.columns), "x", s(g.rows), " must have 1..256 columns and rows");
  if (g.tile_width < 1 || g.tile_height < 1 || g.tile_width > 65536 || g.tile_height > 65536)
    return Fail("tile size ", s(g.tile_width), "x", s(g.tile_height),
                " must be 1..65536 pixels each way");
  if (g.bezel_x <= -g.tile_width || g.bezel_y <= -g.tile_height)
    return Fail("overlap ", s(-g.bezel_x), "/", s(-g.bezel_y),
                " px must be smaller than the tile size ", s(g.tile_width), "x", s(g.tile_height));
  if (g.bezel_x > 65536 || g.bezel_y > 65536)
    return Fail("bezel ", s(g.bezel_x), "/", s(g.bezel_y), " px is larger than 65536");
  return core::Ok();
}

TileOrigin TileOriginBottomUp(const WallGeometry& g, int i, int j) {
  return {i * (g.tile_width + g.bezel_x), j * (g.tile_height + g.bezel_y)};
}

CropRect TileCropTopDown(const WallGeometry& g, int i, int j) {
  TileOrigin o = TileOriginBottomUp(g, i, j);
  return {o.x0, g.total_height() - (o.y0 + g.tile_height), g.tile_width, g.tile_height};
}

namespace {
// a + (b - a) * k / n, exactly a at k = 0 and exactly b at k = n (the canvas edges).
double Lerp(double a, double b, int k, int n) {
  if (k == 0) return a;
  if (k == n) return b;
  return a + (b - a) * double(k) / double(n);
}
}  // namespace

core::Frustum TileFrustum(const core::Frustum& gl, const WallGeometry& g, int i, int j) {
  TileOrigin o = TileOriginBottomUp(g, i, j);
  const int W = g.total_width(), H = g.total_height();
  core::Frustum t = gl;
  t.l = Lerp(gl.l, gl.r, o.x0, W);
  t.r = Lerp(gl.l, gl.r, o.x0 + g.tile_width, W);
  t.b = Lerp(gl.b, gl.t, o.y0, H);
  t.t = Lerp(gl.b, gl.t, o.y0 + g.tile_height, H);
  return t;
}

core::Mat4d TileClipTransform(const WallGeometry& g, int i, int j) {
  TileOrigin o = TileOriginBottomUp(g, i, j);
  const double W = g.total_width(), H = g.total_height();
  const double w = g.tile_width, h = g.tile_height;
  core::Mat4d m = core::Identity();
  m[0] = W / w;
  m[12] = (W - 2.0 * o.x0 - w) / w;
  m[5] = H / h;
  m[13] = (H - 2.0 * o.y0 - h) / h;
  return m;
}

core::Frustum GlobalFrustumFromFov(const WallGeometry& g, double fov_y, double n, double f) {
  return core::SymmetricFrustum(fov_y, g.aspect(), n, f);
}

core::Result<ScreenFrustum> FrustumFromScreen(const core::Vec3d& pa, const core::Vec3d& pb,
                                              const core::Vec3d& pc, const core::Vec3d& pe,
                                              double n, double f) {
  core::Vec3d right = pb - pa, up = pc - pa;
  double wr = core::Norm(right), hu = core::Norm(up);
  if (!(wr > 1e-9) || !(hu > 1e-9)) return Fail("screen corners coincide");
  core::Vec3d vr = right / wr, vu = up / hu;
  if (std::abs(core::Dot(vr, vu)) > 1e-3)
    return Fail("screen corners are not a rectangle (edges at ",
                std::to_string(std::acos(std::clamp(core::Dot(vr, vu), -1.0, 1.0)) * 180 / M_PI),
                " degrees)");
  vu = core::Normalized(vu - vr * core::Dot(vr, vu));
  core::Vec3d vn = core::Cross(vr, vu);
  core::Vec3d va = pa - pe, vb = pb - pe, vc = pc - pe;
  double d = -core::Dot(va, vn);
  if (!(d > 1e-9))
    return Fail("eye is on or behind the screen plane (distance ", std::to_string(d), ")");
  ScreenFrustum s;
  s.frustum.l = core::Dot(vr, va) * n / d;
  s.frustum.r = core::Dot(vr, vb) * n / d;
  s.frustum.b = core::Dot(vu, va) * n / d;
  s.frustum.t = core::Dot(vu, vc) * n / d;
  s.frustum.n = n;
  s.frustum.f = f;
  // Rotation taking camera x/y/z to vr/vu/vn: LookRotation(forward = -vn, up = vu).
  s.screen_to_frame = core::LookRotation(-vn, vu);
  return s;
}

}  // namespace pw::wall
