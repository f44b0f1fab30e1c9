// Real data: the Stanford bunny scans aligned from a perturbed start, PCL's bun0 -> bun4 ICP
// expectation, and the KITTI frame coloured from its photo with the given calibration.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <sstream>

#include "image/image.h"
#include "io/reader.h"
#include "registration/colorize.h"
#include "registration/pcl_align.h"
#include "registration/register_scans.h"

namespace pw::reg {
namespace {

using core::Vec3d;

std::string DataDir() { return std::string(PW_SOURCE_DIR) + "/../shared/data"; }

#define SKIP_WITHOUT(dir) \
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << "real data not found: " << (dir)

// PCL's ascii PCD test clouds: the x y z columns (the first three fields).
std::vector<Vec3d> ReadAsciiPcdXyz(const std::string& path) {
  std::ifstream f(path);
  std::string line;
  std::vector<Vec3d> p;
  bool data = false;
  while (std::getline(f, line)) {
    if (!data) {
      if (line.rfind("DATA", 0) == 0) {
        EXPECT_NE(line.find("ascii"), std::string::npos) << path;
        data = true;
      }
      continue;
    }
    std::istringstream ls(line);
    Vec3d v;
    if (ls >> v.x >> v.y >> v.z) p.push_back(v);
  }
  return p;
}

struct ConfScan {
  std::string file;
  RigidPose pose;  // published alignment: scan -> world
};

// bun.conf: "bmesh NAME tx ty tz qx qy qz qw" with p_world = R(qx, qy, qz, -qw) p + t.
std::vector<ConfScan> ReadBunConf(const std::string& path) {
  std::ifstream f(path);
  std::string line;
  std::vector<ConfScan> out;
  while (std::getline(f, line)) {
    std::istringstream ls(line);
    std::string kind;
    ls >> kind;
    if (kind != "bmesh") continue;
    ConfScan s;
    double t[3], q[4];
    ls >> s.file >> t[0] >> t[1] >> t[2] >> q[0] >> q[1] >> q[2] >> q[3];
    const Eigen::Quaterniond qq(-q[3], q[0], q[1], q[2]);
    s.pose.R = qq.normalized().toRotationMatrix();
    s.pose.t = {t[0], t[1], t[2]};
    out.push_back(s);
  }
  return out;
}

TEST(RealData, BunnyScansAlignFromPerturbedStart) {
  const std::string dir = DataDir() + "/bunny-scans";
  SKIP_WITHOUT(dir);
  const auto conf = ReadBunConf(dir + "/bun.conf");
  ASSERT_EQ(conf.size(), 10u);
  std::vector<std::vector<Vec3d>> scans;
  std::vector<RigidPose> truth, start;
  std::mt19937 rng(42);
  std::normal_distribution<double> nd(0, 1);
  for (const auto& c : conf) {
    auto r = io::ReadAll(dir + "/" + c.file);
    ASSERT_TRUE(r.ok()) << r.error().message;
    ASSERT_GT(r->size(), 10000u) << c.file;
    scans.push_back(r->position);
    truth.push_back(c.pose);
    // Perturb: 3 degrees about a random axis through the scan's world centroid, and 5 mm.
    RigidPose p = c.pose;
    if (scans.size() > 1) {
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (const auto& x : scans.back()) centroid += p.Apply({x.x, x.y, x.z});
      centroid /= double(scans.back().size());
      const Eigen::Vector3d axis = Eigen::Vector3d(nd(rng), nd(rng), nd(rng)).normalized();
      const Eigen::Matrix3d dR = Eigen::AngleAxisd(3.0 * M_PI / 180, axis).toRotationMatrix();
      const Eigen::Vector3d dt = Eigen::Vector3d(nd(rng), nd(rng), nd(rng)).normalized() * 0.005;
      p.R = dR * p.R;
      p.t = dR * (p.t - centroid) + centroid + dt;
    }
    start.push_back(p);
  }
  auto median_error = [&](const std::vector<RigidPose>& poses, std::vector<double>* per_scan) {
    std::vector<double> all;
    if (per_scan) per_scan->clear();
    for (size_t k = 0; k < scans.size(); ++k) {
      std::vector<double> d;
      for (size_t i = 0; i < scans[k].size(); i += 4) {
        const Eigen::Vector3d x(scans[k][i].x, scans[k][i].y, scans[k][i].z);
        d.push_back((poses[k].Apply(x) - truth[k].Apply(x)).norm());
      }
      all.insert(all.end(), d.begin(), d.end());
      std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
      if (per_scan) per_scan->push_back(d[d.size() / 2]);
    }
    std::nth_element(all.begin(), all.begin() + all.size() / 2, all.end());
    return all[all.size() / 2];
  };
  const double before = median_error(start, nullptr);
  GlobalOptions o;
  o.icp.max_correspondence_distance = 0.016;  // then 8, 4, 2 mm
  o.rounds = 4;
  o.icp_source_points = 4000;
  o.edge_pairs = 1000;
  o.fixed = 0;  // bun000 keeps its published pose (the gauge)
  // Every other point keeps the run short; the error is measured on all points.
  std::vector<std::vector<Vec3d>> half(scans.size());
  for (size_t k = 0; k < scans.size(); ++k)
    for (size_t i = 0; i < scans[k].size(); i += 2) half[k].push_back(scans[k][i]);
  auto r = RegisterGlobal(half, start, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  std::vector<double> per_scan;
  const double after = median_error(r->poses, &per_scan);
  std::printf(
      "bunny: median point distance to the published alignment %.3f mm -> %.3f mm "
      "(%zu edges, pose-graph RMS %.3f mm, spacing %.3f mm, %zu rounds, %zu steps, %.1f s)\n",
      before * 1e3, after * 1e3, r->edges.size(), r->rms_after * 1e3, r->spacing * 1e3, r->rounds,
      r->iterations, r->seconds);
  for (size_t k = 0; k < conf.size(); ++k)
    std::printf("  %-12s median %.3f mm\n", conf[k].file.c_str(), per_scan[k] * 1e3);
  EXPECT_GT(before, 0.002);
  EXPECT_LT(after, 0.0005);
}

TEST(RealData, PclIcpBun0ToBun4) {
  const std::string dir = DataDir() + "/pcl";
  SKIP_WITHOUT(dir);
  const auto src = ReadAsciiPcdXyz(dir + "/bun0.pcd");
  const auto tgt = ReadAsciiPcdXyz(dir + "/bun4.pcd");
  ASSERT_EQ(src.size(), 397u);
  ASSERT_EQ(tgt.size(), 361u);
  IcpOptions o;
  o.max_iterations = 50;
  o.transformation_epsilon = 1e-8;
  o.max_correspondence_distance = 0.05;
  auto r = IcpAlign(src, tgt, Eigen::Matrix4d::Identity(), o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  // PCL's test_registration.cpp expectation (its tolerances: 1e-3, 1e-2 for (0, 1)).
  const double expect[3][4] = {{0.8806, 0.036481287330389023, -0.4724, 0.03453},
                               {-0.02354, 0.9992, 0.03326, -0.001519},
                               {0.4732, -0.01817, 0.8808, 0.04116}};
  double worst = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) {
      const double tol = (i == 0 && j == 1) ? 1e-2 : 1e-3;
      EXPECT_NEAR(r->transform(i, j), expect[i][j], tol) << i << "," << j;
      if (!(i == 0 && j == 1)) worst = std::max(worst, std::abs(r->transform(i, j) - expect[i][j]));
    }
  std::printf("pcl bun0 -> bun4: largest deviation from PCL's expectation %.2g, ICP %.3f s\n",
              worst, r->seconds);
}

// Default pairwise registration of two bunny scans onto bun000 from the published pose and from
// wrong starts (about the scan's centroid): the verdict calls every result worse than 1 degree
// or 10 cm (here also 1 mm, a tenth of the 0.1 m-wide bunny's scale) doubtful and every better one
// ok.
TEST(RealData, BunnyPairVerdictSeparatesGoodFromWrong) {
  const std::string dir = DataDir() + "/bunny-scans";
  SKIP_WITHOUT(dir);
  const auto conf = ReadBunConf(dir + "/bun.conf");
  ASSERT_EQ(conf.size(), 10u);
  auto load = [&](const std::string& f) {
    auto r = io::ReadAll(dir + "/" + f);
    EXPECT_TRUE(r.ok()) << r.error().message;
    return r.ok() ? r->position : std::vector<Vec3d>{};
  };
  const auto fixed = load("bun000.ply");
  for (const char* name : {"bun045.ply", "bun315.ply"}) {
    const auto it =
        std::find_if(conf.begin(), conf.end(), [&](const ConfScan& c) { return c.file == name; });
    ASSERT_NE(it, conf.end());
    const auto moving = load(name);
    Eigen::Matrix4d truth = Eigen::Matrix4d::Identity();
    truth.topLeftCorner<3, 3>() = it->pose.R;
    truth.topRightCorner<3, 1>() = it->pose.t;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : moving) c += it->pose.Apply({p.x, p.y, p.z});
    c /= double(moving.size());
    auto about = [&](const Eigen::Matrix3d& dR, const Eigen::Vector3d& dt) {
      Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
      m.topLeftCorner<3, 3>() = dR;
      m.topRightCorner<3, 1>() = c - dR * c + dt;
      return Eigen::Matrix4d(m * truth);
    };
    const std::vector<std::pair<std::string, Eigen::Matrix4d>> starts = {
        {"published", truth},
        {"good (1 deg, 3 mm)",
         about(Eigen::AngleAxisd(M_PI / 180, Eigen::Vector3d(0.3, 0.2, 1).normalized())
                   .toRotationMatrix(),
               {0.003, -0.002, 0.001})},
        {"rotated 30 deg",
         about(Eigen::AngleAxisd(M_PI / 6, Eigen::Vector3d::UnitY()).toRotationMatrix(),
               {0, 0, 0})},
        {"flipped",
         about(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix(), {0, 0, 0})}};
    for (const auto& [what, start] : starts) {
      PairOptions o;
      auto r = AlignPair(moving, fixed, nullptr, nullptr, nullptr, true, start, o);
      if (!r.ok()) {
        std::printf("%s, %s: failed: %s\n", name, what.c_str(), r.error().message.c_str());
        continue;
      }
      const Eigen::Matrix4d& T = r->transform;
      const double deg = Eigen::AngleAxisd(Eigen::Matrix3d(T.topLeftCorner<3, 3>() *
                                                           truth.topLeftCorner<3, 3>().transpose()))
                             .angle() *
                         180 / M_PI;
      const double m = (T.topLeftCorner<3, 3>() * it->pose.R.transpose() * (c - it->pose.t) +
                        T.topRightCorner<3, 1>() - c)
                           .norm();
      const auto& k = r->confidence;
      std::printf(
          "%s, %-20s %8.3f deg %8.5f m  %-8s overlap %.3f/%.3f ratio %.2f constraint "
          "%.4f\n",
          name, what.c_str(), deg, m, k.verdict().c_str(), k.overlap_moving, k.overlap_fixed,
          k.residual_ratio, k.constraint);
      const bool good = deg <= 1.0 && m <= 0.001;
      EXPECT_EQ(k.ok, good) << name << ", " << what << ": " << deg << " deg, " << m << " m";
      if (what == "published" || what.rfind("good", 0) == 0) {
        EXPECT_TRUE(good) << name << ", " << what;
      }
    }
  }
}

// KITTI calibration: "KEY: numbers" lines.
std::vector<double> CalibRow(const std::string& path, const std::string& key) {
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind(key + ":", 0) != 0) continue;
    std::istringstream ls(line.substr(key.size() + 1));
    std::vector<double> v;
    double x;
    while (ls >> x) v.push_back(x);
    return v;
  }
  return {};
}

TEST(RealData, KittiFrameColoursFromItsPhoto) {
  const std::string dir = DataDir() + "/kitti-frame";
  SKIP_WITHOUT(dir);
  const std::string calib = dir + "/000008_calib.derived.txt";
  const auto P2 = CalibRow(calib, "P2"), R0 = CalibRow(calib, "R0_rect"),
             Tr = CalibRow(calib, "Tr_velo_to_cam");
  ASSERT_EQ(P2.size(), 12u);
  ASSERT_EQ(R0.size(), 9u);
  ASSERT_EQ(Tr.size(), 12u);
  // P2 = K [I | b]; camera pose x_cam = R0 (Tr_R X + Tr_t) + b.
  Eigen::Matrix3d K, Rr, TrR;
  Eigen::Vector3d p4, Trt;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      K(i, j) = P2[size_t(4 * i + j)];
      Rr(i, j) = R0[size_t(3 * i + j)];
      TrR(i, j) = Tr[size_t(4 * i + j)];
    }
    p4(i) = P2[size_t(4 * i + 3)];
    Trt(i) = Tr[size_t(4 * i + 3)];
  }
  ASSERT_EQ(K(0, 1), 0);
  ASSERT_EQ(K(1, 0), 0);
  auto img = image::ReadImage(dir + "/000008.png");
  ASSERT_TRUE(img.ok()) << img.error().message;
  Intrinsics k;
  k.width = img->width;
  k.height = img->height;
  k.fx = K(0, 0);
  k.fy = K(1, 1);
  k.cx = K(0, 2);
  k.cy = K(1, 2);
  CameraPose pose;
  pose.R = Rr * TrR;
  pose.t = Rr * Trt + K.inverse() * p4;
  // Points: float32 x, y, z, reflectance.
  std::vector<char> bytes;
  {
    std::ifstream g(dir + "/000008.bin", std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(g), {});
  }
  ASSERT_EQ(bytes.size() % 16, 0u);
  std::vector<Vec3d> pts(bytes.size() / 16);
  for (size_t i = 0; i < pts.size(); ++i) {
    float v[4];
    std::memcpy(v, bytes.data() + 16 * i, 16);
    pts[i] = {v[0], v[1], v[2]};
  }
  ASSERT_EQ(pts.size(), 17238u);
  // Every point projects in front of the camera and inside the image, against P2 directly.
  size_t inside = 0;
  for (const auto& x : pts) {
    const Eigen::Vector3d X(x.x, x.y, x.z);
    const auto px = ProjectToPixel(k, pose.R * X + pose.t);
    ASSERT_TRUE(px.has_value());
    Eigen::Vector4d Xh(x.x, x.y, x.z, 1);
    Eigen::Matrix<double, 3, 4> Tr34, P34;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) {
        Tr34(i, j) = Tr[size_t(4 * i + j)];
        P34(i, j) = P2[size_t(4 * i + j)];
      }
    Eigen::Vector4d cam;
    cam << Rr * (Tr34 * Xh), 1;
    const Eigen::Vector3d h = P34 * cam;
    EXPECT_LT((Eigen::Vector2d(h.x() / h.z(), h.y() / h.z()) - *px).norm(), 1e-6);
    // The published check (data README) counts 0 <= u < width, 0 <= v < height; with pixel
    // centres at integers 29 points fall in the last half pixel, where sampling clamps.
    inside += px->x() >= 0 && px->x() < k.width && px->y() >= 0 && px->y() < k.height;
  }
  EXPECT_EQ(inside, pts.size());
  Photo ph{"000008.png", &*img, k, pose};
  ColorizeOptions o;
  auto r = ColorizePoints(pts, {}, {ph}, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const double frac = double(r->colored_count) / double(pts.size());
  // Colours vary (not a constant or black image sampled).
  double mean = 0, m2 = 0;
  size_t n = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    if (!r->colored[i]) continue;
    const double g = (r->rgb[3 * i] + r->rgb[3 * i + 1] + r->rgb[3 * i + 2]) / 3.0;
    ++n;
    const double d = g - mean;
    mean += d / double(n);
    m2 += d * (g - mean);
  }
  const double sd = n > 1 ? std::sqrt(m2 / double(n - 1)) : 0;
  std::printf("kitti: %zu of %zu points coloured (%.1f%%), grey mean %.1f sd %.1f, %.3f s\n",
              r->colored_count, pts.size(), 100 * frac, mean, sd, r->seconds);
  EXPECT_GT(frac, 0.6);
  EXPECT_LE(frac, 1.0);
  EXPECT_GT(sd, 15);
  EXPECT_GT(mean, 20);
  EXPECT_LT(mean, 235);
}

}  // namespace
}  // namespace pw::reg
