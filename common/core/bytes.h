// Little-endian loads and stores of fixed-size values in byte buffers: the one helper of the
// file formats and messages (LAS/LAZ, COPC, Potree, ...), which are all little endian. The host
// must be little endian too (checked at compile time), so a load is a copy.
#pragma once

#include <bit>
#include <cstring>

namespace pw::core {

static_assert(std::endian::native == std::endian::little,
              "pointwall's file formats are little endian and assume a little-endian host");

template <class T>
inline T LoadLE(const void* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

template <class T>
inline void StoreLE(void* p, T v) {
  std::memcpy(p, &v, sizeof v);
}

}  // namespace pw::core
