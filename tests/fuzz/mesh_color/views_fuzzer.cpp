// libFuzzer entry for the views file of mesh-color (docs/formats/views.md), parsed from memory
// without following file references. An accepted file must round-trip exactly.
#include <cstddef>
#include <cstdint>
#include <string>

#include "mesh_color/views.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace pw::mesh_color;
  const std::string text(reinterpret_cast<const char*>(data), size);
  ParseOptions o;
  o.read_files = false;
  auto r = ParseViews(text, "fuzz-input", "", o);
  if (!r.ok()) {
    if (r.error().message.find('\n') != std::string::npos) __builtin_trap();  // one line
    return 0;
  }
  const std::string again = FormatViews(*r);
  auto back = ParseViews(again, "fuzz-again", "", o);
  if (!back.ok() || FormatViews(*back) != again) __builtin_trap();
  for (const auto& v : *r)
    if (!pw::raster::Validate(ToRasterCamera(v)).ok()) __builtin_trap();  // accepted = usable
  return 0;
}
