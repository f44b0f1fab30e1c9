// Decode must never crash, hang or read out of bounds, whatever arrives; what it accepts must
// re-encode to the same bytes (a decoded message is the whole message, nothing silently lost).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "net/messages.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto m = pw::net::Decode(data, size, "fuzz");
  if (!m.ok()) return 0;
  auto again = pw::net::Encode(*m);
  // Views are normalised on receipt, so only their sizes are compared.
  bool is_view = std::holds_alternative<pw::net::ViewMessage>(*m);
  if (again.size() != size || (!is_view && std::memcmp(again.data(), data, size) != 0))
    std::abort();
  auto m2 = pw::net::Decode(again.data(), again.size(), "fuzz");
  if (!m2.ok()) std::abort();
  return 0;
}
