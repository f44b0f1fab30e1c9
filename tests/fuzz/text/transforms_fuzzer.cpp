// libFuzzer target: the transforms file parser (docs/formats/transforms.md).
#include "fuzz_input.h"
#include "registration/transforms_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)pw::reg::ParseTransforms(pw::fuzz::Text(data, size), "fuzz.transforms");
  return 0;
}
