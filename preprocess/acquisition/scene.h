// Scene files for the simulated acquisition (docs/formats/scene.md): geometry with materials,
// scanner stations, cameras and the list of effects to simulate. Only listed effects are
// applied; with none, scans and photos are exact.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "acquisition/geometry.h"
#include "core/camera.h"
#include "core/result.h"
#include "io/reader.h"
#include "soi/capture.h"
#include "soi/omni_camera.h"

namespace pw::prep::sim {

struct Station {
  std::string name;
  io::Pose pose;  // scanner frame -> world; the scanner rotates about its local +z axis
  double hfov_deg = 360, vfov_deg = 150;
  double theta_center_deg = 0, phi_center_deg = 0;
  double h_step_deg = 0.5, v_step_deg = 0.5;
  double min_range = 0.3, max_range = 12.0;
  double accuracy = 0.0127;  // nominal 1-sigma range accuracy (m); used by range_noise if asked
  std::string preset;
  int strips() const;  // azimuth steps
  int samples_per_strip() const;
  double Theta(int strip) const;  // radians, wrapped to (-pi, pi]
  double Phi(int sample) const;   // radians
};

struct Camera {
  std::string name;
  // Camera -> world in the OpenCV convention: camera x right, y down, z forward (view direction).
  core::Vec3d position;
  core::Quat orientation;
  int width = 640, height = 480;
  double fx = 500, fy = 500, cx = 319.5, cy = 239.5;  // pixel centres at integer coordinates
  double k1 = 0, k2 = 0, k3 = 0;  // radial distortion (used only with the lens_distortion effect)
};

enum class EffectType {
  kRangeNoise,      // r += N(0, sigma + sigma_per_m * r)
  kIntensityBias,   // r += B(true intensity): linear b0 + slope * i, or a piecewise-linear table
  kIntensityNoise,  // i += N(0, sigma) in 8-bit units, rounded and clamped
  kMixedPixels,     // at depth edges: r = r + w (r_neighbour - r), w ~ U(0, max_weight)
  kDropout,         // each sample lost with probability `rate`; below_intensity always lost
  kRangeLimits,     // max range grows linearly with intensity from dark_max_range to max_range
  kLensDistortion,  // photos through the radial distortion k1, k2, k3
  kVignetting,      // photo colour *= 1 - strength * (rho / rho_corner)^2
  // Omnidirectional capture effects (docs/formats/scene.md, [omni_capture]).
  kSensorNoise,    // omni image colour += N(0, sigma_rgb[c]) per pixel and channel
  kPoseNoise,      // stored position / heading = truth + N(0, sigma_x / sigma_y / sigma_heading)
  kExposure,       // omni image colour *= gain, one gain ~ U(gain_min, gain_max) per image
  kFiducialNoise,  // fiducial observations += N(0, sigma) pixels in u and v
  kProxyError,     // proxy triangles moved by `offset` metres along their normal
};

const char* ToString(EffectType t);

struct Effect {
  EffectType type;
  std::vector<std::string> objects;   // empty: all (scanner effects keyed on the hit object)
  std::vector<std::string> stations;  // empty: all stations
  std::vector<std::string> cameras;   // empty: all cameras
  // Parameters (which ones are used depends on type; see docs/formats/scene.md).
  double sigma = -1;         // range_noise (m; -1: station accuracy), intensity_noise (8-bit)
  double sigma_per_m = 0;    // range_noise
  double b0 = 0, slope = 0;  // intensity_bias linear
  std::vector<std::pair<double, double>> table;  // intensity_bias table (i, metres), sorted
  double probability = 0.5, min_gap = 0.05, max_weight = 0.5;  // mixed_pixels
  double rate = 0, below_intensity = -1;                       // dropout
  double dark_max_range = 0;  // range_limits (metres at intensity 0)
  bool override_k = false;    // lens_distortion: k1..k3 given in the effect
  double k1 = 0, k2 = 0, k3 = 0;
  double strength = 0.3;                                   // vignetting
  std::array<double, 3> sigma_rgb{0, 0, 0};                // sensor_noise (8-bit units)
  double sigma_x = 0, sigma_y = 0, sigma_heading_deg = 0;  // pose_noise (m, m, degrees)
  double gain_min = 0.8, gain_max = 1.2;                   // exposure
  double offset = 0;                                       // proxy_error (m)
  bool AppliesTo(const std::vector<std::string>& names, const std::string& name) const;
  double Bias(int intensity) const;  // intensity_bias at an 8-bit intensity
};

// [omni_capture]: a Sea of Images capture path of upright omnidirectional cameras (paper 002):
// zig-zag rows parallel to x across the rectangle [area_min, area_max] at eye height.
struct OmniCaptureSpec {
  soi::OmniCamera camera;
  double area_min[2] = {0, 0}, area_max[2] = {0, 0};  // x, y (metres)
  double row_spacing = 0.05;                          // between rows (y)
  double step = 0.05;                                 // along a row (x)
  double eye_height = 1.6;                            // z of every camera centre
  double heading_deg = 0;   // heading of every view (the cart does not turn)
  int proxy_segments = 24;  // spheres and cylinders in proxy.ply: steps around
};

struct Scene {
  std::string name;
  std::string path;  // the file it came from
  uint64_t seed = 1;
  Rgb8 background{0, 0, 0};  // photo colour where a pixel ray hits nothing
  std::vector<Object> objects;
  std::vector<Station> stations;
  std::vector<Camera> cameras;
  std::vector<Effect> effects;
  bool has_omni = false;  // an [omni_capture] section was given
  OmniCaptureSpec omni;
  std::vector<soi::Fiducial> fiducials;    // [[fiducial]]
  const Effect* Find(EffectType t) const;  // first effect of that type, or null
};

// Parses a TOML scene file; relative paths (meshes, textures) are relative to the file.
core::Result<Scene> LoadScene(const std::string& path);
core::Result<Scene> ParseScene(const std::string& text, const std::string& name,
                               const std::string& base_dir);

// Triangle meshes from OBJ (v, vt, f; polygons fanned) or PLY (ascii or binary little/big
// endian; vertex x y z, face vertex_indices).
core::Result<std::vector<Triangle>> LoadMesh(const std::string& path,
                                             std::vector<std::array<double, 6>>* uv);

// Camera helpers: world <-> pixel with or without distortion (pixel centres at integers).
core::Vec3d CameraToWorldDir(const Camera& c, double xn, double yn);
bool ProjectToPixel(const Camera& c, const core::Vec3d& world, bool distort, double& u, double& v);
// Inverse of the radial distortion: distorted normalised (xd, yd) -> undistorted. False when
// the Newton iteration does not converge (beyond the distortion's fold).
bool Undistort(double k1, double k2, double k3, double xd, double yd, double& xu, double& yu);

}  // namespace pw::prep::sim
