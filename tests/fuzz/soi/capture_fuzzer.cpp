// libFuzzer target: the capture file parser (docs/formats/capture.md).
#include "fuzz_input.h"
#include "soi/capture.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)pw::soi::ParseCapture(pw::fuzz::Text(data, size), "fuzz.json");
  return 0;
}
