// `pw-prep planes`: the hybrid level of detail of paper 001 over a whole model
// (docs/tools/planes.md). Bottom up, every node clusters its own points with its children's
// clustered points on a res^3 grid of its cube, detects planes among them (ransac.h), splats
// the planes' textures, packs them per grandparent into atlases, and keeps the points no plane
// took; the result is the layer MODEL/hybrid/ (layer.h).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/result.h"
#include "octree/format.h"
#include "planes/ransac.h"

namespace pw::planes {

struct HybridOptions {
  uint32_t res = 64;  // eps = node side / res
  RansacOptions ransac;
  core::ProgressFn progress;
};

struct LevelStats {
  int level = 0;
  uint64_t nodes = 0;
  uint64_t simplified = 0;  // clustered points
  uint64_t planes = 0;      // accepted planes (one quad each)
  uint64_t quads = 0;
  uint64_t texels = 0;
  uint64_t remaining = 0;  // simplified points no plane took
};

struct HybridSummary {
  std::string layer_dir;
  uint64_t generation = 0;
  uint64_t input_points = 0;  // points read from the model (every node's own points)
  uint64_t nodes = 0;
  uint64_t atlases = 0;
  int candidates = 0;
  std::vector<LevelStats> levels;
  uint64_t layer_bytes = 0;  // hybrid.bin
  uint64_t atlas_bytes = 0;  // all PNG files
  double seconds = 0;
  double cluster_seconds = 0;  // reading and clustering
  double plane_seconds = 0;    // RANSAC
  double texture_seconds = 0;  // splatting and packing
  double write_seconds = 0;    // PNG encoding and the layer file
};

// The cell of the model point with integer coordinates q on the res^3 grid of node k, in exact
// integer arithmetic: floor((q - node min) res / side) per axis, clamped to [0, res - 1]. A
// point on an inner cell face belongs to the cell above it, on the root's max face to the last
// cell; the cells of a child nest exactly in its parent's.
std::array<uint32_t, 3> GridCell(const octree::Grid& g, const octree::NodeKey& k,
                                 const octree::IVec3& q, uint32_t res);

core::Result<HybridSummary> BuildHybrid(const std::string& model_dir, const HybridOptions& o);

}  // namespace pw::planes
