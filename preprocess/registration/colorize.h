// Colours from photos onto points (paper 000 section 5, paper 003's blending): each photo
// renders a depth image of the points (splat z-buffer), a point takes a sample from a photo only
// where it is visible (z <= D(u, v) + tolerance), and the samples of several photos are blended
// by color_blend.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "camera_model.h"
#include "color_blend.h"
#include "core/progress.h"
#include "core/result.h"
#include "core/vec.h"
#include "image/image.h"

namespace pw::reg {

struct Photo {
  std::string name;
  const image::Image* image = nullptr;  // not owned
  Intrinsics intrinsics;                // of this (possibly undistorted) image
  CameraPose pose;                      // world -> camera
};

struct ColorizeOptions {
  double depth_tolerance = 0.01;        // relative to depth (1%)
  double spacing_tolerance = 2.0;       // ... plus this many point spacings,
  double max_spacing_tolerance = 0.05;  // ... at most this fraction of the depth
  double splat_scale = 0.75;            // splat radius in pixels = scale * f * spacing / z
  int max_splat_radius = 8;             // pixels
  int spacing_k = 6;                    // point spacing = distance to the k-th nearest neighbour
  int normal_k = 12;                    // PCA normals when none are given
  BlendOptions blend;
  int threads = 0;
};

// Depth image of the points (camera z, +inf where empty), row-major, width * height.
struct DepthImage {
  int width = 0, height = 0;
  std::vector<float> z;
  float at(int x, int y) const { return z[size_t(y) * size_t(width) + size_t(x)]; }
};
// `spacing` (per point, metres) sets each splat's radius; empty: one-pixel splats.
DepthImage RenderDepth(const std::vector<core::Vec3d>& points, const std::vector<double>& spacing,
                       const Intrinsics& k, const CameraPose& pose, const ColorizeOptions& o);

struct PhotoStats {
  size_t in_front = 0, in_image = 0, visible = 0;
};

struct ColorizeResult {
  std::vector<uint8_t> rgb;      // 3 per point (0 where uncoloured)
  std::vector<uint8_t> colored;  // 1 where some photo saw the point
  std::vector<PhotoStats> photos;
  size_t colored_count = 0, fallback_count = 0;
  double seconds = 0;
};

// `normals` may be empty (PCA normals from the points); otherwise one per point (zero = unknown).
core::Result<ColorizeResult> ColorizePoints(const std::vector<core::Vec3d>& points,
                                            const std::vector<core::Vec3d>& normals,
                                            const std::vector<Photo>& photos,
                                            const ColorizeOptions& options,
                                            const core::ProgressFn& progress = {});

// Point spacing (distance to the k-th nearest neighbour) and PCA normals (unoriented).
std::vector<double> PointSpacing(const std::vector<core::Vec3d>& points, int k);
std::vector<core::Vec3d> PcaNormals(const std::vector<core::Vec3d>& points, int k);

// Bilinear sample (pixel centres at integer coordinates); false outside the image.
bool SampleBilinear(const image::Image& img, double u, double v, double rgb[3]);

}  // namespace pw::reg
