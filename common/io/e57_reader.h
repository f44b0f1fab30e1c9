// ASTM E2807 (E57) reader: see docs/formats/e57.md.
#pragma once

#include <memory>
#include <string>

#include "core/result.h"
#include "io/reader.h"

namespace pw::io {

core::Result<std::unique_ptr<PointReader>> OpenE57Reader(const std::string& path);

}  // namespace pw::io
