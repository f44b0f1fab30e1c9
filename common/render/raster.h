// Internal to pw::render: the pixel and colour rules of batch.h in C++. The GLSL in
// glsl_common.cpp mirrors every line of this file (same operations in the same order, `precise`),
// so that the cpu and gl-compute backends agree bit for bit. Change both together.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "render/batch.h"

namespace pw::render::detail {

// Column-major float matrix: (T*p).x,y are window coordinates times w, .z clip z, .w clip w.
struct BatchTransform {
  std::array<float, 16> m{};
};
// T = Viewport * P * R * Translate(origin - eye), composed in double; on a canvas (wall tile)
// P is the canvas projection and Viewport the canvas's, so that (T*p).xy are canvas pixels.
BatchTransform MakeBatchTransform(const FrameParams& f, const core::Vec3d& origin);
// Whether the frame is a tile of a canvas (FrameParams::canvas_*), as MakeBatchTransform decides.
inline bool HasCanvas(const FrameParams& f) { return f.canvas_width > 0 && f.canvas_height > 0; }

inline int SplatSize(float batch_size, float default_size) {
  float s = batch_size > 0 ? batch_size : default_size;
  if (!(s >= 1.0f)) return 1;
  if (s >= 64.0f) return 64;
  return int(s + 0.5f);
}

// Adaptive splat side for a point with 1/w = inv: round(k * inv) in [1, max_size].
inline int AdaptiveSplatSize(float k, float inv, int max_size) {
  float s = k * inv;
  if (!(s >= 1.0f)) return 1;
  if (s >= float(max_size)) return max_size;
  return int(s + 0.5f);
}
// k of a batch with `spacing` (AdaptiveSplatSize): spacing * projection[1][1] * height / 2 of the
// frame (of its canvas on a wall tile), in double, rounded to float once.
float AdaptiveSplatScale(const FrameParams& f, double spacing);
// The frame's largest splat (adaptive batches: max_point_size, clamped to 1..64).
inline int MaxAdaptiveSplat(const DrawSettings& s) { return std::clamp(s.max_point_size, 1, 64); }
// Whether pixel (i, j) of an N-pixel splat belongs to it (round splats; squares keep all).
inline bool RoundSplatCovers(int i, int j, int n) {
  const int a = 2 * i - n + 1, b = 2 * j - n + 1;
  return a * a + b * b <= n * n;
}

struct Projected {
  float xw, yw;
  float inv;  // 1 / w
  uint32_t depth_bits;
  bool keep;
};

inline Projected Project(const BatchTransform& t, const core::Vec3f& p) {
  const float* m = t.m.data();
  float cx = m[0] * p.x + m[4] * p.y + m[8] * p.z + m[12];
  float cy = m[1] * p.x + m[5] * p.y + m[9] * p.z + m[13];
  float cz = m[2] * p.x + m[6] * p.y + m[10] * p.z + m[14];
  float cw = m[3] * p.x + m[7] * p.y + m[11] * p.z + m[15];
  float inv = 1.0f / cw;
  Projected r;
  r.xw = cx * inv;
  r.yw = cy * inv;
  r.inv = inv;
  std::memcpy(&r.depth_bits, &cw, 4);
  r.keep = cw > 0.0f && cz >= -cw && cz <= cw;
  return r;
}

// First column (row) of an N-pixel splat centred on window coordinate v.
inline int SplatStart(float v, int n) {
  if (n & 1) return int(std::floor(v)) - (n - 1) / 2;
  return int(std::floor(v + 0.5f)) - n / 2;
}

// Per-frame colour constants.
struct ColorParams {
  ColorMode mode = ColorMode::kRgb;
  float intensity_low = 0, intensity_scale = 1;  // grey = Unorm8((i - low) * scale)
  uint32_t rgb16_multiplier = 1;                 // Rgb16To8(min(v * multiplier, 65535))
  std::array<uint32_t, 256> ramp{};              // packed RGBA8 elevation ramp
  float light[3] = {0, 0, 1};                    // world direction towards the eye (headlight)
};
ColorParams MakeColorParams(const FrameParams& f);
// Per-batch elevation constants: t = local.z * a + b.
struct ElevationAB {
  float a = 1, b = 0;
};
ElevationAB MakeElevation(const FrameParams& f, const core::Vec3d& origin);

inline uint32_t Unorm8(float v) {
  float c = v > 0.0f ? std::min(v, 1.0f) : 0.0f;
  return uint32_t(c * 255.0f + 0.5f);
}
inline uint32_t Pack(uint32_t r, uint32_t g, uint32_t b, uint32_t a) {
  return r | (g << 8) | (b << 16) | (a << 24);
}
inline uint32_t Rgb16To8(uint32_t v) { return (v * 255u + 32767u) / 65535u; }

inline uint32_t IntensityGrey(const ColorParams& cp, float i) {
  float t = (i - cp.intensity_low) * cp.intensity_scale;
  uint32_t g = Unorm8(t);
  return Pack(g, g, g, 255u);
}

inline uint32_t BaseColor(const ColorParams& cp, const DrawBatch& b, size_t i) {
  if (!b.rgb16.empty()) {
    const io::Rgb16& c = b.rgb16[i];
    const uint32_t m = cp.rgb16_multiplier;
    return Pack(Rgb16To8(std::min(c.r * m, 65535u)), Rgb16To8(std::min(c.g * m, 65535u)),
                Rgb16To8(std::min(c.b * m, 65535u)), 255u);
  }
  if (!b.rgba8.empty()) return b.rgba8[i] | 0xFF000000u;
  if (!b.intensity.empty()) return IntensityGrey(cp, b.intensity[i]);
  return 0xFFFFFFFFu;
}

inline uint32_t ShadeChannel(uint32_t c, float f) { return uint32_t(float(c) * f + 0.5f); }

inline uint32_t PointColor(const ColorParams& cp, const ElevationAB& e, const DrawBatch& b,
                           size_t i) {
  switch (cp.mode) {
    case ColorMode::kRgb:
      return BaseColor(cp, b, i);
    case ColorMode::kIntensity:
      if (!b.intensity.empty()) return IntensityGrey(cp, b.intensity[i]);
      return BaseColor(cp, b, i);
    case ColorMode::kElevation: {
      float t = b.local[i].z * e.a + e.b;
      return cp.ramp[Unorm8(t)];
    }
    case ColorMode::kNormal: {
      uint32_t c = BaseColor(cp, b, i);
      if (b.normal.empty()) return c;
      const core::Vec3f& n = b.normal[i];
      float d = std::fabs(n.x * cp.light[0] + n.y * cp.light[1] + n.z * cp.light[2]);
      float f = 0.25f + 0.75f * std::min(d, 1.0f);
      return Pack(ShadeChannel(c & 255u, f), ShadeChannel((c >> 8) & 255u, f),
                  ShadeChannel((c >> 16) & 255u, f), 255u);
    }
  }
  return 0xFFFFFFFFu;
}

// Validates a batch against the frame (non-zero id, spans at least `count` long).
core::Status ValidateBatch(const DrawBatch& b, const char* backend);

// Eye-dome lighting on a bottom-up RGBA8 colour and linear depth (0 = background) buffer, as
// Potree: response = mean over 8 neighbours at `radius` of max(0, log2 d - log2 d_n) (100 for a
// background pixel next to a point), shade = exp(-300 * strength * response).
struct EdlOffsets {
  std::array<int, 16> xy{};  // 8 (dx, dy) pairs
};
EdlOffsets MakeEdlOffsets(float radius);
// `log_depth` holds log2(depth) where depth > 0. Rows [row_begin, row_end) of color_out.
void EyeDomeLighting(const uint32_t* color_in, const float* depth, const float* log_depth,
                     int width, int height, const DrawSettings& s, uint32_t* color_out,
                     int row_begin, int row_end);

}  // namespace pw::render::detail
