// A small deterministic point renderer: projects points with the core camera math, snaps them
// to pixel centres and draws square splats with a depth test. It is the stitching reference of
// the wall tests (a tile render must equal the crop of the whole-canvas render pixel for pixel)
// and pw-server's synthetic test scene.
#pragma once

#include <cstdint>
#include <vector>

#include "core/camera.h"
#include "image/image.h"

namespace pw::wall {

struct ColoredPoint {
  core::Vec3d p;
  uint8_t rgba[4] = {0, 0, 0, 255};
};

// `count` points of a fixed scene in [-1, 1]^3 (a few coloured boxes' surfaces and a random
// cloud), the same for a given seed on every machine.
std::vector<ColoredPoint> TestScene(uint64_t seed, size_t count);

struct PointRenderStats {
  uint64_t points_drawn = 0;  // points whose centre pixel fell inside the framebuffer
};

// Renders into a width x height image (top-down rows, background black with alpha 255) with
// the projection glFrustum(fr) and the view matrix of `view`. Splats are (2*radius+1)^2 pixels.
image::Image RenderPoints(const std::vector<ColoredPoint>& pts, const core::View& view,
                          const core::Frustum& fr, int width, int height, int radius,
                          PointRenderStats* stats = nullptr);

}  // namespace pw::wall
