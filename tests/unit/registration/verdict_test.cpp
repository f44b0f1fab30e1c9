// Registration with default options on simulated scan pairs (the shipped office, corridor and
// outdoor-like site scenes), from correct and deliberately wrong starts: the verdict must call
// every result worse than 1 degree or 10 cm doubtful and every better one ok. Also the defaults'
// building blocks: random subsets that cannot alias with scan rows, a point spacing that a few
// far range returns do not move, the voxel that follows from it.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <string>

#include "acquisition/scene.h"
#include "acquisition/simulate.h"
#include "io/rtpi.h"
#include "registration/register_scans.h"
#include "registration/robust_icp.h"

namespace pw::reg {
namespace sim = pw::prep::sim;
namespace {

using core::Vec3d;

struct Station {
  std::vector<Vec3d> points;  // world frame
  Eigen::Vector3d origin;
};

std::vector<Station> SimulateScene(const std::string& name) {
  auto scene = sim::LoadScene(std::string(PW_SOURCE_DIR) + "/config/scenes/" + name + ".toml");
  EXPECT_TRUE(scene.ok()) << scene.error().message;
  sim::SimulateOptions so;
  so.photos = false;
  so.threads = 2;
  auto sim = sim::Simulate(*scene, so);
  EXPECT_TRUE(sim.ok()) << sim.error().message;
  std::vector<Station> out;
  for (const auto& st : sim->stations) {
    Station s;
    s.points = io::RtpiToPoints(st.scan).position;
    s.origin = {st.scan.pose.t.x, st.scan.pose.t.y, st.scan.pose.t.z};
    out.push_back(std::move(s));
  }
  return out;
}

Eigen::Matrix4d Perturb(const Eigen::Matrix3d& dR, const Eigen::Vector3d& dt,
                        const Eigen::Vector3d& centre) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = dR;
  m.topRightCorner<3, 1>() = centre - dR * centre + dt;
  return m;
}

Eigen::Vector3d Centroid(const std::vector<Vec3d>& p) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& q : p) c += Eigen::Vector3d(q.x, q.y, q.z);
  return c / double(p.size());
}

struct Outcome {
  std::string what;
  double deg = 0, m = 0;
  bool ran = false, ok = false;
};

// Runs the default pairwise registration of b onto a (truth: identity) from five starts.
std::vector<Outcome> RunStarts(const std::string& scene, const Station& a, const Station& b) {
  const Eigen::Vector3d c = Centroid(b.points);
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  const std::vector<std::pair<std::string, Eigen::Matrix4d>> starts = {
      {"exact", Eigen::Matrix4d::Identity()},
      {"good (1 deg, 4 cm)",
       Perturb(Eigen::AngleAxisd(M_PI / 180, Eigen::Vector3d(0.3, 0.2, 1).normalized())
                   .toRotationMatrix(),
               {0.03, -0.03, 0.01}, c)},
      {"rotated 30 deg", Perturb(Eigen::AngleAxisd(M_PI / 6, z).toRotationMatrix(), {0, 0, 0}, c)},
      {"shifted 2 m", Perturb(Eigen::Matrix3d::Identity(), {2, 0, 0}, c)},
      {"flipped", Perturb(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix(),
                          {0, 0, 0}, c)}};
  std::vector<Outcome> out;
  for (const auto& [what, start] : starts) {
    PairOptions o;
    o.moving_origin = b.origin;
    o.fixed_origin = a.origin;
    Outcome oc;
    oc.what = scene + ", " + what;
    auto r = AlignPair(b.points, a.points, nullptr, nullptr, nullptr, true, start, o);
    if (r.ok()) {
      oc.ran = true;
      const Eigen::Matrix4d& T = r->transform;
      oc.deg = Eigen::AngleAxisd(Eigen::Matrix3d(T.topLeftCorner<3, 3>())).angle() * 180 / M_PI;
      oc.m = (T.topLeftCorner<3, 3>() * c + T.topRightCorner<3, 1>() - c).norm();
      oc.ok = r->confidence.ok;
      std::printf(
          "%-32s %8.3f deg %8.3f m  %-8s overlap %.3f/%.3f ratio %.2f constraint %.4f "
          "free space %.3f\n",
          oc.what.c_str(), oc.deg, oc.m, r->confidence.verdict().c_str(),
          r->confidence.overlap_moving, r->confidence.overlap_fixed, r->confidence.residual_ratio,
          r->confidence.constraint, r->confidence.free_space.value_or(-1));
    } else {
      std::printf("%-32s failed: %s\n", oc.what.c_str(), r.error().message.c_str());
    }
    out.push_back(oc);
  }
  return out;
}

void ExpectSeparated(const std::vector<Outcome>& v) {
  for (const auto& oc : v) {
    if (!oc.ran) continue;  // an error is not a silent wrong result
    const bool good = oc.deg <= 1.0 && oc.m <= 0.10;
    EXPECT_EQ(oc.ok, good) << oc.what << ": " << oc.deg << " deg, " << oc.m << " m";
  }
}

TEST(Verdict, OfficeFromGoodAndWrongStarts) {
  const auto st = SimulateScene("office");
  ASSERT_GE(st.size(), 2u);
  const auto v = RunStarts("office", st[0], st[1]);
  ExpectSeparated(v);
  // From the exact and the good start the default schedule ends near the truth.
  for (size_t k : {0u, 1u}) {
    ASSERT_TRUE(v[k].ran) << v[k].what;
    EXPECT_LT(v[k].deg, 0.1) << v[k].what;
    EXPECT_LT(v[k].m, 0.005) << v[k].what;
    EXPECT_TRUE(v[k].ok) << v[k].what;
  }
  // The flipped start ends upside down, and says so.
  ASSERT_TRUE(v[4].ran);
  EXPECT_GT(v[4].deg, 90);
  EXPECT_FALSE(v[4].ok);
}

TEST(Verdict, CorridorWithOccluders) {
  const auto st = SimulateScene("corridor");
  ASSERT_GE(st.size(), 2u);
  ExpectSeparated(RunStarts("corridor", st[0], st[1]));
}

TEST(Verdict, OutdoorSite) {
  const auto st = SimulateScene("utm-site");
  ASSERT_GE(st.size(), 2u);
  const auto v = RunStarts("utm-site", st[0], st[1]);
  ExpectSeparated(v);
  ASSERT_TRUE(v[1].ran);
  EXPECT_TRUE(v[1].ok) << "the good start must end ok";
}

TEST(Defaults, RandomSubsetDoesNotAliasWithRows) {
  // 100 rows of 100 points: a stride of 100 would take every sample from one column.
  const auto idx = RandomSubset(10000, 100, 5);
  ASSERT_EQ(idx.size(), 100u);
  std::set<size_t> cols, all(idx.begin(), idx.end());
  for (size_t i : idx) cols.insert(i % 100);
  EXPECT_EQ(all.size(), 100u);  // no repeats
  EXPECT_GT(cols.size(), 50u);
  EXPECT_EQ(RandomSubset(10000, 100, 5), idx);  // seeded: the same again
  EXPECT_EQ(RandomSubset(50, 100, 5).size(), 50u);
}

TEST(Defaults, SpacingAndVoxelIgnoreFarReturns) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 2);
  std::vector<Vec3d> p;
  for (int i = 0; i < 40000; ++i) p.push_back({u(rng), u(rng), 0.001 * u(rng)});
  const ScanModel clean(p);
  const double v_clean = DefaultVoxel(p, p, clean.spacing());
  for (int i = 0; i < 5; ++i) p.push_back({30.0 + i, 0, 0});  // five far range returns
  const ScanModel dirty(p);
  EXPECT_NEAR(dirty.spacing(), clean.spacing(), 0.05 * clean.spacing());
  // 40000 points on 4 m^2: about 5 mm apart (median nearest neighbour about half of that).
  EXPECT_GT(clean.spacing(), 0.002);
  EXPECT_LT(clean.spacing(), 0.008);
  EXPECT_DOUBLE_EQ(DefaultVoxel(p, p, dirty.spacing()) > 0, true);
  EXPECT_NEAR(DefaultVoxel(p, p, dirty.spacing()), v_clean, 0.3 * v_clean);
}

// A room's floor and ceiling give the vertical of a levelled scan: tilted by 4 degrees, the
// dominant normal near +z is the tilted vertical; a scan of walls only has none, and says so.
TEST(Defaults, DominantUpFromFloorAndCeiling) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> noise(0, 0.003);
  const Eigen::Matrix3d tilt =
      Eigen::AngleAxisd(4 * M_PI / 180, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  std::vector<Vec3d> room, walls;
  auto add = [&](std::vector<Vec3d>& p, const Eigen::Vector3d& o, const Eigen::Vector3d& a,
                 const Eigen::Vector3d& b, int n) {
    const Eigen::Vector3d nrm = a.cross(b).normalized();
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d x = tilt * (o + u(rng) * a + u(rng) * b + noise(rng) * nrm);
      p.push_back({x.x(), x.y(), x.z()});
    }
  };
  const Eigen::Vector3d X(5, 0, 0), Y(0, 4, 0), Z(0, 0, 2.5), O(0, 0, 0);
  for (auto* p : {&room, &walls}) {
    add(*p, O, X, Z, 6000);
    add(*p, Y, X, Z, 6000);
    add(*p, O, Y, Z, 5000);
    add(*p, X, Y, Z, 5000);
  }
  add(room, O, X, Y, 8000);
  add(room, Z, X, Y, 8000);
  auto up = DominantUp(ScanModel(room), Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(up.ok()) << up.error().message;
  const double err =
      std::acos(std::clamp(up->dot(tilt * Eigen::Vector3d::UnitZ()), -1.0, 1.0)) * 180 / M_PI;
  EXPECT_LT(err, 0.2) << "found " << up->transpose();
  // Upside-down hint: the same axis, on the hint's side.
  auto down = DominantUp(ScanModel(room), -Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(down.ok());
  EXPECT_NEAR(down->dot(*up), -1.0, 1e-9);
  // Walls only: nothing horizontal to go by.
  auto none = DominantUp(ScanModel(walls), Eigen::Vector3d::UnitZ());
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.error().message.find("--up"), std::string::npos) << none.error().message;
  EXPECT_FALSE(DominantUp(ScanModel(room), Eigen::Vector3d::Zero()).ok());
}

}  // namespace
}  // namespace pw::reg
