// A synthetic-scene FrameRenderer (wall::RenderPoints over wall::TestScene) for the wall tests,
// the demo before a model exists, and benchmarks of the wall's own overhead. Deterministic: a
// tile render equals its crop of a whole-canvas render pixel for pixel.
#pragma once

#include <memory>

#include "viewer/frame_renderer.h"
#include "wall/point_renderer.h"

namespace pw::server {

struct TestSceneOptions {
  size_t points = 200'000;
  uint64_t seed = 1;
  int splat_radius = 1;  // (2r+1)^2 pixel squares
};

std::unique_ptr<viewer::FrameRenderer> CreateTestSceneRenderer(const viewer::RenderSettings& s,
                                                               const TestSceneOptions& o);

}  // namespace pw::server
