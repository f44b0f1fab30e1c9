#include "io/e57_reader.h"

namespace pw::io {

core::Result<std::unique_ptr<PointReader>> OpenE57Reader(const std::string& path) {
  return core::Fail(path, ": E57 reading is not built into this version");
}

}  // namespace pw::io
