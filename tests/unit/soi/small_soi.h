// A small SOI file of the synthetic room (tiny equirectangular images on a grid of viewpoints),
// written to the temporary directory and opened: the cut cache and LRU baseline tests' input.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>

#include "soi/build.h"
#include "soi/soi_file.h"
#include "synthetic_room.h"

namespace pw::soi::test {

inline const OmniCamera kSmallCam{OmniModel::kEquirectangular, 32, 16};

inline std::unique_ptr<SoiReader> MakeSmallSoi(int nx, int ny, const std::string& tag) {
  const Room room;
  const auto poses = GridPoses(nx, ny, 1.0, 0.8, 0.1);
  std::vector<Pixels8> images;
  for (const auto& p : poses) images.push_back(room.Render(kSmallCam, p));
  SoiIndex index;
  std::vector<std::vector<uint8_t>> frames;
  auto s = EncodeSoi(
      kSmallCam, poses, [&](int v) -> core::Result<Pixels8> { return images[size_t(v)]; },
      room.MakeProxy(), BuildOptions{}, index, frames);
  EXPECT_TRUE(s);
  const auto path =
      (std::filesystem::temp_directory_path() /
       ("pw_soi_" + tag + "_" + std::to_string(nx) + "x" + std::to_string(ny) + ".soi"))
          .string();
  EXPECT_TRUE(WriteSoi(path, index, frames));
  auto r = SoiReader::Open(path);
  EXPECT_TRUE(r);
  return std::move(r).value();
}

}  // namespace pw::soi::test
