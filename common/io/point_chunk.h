// The one in-memory unit of streamed points: structure of arrays, positions in double.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/vec.h"

namespace pw::io {

// Optional attribute flags (bit set in PointChunk::attributes and ScanInfo::attributes).
enum Attribute : uint32_t {
  kIntensity = 1u << 0,  // float, normalised to [0, 1] (see docs/formats/points.md)
  kColor = 1u << 1,      // 16-bit RGB per channel (8-bit sources are scaled by 257)
  kNormal = 1u << 2,     // float unit normal
  kRowCol = 1u << 3,     // int32 row and column in the scan grid
  kScanIndex = 1u << 4,  // uint16 index of the scan the point came from
};

struct Rgb16 {
  uint16_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb16&) const = default;
};

struct PointChunk {
  uint32_t attributes = 0;
  std::vector<core::Vec3d> position;
  std::vector<float> intensity;     // when kIntensity
  std::vector<Rgb16> color;         // when kColor
  std::vector<core::Vec3f> normal;  // when kNormal
  std::vector<int32_t> row, col;    // when kRowCol
  std::vector<uint16_t> scan;       // when kScanIndex

  size_t size() const { return position.size(); }
  bool empty() const { return position.empty(); }
  bool has(uint32_t a) const { return (attributes & a) == a; }

  void clear() {
    position.clear();
    intensity.clear();
    color.clear();
    normal.clear();
    row.clear();
    col.clear();
    scan.clear();
  }
  void reserve(size_t n) {
    position.reserve(n);
    if (has(kIntensity)) intensity.reserve(n);
    if (has(kColor)) color.reserve(n);
    if (has(kNormal)) normal.reserve(n);
    if (has(kRowCol)) {
      row.reserve(n);
      col.reserve(n);
    }
    if (has(kScanIndex)) scan.reserve(n);
  }
  // Appends point i of `src`; attributes this chunk has but src lacks get zero values.
  void append_from(const PointChunk& src, size_t i) {
    position.push_back(src.position[i]);
    if (has(kIntensity)) intensity.push_back(src.has(kIntensity) ? src.intensity[i] : 0.f);
    if (has(kColor)) color.push_back(src.has(kColor) ? src.color[i] : Rgb16{});
    if (has(kNormal)) normal.push_back(src.has(kNormal) ? src.normal[i] : core::Vec3f{});
    if (has(kRowCol)) {
      row.push_back(src.has(kRowCol) ? src.row[i] : 0);
      col.push_back(src.has(kRowCol) ? src.col[i] : 0);
    }
    if (has(kScanIndex)) scan.push_back(src.has(kScanIndex) ? src.scan[i] : 0);
  }
};

}  // namespace pw::io
