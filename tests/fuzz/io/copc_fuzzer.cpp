// libFuzzer entry for the COPC reader: the input is a whole file, read from memory; the COPC
// info VLR and the hierarchy pages (io::ReadCopcHierarchy), then its points through the LAZ
// decoder. Errors must be one line; every node's chunk must lie within the input.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "io/copc.h"
#include "io/laz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace pw::io;
  auto src = Source::OpenMemory(data, size, "fuzz-input");
  auto f = ReadCopcHierarchy(*src);
  if (!f.ok()) {
    if (f.error().message.find('\n') != std::string::npos) {  // one line
      std::fprintf(stderr, "multi-line error: %s\n", f.error().message.c_str());
      __builtin_trap();
    }
    return 0;
  }
  for (const CopcEntry& e : f->nodes)
    if (e.point_count > 0 && (e.offset > size || uint64_t(e.bytes) > size - e.offset))
      __builtin_trap();
  auto r = OpenLasRecordReader(Source::OpenMemory(data, size, "fuzz-input"));
  if (!r.ok()) return 0;
  size_t rl = (*r)->record_info().record_length;
  std::vector<uint8_t> buf(256 * rl);
  uint64_t total = 0;
  while (total < (1u << 18)) {
    auto n = (*r)->ReadRecords(buf.data(), 256);
    if (!n.ok() || *n == 0) break;
    total += *n;
  }
  return 0;
}
