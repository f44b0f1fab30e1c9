// The CPU triangle rasteriser shared by mesh colouring (paper 003, docs/algorithms.md section 9),
// hybrid plane rendering and Sea of Images: double-precision setup, near-plane clipping, a
// guard band instead of image clipping, perspective-correct (1/z) interpolation of depth and
// barycentrics, the top-left fill rule, per-pixel triangle ids with a depth test, and textured
// triangles with nearest or bilinear lookup and alpha cut-out. No GL, no third-party library.
//
// Conventions (the same as preprocess/registration/camera_model.h): camera axes x right, y down,
// z forward; x_cam = R * X_world + t; pixel (x, y) has its centre at the image coordinates
// (x, y), so the image covers [-0.5, width - 0.5) x [-0.5, height - 0.5). A pixel is covered when
// its centre is inside the projected triangle; a centre exactly on an edge belongs to the side
// the point (x + e^2, y + e) falls on for an infinitesimal e > 0 (the top-left rule in image
// coordinates), so triangles sharing an edge cover each pixel of it exactly once.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "core/result.h"
#include "core/vec.h"

namespace pw::raster {

struct Camera {
  int width = 0, height = 0;
  double fx = 1, fy = 1, cx = 0, cy = 0;
  std::array<double, 9> R{1, 0, 0, 0, 1, 0, 0, 0, 1};  // world -> camera rotation, row-major
  core::Vec3d t;                                       // world -> camera translation
  double near_plane = 1e-3;  // geometry with camera z below this is clipped away (metres)
};

// Finite values, positive size and focal lengths, a rotation R (orthonormal, det +1), near > 0.
core::Status Validate(const Camera& cam);
core::Vec3d ToCamera(const Camera& cam, const core::Vec3d& world);
core::Vec3d ToWorld(const Camera& cam, const core::Vec3d& camera_point);
core::Vec3d Centre(const Camera& cam);  // the camera centre in world coordinates
// World point -> image coordinates and camera z; false when z <= near_plane (or not finite).
bool Project(const Camera& cam, const core::Vec3d& world, double& u, double& v, double& z);
// Image coordinates (u, v) at camera depth z -> camera-frame point (x, y, z) (paper 003's
// texture generation, eq. 4) and -> world point.
core::Vec3d BackProjectCamera(const Camera& cam, double u, double v, double z);
core::Vec3d BackProject(const Camera& cam, double u, double v, double z);

struct Options {
  // The paper's rule: draw a triangle only if all three vertices project inside the image (and
  // in front of the near plane). Off (the default), border triangles are clipped and still
  // occlude with the part inside the image.
  bool skip_border = false;
};

// One covered pixel: camera z (exact for planar triangles: 1/z is interpolated) and the
// perspective-correct barycentrics of the triangle's vertices (a, b, c), summing to 1.
struct Fragment {
  int x = 0, y = 0;
  double z = 0;
  double b[3] = {0, 0, 0};
};
using FragmentFn = std::function<void(const Fragment&)>;

enum class Outcome {
  kDrawn,          // at least one fragment
  kNoPixels,       // in view but covers no pixel centre (sub-pixel or between centres)
  kBehind,         // entirely in front of the near plane (behind the camera)
  kOutside,        // projects entirely outside the image
  kDegenerate,     // zero area in space, or seen exactly edge-on
  kNonFinite,      // a vertex with NaN or infinity
  kBorderSkipped,  // Options::skip_border and a vertex outside the image
};

// Rasterises one triangle, calling `fn` once per covered pixel (no depth test).
Outcome RasterizeTriangle(const Camera& cam, const core::Vec3d& a, const core::Vec3d& b,
                          const core::Vec3d& c, const Options& options, const FragmentFn& fn);

// Analytic area in pixels of the triangle's projection, clipped at the near plane and to the
// image rectangle (0 for non-finite or degenerate triangles).
double ProjectedArea(const Camera& cam, const core::Vec3d& a, const core::Vec3d& b,
                     const core::Vec3d& c);

struct Stats {
  uint64_t triangles = 0, drawn = 0, no_pixels = 0, behind = 0, outside = 0;
  uint64_t degenerate = 0, non_finite = 0, border_skipped = 0, bad_index = 0;
  uint64_t fragments = 0;  // covered pixels over all triangles
  uint64_t written = 0;    // fragments that passed the depth test (and the alpha cut-out)
  uint64_t cut_out = 0;    // textured fragments discarded by the alpha cut-out
  void Count(Outcome o);
};

// Per-pixel nearest surface: camera z (+inf where empty) and triangle index (-1 where empty);
// rgba only for textured rendering. Row-major, row 0 at the top.
struct DepthBuffer {
  int width = 0, height = 0;
  std::vector<double> z;
  std::vector<int32_t> id;
  std::vector<uint8_t> rgba;
  void Reset(int w, int h, bool with_color = false);
  size_t index(int x, int y) const { return size_t(y) * size_t(width) + size_t(x); }
  double depth(int x, int y) const { return z[index(x, y)]; }
};

// Renders an indexed mesh into `buf` (reset to the camera's size): nearer wins, a tie keeps the
// triangle drawn first. Faces with an index out of range count as bad_index.
Stats RenderDepth(const Camera& cam, const std::vector<core::Vec3d>& vertices,
                  const std::vector<std::array<uint32_t, 3>>& faces, const Options& options,
                  DepthBuffer& buf);

// An RGBA8 texture (rows top-down, not owned). Texture coordinates (s, t) in [0, 1]: (0, 0) is
// the top-left corner of texel (0, 0), (1, 1) the bottom-right corner of the last texel; texel
// (i, j) has its centre at ((i + 0.5) / width, (j + 0.5) / height); lookups clamp to the edge.
struct Texture {
  int width = 0, height = 0;
  const uint8_t* rgba = nullptr;
  enum class Filter { kNearest, kBilinear } filter = Filter::kBilinear;
  double alpha_cutoff = 128;  // fragments whose sampled alpha is below this are discarded
};
// Sampled RGBA on the 0-255 scale (all zero for an empty texture).
void SampleTexture(const Texture& tex, double s, double t, double rgba[4]);

struct TexturedTriangle {
  core::Vec3d p[3];
  double uv[3][2] = {{0, 0}, {0, 0}, {0, 0}};
  int texture = 0;  // index into the textures given to RenderTextured
};
// Renders textured triangles into `buf` (reset to the camera's size, with colour): the id is the
// triangle's index; a texture index out of range counts as bad_index.
Stats RenderTextured(const Camera& cam, const std::vector<TexturedTriangle>& triangles,
                     const std::vector<Texture>& textures, const Options& options,
                     DepthBuffer& buf);

}  // namespace pw::raster
