// MLS projection (Levin; docs/algorithms.md section 3): theta(d) = exp(-d^2/h^2), h = 4a for
// scanner accuracy a, support radius R_s ~ 3h, an iterated weighted reference plane, a bivariate
// polynomial of degree m (2 -> 1 -> plane on ill conditioning), normals towards the scanner.
// Every input point keeps its output slot; points that cannot be smoothed are counted.
#pragma once

#include <cstdint>
#include <vector>

#include "core/progress.h"
#include "core/result.h"
#include "core/vec.h"

namespace pw::reg {

struct MlsOptions {
  double h = 4 * 0.0127;      // Gaussian width (metres); h = 4a
  double support_radius = 0;  // R_s; 0 means 3h
  int degree = 2;             // polynomial degree 0 (plane), 1 or 2
  int min_neighbors = 3;      // fewer (query included) -> kept unsmoothed
  int max_plane_iterations = 20;
  double plane_tolerance = 1e-6;  // stop when q moves less than this * h
  double max_condition = 1e8;     // of the normal equations, else lower the degree
  int threads = 0;                // 0: hardware concurrency
};

enum class MlsStatus : uint8_t {
  kDegree2 = 0,     // projected with a degree-2 polynomial
  kDegree1 = 1,     // degree 1 (requested, or degree 2 was ill conditioned)
  kPlane = 2,       // reference plane only
  kUnsmoothed = 3,  // too few neighbours: point unchanged, normal zero
  kInvalid = 4,  // coincident or collinear neighbourhood (normal undefined): unchanged, normal zero
};
const char* ToString(MlsStatus s);

struct MlsResult {
  std::vector<core::Vec3d> position;  // same size and order as the input
  std::vector<core::Vec3d> normal;    // unit, p.n < 0 seen from the point's viewpoint
  std::vector<MlsStatus> status;
  std::vector<uint16_t> neighbors;      // neighbours used (clamped to 65535)
  uint64_t count[5] = {0, 0, 0, 0, 0};  // per MlsStatus
  double seconds = 0;
};

// `viewpoints` gives the scanner origin(s) in the points' frame; `viewpoint_index` (empty: all
// points use viewpoints[0]) picks one per point. With no viewpoints the origin is used.
core::Result<MlsResult> MlsProject(const std::vector<core::Vec3d>& points,
                                   const MlsOptions& options,
                                   const std::vector<core::Vec3d>& viewpoints = {},
                                   const std::vector<uint16_t>& viewpoint_index = {},
                                   const core::ProgressFn& progress = {});

}  // namespace pw::reg
