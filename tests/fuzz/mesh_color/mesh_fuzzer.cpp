// libFuzzer entry for the triangle mesh reader (io/mesh.h): PW_FUZZ_MESH 1 PLY, 2 OBJ. An
// accepted mesh has finite vertices, faces in range without repeated indices, and parallel
// colour and uv arrays.
#include <cstddef>
#include <cstdint>
#include <string>

#include "io/mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace pw::io;
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto m = ParseMesh(text, PW_FUZZ_MESH == 1 ? MeshFormat::kPly : MeshFormat::kObj, "fuzz-input");
  if (!m.ok()) {
    if (m.error().message.find('\n') != std::string::npos) __builtin_trap();
    return 0;
  }
  if (m->faces.empty()) __builtin_trap();
  for (const auto& v : m->vertices)
    if (!pw::core::IsFinite(v)) __builtin_trap();
  for (const auto& f : m->faces) {
    for (uint32_t i : f)
      if (i >= m->vertices.size()) __builtin_trap();
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) __builtin_trap();
  }
  if (!m->colors.empty() && m->colors.size() != m->vertices.size()) __builtin_trap();
  if (!m->corner_uv.empty() && m->corner_uv.size() != m->faces.size()) __builtin_trap();
  return 0;
}
