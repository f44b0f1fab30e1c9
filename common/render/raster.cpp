#include "render/raster.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace pw::render {

core::Result<ColorMode> ParseColorMode(std::string_view name) {
  if (name == "rgb") return ColorMode::kRgb;
  if (name == "intensity") return ColorMode::kIntensity;
  if (name == "elevation") return ColorMode::kElevation;
  if (name == "normal") return ColorMode::kNormal;
  return core::Fail("render: colour mode \"", std::string(name),
                    "\" is unknown (expected rgb, intensity, elevation or normal)");
}

core::Result<SplatShape> ParseSplatShape(std::string_view name) {
  if (name == "square") return SplatShape::kSquare;
  if (name == "round") return SplatShape::kRound;
  return core::Fail("render: splat shape \"", std::string(name),
                    "\" is unknown (expected square or round)");
}

const char* ToString(SplatShape shape) { return shape == SplatShape::kRound ? "round" : "square"; }

const char* ToString(ColorMode mode) {
  switch (mode) {
    case ColorMode::kRgb:
      return "rgb";
    case ColorMode::kIntensity:
      return "intensity";
    case ColorMode::kElevation:
      return "elevation";
    case ColorMode::kNormal:
      return "normal";
  }
  return "?";
}

FrameParams MakeFrameParams(const core::View& view, const core::Frustum& frustum, int width,
                            int height, const DrawSettings& settings) {
  FrameParams f;
  f.eye = view.position;
  f.view_rotation = core::ViewRotationOnly(view);
  f.projection = core::ProjectionMatrix(frustum);
  f.width = width;
  f.height = height;
  f.settings = settings;
  return f;
}

namespace detail {

BatchTransform MakeBatchTransform(const FrameParams& f, const core::Vec3d& origin) {
  const bool canvas = HasCanvas(f);
  const double vw = canvas ? f.canvas_width : f.width, vh = canvas ? f.canvas_height : f.height;
  core::Mat4d vp{};
  vp[0] = vw * 0.5;
  vp[12] = vw * 0.5;
  vp[5] = vh * 0.5;
  vp[13] = vh * 0.5;
  vp[10] = 1;
  vp[15] = 1;
  core::Mat4d r = f.view_rotation;
  r[12] = r[13] = r[14] = 0;
  r[3] = r[7] = r[11] = 0;
  r[15] = 1;
  core::Vec3d d = origin - f.eye;  // exact when origin and eye are close (Sterbenz)
  core::Mat4d tr = core::Identity();
  tr[12] = d.x;
  tr[13] = d.y;
  tr[14] = d.z;
  core::Mat4d m =
      core::Mul(vp, core::Mul(canvas ? f.canvas_projection : f.projection, core::Mul(r, tr)));
  BatchTransform t;
  for (int i = 0; i < 16; ++i) t.m[size_t(i)] = float(m[size_t(i)]);
  return t;
}

float AdaptiveSplatScale(const FrameParams& f, double spacing) {
  const bool canvas = HasCanvas(f);
  const double vh = canvas ? f.canvas_height : f.height;
  const core::Mat4d& p = canvas ? f.canvas_projection : f.projection;
  return float(spacing * p[5] * vh * 0.5);
}

ColorParams MakeColorParams(const FrameParams& f) {
  ColorParams cp;
  cp.mode = f.settings.color_mode;
  cp.rgb16_multiplier = std::clamp<uint32_t>(f.settings.rgb16_multiplier, 1u, 65535u);
  const double lo = f.settings.intensity_low, hi = f.settings.intensity_high;
  if (hi > lo && std::isfinite(lo) && std::isfinite(hi)) {
    cp.intensity_low = float(lo);
    cp.intensity_scale = float(1.0 / (hi - lo));
  }
  // Elevation ramp: blue, cyan, green, yellow, red.
  static const double kStops[5][3] = {
      {0, 0, 255}, {0, 255, 255}, {0, 255, 0}, {255, 255, 0}, {255, 0, 0}};
  for (int i = 0; i < 256; ++i) {
    double s = i / 255.0 * 4.0;
    int k = std::min(int(s), 3);
    double t = s - k;
    uint32_t c[3];
    for (int j = 0; j < 3; ++j)
      c[j] = uint32_t(std::lround(kStops[k][j] + (kStops[k + 1][j] - kStops[k][j]) * t));
    cp.ramp[size_t(i)] = Pack(c[0], c[1], c[2], 255u);
  }
  // Camera +z (towards the viewer) in world coordinates: row 2 of the rotation.
  const core::Mat4d& r = f.view_rotation;
  core::Vec3d l{r[2], r[6], r[10]};
  double n = core::Norm(l);
  if (n > 0) l = l / n;
  cp.light[0] = float(l.x);
  cp.light[1] = float(l.y);
  cp.light[2] = float(l.z);
  return cp;
}

ElevationAB MakeElevation(const FrameParams& f, const core::Vec3d& origin) {
  ElevationAB e;
  double range = f.settings.elevation_max - f.settings.elevation_min;
  if (!(range > 0) || !std::isfinite(range)) {
    e.a = 0;
    e.b = 0;
    return e;
  }
  double a = 1.0 / range;
  e.a = float(a);
  e.b = float((origin.z - f.settings.elevation_min) * a);
  return e;
}

core::Status ValidateBatch(const DrawBatch& b, const char* backend) {
  auto where = [&]() { return std::string(backend) + ": batch " + std::to_string(b.id) + ": "; };
  if (b.id == 0) return core::Fail(backend, ": batch id 0 is reserved for the background");
  if (!core::IsFinite(b.origin)) return core::Fail(where(), "origin is not finite");
  auto check = [&](size_t n, const char* what) -> core::Status {
    if (n != 0 && n < b.count)
      return core::Fail(where(), "count ", std::to_string(b.count), " exceeds the ",
                        std::to_string(n), " ", what, " given");
    return core::Ok();
  };
  if (b.local.size() < b.count)
    return core::Fail(where(), "count ", std::to_string(b.count), " exceeds the ",
                      std::to_string(b.local.size()), " positions given");
  PW_TRY(check(b.rgb16.size(), "rgb16 colours"));
  PW_TRY(check(b.rgba8.size(), "rgba8 colours"));
  PW_TRY(check(b.intensity.size(), "intensities"));
  PW_TRY(check(b.normal.size(), "normals"));
  if (!(b.point_size >= 0) || !std::isfinite(b.point_size))
    return core::Fail(where(), "point size ", std::to_string(b.point_size), " is invalid");
  if (!(b.spacing >= 0) || !std::isfinite(b.spacing))
    return core::Fail(where(), "spacing ", std::to_string(b.spacing), " is invalid");
  return core::Ok();
}

EdlOffsets MakeEdlOffsets(float radius) {
  EdlOffsets o;
  double r = std::isfinite(radius) ? std::clamp(double(radius), 0.0, 64.0) : 1.4;
  for (int k = 0; k < 8; ++k) {
    double a = k * M_PI / 4.0;
    o.xy[size_t(2 * k)] = int(std::lround(r * std::cos(a)));
    o.xy[size_t(2 * k + 1)] = int(std::lround(r * std::sin(a)));
  }
  return o;
}

void EyeDomeLighting(const uint32_t* in, const float* depth, const float* logd, int w, int h,
                     const DrawSettings& s, uint32_t* out, int row_begin, int row_end) {
  EdlOffsets off = MakeEdlOffsets(s.edl_radius);
  float scale = 300.0f * s.edl_strength;
  for (int y = row_begin; y < row_end; ++y) {
    for (int x = 0; x < w; ++x) {
      size_t p = size_t(y) * size_t(w) + size_t(x);
      float dp = depth[p];
      float sum = 0;
      for (int k = 0; k < 8; ++k) {
        int qx = x + off.xy[size_t(2 * k)], qy = y + off.xy[size_t(2 * k + 1)];
        if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
        size_t q = size_t(qy) * size_t(w) + size_t(qx);
        if (depth[q] <= 0.0f) continue;
        sum += dp <= 0.0f ? 100.0f : std::max(0.0f, logd[p] - logd[q]);
      }
      uint32_t c = in[p];
      if (sum == 0.0f) {
        out[p] = c;
        continue;
      }
      float shade = std::exp(-(sum / 8.0f) * scale);
      out[p] = Pack(ShadeChannel(c & 255u, shade), ShadeChannel((c >> 8) & 255u, shade),
                    ShadeChannel((c >> 16) & 255u, shade), c >> 24);
    }
  }
}

}  // namespace detail
}  // namespace pw::render
