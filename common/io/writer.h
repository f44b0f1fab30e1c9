// Streaming point writers: binary PLY, LAS 1.4, rtpi (and ASCII PLY/XYZ for people).
#pragma once

#include <functional>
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

// The point records of a LAS or LAZ file written as LAZ, bit for bit: formats 0-3 with LAZ
// compressor 2 (LAS 1.2 header), 6-8 with compressor 3 (LAS 1.4 header). Scale, offset, bounds,
// global encoding, return counts and the VLRs (except the LASzip and COPC ones) are copied,
// EVLRs are not.
// Empty when `in` can be copied so (a LAS/LAZ file of those formats), else why not.
std::string LasToLazProblem(const std::string& in);
struct LasToLazSummary {
  uint64_t points = 0;
  int point_format = 0;
  int compressor = 0;
  uint32_t vlrs_copied = 0;
};
core::Result<LasToLazSummary> CopyLasToLaz(const std::string& in, const std::string& out,
                                           const std::function<void(uint64_t done)>& progress = {});

}  // namespace pw::io
