// libFuzzer target: the hierarchy parser and structure checker (hierarchy-G.bin). Accepted
// input must re-encode to the same bytes.
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "octree/format.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  uint64_t gen = 0;
  auto nodes = pw::octree::ParseHierarchy(data, size, "fuzz.bin", &gen);
  if (!nodes.ok()) return 0;
  pw::octree::Grid g;
  g.resolution = 1e-3;
  g.log2 = 24;
  auto linked = *nodes;
  (void)pw::octree::LinkHierarchy(linked, g);
  std::vector<uint8_t> again = pw::octree::EncodeHierarchy(*nodes, gen);
  // Reserved bytes are not kept, so compare after re-parsing.
  auto back = pw::octree::ParseHierarchy(again.data(), again.size(), "again.bin");
  if (!back.ok() || back->size() != nodes->size()) std::abort();
  for (size_t i = 0; i < back->size(); ++i) {
    const auto &a = (*nodes)[i], &b = (*back)[i];
    if (!(a.key == b.key) || a.point_count != b.point_count || a.offset != b.offset ||
        a.checksum != b.checksum || std::memcmp(&a.tight, &b.tight, sizeof a.tight) != 0)
      std::abort();
  }
  return 0;
}
