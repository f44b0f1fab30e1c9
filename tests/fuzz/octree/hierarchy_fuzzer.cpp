// libFuzzer target: the hierarchy parser and structure checker (hierarchy-G.bin, format
// versions 1 to 3, version 3 with its block checksum table). Accepted input must re-encode, in
// its own version and block size, to a file that parses back to the same nodes.
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "octree/format.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  uint64_t gen = 0;
  int version = 0;
  uint32_t block_records = 0;
  auto nodes = pw::octree::ParseHierarchy(data, size, "fuzz.bin", &gen, &version, &block_records);
  if (!nodes.ok()) return 0;
  pw::octree::Grid g;
  g.resolution = 1e-3;
  g.log2 = 24;
  auto linked = *nodes;
  (void)pw::octree::LinkHierarchy(linked, g);
  std::vector<uint8_t> again = pw::octree::EncodeHierarchy(*nodes, gen, version, block_records);
  // Reserved bytes are not kept, so compare after re-parsing.
  int version2 = 0;
  uint32_t block_records2 = 0;
  auto back = pw::octree::ParseHierarchy(again.data(), again.size(), "again.bin", nullptr,
                                         &version2, &block_records2);
  if (!back.ok() || back->size() != nodes->size() || version2 != version ||
      block_records2 != block_records)
    std::abort();
  for (size_t i = 0; i < back->size(); ++i) {
    const auto &a = (*nodes)[i], &b = (*back)[i];
    if (!(a.key == b.key) || a.point_count != b.point_count || a.offset != b.offset ||
        a.checksum != b.checksum || a.block_crc != b.block_crc ||
        std::memcmp(&a.tight, &b.tight, sizeof a.tight) != 0)
      std::abort();
  }
  return 0;
}
