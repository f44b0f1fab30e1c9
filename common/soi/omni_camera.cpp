#include "soi/omni_camera.h"

#include <algorithm>
#include <cmath>

namespace pw::soi {
namespace {
constexpr double kPi = 3.14159265358979323846;
}

const char* ModelName(OmniModel m) {
  return m == OmniModel::kEquirectangular ? "equirectangular" : "catadioptric";
}

core::Result<OmniModel> ParseModel(const std::string& name) {
  if (name == "equirectangular") return OmniModel::kEquirectangular;
  if (name == "catadioptric") return OmniModel::kCatadioptric;
  return core::Fail("unknown omnidirectional camera model '", name,
                    "' (expected equirectangular or catadioptric)");
}

core::Status Validate(const OmniCamera& cam) {
  if (cam.width < 2 || cam.height < 2 || cam.width > 16384 || cam.height > 16384) {
    return core::Fail("camera size ", std::to_string(cam.width), "x", std::to_string(cam.height),
                      " is outside 2..16384");
  }
  if (cam.model == OmniModel::kCatadioptric &&
      !(cam.max_zenith > 0.1 && cam.max_zenith < kPi - 0.1)) {
    return core::Fail("catadioptric max_zenith must lie in (0.1, pi - 0.1) radians");
  }
  return core::Ok();
}

// Equirectangular: azimuth lambda (counter-clockwise from +x) runs from +pi at u = 0 to -pi at
// u = width, so the heading sits at the image centre and the left half of the image looks left;
// elevation phi runs from +pi/2 at v = 0 to -pi/2 at v = height.
// Catadioptric: a parabolic mirror seen orthographically images zenith angle theta at radius
// r = R tan(theta / 2) / tan(max_zenith / 2), R = half the shorter image side; the heading is
// image-up and +y (left) is image-left.
Projector::Projector(const OmniCamera& cam) : cam_(cam) {
  if (cam.model == OmniModel::kCatadioptric) {
    cos_max_zenith_ = std::cos(cam.max_zenith);
    scale_ = 0.5 * std::min(cam.width, cam.height) / std::tan(0.5 * cam.max_zenith);
  }
}

bool Projector::operator()(const core::Vec3d& d, Pixel& px) const {
  const double n2 = core::Dot(d, d);
  if (!(n2 > 0) || !std::isfinite(n2)) return false;
  const core::Vec3d u = d / std::sqrt(n2);
  if (cam_.model == OmniModel::kEquirectangular) {
    const double lambda = std::atan2(u.y, u.x);
    const double phi = std::asin(std::clamp(u.z, -1.0, 1.0));
    px = {cam_.width * (0.5 - lambda / (2 * kPi)), cam_.height * (0.5 - phi / kPi)};
    return true;
  }
  // Zenith angle theta <= max_zenith, i.e. z >= cos(max_zenith) (a few ulps of slack: the
  // normalisation rounds, and the rim itself is in the image); r sin(lambda) and r cos(lambda)
  // are scale * y / (1 + z) and scale * x / (1 + z).
  if (!(u.z >= cos_max_zenith_ - 1e-14)) return false;
  const double k = scale_ / (1 + u.z);
  px = {0.5 * cam_.width - k * u.y, 0.5 * cam_.height - k * u.x};
  return true;
}

std::optional<Pixel> Project(const OmniCamera& cam, const core::Vec3d& d) {
  Pixel px;
  if (!Projector(cam)(d, px)) return std::nullopt;
  return px;
}

std::optional<core::Vec3d> Unproject(const OmniCamera& cam, const Pixel& px) {
  if (!std::isfinite(px.u) || !std::isfinite(px.v)) return std::nullopt;
  if (px.u < 0 || px.v < 0 || px.u > cam.width || px.v > cam.height) return std::nullopt;
  double lambda = 0, phi = 0;
  if (cam.model == OmniModel::kEquirectangular) {
    lambda = 2 * kPi * (0.5 - px.u / cam.width);
    phi = kPi * (0.5 - px.v / cam.height);
  } else {
    const double dx = px.u - 0.5 * cam.width, dy = px.v - 0.5 * cam.height;
    const double r = std::hypot(dx, dy);
    const double big_r = 0.5 * std::min(cam.width, cam.height);
    if (r > big_r) return std::nullopt;
    lambda = r > 0 ? std::atan2(-dx, -dy) : 0.0;
    const double theta = 2 * std::atan(r / big_r * std::tan(0.5 * cam.max_zenith));
    phi = 0.5 * kPi - theta;
  }
  const double c = std::cos(phi);
  return core::Vec3d{c * std::cos(lambda), c * std::sin(lambda), std::sin(phi)};
}

core::Vec3d CameraToWorld(double heading, const core::Vec3d& d) {
  const double c = std::cos(heading), s = std::sin(heading);
  return {c * d.x - s * d.y, s * d.x + c * d.y, d.z};
}

core::Vec3d WorldToCamera(double heading, const core::Vec3d& d) {
  return CameraToWorld(-heading, d);
}

}  // namespace pw::soi
