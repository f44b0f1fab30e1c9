// libFuzzer target: the scene file parser of the simulated acquisition (docs/formats/scene.md).
// Mesh and texture paths resolve against a folder that does not exist, so the parser's own
// checks are what runs.
#include "acquisition/scene.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)pw::prep::sim::ParseScene(pw::fuzz::Text(data, size), "fuzz.toml", "/nonexistent-pw-fuzz");
  return 0;
}
