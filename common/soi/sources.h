// The per-frame choice of the images a novel view is made from (docs/algorithms.md section 8),
// shared by the standalone walkthrough and the display wall: the observer the cut cache predicts
// from, and the Delaunay triangle of the cut's viewpoints around the eye with its barycentric
// weights. The choice depends only on the cut and the eye, never on the part of the view being
// drawn, so that every wall tile reconstructs from the same three images.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/camera.h"
#include "soi/cut_cache.h"
#include "soi/delaunay.h"
#include "soi/reconstruct.h"

namespace pw::soi {

// The eye of a view (camera frame of core/camera.h: looking down -z) as a SOI pose: its position
// and the heading of its view direction about the vertical (SOI views are level; pitch and roll
// are dropped). A view looking straight up or down keeps heading 0.
Pose EyePose(const core::View& view);

// The observer at `eye` looking along `forward`, moving at (eye - previous) / dt: zero velocity
// when dt is not a positive finite number (the first frame, a repeated frame time).
Observer PredictObserver(const core::Vec3d& eye, const core::Vec3d& forward,
                         const core::Vec3d& previous, double dt);

struct EyeSources {
  std::vector<CutEntry> cut;    // the cut the sources were chosen from (holds their images)
  Location location;            // ids index `cut`; clamped outside the hull
  std::vector<Source> sources;  // location.count entries, images owned by `cut`
  std::array<int, 3> nodes{-1, -1, -1};  // tree nodes of the sources (-1: unused)
  // FNV-1a 64 of the nodes and the weights' bits: equal on two ranks exactly when they chose the
  // same images with the same weights.
  uint64_t fingerprint = 0;
};

// The sources of the view at (x, y) from `cut` (Delaunay sites inserted in the cut's order).
EyeSources SourcesAtEye(std::vector<CutEntry> cut, double x, double y);

}  // namespace pw::soi
