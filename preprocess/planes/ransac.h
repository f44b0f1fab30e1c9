// RANSAC plane detection per octree node with the compactness score of docs/algorithms.md
// section 7: c = v when t < phi (v - 4), else 0; best candidate kept, inliers removed, repeated
// while the score is positive. Each plane becomes one textured quad.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/vec.h"

namespace pw::planes {

struct RansacOptions {
  double phi = 8;              // a texel renders phi times faster than a vertex
  double failure_prob = 1e-6;  // p_f: chance of missing a plane in one round
  int planes = 5;              // k: planes expected per node (sets the candidate count)
  int candidates = 0;          // l; 0: CandidateCount(failure_prob, planes)
  uint64_t seed = 0x0001a7e5ull;
};

// l = ceil(ln(1 / p_f) k^2): the count for equal support p_s ~ 1 / k^2 with ln(1 - p_s) ~ -p_s.
int CandidateCount(double failure_prob, int k);
// Without the approximations: p_s = (n - k)(n - 2k) / (k^2 (n - 1)(n - 2)) for n points on k
// planes of equal support, l = ln(p_f) / ln(1 - p_s). Infinite when p_s <= 0.
double CandidateCountExact(double failure_prob, int k, double n);

// The compactness test t < phi (v - 4), never true for v <= 4.
bool IsCompact(uint64_t texels, uint64_t inliers, double phi);
// c = v when compact, else 0.
uint64_t Score(uint64_t texels, uint64_t inliers, double phi);

// The quad of a plane: the rectangle bounding the inliers' projections on their 2-D PCA axes
// a and b (a x b = normal), or on the in-plane directions of the cube's axes when that needs
// fewer texels (nearly isotropic inliers), grown symmetrically to whole texels of pitch eps:
// corner[0] = origin, corner[1] = origin + a W eps, corner[2] = corner[1] + b H eps,
// corner[3] = origin + b H eps.
struct Quad {
  core::Vec3d normal, a, b, origin;
  double d = 0;  // normal . x = d on the plane
  double eps = 0;
  uint32_t width = 1, height = 1;  // texels W, H (at least 1)
  std::array<core::Vec3d, 4> corner() const;
  uint64_t texels() const { return uint64_t(width) * height; }
};

// The rectangle of points[idx] in the plane (normal, d); the points are projected onto it.
Quad FitQuad(const std::vector<core::Vec3d>& points, const std::vector<uint32_t>& idx,
             const core::Vec3d& normal, double d, double eps);

struct Plane {
  Quad quad;
  std::vector<uint32_t> inliers;  // indices into the input points
};

struct Detection {
  std::vector<Plane> planes;
  std::vector<uint32_t> remaining;  // indices of the points no plane took
  int candidates = 0;               // l used per round
};

// Detects planes among `points` (node-local coordinates, a cube of side `size`) with inlier
// distance eps. Deterministic for a given options.seed.
Detection DetectPlanes(const std::vector<core::Vec3d>& points, double eps, double size,
                       const RansacOptions& o);

}  // namespace pw::planes
