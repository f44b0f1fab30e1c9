// Images in memory and on disk (the only module that includes OpenImageIO).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/result.h"

namespace pw::image {

// 8-bit RGBA, rows top-down (row 0 is the top of the picture, as in PNG files).
struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgba;  // width * height * 4
  Image() = default;
  Image(int w, int h) : width(w), height(h), rgba(size_t(w) * h * 4, 0) {}
  uint8_t* at(int x, int y) { return &rgba[(size_t(y) * width + x) * 4]; }
  const uint8_t* at(int x, int y) const { return &rgba[(size_t(y) * width + x) * 4]; }
};

// Float image with any number of channels (depth maps, HDR photos), rows top-down.
struct FloatImage {
  int width = 0, height = 0, channels = 1;
  std::vector<float> data;
};

core::Status WritePng(const std::string& path, const Image& img);
core::Result<Image> ReadImage(const std::string& path);  // any format OpenImageIO reads -> RGBA8
core::Status WriteFloat(const std::string& path, const FloatImage& img);  // .exr or .tif
core::Result<FloatImage> ReadFloat(const std::string& path);

}  // namespace pw::image
