// Omnidirectional cameras of a Sea of Images capture (docs/formats/capture.md): the paper's
// paraboloidal catadioptric camera (a hemisphere and a little below the horizon in one disc) and an
// equirectangular panorama. Both are upright: the camera frame has +x along the heading, +y to the
// left and +z up, so a pose is a position and one heading angle.
#pragma once

#include <optional>
#include <string>

#include "core/result.h"
#include "core/vec.h"

namespace pw::soi {

enum class OmniModel { kEquirectangular, kCatadioptric };

struct OmniCamera {
  OmniModel model = OmniModel::kEquirectangular;
  int width = 256, height = 256;
  // Catadioptric only: the zenith angle at the rim of the image disc (radians). 100 degrees sees
  // 10 degrees below the horizon, like the paper's camera on its cart.
  double max_zenith = 100.0 * 3.14159265358979323846 / 180.0;
};

struct Pixel {
  double u = 0,
         v = 0;  // continuous image coordinates: the centre of pixel (i, j) is (i + 0.5, j + 0.5)
};

const char* ModelName(OmniModel m);
core::Result<OmniModel> ParseModel(const std::string& name);
// Checks sizes and angles; the message names what is wrong.
core::Status Validate(const OmniCamera& cam);

// Unit direction in the camera frame -> image position; nullopt where the model does not see it.
std::optional<Pixel> Project(const OmniCamera& cam, const core::Vec3d& dir_camera);

// Project with the camera's constants computed once, for per-pixel loops: the catadioptric model
// then needs no trigonometry (tan(theta / 2) = sqrt(x^2 + y^2) / (1 + z) for a unit direction).
// Project is this.
class Projector {
 public:
  explicit Projector(const OmniCamera& cam);
  // Direction (any length > 0) in the camera frame -> image position; false where not seen.
  bool operator()(const core::Vec3d& dir_camera, Pixel& px) const;

 private:
  OmniCamera cam_;
  double cos_max_zenith_ = 0, scale_ = 0;  // catadioptric: R / tan(max_zenith / 2)
};
// Image position -> unit direction in the camera frame; nullopt outside the image (or its disc).
std::optional<core::Vec3d> Unproject(const OmniCamera& cam, const Pixel& px);

// Camera frame <-> world frame for an upright camera with the given heading (radians,
// counter-clockwise about +z from the world +x axis).
core::Vec3d CameraToWorld(double heading, const core::Vec3d& dir_camera);
core::Vec3d WorldToCamera(double heading, const core::Vec3d& dir_world);

}  // namespace pw::soi
