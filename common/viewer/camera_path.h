// Camera paths (docs/formats/camera-path.md): keyframes of time, position, orientation and
// vertical field of view, interpolated linearly in position and field of view and with
// core::Slerp in orientation (stable for nearly identical and for opposite quaternions).
// Recording, playback, and the `--orbit N` path around a model's bounds.
#pragma once

#include <string>
#include <vector>

#include "core/box.h"
#include "core/camera.h"
#include "core/result.h"

namespace pw::viewer {

inline constexpr const char* kCameraPathMagic = "pwpath";
inline constexpr int kCameraPathVersion = 1;

struct PathKey {
  double time = 0;  // seconds, strictly increasing along a path
  core::Vec3d position;
  core::Quat orientation;  // unit; camera looks down its -z axis, +y up (core/camera.h)
  double fov_y = 1.0;      // radians
};

struct CameraPath {
  std::vector<PathKey> keys;
  double duration() const { return keys.empty() ? 0 : keys.back().time - keys.front().time; }
  // The key at time t (clamped to the path's time range). The path must not be empty.
  PathKey Sample(double t) const;
  core::View ViewAt(double t, double aspect, double near_plane, double far_plane) const;
  // Playback: the frame times from the first key to the last at `fps` (the last key included).
  std::vector<double> FrameTimes(double fps) const;
};

// Checks times (finite, strictly increasing), positions (finite), orientations (finite,
// non-zero: they are normalised) and fields of view (in (0, 180) degrees).
core::Status Validate(CameraPath& path, const std::string& name);

core::Result<CameraPath> ParseCameraPath(const std::string& text, const std::string& name);
std::string FormatCameraPath(const CameraPath& path);
core::Result<CameraPath> ReadCameraPath(const std::string& file);
core::Status WriteCameraPath(const std::string& file, const CameraPath& path);

// The key at `angle` (radians, counter-clockwise about +z from +x) on the circle of `radius`
// around `center`, `height` above it, looking at `center` (+z up). The one orbit of pointwall:
// OrbitPath and pw-client's orbit are built from it.
PathKey OrbitKey(const core::Vec3d& center, double radius, double height, double angle,
                 double fov_y);

// N keys one frame apart at `fps`, circling `bounds` at eye height (min z + min(1.7, half the
// height)) at 1.25 times the half diagonal of the footprint, looking inward and level (+z up).
// The last key closes the loop (N + 1 keys, the last equal to the first in position).
core::Result<CameraPath> OrbitPath(const core::Box3d& bounds, int frames, double fps, double fov_y);

// Records views as they are rendered (samples not later than the last one are dropped).
class PathRecorder {
 public:
  void Add(double time, const core::View& view);
  const CameraPath& path() const { return path_; }

 private:
  CameraPath path_;
};

}  // namespace pw::viewer
