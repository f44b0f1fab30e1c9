// rtpi scans (paper 000): a scanner pose plus vertical strips of (r, theta, phi, intensity).
// The byte layout is in docs/formats/rtpi.md.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/result.h"
#include "core/vec.h"
#include "io/point_chunk.h"
#include "io/reader.h"

namespace pw::io {

// One sample in the scanner frame. theta is the azimuth about the scanner's vertical (+z) axis,
// measured from +x towards +y; phi is the elevation above the xy plane; r the range in metres.
// local = r * (cos(phi) cos(theta), cos(phi) sin(theta), sin(phi)).
struct RtpiSample {
  double r = 0;
  double theta = 0;
  double phi = 0;
  float intensity = 0;  // [0, 1]
};

// One vertical strip: the samples of one azimuth step of the scanner head, in order of phi.
struct RtpiStrip {
  std::vector<RtpiSample> samples;
};

struct RtpiScan {
  std::string name;
  Pose pose;                      // scanner frame -> world
  std::vector<RtpiStrip> strips;  // in acquisition order
  size_t point_count() const;
};

core::Vec3d RtpiToLocal(const RtpiSample& s);
// Exact inverse of RtpiToLocal for r > 0 (theta in (-pi, pi], phi in [-pi/2, pi/2]).
RtpiSample LocalToRtpi(const core::Vec3d& p, float intensity);
core::Vec3d PoseApply(const Pose& pose, const core::Vec3d& local);
core::Vec3d PoseApplyInverse(const Pose& pose, const core::Vec3d& world);

core::Result<RtpiScan> ReadRtpi(const std::string& path);
core::Status WriteRtpi(const std::string& path, const RtpiScan& scan);

// Cartesian view of a scan (world coordinates, intensity, row = sample index, col = strip).
PointChunk RtpiToPoints(const RtpiScan& scan);

}  // namespace pw::io
