// rtpi-register's pipeline on synthetic scans: a known transform recovered from picks (Horn +
// ICP) and from automatic FPFH + RANSAC alignment; the global pose graph; the kd-tree; the
// transforms and correspondences files.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>

#include "registration/correspondences.h"
#include "registration/kdtree.h"
#include "registration/pose_graph.h"
#include "registration/register_scans.h"
#include "registration/transforms_file.h"

namespace pw::reg {
namespace {

using core::Vec3d;

// Random samples of rectangles and boxes, about `density` per m^2, with Gaussian noise of
// `noise` per axis; samples outside [xmin, xmax] in x are dropped.
struct SurfaceSampler {
  SurfaceSampler(unsigned seed, double density_, double noise, double xmin_ = -1e300,
                 double xmax_ = 1e300)
      : rng(seed), nd(0, noise), density(density_), xmin(xmin_), xmax(xmax_) {}
  void Keep(Vec3d q) {
    if (q.x < xmin || q.x > xmax) return;
    p.push_back(q + Vec3d{nd(rng), nd(rng), nd(rng)});
  }
  void Rect(Vec3d o, Vec3d e1, Vec3d e2) {
    const int n = int(core::Norm(core::Cross(e1, e2)) * density);
    for (int i = 0; i < n; ++i) {
      const double s = u(rng), t = u(rng);
      Keep(o + e1 * s + e2 * t);
    }
  }
  void Box(Vec3d lo, Vec3d hi) {  // the top and four sides
    const Vec3d d = hi - lo;
    Rect({lo.x, lo.y, hi.z}, {d.x, 0, 0}, {0, d.y, 0});
    Rect(lo, {d.x, 0, 0}, {0, 0, d.z});
    Rect({lo.x, hi.y, lo.z}, {d.x, 0, 0}, {0, 0, d.z});
    Rect(lo, {0, d.y, 0}, {0, 0, d.z});
    Rect({hi.x, lo.y, lo.z}, {0, d.y, 0}, {0, 0, d.z});
  }
  std::mt19937 rng;
  std::uniform_real_distribution<double> u{0, 1};
  std::normal_distribution<double> nd;
  double density, xmin, xmax;
  std::vector<Vec3d> p;
};

// Random samples (about `density` per m^2) of a small scene: floor, three boxes, a sphere cap.
std::vector<Vec3d> Scene(unsigned seed, double xmin, double xmax, double density = 20000,
                         double noise = 0.0005) {
  SurfaceSampler s(seed, density, noise, xmin, xmax);
  s.Rect({0, 0, 0}, {1, 0, 0}, {0, 1, 0});
  s.Box({0.1, 0.2, 0}, {0.3, 0.35, 0.15});
  s.Box({0.4, 0.6, 0}, {0.5, 0.9, 0.25});
  s.Box({0.75, 0.1, 0}, {0.9, 0.2, 0.1});
  const Vec3d c{0.5, 0.3, 0.03};
  const double r = 0.08;
  const int n = int(2 * M_PI * r * r * density);
  for (int i = 0; i < n; ++i) {
    const double z = s.u(s.rng), phi = 2 * M_PI * s.u(s.rng), h = std::sqrt(1 - z * z);
    s.Keep(c + Vec3d{r * h * std::cos(phi), r * h * std::sin(phi), r * z});
  }
  return s.p;
}

RigidPose MakePose(double angle, Eigen::Vector3d axis, Eigen::Vector3d t) {
  RigidPose p;
  p.R = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  p.t = t;
  return p;
}

RigidPose Inverse(const RigidPose& p) {
  RigidPose q;
  q.R = p.R.transpose();
  q.t = -(q.R * p.t);
  return q;
}

double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return RotationDistance(a, b) * 180 / M_PI;
}

// Scan B (moving) is scan A's world seen through an unknown pose T: b = T^-1 * world.
struct Pair {
  std::vector<Vec3d> fixed, moving;
  RigidPose T;  // moving -> fixed
};

Pair MakePair() {
  Pair p;
  p.fixed = Scene(1, -1, 0.68);
  p.T = MakePose(0.35, {0.2, -0.3, 1.0}, {0.3, -0.2, 0.05});
  p.moving = TransformPoints(Scene(2, 0.32, 2), Inverse(p.T));
  return p;
}

TEST(KdTree, MatchesBruteForce) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vec3d> p(3000);
  for (auto& x : p) x = {u(rng), u(rng), u(rng) * 0.1};
  p.push_back(p[5]);  // duplicates are fine
  const KdTree tree(p);
  std::vector<Neighbor> nb;
  for (int q = 0; q < 50; ++q) {
    const Vec3d c{u(rng), u(rng), u(rng)};
    tree.RadiusSearch(c, 0.2, nb);
    size_t brute = 0;
    for (const auto& x : p) brute += core::Norm(x - c) <= 0.2;
    EXPECT_EQ(nb.size(), brute);
    tree.KnnSearch(c, 7, nb);
    std::vector<double> d;
    for (const auto& x : p) d.push_back(core::Norm(x - c));
    std::sort(d.begin(), d.end());
    ASSERT_EQ(nb.size(), 7u);
    for (size_t k = 0; k < 7; ++k) EXPECT_NEAR(std::sqrt(nb[k].sqr_distance), d[k], 1e-12);
  }
}

TEST(Pipeline, RecoversTransformFromPicks) {
  const Pair p = MakePair();
  // Five picked pairs on the overlap objects, 2 mm click error.
  std::mt19937 rng(3);
  std::normal_distribution<double> nd(0, 0.002);
  const std::vector<Eigen::Vector3d> world = {
      {0.4, 0.6, 0.25}, {0.5, 0.9, 0.25}, {0.5, 0.3, 0.11}, {0.45, 0.6, 0.0}, {0.6, 0.1, 0.0}};
  std::vector<Eigen::Vector3d> a, b;
  const RigidPose inv = Inverse(p.T);
  for (const auto& w : world) {
    a.push_back(inv.Apply(w) + Eigen::Vector3d(nd(rng), nd(rng), nd(rng)));
    b.push_back(w + Eigen::Vector3d(nd(rng), nd(rng), nd(rng)));
  }
  PairOptions o;  // default ICP schedule: from 3 x the picks' RMS down to 3 spacings
  auto r = AlignPair(p.moving, p.fixed, &a, &b, nullptr, false, Eigen::Matrix4d::Identity(), o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->coarse, "picks");
  EXPECT_EQ(r->picks.status, AlignStatus::kOk);
  EXPECT_TRUE(r->icp_ran);
  const RigidPose got = FromMatrix(r->transform);
  EXPECT_LT(AngleDeg(got.R, p.T.R), 0.05);
  EXPECT_LT((got.t - p.T.t).norm(), 0.001);
  EXPECT_GT(r->overlap.overlap, 0.3);
  // Random samples about 7 mm apart: nearest-neighbour distances at the truth are a few mm.
  EXPECT_LT(r->overlap.median, 0.005);
  // Collinear picks are refused, with no transform.
  std::vector<Eigen::Vector3d> la, lb;
  for (int i = 0; i < 4; ++i) {
    la.push_back(Eigen::Vector3d(0.1 * i, 0, 0));
    lb.push_back(Eigen::Vector3d(0.1 * i, 0, 0));
  }
  auto bad = AlignPair(p.moving, p.fixed, &la, &lb, nullptr, false, Eigen::Matrix4d::Identity(), o);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("degenerate"), std::string::npos);
}

TEST(Pipeline, RecoversTransformAutomatically) {
  const Pair p = MakePair();
  PairOptions o;
  o.features.voxel = 0.015;
  o.features.inlier_fraction = 0.2;
  auto r = AlignPair(p.moving, p.fixed, nullptr, nullptr, nullptr, false,
                     Eigen::Matrix4d::Identity(), o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->coarse, "features");
  EXPECT_TRUE(r->features.converged);
  const RigidPose coarse = FromMatrix(r->features.transform);
  EXPECT_LT(AngleDeg(coarse.R, p.T.R), 5.0);
  const RigidPose got = FromMatrix(r->transform);
  EXPECT_LT(AngleDeg(got.R, p.T.R), 0.05);
  EXPECT_LT((got.t - p.T.t).norm(), 0.001);
}

// A closed box room (floor, ceiling, four walls) whose only asymmetry is a cabinet and a desk:
// random samples of every surface (about `density` per m^2), in the room's frame, z up.
std::vector<Vec3d> Room(unsigned seed, double density = 800) {
  SurfaceSampler s(seed, density, 0.002);
  const double X = 4, Y = 3, Z = 2.5;
  s.Rect({0, 0, 0}, {X, 0, 0}, {0, Y, 0});  // floor
  s.Rect({0, 0, Z}, {X, 0, 0}, {0, Y, 0});  // ceiling
  s.Rect({0, 0, 0}, {X, 0, 0}, {0, 0, Z});
  s.Rect({0, Y, 0}, {X, 0, 0}, {0, 0, Z});
  s.Rect({0, 0, 0}, {0, Y, 0}, {0, 0, Z});
  s.Rect({X, 0, 0}, {0, Y, 0}, {0, 0, Z});
  s.Box({0.2, 0.2, 0}, {0.8, 0.6, 1.8});   // cabinet in one corner
  s.Box({2.5, 2.2, 0}, {3.7, 2.9, 0.75});  // desk against the far wall
  return s.p;
}

TEST(Pipeline, LevelledSearchFindsHeadingInANearlySymmetricRoom) {
  // The moving scan is the room seen from a station turned by 160 degrees about the vertical
  // and moved: 4 degrees of freedom, as for a levelled scanner.
  const RigidPose T = MakePose(160 * M_PI / 180, {0, 0, 1}, {1.3, -0.7, 0.2});
  const auto fixed = Room(21);
  const auto moving = TransformPoints(Room(22), Inverse(T));
  PairOptions o;
  o.use_icp = true;
  o.refine.start_distance = 0.15;
  o.features.voxel = 0.08;
  o.features.levelled = true;
  auto r =
      AlignPair(moving, fixed, nullptr, nullptr, nullptr, false, Eigen::Matrix4d::Identity(), o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_TRUE(r->features.converged);
  EXPECT_GT(r->features.hypotheses, 0u);
  EXPECT_LT(r->features.tilt_deg, 1e-9);  // the search never leaves the vertical
  const RigidPose coarse = FromMatrix(r->features.transform);
  EXPECT_LT(AngleDeg(coarse.R, T.R), 3.0);
  EXPECT_LT((coarse.t - T.t).norm(), 0.1);
  const RigidPose got = FromMatrix(r->transform);
  EXPECT_LT(AngleDeg(got.R, T.R), 0.1);
  EXPECT_LT((got.t - T.t).norm(), 0.005);
}

TEST(Pipeline, LevelledSearchUsesTheGivenVertical) {
  // The same room with y as the vertical (a y-up scan convention): the heading is about y.
  auto to_y_up = [](std::vector<Vec3d> p) {
    for (auto& q : p) q = {q.x, q.z, -q.y};
    return p;
  };
  const RigidPose T = MakePose(-75 * M_PI / 180, {0, 1, 0}, {0.4, 0.1, 0.9});
  const auto fixed = to_y_up(Room(31));
  const auto moving = TransformPoints(to_y_up(Room(32)), Inverse(T));
  PairOptions o;
  o.use_icp = false;
  o.features.voxel = 0.08;
  o.features.levelled = true;
  o.features.up = {0, 1, 0};
  auto r =
      AlignPair(moving, fixed, nullptr, nullptr, nullptr, false, Eigen::Matrix4d::Identity(), o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const RigidPose coarse = FromMatrix(r->transform);
  EXPECT_LT(AngleDeg(coarse.R, T.R), 3.0);
  EXPECT_LT((coarse.t - T.t).norm(), 0.1);
  // The other verticals are refused: a zero vector is an error, not a silent z.
  o.features.up = {0, 0, 0};
  EXPECT_FALSE(
      AlignPair(moving, fixed, nullptr, nullptr, nullptr, false, Eigen::Matrix4d::Identity(), o)
          .ok());
}

TEST(Pipeline, GlobalAlignmentOfThreeScans) {
  // Three overlapping scans in their own frames; start from perturbed poses.
  const std::vector<RigidPose> truth = {MakePose(0.0, {0, 0, 1}, {0, 0, 0}),
                                        MakePose(0.3, {0, 0.2, 1}, {0.2, 0.1, 0}),
                                        MakePose(-0.5, {0.1, 0, 1}, {-0.1, 0.3, 0.02})};
  const std::vector<std::pair<double, double>> ranges = {{-1, 0.55}, {0.25, 0.8}, {0.5, 2}};
  std::vector<std::vector<Vec3d>> scans;
  for (size_t k = 0; k < 3; ++k)
    scans.push_back(TransformPoints(Scene(unsigned(10 + k), ranges[k].first, ranges[k].second),
                                    Inverse(truth[k])));
  std::vector<RigidPose> start = truth;
  start[1].R = Eigen::AngleAxisd(0.03, Eigen::Vector3d(1, 0, 0)).toRotationMatrix() * start[1].R;
  start[1].t += Eigen::Vector3d(0.008, -0.005, 0.004);
  start[2].R = Eigen::AngleAxisd(-0.03, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix() *
               start[2].R;
  start[2].t += Eigen::Vector3d(-0.006, 0.007, -0.003);
  GlobalOptions o;
  o.icp.max_correspondence_distance = 0.03;
  o.icp.point_to_plane = true;
  o.rounds = 4;
  auto r = RegisterGlobal(scans, start, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_LT(r->rms_after, r->rms_before + 1e-12);
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_LT(AngleDeg(r->poses[k].R, truth[k].R), 0.1) << k;  // target: 0.1 degree, 5 mm
    EXPECT_LT((r->poses[k].t - truth[k].t).norm(), 0.001) << k;
  }
  EXPECT_EQ(r->poses[0].t, truth[0].t);  // the fixed scan does not move
  EXPECT_GE(r->edges.size(), 2u);
}

TEST(PoseGraph, ExactPairsGiveExactPoses) {
  // Three scans, pairs taken from the true poses: the solve must land on them from a bad start.
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1, 1);
  const std::vector<RigidPose> truth = {MakePose(0, {0, 0, 1}, {500000, 5000000, 0}),
                                        MakePose(0.4, {1, 1, 0}, {500001, 5000002, 3}),
                                        MakePose(-1.0, {0, 1, 0.3}, {500003, 4999998, 1})};
  const Eigen::Vector3d site(500000, 5000000, 10);  // all scans near one UTM site
  std::vector<PoseGraphEdge> edges;
  for (auto [i, j] : {std::pair<size_t, size_t>{0, 1}, {1, 2}, {0, 2}}) {
    PoseGraphEdge e;
    e.i = i;
    e.j = j;
    for (int k = 0; k < 50; ++k) {
      const Eigen::Vector3d w = site + 20 * Eigen::Vector3d(u(rng), u(rng), u(rng));
      e.p.push_back(Inverse(truth[i]).Apply(w));
      e.q.push_back(Inverse(truth[j]).Apply(w));
      if (j == 2) e.nq.push_back(Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized());
    }
    edges.push_back(e);
  }
  std::vector<RigidPose> start = truth;
  start[1].R = Eigen::AngleAxisd(0.2, Eigen::Vector3d(0, 0, 1)).toRotationMatrix() * start[1].R;
  start[1].t += Eigen::Vector3d(0.3, 0, -0.2);
  start[2].R = Eigen::AngleAxisd(0.1, Eigen::Vector3d(1, 0, 0)).toRotationMatrix() * start[2].R;
  start[2].t += Eigen::Vector3d(0.5, -0.4, 0.2);
  auto r = SolvePoseGraph(start, edges);
  ASSERT_TRUE(r.ok()) << r.error().message;
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_LT(RotationDistance(r->poses[k].R, truth[k].R), 1e-9) << k;
    EXPECT_LT((r->poses[k].t - truth[k].t).norm(), 1e-6) << k;
  }
  EXPECT_LT(r->rms_after, 1e-8);
  // A scan with no edge is an error that names it.
  std::vector<RigidPose> four = truth;
  four.push_back(RigidPose{});
  auto bad = SolvePoseGraph(four, edges);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("scan 3"), std::string::npos);
}

TEST(TransformsFile, RoundTripAndErrors) {
  TransformsFile tf;
  io::Pose a;
  a.qw = std::cos(0.3);
  a.qz = std::sin(0.3);
  a.t = {500000.123456789, 5000000.987654321, -1.5e-7};
  tf.scans.push_back({"bun000.ply", io::Pose{}});
  tf.scans.push_back({"scan_b.rtpi", a});
  const std::string path = std::string(PW_BINARY_DIR) + "/tests/registration_transforms.txt";
  ASSERT_TRUE(WriteTransforms(path, tf).ok());
  auto r = ReadTransforms(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->scans.size(), 2u);
  const ScanTransform* b = r->Find("scan_b.rtpi");
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->pose.t.x, a.t.x);
  EXPECT_EQ(b->pose.t.y, a.t.y);
  EXPECT_EQ(b->pose.t.z, a.t.z);
  EXPECT_NEAR(b->pose.qw, a.qw, 1e-16);
  EXPECT_NEAR(b->pose.qz, a.qz, 1e-16);
  const char* bad[] = {
      "",
      "pw-transforms 2\n",
      "not-a-transforms-file 1\n",
      "pw-transforms 1\nscan a 1 0 0 0 0 0\n",
      "pw-transforms 1\nscan a 1 0 0 0 0 0 nan\n",
      "pw-transforms 1\nscan a 2 0 0 0 0 0 0\n",
      "pw-transforms 1\nscan a 1 0 0 0 0 0 0\nscan a 1 0 0 0 0 0 0\n",
      "pw-transforms 1\nscan a 1 0 0 0 0 0 0 extra\n",
      "pw-transforms 1\nmatrix a 1 0 0 0 0 0 0\n",
  };
  for (const char* t : bad) {
    auto e = ParseTransforms(t, "x.txt");
    EXPECT_FALSE(e.ok()) << t;
    if (!e.ok()) {
      EXPECT_EQ(e.error().message.rfind("x.txt", 0), 0u) << e.error().message;
    }
  }
  EXPECT_TRUE(ParseTransforms("# c\npw-transforms 1\r\n\nscan a 1 0 0 0 0 0 0\r\n", "x").ok());
}

TEST(Correspondences, TextAndJson) {
  auto t =
      ParsePointPairs("pw-correspondences 1\n# a then b\n1 2 3 4 5 6\n1 1 1 2 2 2 0.5\n", "p.txt");
  ASSERT_TRUE(t.ok()) << t.error().message;
  ASSERT_EQ(t->a.size(), 2u);
  EXPECT_EQ(t->b[0], Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(t->w[1], 0.5);
  auto j = ParsePointPairs(
      R"({"format": "pw-correspondences", "version": 1, "pairs": [{"a": [1,2,3], "b": [4,5,6]}, {"a": [0,0,1], "b": [0,1,0], "w": 2}]})",
      "p.json");
  ASSERT_TRUE(j.ok()) << j.error().message;
  EXPECT_EQ(j->w[0], 1.0);
  EXPECT_EQ(j->w[1], 2.0);
  EXPECT_FALSE(ParsePointPairs("pw-correspondences 1\n1 2 3 4 5\n", "p").ok());
  EXPECT_FALSE(ParsePointPairs("pw-correspondences 1\n1 2 3 4 5 x\n", "p").ok());
  EXPECT_FALSE(ParsePointPairs("pw-correspondences 1\n1 2 3 4 5 6 -1\n", "p").ok());
  EXPECT_FALSE(
      ParsePointPairs(
          "{\"format\": \"pw-correspondences\", \"version\": 1, \"pairs\": [{\"a\": [1,2]}]}", "p")
          .ok());
  EXPECT_FALSE(ParsePointPairs("{broken", "p").ok());
  auto im = ParseImagePairs("pw-image-correspondences 1\n10.5 20 1 2 3\n", "i.txt");
  ASSERT_TRUE(im.ok()) << im.error().message;
  EXPECT_EQ(im->pixel[0], Eigen::Vector2d(10.5, 20));
  EXPECT_EQ(im->point[0], Eigen::Vector3d(1, 2, 3));
  EXPECT_FALSE(ParseImagePairs("pw-correspondences 1\n10 20 1 2 3\n", "i").ok());
}

}  // namespace
}  // namespace pw::reg
