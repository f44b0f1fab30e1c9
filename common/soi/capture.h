// A Sea of Images capture (docs/formats/capture.md): one omnidirectional camera model, a proxy
// mesh of the scene, and the captured views with their (estimated) poses, ground truth where the
// capture was simulated, and fiducial observations where the scene has fiducials.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/result.h"
#include "core/vec.h"
#include "soi/omni_camera.h"

namespace pw::soi {

inline constexpr int kCaptureVersion = 1;

struct Fiducial {
  int id = 0;
  core::Vec3d position;  // world, metres
};

struct Observation {
  int fiducial = 0;  // Fiducial::id
  Pixel pixel;
};

struct CaptureView {
  std::string image;     // relative to the capture file's folder
  core::Vec3d position;  // estimated (what a real capture would know)
  double heading = 0;    // radians, counter-clockwise about +z from world +x
  bool has_truth = false;
  core::Vec3d true_position;
  double true_heading = 0;
  std::vector<Observation> observations;
};

struct Capture {
  OmniCamera camera;
  std::string proxy;  // triangle mesh (PLY or OBJ) of the scene, relative to the capture folder;
                      // may be empty
  std::vector<Fiducial> fiducials;
  std::vector<CaptureView> views;
};

// Reads and checks a capture file; errors name the file and the element ("views[12].heading").
core::Result<Capture> ReadCapture(const std::string& path);
// The same from the file's text; `name` is used in messages.
core::Result<Capture> ParseCapture(const std::string& text, const std::string& name);
// Writes the file crash-safe (a temporary beside it, then a rename).
core::Status WriteCapture(const std::string& path, const Capture& capture);
// `relative` (an image or proxy entry) resolved against the folder of `capture_path`.
std::string ResolvePath(const std::string& capture_path, const std::string& relative);

}  // namespace pw::soi
