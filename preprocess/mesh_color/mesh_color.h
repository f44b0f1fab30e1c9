// Paper 003's point-based colouring of a triangle mesh from several photographs
// (docs/algorithms.md section 9, docs/tools/mesh-color.md): a depth image per view with
// pw::raster, adaptive upsampling with mesh colours (R = max(1, ceil(sqrt(K * alpha)))), colour
// from every view that sees a sample through registration/color_blend.h, and the pixel usage
// and repetition rates (PUR, PRR).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/result.h"
#include "core/vec.h"
#include "image/image.h"
#include "io/mesh.h"
#include "io/point_chunk.h"
#include "mesh_color/views.h"
#include "raster/raster.h"
#include "registration/color_blend.h"

namespace pw::mesh_color {

// Mesh-colours resolution of a triangle whose largest projected area is `alpha` pixels:
// max(1, ceil(sqrt(density * alpha))), at most max_resolution.
int Resolution(double alpha, double density, int max_resolution);
// Samples of one triangle at resolution R, vertices included: (R + 1)(R + 2) / 2.
uint64_t SamplesPerTriangle(int r);

// The surface samples: vertices first, then edge samples (an edge shared by faces is sampled
// once, at the largest resolution of its faces), then face-interior samples.
struct Samples {
  std::vector<core::Vec3d> position;
  std::vector<core::Vec3d> normal;  // unit (area-weighted over the faces it belongs to), or zero
  uint64_t vertices = 0, edge_samples = 0, face_samples = 0;
};
// `resolution` holds one R >= 1 per face; faces index mesh.vertices (validated by the caller).
// Vertices no face uses are left out.
Samples Upsample(const std::vector<core::Vec3d>& vertices,
                 const std::vector<std::array<uint32_t, 3>>& faces,
                 const std::vector<int>& resolution);

// PUR and PRR (docs/tools/mesh-color.md): for a view, V = pixels with finite depth and c(p) the
// number of visible samples whose projection falls in pixel p.
struct PixelMetrics {
  uint64_t depth_pixels = 0;  // sum of |V_k|
  uint64_t used_pixels = 0;   // sum of |{p in V_k : c_k(p) >= 1}|
  uint64_t hit_pixels = 0;    // sum of |{p : c_k(p) >= 1}|
  uint64_t hits = 0;          // sum of c_k(p)
  double pur() const { return depth_pixels ? double(used_pixels) / double(depth_pixels) : 0; }
  double prr() const { return hit_pixels ? double(hits) / double(hit_pixels) : 0; }
  void Add(const PixelMetrics& o);
};
// One view: `finite[p]` is non-zero where the depth is finite, `count[p]` is c(p).
PixelMetrics CountPixels(const std::vector<uint8_t>& finite, const std::vector<uint32_t>& count);

struct Options {
  bool upsample = true;           // false: vertices only (R = 1)
  double density = 1;             // K in R = ceil(sqrt(K alpha)); 1 is the paper's choice
  int uniform_resolution = 0;     // > 0: this R for every face instead of the adaptive rule
  int max_resolution = 64;        // cap of R (a face filling the image would give hundreds)
  bool skip_border = false;       // the paper's rule for the depth images (raster::Options)
  double depth_tolerance = 0.01;  // visible if z <= D(pixel) + tolerance * z
  double near_plane = 1e-3;       // metres
  // Bilinear samples leave out texels whose depth does not match the sample's (background or
  // another surface at a silhouette); off: plain bilinear samples as the paper.
  bool depth_aware_sampling = true;
  reg::BlendOptions blend{50, reg::BlendOptions::NegativeCos::kOrient};
};

struct ViewReport {
  std::string name;
  raster::Stats raster;
  uint64_t visible_faces = 0;    // faces with a pixel in the depth image, or a visible centroid
  uint64_t visible_samples = 0;  // samples that took a colour sample from this view
  PixelMetrics metrics;
  double depth_seconds = 0;  // rendering the depth image
};

struct Report {
  uint64_t faces = 0, degenerate_faces = 0;  // degenerate: zero area, skipped
  uint64_t vertices = 0, edge_samples = 0, face_samples = 0;
  uint64_t colored = 0, fallback = 0, uncolored = 0;
  uint64_t capped_faces = 0;  // faces whose R hit max_resolution
  int max_r = 0;
  std::vector<ViewReport> views;
  PixelMetrics overall;
  double seconds = 0;
};

struct Output {
  io::PointChunk
      points;  // positions, 16-bit colours (8-bit x 257; black where uncoloured), normals
  std::vector<uint8_t> colored;  // 1 where some view coloured the sample
  Report report;
};

// `images[k]` belongs to views[k] and must have the size of its intrinsics.
core::Result<Output> ColorMesh(const io::Mesh& mesh, const std::vector<View>& views,
                               const std::vector<image::Image>& images, const Options& options,
                               const core::ProgressFn& progress = {});

}  // namespace pw::mesh_color
