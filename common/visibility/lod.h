// Level of detail (docs/architecture.md design decision 4, docs/algorithms.md section 5 "prefix
// LOD"): a node is drawn as the prefix of ceil(lod * n) of its shuffled points, with the splat
// grown by 1/sqrt(lod). The level is user-set (1, 1/2, 1/4, ...) and, when adaptive, made coarser
// while the viewer moves fast (paper 000 section 6). The point budget per frame is enforced by PLP
// (plp.h).
#pragma once

#include <cstdint>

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

}  // namespace pw::visibility
