// Real data: our RANSAC (preprocess/planes) against PCL's SACSegmentation on PCL's
// sac_plane_test.pcd, with PCL's own expectation for that cloud: more than 2000 inliers at a
// 0.03 distance threshold and plane coefficients (a, b, c) / d of a x + b y + c z + d = 0 near
// (-0.8964, -0.5868, -1.208) within 0.1.
#include <gtest/gtest.h>

#include <pcl/ModelCoefficients.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <cmath>
#include <filesystem>

#include "io/reader.h"
#include "planes/ransac.h"

namespace pw::planes {
namespace {

std::string DataFile() {
  return std::string(PW_SOURCE_DIR) + "/../shared/data/pcl/sac_plane_test.pcd";
}

constexpr double kThreshold = 0.03;
constexpr double kExpected[3] = {-0.8964, -0.5868, -1.208};

TEST(PlanesRealData, RansacAgreesWithPclOnSacPlaneTest) {
  const std::string path = DataFile();
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "real data not found: " << path;
  auto chunk = io::ReadAll(path);
  ASSERT_TRUE(chunk.ok()) << chunk.error().message;
  const std::vector<core::Vec3d>& pts = chunk->position;
  ASSERT_GT(pts.size(), 3000u);

  // The oracle: PCL's RANSAC plane segmentation with the same threshold.
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& p : pts) cloud->push_back(pcl::PointXYZ(float(p.x), float(p.y), float(p.z)));
  pcl::SACSegmentation<pcl::PointXYZ> seg;
  seg.setModelType(pcl::SACMODEL_PLANE);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setDistanceThreshold(kThreshold);
  seg.setMaxIterations(1000);
  seg.setInputCloud(cloud);
  pcl::PointIndices pcl_inliers;
  pcl::ModelCoefficients pcl_coef;
  seg.segment(pcl_inliers, pcl_coef);
  ASSERT_EQ(pcl_coef.values.size(), 4u);
  EXPECT_GT(pcl_inliers.indices.size(), 2000u);
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(pcl_coef.values[size_t(i)] / pcl_coef.values[3], kExpected[i], 0.1) << "PCL " << i;

  // Ours: the first (largest compact) plane, eps = the same threshold.
  core::Box3d box;
  for (const auto& p : pts) box.extend(p);
  RansacOptions o;
  const Detection d = DetectPlanes(pts, kThreshold, box.max_extent(), o);
  ASSERT_FALSE(d.planes.empty());
  const Plane& first = d.planes[0];
  EXPECT_GT(first.inliers.size(), 2000u);
  // n . x = d_ours, i.e. a = n, d = -d_ours in a x + b y + c z + d = 0.
  const double dd = -first.quad.d;
  const double ours[3] = {first.quad.normal.x / dd, first.quad.normal.y / dd,
                          first.quad.normal.z / dd};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(ours[i], kExpected[i], 0.1) << "ours " << i;
    EXPECT_NEAR(ours[i], pcl_coef.values[size_t(i)] / pcl_coef.values[3], 0.1)
        << "ours vs PCL " << i;
  }
  // Both find nearly the same support (PCL's count is of its unrefined model).
  const double ratio = double(first.inliers.size()) / double(pcl_inliers.indices.size());
  EXPECT_GT(ratio, 0.9);
  EXPECT_LT(ratio, 1.1);
  std::printf(
      "sac_plane_test: %zu points, ours %zu inliers (%.4f, %.4f, %.4f), PCL %zu (%.4f, %.4f, "
      "%.4f)\n",
      pts.size(), first.inliers.size(), ours[0], ours[1], ours[2], pcl_inliers.indices.size(),
      pcl_coef.values[0] / pcl_coef.values[3], pcl_coef.values[1] / pcl_coef.values[3],
      pcl_coef.values[2] / pcl_coef.values[3]);
}

}  // namespace
}  // namespace pw::planes
