// libFuzzer target: the SOI file reader (docs/formats/soi.md): header, node table, proxy, and
// every frame's checksum and decoding for images up to 128 x 128.
#include <cstdint>
#include <string>

#include "soi/soi_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto r = pw::soi::SoiReader::FromMemory(std::string(reinterpret_cast<const char*>(data), size),
                                          "fuzz.soi");
  if (!r) return 0;
  const auto& idx = (*r)->index();
  for (size_t i = 0; i < idx.nodes.size(); ++i) (void)(*r)->ReadFrame(int(i));
  const auto& cam = idx.header.camera;
  if (uint64_t(cam.width) * uint64_t(cam.height) <= 128 * 128 && idx.nodes.size() <= 64)
    (void)(*r)->DecodeAll(nullptr);
  return 0;
}
