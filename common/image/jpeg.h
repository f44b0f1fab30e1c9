// JPEG in memory through libturbojpeg (the only file that includes it): Sea of Images codes its
// frames and the flat baseline with this one codec so that both sides of a comparison match.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/result.h"

namespace pw::image {

// Interleaved 8-bit pixels, rows top-down: channels 1 (grey) or 3 (RGB).
struct Pixels8 {
  int width = 0, height = 0, channels = 3;
  std::vector<uint8_t> data;  // width * height * channels
};

struct JpegOptions {
  int quality = 75;       // 1..100
  bool subsample = true;  // 4:2:0 chroma (the usual camera setting); false: 4:4:4
};

// Encodes; fails on an empty image, a bad channel count or quality, or a codec error.
core::Result<std::vector<uint8_t>> EncodeJpeg(const Pixels8& img, const JpegOptions& options);
// Decodes to `channels` (1 or 3) channels; `name` is used in messages ("<name>: corrupt JPEG:
// ..."). Images larger than max_pixels are refused before any allocation.
core::Result<Pixels8> DecodeJpeg(const uint8_t* data, size_t size, int channels,
                                 const std::string& name, uint64_t max_pixels = uint64_t(1) << 28);

}  // namespace pw::image
