// Temporary: formats whose readers/writers are being written (this file goes away with them).
#include "io/sink.h"
#include "io/source.h"

namespace pw::io {
namespace {
core::Error NotYet(const std::string& name, const char* fmt) {
  return core::Fail(name, ": ", fmt, " support is not built into this version yet");
}
}  // namespace
core::Result<std::unique_ptr<PointReader>> OpenPtsReader(std::unique_ptr<Source> s) { return NotYet(s->name(), "PTS"); }
core::Result<std::unique_ptr<PointReader>> OpenXyzReader(std::unique_ptr<Source> s) { return NotYet(s->name(), "XYZ"); }
core::Result<std::unique_ptr<PointWriter>> CreateXyzWriter(const std::string& p, const WriterOptions&) { return NotYet(p, "XYZ writing"); }
}  // namespace pw::io
