// The hybrid layer's packed records (docs/formats/hybrid.md): remaining points in 42 bits
// (6 bits per axis quantised in the node cube, 24-bit RGB) and quads in 448 bits (4 corners as
// 3 x float32, relative to the node cube's min corner, and 4 x uint16 atlas texel coordinates).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/box.h"
#include "core/vec.h"

namespace pw::planes {

inline constexpr int kAxisBits = 6;
inline constexpr int kChannelBits = 8;
inline constexpr int kPointBits = 3 * kAxisBits + 3 * kChannelBits;  // 42
inline constexpr int kCornerBits = 3 * 32;
inline constexpr int kTexCoordBits = 16;
inline constexpr int kQuadBits = 4 * kCornerBits + 4 * kTexCoordBits;  // 448
inline constexpr size_t kQuadBytes = kQuadBits / 8;                    // 56
inline constexpr uint32_t kAxisCells = 1u << kAxisBits;                // 64

// Bytes of a node's remaining-point stream: ceil(42 n / 8).
inline constexpr uint64_t PointStreamBytes(uint64_t n) { return (n * kPointBits + 7) / 8; }

// Little-endian bit stream, least significant bit first; the last byte is zero-padded.
class BitWriter {
 public:
  void Put(uint64_t value, int bits);
  size_t bits() const { return bits_; }
  std::vector<uint8_t>& bytes() { return bytes_; }

 private:
  std::vector<uint8_t> bytes_;
  size_t bits_ = 0;
};

class BitReader {
 public:
  BitReader(const uint8_t* data, size_t bytes) : data_(data), bytes_(bytes) {}
  // Returns false (and 0) when the stream ends before `bits` more bits.
  bool Get(int bits, uint64_t* value);
  size_t bits() const { return pos_; }

 private:
  const uint8_t* data_;
  size_t bytes_;
  size_t pos_ = 0;
};

struct Rgb8 {
  uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb8&) const = default;
};

struct RemainingPoint {
  std::array<uint8_t, 3> q{};  // cell per axis, 0..63
  Rgb8 color;
  bool operator==(const RemainingPoint&) const = default;
};

// Cell of p per axis: floor((p - min) / size * 64), clamped to 0..63 (the max faces fall into
// the last cell).
RemainingPoint QuantizePoint(const core::Vec3d& p, const core::Box3d& cube, Rgb8 color);
// The cell centre: min + (q + 1/2) size / 64, at most size / 128 from the quantised point.
core::Vec3d DequantizePoint(const RemainingPoint& r, const core::Box3d& cube);

std::vector<uint8_t> EncodePoints(const std::vector<RemainingPoint>& pts);
// Decodes n points; false when `bytes` is shorter than PointStreamBytes(n).
bool DecodePoints(const uint8_t* data, size_t bytes, uint64_t n, std::vector<RemainingPoint>* out);

struct QuadRecord {
  // Corners relative to the node cube's min corner: c0, c0 + a W eps, c0 + a W eps + b H eps,
  // c0 + b H eps; texel (i, j) of the quad's texture is atlas texel (tex_min[0] + i,
  // tex_min[1] + j), i along a (c0 -> c1), j along b (c0 -> c3).
  std::array<core::Vec3f, 4> corner{};
  std::array<uint16_t, 2> tex_min{}, tex_max{};  // atlas texels, max exclusive
  bool operator==(const QuadRecord&) const = default;
};

void EncodeQuad(const QuadRecord& q, BitWriter& w);
bool DecodeQuad(BitReader& r, QuadRecord* q);

}  // namespace pw::planes
