// libFuzzer target: the wall configuration parser (TOML, docs/formats/wall-config.md).
#include "fuzz_input.h"
#include "wall/wall_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)pw::wall::ParseWallConfig(pw::fuzz::Text(data, size), "fuzz.toml");
  return 0;
}
