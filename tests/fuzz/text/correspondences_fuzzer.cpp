// libFuzzer target: the point-pair and image-pair pick files (docs/formats/correspondences.md).
#include "fuzz_input.h"
#include "registration/correspondences.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string text = pw::fuzz::Text(data, size);
  (void)pw::reg::ParsePointPairs(text, "fuzz.pairs");
  (void)pw::reg::ParseImagePairs(text, "fuzz.picks");
  return 0;
}
