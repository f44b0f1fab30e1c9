// Helpers of the mesh_color tests: views looking at a point, constant and rendered images.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "image/image.h"
#include "mesh_color/views.h"

namespace pw::mesh_color::test {

// A view at `eye` looking at `target` (world +y is image up), pixel centres at integers.
inline View LookAt(const std::string& name, core::Vec3d eye, core::Vec3d target, int w, int h,
                   double f) {
  View v;
  v.name = name;
  v.image = name + ".png";
  v.intrinsics.width = w;
  v.intrinsics.height = h;
  v.intrinsics.fx = v.intrinsics.fy = f;
  v.intrinsics.cx = (w - 1) / 2.0;
  v.intrinsics.cy = (h - 1) / 2.0;
  const core::Vec3d z = core::Normalized(target - eye);
  core::Vec3d up{0, 1, 0};
  if (std::abs(core::Dot(up, z)) > 0.99) up = {0, 0, 1};
  const core::Vec3d x = core::Normalized(core::Cross(up * -1.0, z));  // image x right
  const core::Vec3d y = core::Cross(z, x);                            // image y down
  for (int c = 0; c < 3; ++c) {
    v.pose.R(0, c) = x[c];
    v.pose.R(1, c) = y[c];
    v.pose.R(2, c) = z[c];
  }
  const Eigen::Vector3d e(eye.x, eye.y, eye.z);
  v.pose.t = -(v.pose.R * e);
  return v;
}

inline image::Image Constant(int w, int h, uint8_t r, uint8_t g, uint8_t b) {
  image::Image img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* p = img.at(x, y);
      p[0] = r;
      p[1] = g;
      p[2] = b;
      p[3] = 255;
    }
  return img;
}

class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            ("pw_mesh_color_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string File(const std::string& n) const { return (path_ / n).string(); }
  std::string path() const { return path_.string(); }

 private:
  std::filesystem::path path_;
};

}  // namespace pw::mesh_color::test
