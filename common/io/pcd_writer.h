// PCD writer (PCL's point cloud data, version 0.7): binary (default) or ascii; see
// docs/formats/pcd.md, "Writing".
#pragma once

#include <memory>
#include <string>

#include "io/writer.h"

namespace pw::io {

core::Result<std::unique_ptr<PointWriter>> CreatePcdWriter(const std::string& path,
                                                           const WriterOptions& o);

}  // namespace pw::io
