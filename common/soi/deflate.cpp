#include "soi/deflate.h"

#include <zlib.h>

namespace pw::soi {

std::vector<uint8_t> Deflate(const std::vector<uint8_t>& raw) {
  uLongf size = compressBound(uLong(raw.size()));
  std::vector<uint8_t> out(size);
  if (compress2(out.data(), &size, raw.data(), uLong(raw.size()), 6) != Z_OK) return {};
  out.resize(size);
  return out;
}

core::Result<std::vector<uint8_t>> Inflate(const uint8_t* data, size_t size, size_t expected,
                                           const std::string& name) {
  std::vector<uint8_t> out(expected);
  uLongf out_size = uLongf(expected);
  uLong in_size = uLong(size);
  const int rc = uncompress2(out.data(), &out_size, data, &in_size);
  if (rc != Z_OK || out_size != expected || in_size != size)
    return core::Fail(name, ": corrupt deflate stream (",
                      rc == Z_BUF_ERROR ? "too long or short" : "bad data", ")");
  return out;
}

}  // namespace pw::soi
