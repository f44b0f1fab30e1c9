// What the draw backends draw (docs/architecture-render.md): batches of points with a double
// origin and float local positions, frame parameters, settings, counters and the ID image.
//
// Pixel rules, the same in every backend (cpu and gl-compute bit for bit, gl-points as the GPU
// rasterises points, i.e. up to ties of GL's window depth):
//   - Transform (camera-relative): d = batch.origin - eye in double; the batch matrix
//     T = Viewport * projection * view_rotation * Translate(d) is composed in double and then
//     rounded to float; a point's window position is (T*p).xy / (T*p).w in float, with the
//     products summed left to right (x, y, z, constant) and 1/w multiplied (no fused ops).
//   - A point is kept when w > 0 and -w <= z_clip <= w (near and far planes).
//   - Splat of N px: N = round(point size), 1..64, or, for a batch with a `spacing` (adaptive
//     size), N = round(k * (1/w)) clamped to [1, max_point_size], k = float(spacing * focal)
//     with focal = projection[1][1] * viewport height / 2 (the canvas's on a wall tile), per
//     point. Columns [x0, x0 + N) with
//     x0 = floor(xw) - (N-1)/2 for odd N and x0 = floor(xw + 0.5) - N/2 for even N, rows alike:
//     a one-pixel point covers pixel (floor(xw), floor(yw)) (window coordinates, y up). Splat
//     pixels outside the framebuffer are dropped; the rest of the splat is drawn, also when its
//     centre is outside (gl-points: its GL viewport extends past the framebuffer by the splat).
//     Round splats keep the pixels (i, j) of the square (0 <= i, j < N) with
//     (2i - N + 1)^2 + (2j - N + 1)^2 <= N^2 (pixel centres within N/2 of the splat centre).
//     Every pixel of a splat is depth-tested on its own with the point's depth.
//   - Depth = the clip w (distance along the view axis). Nearest wins; equal depth: the point
//     drawn first in the frame wins (batches in Draw order, points in index order).
//   - Colour of the winning point per ColorMode, in integer or exactly specified float
//     arithmetic (colour.h); ID = the batch id (0 = background).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/camera.h"
#include "core/result.h"
#include "core/vec.h"
#include "io/point_chunk.h"

namespace pw::render {

enum class ColorMode : uint8_t {
  kRgb,        // the point's colour (Rgb16 or RGBA8); intensity as grey without colour; else white
  kIntensity,  // intensity as grey; the rgb rule without intensity
  kElevation,  // world z over [elevation_min, elevation_max] through a 256-entry colour ramp
  kNormal,     // the rgb colour shaded by |normal . direction to the eye|; unshaded without normals
};
core::Result<ColorMode> ParseColorMode(std::string_view name);  // "rgb", "intensity", ...
const char* ToString(ColorMode mode);

enum class SplatShape : uint8_t { kSquare, kRound };
core::Result<SplatShape> ParseSplatShape(std::string_view name);  // "square", "round"
const char* ToString(SplatShape shape);

// One draw call's points. Nothing is copied by Draw() for the cpu backend: the arrays must stay
// valid until End() returns. Optional arrays are empty spans; when given they must hold at least
// `count` elements. Node data of the octree (octree::NodePoints) maps onto this without
// conversion (render/node_batch.h).
struct DrawBatch {
  uint32_t id = 0;                        // non-zero; the ID-buffer value and the GPU cache key
  core::Vec3d origin{};                   // world position of local (0, 0, 0)
  std::span<const core::Vec3f> local{};   // positions relative to origin
  std::span<const io::Rgb16> rgb16{};     // optional colour, 16 bits per channel
  std::span<const uint32_t> rgba8{};      // optional colour r | g << 8 | b << 16 | a << 24 (used
                                          // when rgb16 is empty)
  std::span<const float> intensity{};     // optional, [0, 1]
  std::span<const core::Vec3f> normal{};  // optional unit normals (world frame)
  size_t count = 0;                       // draw the prefix [0, count) (level of detail)
  float point_size = 0;                   // splat side in pixels; 0 = DrawSettings::point_size
  double spacing = 0;                     // > 0: adaptive splats (world units between points, the
                                          // side a splat covers at its depth); point_size ignored
};

// Paper 001's textured quads (docs/algorithms.md section 7) of one hybrid node. A quad is the
// rectangle c0, c1 = c0 + a W p, c2 = c1 + b H p, c3 = c0 + b H p (a, b unit axes, p the texel
// pitch) with texture texels [tex_min, tex_max) of the batch's atlas: atlas u runs along c0 -> c1,
// v along c0 -> c3 (row v of the atlas counted from the top). Pixel rules, the same in every
// backend (docs/architecture-render.md "Quads"):
//   - Crack hiding (QuadBatch::grow = g > 0): every side moves out by g (the texture coordinates
//     by g / p texels, lookups clamp to the quad's own texels), then the quad is tilted towards
//     the eye by at most g: with centre C, half-axes A, B, unit normal n facing the eye, e the
//     unit direction from C to the eye and t = e - (e.n) n, corner C + r moves by
//     -g |t| (t.r) / (|t.A| + |t.B|) n (no tilt when the denominator is 0).
//   - cpu and gl-compute rasterise both triangles (c0 c1 c2), (c0 c2 c3) with pw::raster on the
//     CPU (near-plane clipping, 1/z interpolation, the top-left rule) in camera-relative double;
//     gl-points draws them as GL triangles with the same vertices computed in its vertex shader.
//   - Texel lookup: nearest, clamped to the quad's texels; a transparent one (alpha < 128) is
//     replaced, where a texel projects to at most a pixel, by the first opaque texel of the
//     bilinear 2 x 2 block (render/quads.h QuadTexel); otherwise the fragment is cut out.
//   - Depth = the clip w, like points; a quad fragment replaces a point only when strictly
//     nearer (equal depth: the point wins), among quads the nearest, then the first drawn wins
//     (cpu and gl-compute; gl-points: GL's rasterisation order). Colour = the texel's RGB
//     (alpha 255) in every colour mode; id = QuadBatch::id.
struct DrawQuad {
  std::array<core::Vec3f, 4> corner{};           // relative to QuadBatch::origin
  std::array<uint16_t, 2> tex_min{}, tex_max{};  // atlas texels, max exclusive
};

// An RGBA8 atlas, rows top-down; not owned (valid until End()).
struct QuadAtlas {
  uint64_t key = 0;  // non-zero; GPU texture cache key (the same atlas, the same key)
  int width = 0, height = 0;
  std::span<const uint8_t> rgba{};  // width * height * 4 bytes
};

struct QuadBatch {
  uint32_t id = 0;  // non-zero; the ID-buffer value and the GPU cache key of the vertices
  core::Vec3d origin{};
  std::span<const DrawQuad> quads{};  // not copied by the cpu backend: valid until End()
  QuadAtlas atlas;
  double grow = 0;  // crack hiding: enlarge by this and tilt by at most this (world units)
};

struct DrawSettings {
  ColorMode color_mode = ColorMode::kRgb;
  float point_size = 1;     // splat side in pixels (rounded, 1..64)
  int max_point_size = 16;  // adaptive splats: at most this (1..64)
  SplatShape splat_shape = SplatShape::kSquare;
  // Intensity stretch (grey of the intensity and rgb modes): clamp((i - low) / (high - low)),
  // as (i - low) * scale in float with scale = float(1 / (high - low)); high <= low: no stretch.
  double intensity_low = 0, intensity_high = 1;
  // Rgb16 colours are multiplied by this (saturating at 65535) before the 8-bit conversion: 257
  // shows 8-bit colours stored in 16-bit fields (values 0..255, as in many LAS files) as such.
  uint32_t rgb16_multiplier = 1;
  double elevation_min = 0, elevation_max = 1;  // world z range of the elevation ramp
  bool eye_dome_lighting = false;
  float edl_strength = 1.0f;  // Potree's edlStrength: shade = exp(-response * 300 * strength)
  float edl_radius = 1.4f;    // pixels to the 8 neighbours (Potree's default 1.4)
  std::array<uint8_t, 4> background{0, 0, 0, 255};
};

struct FrameParams {
  core::Vec3d eye;                               // camera position in world coordinates
  core::Mat4d view_rotation = core::Identity();  // world -> camera rotation; translation ignored
  core::Mat4d projection = core::Identity();     // camera -> clip (any glFrustum-like matrix)
  int width = 0, height = 0;                     // framebuffer (viewport) size in pixels
  DrawSettings settings;
  // Wall tiles (every backend): when canvas_width > 0 and canvas_height > 0, points are
  // projected with canvas_projection onto the whole canvas (canvas_width x canvas_height window
  // pixels) and the framebuffer is the part of it from window pixel (canvas_x, canvas_y)
  // (bottom-left, y up), so that each pixel's arithmetic is that of one render of the whole
  // canvas (a tile's own off-axis projection rounds differently in float): stitched cpu and
  // gl-compute tiles equal the canvas render bit for bit, gl-points tiles its own canvas render
  // (the same window positions and GL depths). `projection` stays the tile's (callers cull with
  // it); the backends draw with these fields.
  core::Mat4d canvas_projection = core::Identity();
  int canvas_width = 0, canvas_height = 0, canvas_x = 0, canvas_y = 0;
};
// Frame parameters of a view seen through `frustum` (the whole view or one wall tile).
FrameParams MakeFrameParams(const core::View& view, const core::Frustum& frustum, int width,
                            int height, const DrawSettings& settings = {});

// Per-frame counters, returned by End().
struct FrameCounters {
  uint64_t batches = 0;
  uint64_t points = 0;   // points submitted (sum of the batches' counts)
  uint64_t quads = 0;    // quads submitted (DrawQuads)
  uint64_t uploads = 0;  // batches uploaded to the GPU this frame
  uint64_t upload_bytes = 0;
  uint64_t cache_hits = 0;    // batches drawn from GPU buffers already resident
  uint64_t evictions = 0;     // GPU buffers evicted this frame (budget or Evict calls)
  uint64_t cached_bytes = 0;  // GPU buffer bytes resident after the frame
  double upload_ms = 0;       // time spent uploading in Draw()
  double draw_ms = 0;         // Begin() to the end of End(), which waits for the GPU
};

// Per-pixel batch id of the winning point (0 = background), rows top-down like image::Image.
struct IdImage {
  int width = 0, height = 0;
  std::vector<uint32_t> ids;
  uint32_t at(int x, int y) const { return ids[size_t(y) * size_t(width) + size_t(x)]; }
};

}  // namespace pw::render
