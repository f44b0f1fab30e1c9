// The transforms file that rtpi-register writes and the octree tools apply
// (docs/formats/transforms.md): one rigid pose per scan, world = R(q) * local + t.
#pragma once

#include <string>
#include <vector>

#include "core/result.h"
#include "io/reader.h"

namespace pw::reg {

struct ScanTransform {
  std::string name;  // the scan's file name as given to rtpi-register (no whitespace)
  io::Pose pose;     // scan frame -> world
};

struct TransformsFile {
  std::vector<ScanTransform> scans;
  const ScanTransform* Find(const std::string& name) const;
};

core::Status WriteTransforms(const std::string& path, const TransformsFile& file);
core::Result<TransformsFile> ReadTransforms(const std::string& path);
// Parses the text of a transforms file (`path` only names it in errors).
core::Result<TransformsFile> ParseTransforms(const std::string& text, const std::string& path);

}  // namespace pw::reg
