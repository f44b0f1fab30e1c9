// A minimal E57 (ASTM E2807) writer: one CompressedVector per scan, bit-packed (bitPackCodec),
// in checksummed 1024-byte pages, XML section last. See docs/formats/e57.md.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/result.h"
#include "core/vec.h"
#include "io/point_chunk.h"
#include "io/reader.h"
#include "io/writer.h"

namespace pw::io {

enum class E57Coordinates {
  kScaledInteger,  // integers of scale metres (radians for angles), bit width from the data range
  kFloat,          // Float precision="single"
  kDouble,         // Float precision="double"
};

struct E57WriteScan {
  ScanDesc desc;      // name and pose (scan frame -> world); desc.points is ignored
  PointChunk points;  // world coordinates; the attributes in points.attributes are written
                      // (kIntensity, kColor, kRowCol, kNormal; kScanIndex is implied)
  // Optional: (range, azimuth, elevation) in the scan frame, one per point. When non-empty they
  // are written as sphericalRange/Azimuth/Elevation and points.position is not used (it may be
  // empty); the attribute arrays must then have spherical.size() entries.
  std::vector<core::Vec3d> spherical;
  // Optional, one per point: 0 valid, 1 direction only, 2 invalid. Written as
  // cartesianInvalidState (or sphericalInvalidState) when non-empty.
  std::vector<uint8_t> invalid_state;
};

struct E57WriteOptions {
  E57Coordinates coordinates = E57Coordinates::kScaledInteger;
  double scale = 1e-4;        // ScaledInteger resolution for cartesian and range (metres)
  double angle_scale = 1e-7;  // ScaledInteger resolution for azimuth and elevation (radians)
  unsigned intensity_bits =
      16;                       // Integer intensity 0 .. 2^bits-1 (1..32); 0: Float single in [0,1]
  unsigned color_bits = 16;     // Integer colours 0 .. 2^bits-1: 8 or 16
  size_t packet_bytes = 32768;  // largest data packet (64 .. 65536 bytes)
  bool empty_packets = false;   // put an ignored packet (type 2) after every data packet
  bool index_packet = true;     // end each section with an index packet (type 0)
};

// Writes all scans to `path` (through a temporary file renamed into place).
core::Status WriteE57(const std::string& path, const std::vector<E57WriteScan>& scans,
                      const E57WriteOptions& options = {});

// Streaming writer for CreatePointWriter: one scan, identity pose, points in world coordinates.
// With options.bounds set, coordinates are ScaledInteger of options.las_scale within those bounds
// (points outside are an error); otherwise Float double. Intensity and colour are 16-bit Integers,
// row/col 32-bit Integers, normals Float single in the "nor" extension namespace.
core::Result<std::unique_ptr<PointWriter>> CreateE57Writer(const std::string& path,
                                                           const WriterOptions& options);

}  // namespace pw::io
