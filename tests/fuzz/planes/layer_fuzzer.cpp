// libFuzzer target: the hybrid layer parser (docs/formats/hybrid.md) and the per-node quad and
// point decoders. Must never crash, hang or read out of bounds on any input. Each input is
// parsed as given and once more with both CRC-32C fields recomputed, so that mutations reach
// the structural checks behind the checksums.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/crc32c.h"
#include "planes/layer.h"

namespace {

void Parse(const uint8_t* data, size_t size) {
  auto l = pw::planes::ParseLayer(data, size, "fuzz/hybrid.bin");
  if (!l.ok()) return;
  for (size_t i = 0; i < l->nodes.size(); ++i) {
    if (l->nodes[i].quads > 0) (void)l->Quads(i, "fuzz");
    (void)l->Points(i, "fuzz");
  }
}

void PutU32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = uint8_t(v >> (8 * i));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  Parse(data, size);
  if (size >= pw::planes::kLayerHeaderBytes) {
    std::vector<uint8_t> b(data, data + size);
    const size_t h = pw::planes::kLayerHeaderBytes;
    PutU32(&b[88], pw::core::Crc32c(b.data() + h, b.size() - h));
    PutU32(&b[92], pw::core::Crc32c(b.data(), 92));
    Parse(b.data(), b.size());
  }
  return 0;
}
