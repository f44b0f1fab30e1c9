// Streaming point readers: bounded memory whatever the file size.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/box.h"
#include "core/result.h"
#include "io/point_chunk.h"

namespace pw::io {

// A rigid pose: world = rotation * local + translation (rotation as unit quaternion w, x, y, z).
struct Pose {
  double qw = 1, qx = 0, qy = 0, qz = 0;
  core::Vec3d t;
};

struct ScanDesc {
  std::string name;
  Pose pose;            // already applied to positions returned by readers
  uint64_t points = 0;  // as declared by the file
};

struct ScanInfo {
  std::string path;
  std::string format;            // "ply", "pcd", "las", "pts", "xyz", "e57", "rtpi", "model"
  std::string format_version;    // e.g. "1.4", "binary_little_endian 1.0"
  uint64_t declared_points = 0;  // from the header; 0 when the format has no count
  bool count_known = false;
  core::Box3d declared_bounds;        // from the header when it has one (LAS, E57), else empty
  uint32_t attributes = 0;            // Attribute flags the reader will fill
  std::vector<ScanDesc> scans;        // E57/rtpi/model: the scans in the file
  std::vector<std::string> warnings;  // one line each: what the reader worked around
};

class PointReader {
 public:
  virtual ~PointReader() = default;
  virtual const ScanInfo& info() const = 0;
  // Clears `out`, sets out.attributes = info().attributes and reads up to max_points points.
  // Returns the number read; 0 means the end of the data. An error is final.
  virtual core::Result<size_t> Read(PointChunk& out, size_t max_points) = 0;
  // Points the reader dropped on purpose (NaN/invalid markers in PCD, E57 invalid states).
  virtual uint64_t skipped() const { return 0; }
};

// Opens any supported file, by magic first and extension second.
core::Result<std::unique_ptr<PointReader>> OpenPointReader(const std::string& path);

// Reads a whole file (for tests and small files only).
core::Result<PointChunk> ReadAll(const std::string& path);

}  // namespace pw::io
