// zlib deflate in memory (the only file of common/soi that includes zlib): the lossless frames.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/result.h"

namespace pw::soi {

std::vector<uint8_t> Deflate(const std::vector<uint8_t>& raw);
// Inflates to exactly `expected` bytes; a stream that is corrupt, short or long is an error.
core::Result<std::vector<uint8_t>> Inflate(const uint8_t* data, size_t size, size_t expected,
                                           const std::string& name);

}  // namespace pw::soi
