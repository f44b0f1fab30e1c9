// libFuzzer targets for the E57 reader (PW_E57_FUZZ_XML=0) and its XML parser (=1).
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "io/e57_pages.h"
#include "io/e57_reader.h"
#include "io/e57_xml.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
#if PW_E57_FUZZ_XML
  auto r = pw::io::e57::ParseXml(std::string_view(reinterpret_cast<const char*>(data), size));
  (void)r;
#else
  // The reader works on a path: write the input to a private file. Inputs whose size is a whole
  // number of pages get their checksums repaired so that mutations reach the XML and the packets;
  // the others exercise the checksum and length checks.
  std::vector<uint8_t> bytes(data, data + size);
  if (size % pw::io::e57::kPageSize == 0)
    for (size_t p = 0; p < size; p += pw::io::e57::kPageSize) pw::io::e57::StorePageCrc(&bytes[p]);
  static const std::string path = "/tmp/pw_e57_fuzz_" + std::to_string(::getpid()) + ".e57";
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  std::fwrite(bytes.data(), 1, bytes.size(), f);
  std::fclose(f);
  auto reader = pw::io::OpenE57Reader(path);
  if (reader.ok()) {
    pw::io::PointChunk chunk;
    for (int i = 0; i < 100000; ++i) {
      auto n = (*reader)->Read(chunk, 4096);
      if (!n.ok() || *n == 0) break;
    }
  }
#endif
  return 0;
}
