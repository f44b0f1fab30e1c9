// ParseCurveSecret must never crash or read out of bounds, whatever a key file holds; what it
// accepts must be a key that formats and parses back to itself.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "net/transport.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  auto key = pw::net::ParseCurveSecret(text, "fuzz");
  if (!key.ok()) return 0;
  if (key->size() != 40) std::abort();
  auto again = pw::net::ParseCurveSecret(pw::net::FormatCurveSecret(*key), "fuzz");
  if (!again.ok() || *again != *key) std::abort();
  return 0;
}
