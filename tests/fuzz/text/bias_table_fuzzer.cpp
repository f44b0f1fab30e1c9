// libFuzzer target: the per-intensity bias table parser (docs/formats/bias-table.md).
#include "acquisition/bias.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)pw::prep::ParseBiasTable(pw::fuzz::Text(data, size), "fuzz.table");
  return 0;
}
