// libFuzzer target: the hybrid layer parser (docs/formats/hybrid.md) and the per-node quad and
// point decoders. Must never crash, hang or read out of bounds on any input.
#include <cstddef>
#include <cstdint>

#include "planes/layer.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto l = pw::planes::ParseLayer(data, size, "fuzz/hybrid.bin");
  if (!l.ok()) return 0;
  for (size_t i = 0; i < l->nodes.size(); ++i) {
    if (l->nodes[i].quads > 0) (void)l->Quads(i, "fuzz");
    (void)l->Points(i, "fuzz");
  }
  return 0;
}
