// libFuzzer target: the model metadata parser (model.json). Whatever it accepts must encode and
// parse again to the same text.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "octree/format.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  auto m = pw::octree::ParseMetadata(text, "fuzz.json");
  if (!m.ok()) return 0;
  std::string again = pw::octree::EncodeMetadata(*m);
  auto m2 = pw::octree::ParseMetadata(again, "again.json");
  if (!m2.ok() || pw::octree::EncodeMetadata(*m2) != again) std::abort();
  return 0;
}
