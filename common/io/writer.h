// Streaming point writers: binary PLY, LAS 1.4, rtpi (and ASCII PLY/XYZ for people).
#pragma once

#include <memory>
#include <string>

#include "core/result.h"
#include "io/point_chunk.h"
#include "io/reader.h"

namespace pw::io {

struct WriterOptions {
  uint32_t attributes = 0;  // which attributes to write (absent ones in chunks are zero)
  core::Box3d bounds;       // optional hint (LAS header scale/offset); writers may rescan
  double las_scale = 1e-4;  // LAS: coordinate resolution in metres
  bool ascii = false;       // PLY: ascii instead of binary_little_endian
  Pose pose;                // rtpi: scanner pose (points are converted to its frame)
  std::string scan_name;    // rtpi: scan name stored in the header
};

class PointWriter {
 public:
  virtual ~PointWriter() = default;
  virtual core::Status Write(const PointChunk& chunk) = 0;
  // Finalises headers and renames the temporary file into place. Without Close() the target
  // path is never touched (no partial files).
  virtual core::Status Close() = 0;
};

// Chooses the format from the extension: .ply, .las, .rtpi, .xyz.
core::Result<std::unique_ptr<PointWriter>> CreatePointWriter(const std::string& path,
                                                             const WriterOptions& options);

}  // namespace pw::io
