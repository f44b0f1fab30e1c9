// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), the checksum of node data and the
// hierarchy file. Uses the SSE4.2 instruction when the CPU has it, a table otherwise.
#pragma once

#include <cstddef>
#include <cstdint>

namespace pw::core {

// Continues a CRC: Crc32c(data, n) == Crc32c(second, n2, Crc32c(first, n1)) for split input.
uint32_t Crc32c(const void* data, size_t n, uint32_t crc = 0);

}  // namespace pw::core
