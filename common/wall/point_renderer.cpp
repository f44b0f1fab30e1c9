#include "wall/point_renderer.h"

#include <cmath>
#include <limits>

namespace pw::wall {

namespace {

uint64_t SplitMix(uint64_t& s) {
  uint64_t z = (s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double Uniform(uint64_t& s) { return double(SplitMix(s) >> 11) * 0x1.0p-53; }

}  // namespace

std::vector<ColoredPoint> TestScene(uint64_t seed, size_t count) {
  std::vector<ColoredPoint> out;
  out.reserve(count);
  uint64_t s = seed * 0x2545F4914F6CDD1Dull + 1;
  for (size_t k = 0; k < count; ++k) {
    ColoredPoint cp;
    if (k % 4 == 3) {  // random cloud
      cp.p = {2 * Uniform(s) - 1, 2 * Uniform(s) - 1, 2 * Uniform(s) - 1};
    } else {  // surfaces of three boxes
      int box = int(k % 3);
      core::Vec3d c{-0.5 + 0.5 * box, 0.4 * box - 0.4, -0.3 * box};
      double half = 0.18 + 0.06 * box;
      int face = int(SplitMix(s) % 6);
      double a = 2 * Uniform(s) - 1, b = 2 * Uniform(s) - 1;
      core::Vec3d q;
      int axis = face / 2;
      double sign = face % 2 ? 1 : -1;
      q[axis] = sign;
      q[(axis + 1) % 3] = a;
      q[(axis + 2) % 3] = b;
      cp.p = c + q * half;
    }
    cp.rgba[0] = uint8_t(std::lround(127.5 + 127.5 * cp.p.x));
    cp.rgba[1] = uint8_t(std::lround(127.5 + 127.5 * cp.p.y));
    cp.rgba[2] = uint8_t(std::lround(127.5 + 127.5 * cp.p.z));
    cp.rgba[3] = 255;
    out.push_back(cp);
  }
  return out;
}

image::Image RenderPoints(const std::vector<ColoredPoint>& pts, const core::View& view,
                          const core::Frustum& fr, int width, int height, int radius,
                          PointRenderStats* stats) {
  image::Image img(width, height);
  for (size_t k = 3; k < img.rgba.size(); k += 4) img.rgba[k] = 255;
  std::vector<double> depth(size_t(width) * height, std::numeric_limits<double>::infinity());
  const core::Mat4d vm = core::ViewMatrix(view);
  const core::Mat4d pm = core::ProjectionMatrix(fr);
  uint64_t drawn = 0;
  for (const ColoredPoint& cp : pts) {
    const core::Vec3d& p = cp.p;
    double ex = vm[0] * p.x + vm[4] * p.y + vm[8] * p.z + vm[12];
    double ey = vm[1] * p.x + vm[5] * p.y + vm[9] * p.z + vm[13];
    double ez = vm[2] * p.x + vm[6] * p.y + vm[10] * p.z + vm[14];
    double d = -ez;  // distance along the view axis: identical for every tile of a frame
    if (!(d >= fr.n && d <= fr.f)) continue;
    double cx = pm[0] * ex + pm[8] * ez, cy = pm[5] * ey + pm[9] * ez, cw = -ez;
    double wx = (cx / cw + 1) * 0.5 * width, wy = (cy / cw + 1) * 0.5 * height;
    if (!(wx > -radius - 1 && wx < width + radius + 1 && wy > -radius - 1 &&
          wy < height + radius + 1))
      continue;
    int px = int(std::floor(wx)), py = int(std::floor(wy));  // py counted from the bottom
    if (px >= 0 && px < width && py >= 0 && py < height) ++drawn;
    for (int dy = -radius; dy <= radius; ++dy) {
      int y = py + dy;
      if (y < 0 || y >= height) continue;
      int row = height - 1 - y;
      for (int dx = -radius; dx <= radius; ++dx) {
        int x = px + dx;
        if (x < 0 || x >= width) continue;
        size_t idx = size_t(row) * width + x;
        if (d < depth[idx]) {
          depth[idx] = d;
          uint8_t* o = &img.rgba[idx * 4];
          o[0] = cp.rgba[0];
          o[1] = cp.rgba[1];
          o[2] = cp.rgba[2];
          o[3] = cp.rgba[3];
        }
      }
    }
  }
  if (stats) stats->points_drawn = drawn;
  return img;
}

}  // namespace pw::wall
