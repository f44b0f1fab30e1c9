// libFuzzer entry for the scan readers: the input is the whole file, read from memory.
// PW_FUZZ_FORMAT selects the reader (1 PLY, 2 PCD, 3 LAS, 4 PTS, 5 XYZ, 6 rtpi, 7 PTX, 8 VTK).
#include <cstddef>
#include <cstdint>

#include "io/source.h"
#include "io/vtk_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace pw::io;
  auto src = Source::OpenMemory(data, size, "fuzz-input");
  pw::core::Result<std::unique_ptr<PointReader>> r = pw::core::Error{};
  switch (PW_FUZZ_FORMAT) {
    case 1:
      r = OpenPlyReader(std::move(src));
      break;
    case 2:
      r = OpenPcdReader(std::move(src));
      break;
    case 3:
      r = OpenLasReader(std::move(src));
      break;
    case 4:
      r = OpenPtsReader(std::move(src));
      break;
    case 5:
      r = OpenXyzReader(std::move(src));
      break;
    case 7:
      r = OpenPtxReader(std::move(src));
      break;
    case 8:
      r = OpenVtkReader(std::move(src));
      break;
    default:
      r = OpenRtpiReader(std::move(src));
      break;
  }
  if (!r.ok()) return 0;
  PointReader& reader = **r;
  PointChunk c;
  uint64_t total = 0;
  while (total < (1u << 22)) {
    auto n = reader.Read(c, 1024);
    if (!n.ok() || *n == 0) break;
    if (c.size() != *n) __builtin_trap();  // a chunk must hold what Read reports
    if (c.has(kColor) && c.color.size() != c.size()) __builtin_trap();
    if (c.has(kIntensity) && c.intensity.size() != c.size()) __builtin_trap();
    if (c.has(kRowCol) && (c.row.size() != c.size() || c.col.size() != c.size())) __builtin_trap();
    for (const auto& p : c.position)
      if (!pw::core::IsFinite(p)) __builtin_trap();  // readers never return non-finite points
    total += *n;
  }
  return 0;
}
