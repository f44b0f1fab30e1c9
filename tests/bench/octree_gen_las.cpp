// Writes a synthetic aerial-LiDAR-like LAS file (2.5D terrain with buildings, intensity and
// colour) of N points, streaming, for the oct-gen / oct-add benchmarks (deploy/bench.sh).
// Usage: octree_gen_las OUT.las N [--seed S] [--origin X Y] [--extent M]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "io/writer.h"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr,
                 "usage: octree_gen_las OUT.las N [--seed S] [--origin X Y] [--extent M]\n");
    return 2;
  }
  std::string out = argv[1];
  uint64_t n = std::strtoull(argv[2], nullptr, 10);
  uint64_t seed = 1;
  double x0 = 500000, y0 = 5000000, extent = 2000;
  for (int i = 3; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--seed" && i + 1 < argc)
      seed = std::strtoull(argv[++i], nullptr, 10);
    else if (a == "--origin" && i + 2 < argc) {
      x0 = std::atof(argv[++i]);
      y0 = std::atof(argv[++i]);
    } else if (a == "--extent" && i + 1 < argc)
      extent = std::atof(argv[++i]);
    else {
      std::fprintf(stderr, "octree_gen_las: unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  pw::io::WriterOptions w;
  w.attributes = pw::io::kIntensity | pw::io::kColor;
  w.bounds = pw::core::Box3d({x0, y0, 0}, {x0 + extent, y0 + extent, 120});
  w.las_scale = 1e-3;
  auto writer = pw::io::CreatePointWriter(out, w);
  if (!writer.ok()) {
    std::fprintf(stderr, "octree_gen_las: %s\n", writer.error().message.c_str());
    return 1;
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> noise(0, 0.03);
  pw::io::PointChunk c;
  c.attributes = w.attributes;
  uint64_t done = 0;
  while (done < n) {
    c.clear();
    uint64_t m = std::min<uint64_t>(n - done, 1 << 20);
    for (uint64_t i = 0; i < m; ++i) {
      double x = u(rng) * extent, y = u(rng) * extent;
      double z = 20 + 8 * std::sin(x / 97.0) * std::cos(y / 131.0) + 0.002 * x;
      bool roof = std::fmod(x, 60.0) < 25 && std::fmod(y, 80.0) < 30;
      if (roof) z += 12;
      z += noise(rng);
      c.position.push_back({x0 + x, y0 + y, std::clamp(z, 0.0, 119.0)});
      c.intensity.push_back(float(roof ? 0.7 : 0.3) + float(u(rng) * 0.2));
      uint16_t g = uint16_t(roof ? 40000 : 20000 + int(u(rng) * 20000));
      c.color.push_back({uint16_t(g / 2), g, uint16_t(g / 3)});
    }
    auto st = (*writer)->Write(c);
    if (!st.ok()) {
      std::fprintf(stderr, "octree_gen_las: %s\n", st.error().message.c_str());
      return 1;
    }
    done += m;
  }
  auto st = (*writer)->Close();
  if (!st.ok()) {
    std::fprintf(stderr, "octree_gen_las: %s\n", st.error().message.c_str());
    return 1;
  }
  return 0;
}
