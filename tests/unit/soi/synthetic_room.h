// Test captures without the simulator: a textured box room rendered analytically (ray against
// the box, a procedural texture per wall) through the omnidirectional camera, with the box as the
// proxy mesh. Shared by the soi unit tests and the soi benchmark.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/vec.h"
#include "image/jpeg.h"
#include "soi/coding.h"
#include "soi/omni_camera.h"
#include "soi/proxy.h"

namespace pw::soi::test {

struct Room {
  core::Vec3d lo{0, 0, 0}, hi{4, 3, 2.5};
  // Texture: tiles of `tile` metres with a colour per wall, smooth stripes and a grain.
  double tile = 0.3;

  std::vector<core::Vec3d> Vertices() const {
    std::vector<core::Vec3d> v;
    for (int i = 0; i < 8; ++i)
      v.push_back({(i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z});
    return v;
  }
  std::vector<std::array<uint32_t, 3>> Faces() const {
    return {{0, 1, 3}, {0, 3, 2}, {4, 6, 7}, {4, 7, 5}, {0, 4, 5}, {0, 5, 1},
            {2, 3, 7}, {2, 7, 6}, {0, 2, 6}, {0, 6, 4}, {1, 5, 7}, {1, 7, 3}};
  }
  Proxy MakeProxy() const { return Proxy::Build(Vertices(), Faces()).value(); }

  // Exit point of a ray from inside the box and the axis of the wall it hits.
  core::Vec3d Hit(const core::Vec3d& o, const core::Vec3d& d, int& axis, int& side) const {
    double best = 1e300;
    axis = 0;
    side = 0;
    for (int k = 0; k < 3; ++k) {
      if (d[k] == 0) continue;
      const double t = ((d[k] > 0 ? hi[k] : lo[k]) - o[k]) / d[k];
      if (t > 0 && t < best) {
        best = t;
        axis = k;
        side = d[k] > 0;
      }
    }
    return o + d * best;
  }

  std::array<double, 3> Colour(const core::Vec3d& p, int axis, int side) const {
    const int a = (axis + 1) % 3, b = (axis + 2) % 3;
    const double s = p[a], t = p[b];
    const int wall = axis * 2 + side;
    const double base[6][3] = {{200, 80, 60},  {60, 160, 90},   {70, 90, 200},
                               {210, 190, 70}, {150, 150, 150}, {120, 60, 150}};
    const bool checker = (int(std::floor(s / tile)) + int(std::floor(t / tile))) % 2 == 0;
    const double stripe = 0.5 + 0.5 * std::sin(7.0 * s + 3.0 * t + wall);
    const double grain = 0.5 + 0.5 * std::sin(9.0 * s) * std::cos(7.0 * t);
    std::array<double, 3> c{};
    for (int k = 0; k < 3; ++k)
      c[size_t(k)] = std::clamp(
          base[wall][k] * (checker ? 1.0 : 0.55) + 40 * stripe - 20 + 25 * grain, 0.0, 255.0);
    return c;
  }

  // The image from `pose` (2 x 2 rays a pixel; black outside a catadioptric disc).
  Pixels8 Render(const OmniCamera& cam, const Pose& pose) const {
    Pixels8 img;
    img.width = cam.width;
    img.height = cam.height;
    img.channels = 3;
    img.data.assign(size_t(cam.width) * size_t(cam.height) * 3, 0);
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        double acc[3] = {0, 0, 0};
        int n = 0;
        for (int sy = 0; sy < 2; ++sy)
          for (int sx = 0; sx < 2; ++sx) {
            const auto d = Unproject(cam, {x + 0.25 + 0.5 * sx, y + 0.25 + 0.5 * sy});
            if (!d) continue;
            int axis = 0, side = 0;
            const core::Vec3d p = Hit(pose.position, CameraToWorld(pose.heading, *d), axis, side);
            const auto c = Colour(p, axis, side);
            for (int k = 0; k < 3; ++k) acc[k] += c[size_t(k)];
            ++n;
          }
        if (n == 0) continue;
        for (int k = 0; k < 3; ++k)
          img.data[(size_t(y) * size_t(cam.width) + size_t(x)) * 3 + size_t(k)] =
              uint8_t(std::lround(acc[k] / n));
      }
    return img;
  }
};

// A zig-zag grid of viewpoints at eye height inside the room.
inline std::vector<Pose> GridPoses(int nx, int ny, double x0, double y0, double step,
                                   double z = 1.5) {
  std::vector<Pose> out;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int ii = (j % 2 == 0) ? i : nx - 1 - i;
      out.push_back({{x0 + ii * step, y0 + j * step, z}, 0.05 * j});
    }
  return out;
}

}  // namespace pw::soi::test
