#include "soi/sources.h"

#include <cmath>
#include <cstring>
#include <utility>

namespace pw::soi {

Pose EyePose(const core::View& view) {
  const core::Vec3d fwd = core::Rotate(view.orientation, {0, 0, -1});
  return {view.position, std::atan2(fwd.y, fwd.x)};
}

Observer PredictObserver(const core::Vec3d& eye, const core::Vec3d& forward,
                         const core::Vec3d& previous, double dt) {
  Observer o;
  o.position = eye;
  o.view = forward;
  o.velocity = std::isfinite(dt) && dt > 0 ? (eye - previous) / dt : core::Vec3d{0, 0, 0};
  return o;
}

EyeSources SourcesAtEye(std::vector<CutEntry> cut, double x, double y) {
  EyeSources r;
  r.cut = std::move(cut);
  Delaunay dt;
  for (size_t i = 0; i < r.cut.size(); ++i)
    dt.Insert(r.cut[i].pose.position.x, r.cut[i].pose.position.y, int(i));
  r.location = dt.Locate(x, y);
  uint64_t h = 14695981039346656037ull;
  auto mix = [&h](const void* p, size_t n) {
    const auto* b = static_cast<const uint8_t*>(p);
    for (size_t k = 0; k < n; ++k) h = (h ^ b[k]) * 1099511628211ull;
  };
  for (int k = 0; k < r.location.count; ++k) {
    const CutEntry& e = r.cut[size_t(r.location.id[size_t(k)])];
    const double w = r.location.weight[size_t(k)];
    r.sources.push_back({e.pose, e.image.get(), w});
    r.nodes[size_t(k)] = e.node;
    mix(&e.node, sizeof e.node);
    mix(&w, sizeof w);
  }
  r.fingerprint = h;
  return r;
}

}  // namespace pw::soi
