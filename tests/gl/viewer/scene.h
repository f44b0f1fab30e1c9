// Test scenes for the viewer: an occluded indoor scene (a room split by a wall with a door,
// boxes, a floor) as a coloured point chunk, built into a model with the octree builder.
#pragma once

#include <filesystem>
#include <random>
#include <string>

#include "io/point_chunk.h"
#include "octree/builder.h"
#include "octree/input.h"

namespace pw::test {

inline io::PointChunk IndoorScene(size_t points, core::Vec3d offset = {}, uint32_t seed = 7) {
  io::PointChunk c;
  c.attributes = io::kColor;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  auto add = [&](core::Vec3d p, io::Rgb16 col) {
    c.position.push_back(p + offset);
    c.color.push_back(col);
  };
  const size_t floor_n = points / 3, wall_n = points / 3, box_n = points - floor_n - wall_n;
  for (size_t i = 0; i < floor_n; ++i)
    add({20 * u(rng), 12 * u(rng), 0.0}, {uint16_t(20000 + 20000 * u(rng)), 30000, 20000});
  for (size_t i = 0; i < wall_n; ++i) {
    // Outer walls on x = 0, x = 20, y = 0, y = 12 and an inner wall at x = 10 with a door.
    double t = u(rng), z = 3 * u(rng);
    int w = int(u(rng) * 5);
    core::Vec3d p;
    if (w == 0) p = {0, 12 * t, z};
    if (w == 1) p = {20, 12 * t, z};
    if (w == 2) p = {20 * t, 0, z};
    if (w == 3) p = {20 * t, 12, z};
    if (w == 4) {
      p = {10, 12 * t, z};
      if (p.y > 5 && p.y < 7 && z < 2.2) continue;
    }
    add(p, {uint16_t(10000 * w), 50000, uint16_t(60000 - 10000 * w)});
  }
  for (size_t i = 0; i < box_n; ++i) {
    int b = int(u(rng) * 6);
    core::Vec3d base{2.0 + 3.0 * b, 2.0 + (b % 3) * 3.0, 0};
    add(base + core::Vec3d{1.5 * u(rng), 1.5 * u(rng), 1.5 * u(rng)},
        {60000, uint16_t(10000 * b), uint16_t(5000 * b)});
  }
  return c;
}

inline core::Result<octree::BuildSummary> BuildScene(const std::string& dir, io::PointChunk chunk,
                                                     uint32_t capacity = 2000,
                                                     uint64_t memory = 64ull << 20) {
  octree::BuildOptions o;
  o.capacity = capacity;
  o.overwrite = true;
  o.threads = 2;
  o.memory = memory;
  o.resolution = 1e-4;
  return octree::BuildModel({octree::ChunkInput("scene", std::move(chunk))}, dir, o);
}

inline std::string TempDir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() /
           ("pw_viewer_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d.string();
}

}  // namespace pw::test
