// libFuzzer entry for the LAZ decoder: the input is a whole LAS/LAZ file, read from memory as
// point records (the LAZ paths: VLR, chunk table, point-wise and layered chunks).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "io/laz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace pw::io;
  auto src = Source::OpenMemory(data, size, "fuzz-input");
  auto r = OpenLasRecordReader(std::move(src));
  if (!r.ok()) return 0;
  LasRecordReader& reader = **r;
  size_t rl = reader.record_info().record_length;
  std::vector<uint8_t> buf(512 * rl);
  uint64_t total = 0;
  while (total < (1u << 20)) {
    auto n = reader.ReadRecords(buf.data(), 512);
    if (!n.ok()) {
      if (n.error().message.find('\n') != std::string::npos) __builtin_trap();  // one line
      break;
    }
    if (*n == 0) break;
    if (*n > 512) __builtin_trap();
    total += *n;
  }
  if (total > reader.record_info().points) __builtin_trap();  // never more than declared
  return 0;
}
