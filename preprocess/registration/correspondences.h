// Picked correspondences (docs/formats/correspondences.md): 3-D pairs between two scans for
// rtpi-register, 2-D/3-D pairs between a photo and the points for colorize. Text or JSON.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/result.h"

namespace pw::reg {

struct PointPairs {
  std::vector<Eigen::Vector3d> a, b;  // a: the moving scan, b: the fixed scan
  std::vector<double> w;              // one weight per pair (1 when not given)
};

struct ImagePairs {
  std::vector<Eigen::Vector2d> pixel;  // (u, v) in the photo, pixel centres at integers
  std::vector<Eigen::Vector3d> point;  // world coordinates
};

core::Result<PointPairs> ParsePointPairs(const std::string& text, const std::string& path);
core::Result<PointPairs> ReadPointPairs(const std::string& path);
core::Result<ImagePairs> ParseImagePairs(const std::string& text, const std::string& path);
core::Result<ImagePairs> ReadImagePairs(const std::string& path);

}  // namespace pw::reg
