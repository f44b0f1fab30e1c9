// Helpers of the text-parser fuzz targets.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>

namespace pw::fuzz {

inline std::string Text(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// For parsers that only read files: the input written to a file of this process.
inline std::string AsFile(const uint8_t* data, size_t size, const char* ext) {
  std::string path = "/tmp/pw_fuzz_" + std::to_string(::getpid()) + ext;
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(data), long(size));
  return path;
}

}  // namespace pw::fuzz
