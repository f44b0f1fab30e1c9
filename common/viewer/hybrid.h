// Paper 001's hybrid level of detail at render time (docs/algorithms.md section 7,
// docs/architecture-viewer.md "Hybrid rendering"): the hybrid layer beside a model
// (docs/formats/hybrid.md) decoded for drawing, and the cut by screen-space error over its nodes.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/box.h"
#include "core/camera.h"
#include "core/result.h"
#include "image/image.h"
#include "render/batch.h"

namespace pw::octree {
class Model;
struct Node;
}  // namespace pw::octree

namespace pw::viewer {

// One node of the layer: it stands for its whole subtree at error eps = side / res.
struct HybridNode {
  core::Box3d cube;
  double eps = 0;
  core::Box3d bounds;  // the cube and every quad corner, grown by eps (frustum culling)
  std::vector<render::DrawQuad> quads;
  uint32_t atlas = 0;              // index into HybridScene::atlases (when quads is not empty)
  std::vector<core::Vec3f> local;  // remaining points relative to cube.min (cell centres)
  std::vector<uint32_t> rgba8;     // their colours
  bool empty() const { return quads.empty() && local.empty(); }
};

struct HybridScene {
  uint32_t res = 64;
  std::vector<HybridNode> nodes;      // in the model's node order
  std::vector<image::Image> atlases;  // RGBA8, rows top-down
  uint64_t quads = 0, points = 0, texels = 0, bytes = 0;
};

// Reads MODEL/hybrid (checked against the model: generation, node keys and cubes, every atlas's
// size and CRC) and decodes every node's quads and remaining points and every atlas.
core::Result<HybridScene> LoadHybridScene(const octree::Model& model);

struct HybridCutParams {
  core::View view;
  core::Frustum cull;         // frustum of the frame (culls node bounds)
  double focal_px = 1;        // pixels per unit at distance 1 (projection[1][1] * height / 2)
  double screen_error = 0.5;  // pixels
  // Optional (PLP/cPLP): only nodes marked here are visited; an unmarked child is skipped and a
  // node none of whose children is marked is drawn itself.
  const std::vector<uint8_t>* marked = nullptr;
};

// The cut: from the root, a node whose bounds are in the frustum is drawn when its projected
// error eps * focal_px / max(distance from the eye to its cube, near) is <= screen_error or it
// has no (marked) children; otherwise its children are visited. Nodes are returned ascending.
std::vector<int32_t> HybridCut(const HybridScene& scene, const std::vector<octree::Node>& nodes,
                               const HybridCutParams& p);
// The projected error of node n in pixels, as HybridCut computes it.
double HybridError(const HybridScene& scene, size_t n, const core::View& view, double focal_px);

// How far crack hiding grows (and at most tilts) node n's quads, in world units: the larger of
// its error eps (the paper's rule) and half a pixel at the node's farthest cube corner. A point
// marks the whole pixel it falls in, while a quad covers only the pixels whose centres it
// contains, so without the half pixel every outline a quad shares with empty space (a wall's
// top edge, a silhouette) loses a row of pixels that the point render shows.
double CrackHidingGrow(const HybridScene& scene, size_t n, const core::View& view, double focal_px);

}  // namespace pw::viewer
