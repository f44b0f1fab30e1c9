// Level of detail (docs/architecture.md design decision 4, docs/algorithms.md section 5 "prefix
// LOD"): a node is drawn as the prefix of ceil(lod * n) of its shuffled points, with the splat
// grown by 1/sqrt(lod). The level is user-set (1, 1/2, 1/4, ...) and, when adaptive, made coarser
// while the viewer moves fast (paper 000 section 6). The point budget per frame is enforced by PLP
// (plp.h).
#pragma once

#include <cstdint>
#include <vector>

#include "octree/model.h"
#include "visibility/culling.h"

namespace pw::visibility {

inline constexpr double kMinLod = 1.0 / 64;

// Snaps a user fraction to the nearest power of two 2^-k in [kMinLod, 1]; non-finite or
// non-positive values give 1.
double SnapLod(double lod);

// Points drawn of a node holding n points at `lod` (at least one point when n > 0).
uint64_t LodPoints(uint64_t n, double lod);

// Splat size multiplier for `lod`: 1/sqrt(lod).
double LodSplatScale(double lod);

struct AdaptiveLodOptions {
  double reference_speed = 1.0;  // model units per second at which the level halves once
  double min_lod = kMinLod;
};

// User level `user_lod` made coarser with speed: one halving per doubling of
// (1 + speed / reference_speed), i.e. lod = user_lod * 2^-floor(log2(1 + speed / ref)).
double AdaptiveLod(double user_lod, double speed, const AdaptiveLodOptions& opt);

// Adaptive splats (Potree's adaptive point size, per node; docs/architecture-render.md): the
// world spacing each drawn node's splats cover.
//
// SubtreeSpacing (view-independent, for one level of detail): a node drawn as a prefix of
// c = LodPoints(n, lod) of its n points has own = spacing / sqrt(c / n) (a prefix is a uniform
// subsample); a node with children takes min(own, the children's values averaged with their
// subtree point counts as weights), bottom-up, since its points interleave with theirs at their
// density: the finest level sets the size (an empty node takes the average).
std::vector<double> SubtreeSpacing(const std::vector<octree::Node>& nodes, double lod);

struct DrawnNode {
  int32_t node = -1;   // index into `nodes`
  uint64_t count = 0;  // points drawn (a prefix)
};
// The spacing of each drawn node of a frame: its SubtreeSpacing value, except, when `partial`
// (a frame whose visibility left out nodes it would draw given more budget or time), for a node
// with a child that the culler does not put outside the frustum and that is not drawn: that node
// keeps its own (coarser) value, so that its splats close the gap (as Potree sizes points by the
// deepest node drawn). Exact frames (partial false) depend only on the level of detail, so that
// wall tiles and the whole canvas size every node alike.
std::vector<double> DrawSpacing(const std::vector<octree::Node>& nodes,
                                const std::vector<double>& subtree_spacing,
                                const std::vector<DrawnNode>& drawn, bool partial,
                                const FrustumCuller& culler);

}  // namespace pw::visibility
