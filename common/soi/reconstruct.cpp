#include "soi/reconstruct.h"

#include <algorithm>
#include <cmath>

namespace pw::soi {

bool OutputRay(const OutputView& view, int x, int y, core::Vec3d& dir) {
  core::Vec3d d;
  if (view.kind == OutputView::Kind::kOmni) {
    const auto u = Unproject(view.omni, {x + 0.5, y + 0.5});
    if (!u) return false;
    d = *u;
  } else {
    // The canvas and this pixel's place in it (the view itself when it is the whole canvas).
    const bool part = view.canvas_width > 0;
    const int cw = part ? view.canvas_width : view.width;
    const int ch = part ? view.canvas_height : view.height;
    const int cx = part ? view.canvas_x + x : x, cy = part ? view.canvas_y + y : y;
    if (view.kind == OutputView::Kind::kPlanar && view.off_axis()) {
      const double tx = view.tan_left + (cx + 0.5) / cw * (view.tan_right - view.tan_left);
      const double ty = view.tan_top - (cy + 0.5) / ch * (view.tan_top - view.tan_bottom);
      d = core::Normalized(core::Vec3d{1, -tx, ty});
    } else {
      const double f = 0.5 * cw / std::tan(0.5 * view.hfov);
      const double sx = cx + 0.5 - 0.5 * cw, sy = cy + 0.5 - 0.5 * ch;
      if (view.kind == OutputView::Kind::kPlanar) {
        d = core::Normalized(core::Vec3d{f, -sx, -sy});
      } else {
        const double az = -sx / cw * view.hfov;
        const double fa = cw / view.hfov;  // pixels per radian at the horizon
        d = core::Normalized(core::Vec3d{std::cos(az), std::sin(az), -sy / fa});
      }
    }
  }
  dir = CameraToWorld(view.pose.heading, d);
  return true;
}

Pixels8 Reconstruct(const OmniCamera& cam, const Proxy& proxy, const OutputView& view,
                    const std::vector<Source>& sources, WarpMode mode) {
  const int w = view.kind == OutputView::Kind::kOmni ? view.omni.width : view.width;
  const int h = view.kind == OutputView::Kind::kOmni ? view.omni.height : view.height;
  Pixels8 out;
  out.width = w;
  out.height = h;
  out.channels = 3;
  out.data.assign(size_t(w) * size_t(h) * 3, 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      core::Vec3d d;
      if (!OutputRay(view, x, y, d)) continue;
      core::Vec3d hit;
      bool at_infinity = mode == WarpMode::kUnwarped;
      if (!at_infinity) {
        const auto t = proxy.Intersect(view.pose.position, d);
        if (t)
          hit = view.pose.position + d * *t;
        else
          at_infinity = true;
      }
      double acc[3] = {0, 0, 0}, wsum = 0;
      for (const Source& s : sources) {
        if (!s.image || !(s.weight > 0)) continue;
        const core::Vec3d dir = at_infinity ? d : hit - s.pose.position;
        const auto px = Project(cam, WorldToCamera(s.pose.heading, dir));
        if (!px) continue;
        double rgb[3];
        Sample(cam, *s.image, px->u, px->v, rgb);
        for (int c = 0; c < 3; ++c) acc[c] += s.weight * rgb[c];
        wsum += s.weight;
      }
      if (!(wsum > 0)) continue;
      uint8_t* o = &out.data[(size_t(y) * size_t(w) + size_t(x)) * 3];
      for (int c = 0; c < 3; ++c) o[c] = uint8_t(std::clamp(std::lround(acc[c] / wsum), 0L, 255L));
    }
  return out;
}

}  // namespace pw::soi
