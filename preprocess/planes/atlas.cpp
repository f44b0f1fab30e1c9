#include "planes/atlas.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace pw::planes {

Packing ShelfPack(const std::vector<Size2>& rects, uint32_t width, uint32_t gutter) {
  Packing p;
  p.width = width;
  p.at.resize(rects.size());
  std::vector<size_t> order(rects.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return rects[a].h > rects[b].h; });
  uint64_t x = 0, y = 0, row = 0;
  for (size_t i : order) {
    const Size2 r = rects[i];
    if (x > 0 && x + r.w > width) {
      y += row + gutter;
      x = 0;
      row = 0;
    }
    p.at[i] = {uint32_t(x), uint32_t(y)};
    x += uint64_t(r.w) + gutter;
    row = std::max<uint64_t>(row, r.h);
  }
  p.height = uint32_t(y + row);
  return p;
}

uint32_t AtlasWidth(const std::vector<Size2>& rects, uint32_t gutter) {
  uint64_t widest = 0;
  double area = 0;
  for (const auto& r : rects) {
    widest = std::max<uint64_t>(widest, r.w);
    area += double(r.w + gutter) * double(r.h + gutter);
  }
  return uint32_t(std::max<uint64_t>(widest, uint64_t(std::ceil(std::sqrt(area)))));
}

image::Image SplatTexture(const Quad& q, const PointSet& set, const std::vector<uint32_t>& idx) {
  image::Image img(int(q.width), int(q.height));
  std::vector<double> acc(size_t(q.width) * q.height * 4, 0.0);
  for (uint32_t i : idx) {
    const core::Vec3d rel = set.position[i] - q.origin;
    const double u = std::floor(core::Dot(rel, q.a) / q.eps);
    const double v = std::floor(core::Dot(rel, q.b) / q.eps);
    const size_t tx = size_t(std::clamp(u, 0.0, double(q.width - 1)));
    const size_t ty = size_t(std::clamp(v, 0.0, double(q.height - 1)));
    double* a = &acc[(ty * q.width + tx) * 4];
    const double w = double(std::max<uint64_t>(set.weight[i], 1));
    a[0] += set.color[i].x * w;
    a[1] += set.color[i].y * w;
    a[2] += set.color[i].z * w;
    a[3] += w;
  }
  for (size_t t = 0; t < size_t(q.width) * q.height; ++t) {
    const double* a = &acc[t * 4];
    if (a[3] <= 0) continue;
    for (int c = 0; c < 3; ++c)
      img.rgba[t * 4 + size_t(c)] = uint8_t(std::clamp(std::lround(a[c] / a[3]), 0l, 255l));
    img.rgba[t * 4 + 3] = 255;
  }
  return img;
}

void FillTextureGaps(image::Image& tex, int passes) {
  const int w = tex.width, h = tex.height;
  for (int pass = 0; pass < passes; ++pass) {
    const image::Image before = tex;
    auto opaque = [&](int x, int y) {
      return x >= 0 && y >= 0 && x < w && y < h && before.at(x, y)[3] == 255;
    };
    bool changed = false;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        if (before.at(x, y)[3] != 0) continue;
        const bool gap = (opaque(x - 1, y) && opaque(x + 1, y)) ||
                         (opaque(x, y - 1) && opaque(x, y + 1)) ||
                         (opaque(x - 1, y - 1) && opaque(x + 1, y + 1)) ||
                         (opaque(x + 1, y - 1) && opaque(x - 1, y + 1));
        if (!gap) continue;
        uint32_t sum[3] = {0, 0, 0}, n = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx)
            if ((dx || dy) && opaque(x + dx, y + dy)) {
              const uint8_t* c = before.at(x + dx, y + dy);
              for (int k = 0; k < 3; ++k) sum[k] += c[k];
              ++n;
            }
        uint8_t* t = tex.at(x, y);
        for (int k = 0; k < 3; ++k) t[k] = uint8_t((sum[k] + n / 2) / n);
        t[3] = 255;
        changed = true;
      }
    if (!changed) break;
  }
}

void Blit(const image::Image& tex, Pos2 at, image::Image& atlas) {
  for (int y = 0; y < tex.height; ++y)
    std::copy(tex.at(0, y), tex.at(0, y) + size_t(tex.width) * 4,
              atlas.at(int(at.x), int(at.y) + y));
}

}  // namespace pw::planes
