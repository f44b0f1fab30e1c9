// The model the export tests (Potree, COPC) start from: points at UTM-like coordinates built
// into an octree model in a temporary directory. Tests that include this link pw::octree.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <utility>

#include "io/point_chunk.h"
#include "octree/builder.h"
#include "octree/input.h"
#include "octree/model.h"
#include "temp_dir.h"

namespace pw::test {

// n points in a 10 m cube at UTM-like coordinates, on a 1 mm grid (+0.2 mm, so that quantising
// never meets a rounding tie), with the given attributes (intensity and colour vary per point).
inline io::PointChunk UtmPoints(size_t n, uint32_t attributes, uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> d(0, 10);
  io::PointChunk c;
  c.attributes = attributes;
  for (size_t i = 0; i < n; ++i) {
    auto snap = [](double v) { return std::floor(v * 1000.0) / 1000.0 + 0.0002; };
    c.position.push_back({500000 + snap(d(rng)), 4000000 + snap(d(rng)), 100 + snap(d(rng))});
    if (attributes & io::kIntensity) c.intensity.push_back(float(i % 997) / 996.f);
    if (attributes & io::kColor)
      c.color.push_back({uint16_t(i * 7 % 65536), uint16_t(i * 13 % 65536), uint16_t(i % 256)});
  }
  return c;
}

// Builds `c` into "<t>/model" with the given node capacity and opens it.
inline octree::Model BuildTestModel(const TempDir& t, io::PointChunk c, uint32_t capacity) {
  octree::BuildOptions o;
  o.capacity = capacity;
  o.threads = 2;
  o.memory = 64ull << 20;
  auto s = octree::BuildModel({octree::ChunkInput("scan", std::move(c))}, t / "model", o);
  EXPECT_TRUE(s.ok()) << s.error().message;
  auto m = octree::Model::Open(t / "model");
  EXPECT_TRUE(m.ok()) << m.error().message;
  return std::move(m).value();
}

}  // namespace pw::test
