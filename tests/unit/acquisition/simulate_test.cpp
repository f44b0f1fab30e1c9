// Simulated acquisition: exact without effects, each effect's statistics match its parameters,
// photos are exact projections, determinism, the output files.
#include "acquisition/simulate.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "acquisition/bias.h"
#include "acquisition_test_util.h"
#include "image/image.h"

namespace pw::prep {
namespace {

using core::Vec3d;

std::string V(Vec3d p) {
  char b[128];
  std::snprintf(b, sizeof b, "[%.6f, %.6f, %.6f]", p.x, p.y, p.z);
  return b;
}

// A room seen from inside with one object of every kind, shifted by `off`.
std::string AllShapesScene(Vec3d off, const std::string& extra = "") {
  return "[scene]\nseed = 3\n"
         "[[object]]\nname = \"room\"\ntype = \"box\"\nmin = " +
         V(off + Vec3d{-4, -4, -1}) + "\nmax = " + V(off + Vec3d{5, 4, 3}) +
         "\ncolor = [200, 200, 200]\n"
         "[[object]]\nname = \"ball\"\ntype = \"sphere\"\ncenter = " +
         V(off + Vec3d{2, 1, 0.5}) +
         "\nradius = 0.6\ncolor = [250, 20, 20]\n"
         "[[object]]\nname = \"drum\"\ntype = \"cylinder\"\nbase = " +
         V(off + Vec3d{-2, 2, -1}) +
         "\naxis = [0.1, 0.0, 1.0]\nradius = 0.4\nheight = 1.5\ncolor = [20, 250, 20]\n"
         "[[object]]\nname = \"crate\"\ntype = \"box\"\nmin = " +
         V(off + Vec3d{1, -3, -1}) + "\nmax = " + V(off + Vec3d{2, -2, 0}) +
         "\nyaw_deg = 30\nintensity = 33\n"
         "[[object]]\nname = \"panel\"\ntype = \"plane\"\norigin = " +
         V(off + Vec3d{-3, -2, 0}) +
         "\nu = [0.0, 1.5, 0.0]\nv = [0.0, 0.0, 1.2]\npattern = \"checker\"\ncells = [3, 3]\n"
         "[[object]]\nname = \"chair\"\ntype = \"mesh\"\nfile = \"meshes/chair.obj\"\ntranslate "
         "= " +
         V(off + Vec3d{0, 2, -1}) +
         "\nyaw_deg = 45\nscale = 1.5\n"
         "[[station]]\nname = \"s\"\nposition = " +
         V(off + Vec3d{0.1, 0.2, 0.3}) +
         "\nyaw_deg = 17\npitch_deg = 3\nh_step_deg = 1.5\nv_step_deg = 1.5\nvfov_deg = 160\n"
         "min_range = 0.1\nmax_range = 50\n" +
         extra;
}

void ExpectExact(Vec3d off) {
  sim::Scene scene = test::SceneFromText(AllShapesScene(off));
  ASSERT_FALSE(scene.objects.empty());
  sim::SimulationResult r = test::Run(scene);
  const auto& st = r.stations[0];
  ASSERT_EQ(st.scan.point_count(), st.hits);
  EXPECT_EQ(st.hits, st.rays);  // a closed room: every ray hits something
  std::map<int, int> per_object;
  double worst = 0;
  for (size_t j = 0; j < st.scan.strips.size(); ++j) {
    ASSERT_EQ(st.scan.strips[j].samples.size(), st.truth[j].size());
    for (size_t k = 0; k < st.truth[j].size(); ++k) {
      const auto& s = st.scan.strips[j].samples[k];
      const auto& t = st.truth[j][k];
      ASSERT_EQ(s.r, t.r);
      ASSERT_EQ(s.theta, t.theta);
      ASSERT_EQ(s.phi, t.phi);
      ASSERT_EQ(sim::Luminance({0, 0, 0}), 0);
      ASSERT_EQ(s.intensity, t.intensity / 255.0f);
      Vec3d p = io::PoseApply(st.scan.pose, io::RtpiToLocal(s));
      double d = scene.objects[t.object].shape->Distance(p) / s.r;
      worst = std::max(worst, d);
      ++per_object[t.object];
    }
  }
  EXPECT_LE(worst, 1e-9) << "worst relative distance to the surface";
  std::printf("[ exact ] offset %.0f: %llu points, worst distance / range %.2e\n", off.x,
              static_cast<unsigned long long>(st.hits), worst);
  EXPECT_EQ(per_object.size(), scene.objects.size()) << "every object seen";
  // Intensities from the materials: the crate's fixed 33, the ball's colour luminance.
  for (size_t j = 0; j < st.truth.size(); ++j)
    for (const auto& t : st.truth[j]) {
      if (scene.objects[t.object].name == "crate") {
        ASSERT_EQ(t.intensity, 33);
      }
      if (scene.objects[t.object].name == "ball") {
        ASSERT_EQ(t.intensity, sim::Luminance({250, 20, 20}));
        ASSERT_EQ(t.color, (sim::Rgb8{250, 20, 20}));
      }
    }
}

TEST(Simulate, NoEffectsIsExact) { ExpectExact({0, 0, 0}); }
TEST(Simulate, NoEffectsIsExactAtUtm) { ExpectExact({500000, 5000000, 120}); }

TEST(Simulate, DeterministicAcrossThreadsAndSeeds) {
  std::string fx =
      "[[effect]]\ntype = \"range_noise\"\nsigma = 0.01\n"
      "[[effect]]\ntype = \"dropout\"\nrate = 0.1\n"
      "[[effect]]\ntype = \"mixed_pixels\"\n";
  sim::Scene a = test::SceneFromText(AllShapesScene({}, fx));
  auto r1 = test::Run(a, 1), r3 = test::Run(a, 3);
  ASSERT_EQ(r1.stations[0].scan.point_count(), r3.stations[0].scan.point_count());
  for (size_t j = 0; j < r1.stations[0].scan.strips.size(); ++j)
    for (size_t k = 0; k < r1.stations[0].scan.strips[j].samples.size(); ++k)
      ASSERT_EQ(r1.stations[0].scan.strips[j].samples[k].r,
                r3.stations[0].scan.strips[j].samples[k].r);
  sim::Scene b = test::SceneFromText(AllShapesScene({}, fx));
  b.seed = 4;
  auto rb = test::Run(b);
  EXPECT_NE(
      rb.stations[0].scan.point_count() == r1.stations[0].scan.point_count() &&
          rb.stations[0].scan.strips[5].samples[5].r == r1.stations[0].scan.strips[5].samples[5].r,
      true);
}

// A flat wall 3 m in front of the scanner, filling its field of view; `mat` gives its material.
std::string WallScene(const std::string& effects, const std::string& mat = "intensity = 128\n",
                      double step = 0.2) {
  char st[512];
  std::snprintf(st, sizeof st,
                "[[station]]\nname = \"s\"\nposition = [0, 0, 0]\nhfov_deg = 60\nvfov_deg = 50\n"
                "h_step_deg = %g\nv_step_deg = %g\nmin_range = 0.1\nmax_range = 30\n",
                step, step);
  return "[scene]\nseed = 11\n[[object]]\nname = \"wall\"\ntype = \"plane\"\n"
         "origin = [3.0, -4.0, -3.0]\nu = [0.0, 8.0, 0.0]\nv = [0.0, 0.0, 6.0]\n" +
         mat + st + effects;
}

struct Residuals {
  double mean = 0, sd = 0;
  uint64_t n = 0;
};

Residuals RangeResiduals(const sim::StationResult& st) {
  Residuals r;
  double s = 0, s2 = 0;
  for (size_t j = 0; j < st.truth.size(); ++j)
    for (size_t k = 0; k < st.truth[j].size(); ++k) {
      double e = st.scan.strips[j].samples[k].r - st.truth[j][k].r;
      s += e;
      s2 += e * e;
      ++r.n;
    }
  r.mean = s / r.n;
  r.sd = std::sqrt(s2 / r.n - r.mean * r.mean);
  return r;
}

TEST(SimulateEffects, RangeNoiseSigma) {
  auto r = test::Run(
      test::SceneFromText(WallScene("[[effect]]\ntype = \"range_noise\"\nsigma = 0.01\n")));
  Residuals e = RangeResiduals(r.stations[0]);
  ASSERT_GT(e.n, 60000u);
  // Standard error of the sd: sigma / sqrt(2n) (~0.3 %); of the mean: sigma / sqrt(n).
  EXPECT_NEAR(e.sd, 0.01, 4 * 0.01 / std::sqrt(2.0 * e.n));
  EXPECT_NEAR(e.mean, 0.0, 4 * 0.01 / std::sqrt(double(e.n)));
}

TEST(SimulateEffects, RangeNoiseDefaultsToStationAccuracyAndGrowsWithRange) {
  std::string sc = WallScene("[[effect]]\ntype = \"range_noise\"\nsigma_per_m = 0.002\n");
  sim::Scene s = test::SceneFromText(sc);
  s.stations[0].accuracy = 0.004;
  auto r = test::Run(s);
  const auto& st = r.stations[0];
  // Normalised residuals e / (0.004 + 0.002 r) have unit sd.
  double s2 = 0;
  uint64_t n = 0;
  for (size_t j = 0; j < st.truth.size(); ++j)
    for (size_t k = 0; k < st.truth[j].size(); ++k) {
      double tr = st.truth[j][k].r;
      double e = (st.scan.strips[j].samples[k].r - tr) / (0.004 + 0.002 * tr);
      s2 += e * e;
      ++n;
    }
  EXPECT_NEAR(std::sqrt(s2 / n), 1.0, 4 / std::sqrt(2.0 * n));
}

TEST(SimulateEffects, IntensityBiasTableIsExact) {
  auto r = test::Run(
      test::SceneFromText(WallScene("[[effect]]\ntype = \"intensity_bias\"\nkind = "
                                    "\"table\"\npoints = [[0, 0.03], [100, 0.0], [255, -0.01]]\n",
                                    "pattern = \"checker\"\ncells = [16, 12]\ncolor = [10, 10, "
                                    "10]\ncolor2 = [240, 240, 240]\n")));
  const auto& st = r.stations[0];
  std::map<int, int> seen;
  for (size_t j = 0; j < st.truth.size(); ++j)
    for (size_t k = 0; k < st.truth[j].size(); ++k) {
      const auto& t = st.truth[j][k];
      double expect = t.intensity <= 100 ? 0.03 * (1 - t.intensity / 100.0)
                                         : -0.01 * (t.intensity - 100) / 155.0;
      ASSERT_NEAR(st.scan.strips[j].samples[k].r - t.r, expect, 1e-12);
      ASSERT_TRUE(t.flags & sim::kFlagBiased);
      ++seen[t.intensity];
    }
  EXPECT_EQ(seen.size(), 2u);  // both checker intensities
}

TEST(SimulateEffects, IntensityNoiseSigma) {
  auto r = test::Run(
      test::SceneFromText(WallScene("[[effect]]\ntype = \"intensity_noise\"\nsigma = 6\n")));
  const auto& st = r.stations[0];
  double s = 0, s2 = 0;
  uint64_t n = 0;
  for (size_t j = 0; j < st.truth.size(); ++j)
    for (size_t k = 0; k < st.truth[j].size(); ++k) {
      double e =
          IntensityBin(st.scan.strips[j].samples[k].intensity) - double(st.truth[j][k].intensity);
      ASSERT_EQ(st.scan.strips[j].samples[k].r, st.truth[j][k].r);  // range untouched
      s += e;
      s2 += e * e;
      ++n;
    }
  double mean = s / n, sd = std::sqrt(s2 / n - mean * mean);
  double expect = std::sqrt(36.0 + 1.0 / 12);  // plus rounding to 8 bits
  EXPECT_NEAR(sd, expect, 4 * expect / std::sqrt(2.0 * n));
  EXPECT_NEAR(mean, 0.0, 4 * expect / std::sqrt(double(n)));
}

TEST(SimulateEffects, DropoutRate) {
  auto r =
      test::Run(test::SceneFromText(WallScene("[[effect]]\ntype = \"dropout\"\nrate = 0.2\n")));
  const auto& st = r.stations[0];
  double kept = double(st.scan.point_count()) / double(st.hits);
  double se = std::sqrt(0.2 * 0.8 / st.hits);
  EXPECT_NEAR(kept, 0.8, 4 * se);
  EXPECT_EQ(st.dropped + st.scan.point_count(), st.hits);
  // below_intensity drops every dark return.
  auto d = test::Run(test::SceneFromText(
      WallScene("[[effect]]\ntype = \"dropout\"\nrate = 0.0\nbelow_intensity = 50\n",
                "pattern = \"checker\"\ncells = [16, 12]\ncolor = [10, 10, 10]\ncolor2 = [240, "
                "240, 240]\n")));
  uint64_t dark = 0;
  for (const auto& s : d.stations[0].truth)
    for (const auto& t : s) dark += t.intensity < 50;
  EXPECT_EQ(dark, 0u);
  EXPECT_GT(d.stations[0].dropped, d.stations[0].hits / 3);
}

TEST(SimulateEffects, RangeLimitsDependOnIntensity) {
  // A long floor, dark and bright halves: dark returns end at 4 m, bright ones at 10 m.
  std::string sc =
      "[[object]]\nname = \"dark\"\ntype = \"plane\"\norigin = [0, -10, -1]\nu = [30, 0, 0]\nv = "
      "[0, 10, 0]\nintensity = 0\n"
      "[[object]]\nname = \"bright\"\ntype = \"plane\"\norigin = [0, 0, -1]\nu = [30, 0, 0]\nv = "
      "[0, 10, 0]\nintensity = 255\n"
      "[[station]]\nposition = [0, 0, 0]\nhfov_deg = 120\nvfov_deg = 80\nphi_center_deg = -45\n"
      "h_step_deg = 0.5\nv_step_deg = 0.25\nmin_range = 0.1\nmax_range = 10\n"
      "[[effect]]\ntype = \"range_limits\"\ndark_max_range = 4\n";
  auto r = test::Run(test::SceneFromText(sc));
  double max_dark = 0, max_bright = 0;
  for (const auto& s : r.stations[0].truth)
    for (const auto& t : s)
      (t.intensity == 0 ? max_dark : max_bright) =
          std::max(t.intensity == 0 ? max_dark : max_bright, t.r);
  EXPECT_LE(max_dark, 4.0);
  EXPECT_GT(max_dark, 3.8);
  EXPECT_LE(max_bright, 10.0);
  EXPECT_GT(max_bright, 9.5);
  EXPECT_GT(r.stations[0].beyond_reach, 0u);
}

TEST(SimulateEffects, MixedPixelsOnlyAtDepthEdges) {
  // A box 1 m in front of the wall: its silhouette is a depth edge of about 1 m.
  std::string box =
      "[[object]]\nname = \"box\"\ntype = \"box\"\nmin = [2.0, -0.5, -0.5]\nmax = [2.2, 0.5, 0.5]\n"
      "intensity = 100\n";
  auto sc = test::SceneFromText(WallScene(
      box +
      "[[effect]]\ntype = \"mixed_pixels\"\nprobability = 0.6\nmin_gap = 0.3\nmax_weight = 0.5\n"));
  auto r = test::Run(sc);
  const auto& st = r.stations[0];
  const auto& sta = sc.stations[0];
  const int nv = sta.samples_per_strip();
  const double step = sta.v_step_deg * 3.14159265358979323846 / 180;
  // The true range grid from the truth (no dropouts: every ray hit, so (j, k) is complete).
  ASSERT_EQ(st.scan.point_count(), st.rays);
  std::vector<double> grid(st.rays);
  for (size_t j = 0; j < st.truth.size(); ++j)
    for (const auto& t : st.truth[j]) {
      int k = int(std::lround((t.phi - sta.Phi(0)) / step));
      grid[j * nv + size_t(k)] = t.r;
    }
  auto at = [&](int j, int k) { return grid[size_t(j) * nv + size_t(k)]; };
  uint64_t edges = 0, mixed = 0;
  for (int j = 0; j < int(st.truth.size()); ++j)
    for (int k = 0; k < nv; ++k) {
      double r0 = at(j, k), jump = 0;
      std::vector<double> nb;
      for (auto [dj, dk] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}}) {
        int jj = j + dj, kk = k + dk;
        if (jj < 0 || kk < 0 || jj >= int(st.truth.size()) || kk >= nv) continue;
        jump = std::max(jump, std::abs(at(jj, kk) - r0));
        nb.push_back(at(jj, kk));
      }
      bool edge = jump > 0.3;
      edges += edge;
      const auto& s = st.scan.strips[size_t(j)].samples[size_t(k)];
      const auto& t = st.truth[size_t(j)][size_t(k)];
      if (s.r != t.r) {
        ++mixed;
        ASSERT_TRUE(edge) << "mixed pixel away from a depth edge at strip " << j << " sample " << k;
        ASSERT_TRUE(t.flags & sim::kFlagMixed);
        bool between = false;
        for (double rn : nb)
          between |=
              (s.r - r0) * (rn - r0) > 0 && std::abs(s.r - r0) <= 0.5 * std::abs(rn - r0) + 1e-12;
        ASSERT_TRUE(between) << "mixed range " << s.r << " not between " << r0
                             << " and a neighbour";
      }
    }
  ASSERT_GT(edges, 300u);
  double rate = double(mixed) / double(edges);
  EXPECT_NEAR(rate, 0.6, 4 * std::sqrt(0.6 * 0.4 / edges));
  EXPECT_EQ(mixed, st.mixed);
}

// ---- Photos ----

std::string CheckerWallWithCamera(const std::string& effects) {
  return "[scene]\nbackground = [1, 2, 3]\n"
         "[[object]]\nname = \"wall\"\ntype = \"plane\"\norigin = [-6.0, 5.0, -2.5]\nu = [12.0, "
         "0.0, 0.0]\n"
         "v = [0.0, 0.0, 9.0]\npattern = \"checker\"\ncells = [24, 18]\ncolor = [200, 40, 40]\n"
         "color2 = [30, 180, 60]\n"
         "[[object]]\nname = \"poster\"\ntype = \"plane\"\norigin = [-1.0, 4.9, 0.5]\nu = [1.6, "
         "0.0, 0.0]\n"
         "v = [0.0, 0.0, 1.2]\ntexture = \"textures/poster.png\"\n"
         "[[station]]\nposition = [0, 0, 1.5]\nhfov_deg = 10\nvfov_deg = 10\n"
         "[[camera]]\nname = \"cam\"\nposition = [0.0, 0.0, 1.5]\nlook_at = [0.3, 5.0, 1.4]\n"
         "width = 400\nheight = 300\nhfov_deg = 80\nk1 = -0.2\nk2 = 0.03\n" +
         effects;
}

// Checks the colour at the projections of checker-cell centres and poster-texel centres.
int CheckProjections(const sim::Scene& scene, const sim::PhotoResult& p, bool distort) {
  int checked = 0;
  auto check = [&](Vec3d x, sim::Rgb8 want) {
    double u, v;
    ASSERT_TRUE(sim::ProjectToPixel(p.camera, x, distort, u, v));
    int px = int(std::lround(u)), py = int(std::lround(v));
    if (px < 0 || py < 0 || px >= p.image.width || py >= p.image.height) return;
    const uint8_t* c = p.image.at(px, py);
    ASSERT_EQ(int(c[0]), int(want.r)) << "pixel " << px << "," << py;
    ASSERT_EQ(int(c[1]), int(want.g));
    ASSERT_EQ(int(c[2]), int(want.b));
    ++checked;
  };
  for (int a = 0; a < 24; ++a)
    for (int b = 0; b < 18; ++b) {
      Vec3d x{-6.0 + 0.5 * a + 0.25, 5.0, -2.5 + 0.5 * b + 0.25};
      if (x.x > -1.2 && x.x < 0.8 && x.z > 0.3 && x.z < 1.9) continue;  // behind the poster
      check(x, ((a + b) & 1) ? sim::Rgb8{30, 180, 60} : sim::Rgb8{200, 40, 40});
    }
  auto tex = image::ReadImage(std::string(PW_SOURCE_DIR) + "/config/scenes/textures/poster.png");
  EXPECT_TRUE(tex.ok());
  for (int ty = 2; ty < 48; ty += 5)
    for (int tx = 2; tx < 64; tx += 5) {
      // texel (tx, ty), rows top-down: s = (tx + 0.5) / 64, t = 1 - (ty + 0.5) / 48.
      Vec3d x{-1.0 + 1.6 * (tx + 0.5) / 64, 4.9, 0.5 + 1.2 * (1 - (ty + 0.5) / 48)};
      const uint8_t* c = tex->at(tx, ty);
      check(x, {c[0], c[1], c[2]});
    }
  return checked;
}

TEST(SimulatePhotos, NoEffectsExactProjection) {
  sim::Scene s = test::SceneFromText(CheckerWallWithCamera(""));
  auto p = sim::RenderPhoto(s, s.cameras[0], 2);
  EXPECT_FALSE(p.distorted);
  EXPECT_EQ(p.camera.k1, 0.0);  // distortion not listed: the photo is a pinhole projection
  EXPECT_GT(CheckProjections(s, p, false), 150);
  // Every pixel ray's hit projects back onto its pixel centre.
  for (int y = 0; y < p.image.height; y += 17)
    for (int x = 0; x < p.image.width; x += 13) {
      double xn = (x - p.camera.cx) / p.camera.fx, yn = (y - p.camera.cy) / p.camera.fy;
      sim::Ray ray{p.camera.position, sim::CameraToWorldDir(p.camera, xn, yn)};
      sim::Hit h;
      ASSERT_TRUE(sim::CastRay(s.objects, ray, 0, 1e9, h));
      double u, v;
      ASSERT_TRUE(sim::ProjectToPixel(p.camera, ray.origin + ray.dir * h.t, false, u, v));
      ASSERT_NEAR(u, x, 1e-6);
      ASSERT_NEAR(v, y, 1e-6);
    }
}

TEST(SimulatePhotos, LensDistortionMovesPixelsExactly) {
  sim::Scene s =
      test::SceneFromText(CheckerWallWithCamera("[[effect]]\ntype = \"lens_distortion\"\n"));
  auto p = sim::RenderPhoto(s, s.cameras[0], 2);
  ASSERT_TRUE(p.distorted);
  EXPECT_EQ(p.camera.k1, -0.2);
  EXPECT_GT(CheckProjections(s, p, true), 150);
  // The distortion is large enough that the undistorted projection would be wrong.
  double u0, v0, u1, v1;
  Vec3d corner{-3.25, 5.0, 3.25};
  ASSERT_TRUE(sim::ProjectToPixel(p.camera, corner, false, u0, v0));
  ASSERT_TRUE(sim::ProjectToPixel(p.camera, corner, true, u1, v1));
  EXPECT_GT(std::hypot(u1 - u0, v1 - v0), 20.0);
  // Undistort inverts the distortion.
  double xu, yu;
  ASSERT_TRUE(sim::Undistort(-0.2, 0.03, 0, 0.5 * (1 - 0.2 * 0.41 + 0.03 * 0.41 * 0.41),
                             0.4 * (1 - 0.2 * 0.41 + 0.03 * 0.41 * 0.41), xu, yu));
  EXPECT_NEAR(xu, 0.5, 1e-12);
  EXPECT_NEAR(yu, 0.4, 1e-12);
}

TEST(SimulatePhotos, Vignetting) {
  std::string sc =
      "[[object]]\nname = \"white\"\ntype = \"plane\"\norigin = [-50, 5, -50]\nu = [100, 0, 0]\n"
      "v = [0, 0, 100]\ncolor = [250, 250, 250]\n"
      "[[station]]\nposition = [0, 0, 0]\n"
      "[[camera]]\nname = \"c\"\nposition = [0, 0, 0]\nlook_at = [0, 5, 0]\nwidth = 101\n"
      "height = 81\nhfov_deg = 60\n"
      "[[effect]]\ntype = \"vignetting\"\nstrength = 0.4\n";
  sim::Scene s = test::SceneFromText(sc);
  auto p = sim::RenderPhoto(s, s.cameras[0], 1);
  EXPECT_EQ(p.image.at(50, 40)[0], 250);
  EXPECT_EQ(p.image.at(0, 0)[0], uint8_t(std::lround(250 * 0.6)));
  EXPECT_EQ(p.image.at(100, 80)[1], uint8_t(std::lround(250 * 0.6)));
  double rho2 = 50.0 * 50 + 40.0 * 40;
  EXPECT_EQ(p.image.at(100, 40)[2], uint8_t(std::lround(250 * (1 - 0.4 * 2500 / rho2))));
}

// ---- Files ----

TEST(SimulateFiles, WriteReadBack) {
  sim::Scene s = test::SceneFromText(
      CheckerWallWithCamera("[[effect]]\ntype = \"range_noise\"\nsigma = 0.002\n"));
  auto r = test::Run(s);
  auto dir = std::filesystem::temp_directory_path() / "pw_sim_files";
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(sim::WriteSimulation(s, r, dir.string()).ok());
  const auto& st = r.stations[0];
  auto scan = io::ReadRtpi((dir / (st.scan.name + ".rtpi")).string());
  ASSERT_TRUE(scan.ok()) << scan.error().message;
  ASSERT_EQ(scan->point_count(), st.scan.point_count());
  auto truth = sim::ReadTruth((dir / (st.scan.name + ".truth")).string());
  ASSERT_TRUE(truth.ok()) << truth.error().message;
  ASSERT_EQ(truth->size(), st.truth.size());
  for (size_t j = 0; j < st.truth.size(); ++j) {
    ASSERT_EQ((*truth)[j].size(), st.truth[j].size());
    ASSERT_EQ(scan->strips[j].samples.size(), st.truth[j].size());
    for (size_t k = 0; k < st.truth[j].size(); ++k) {
      ASSERT_EQ((*truth)[j][k].r, st.truth[j][k].r);
      ASSERT_EQ((*truth)[j][k].phi, st.truth[j][k].phi);
      ASSERT_EQ((*truth)[j][k].object, st.truth[j][k].object);
      ASSERT_EQ((*truth)[j][k].color, st.truth[j][k].color);
      ASSERT_EQ(scan->strips[j].samples[k].r, st.scan.strips[j].samples[k].r);
      ASSERT_EQ(scan->strips[j].samples[k].phi, (*truth)[j][k].phi);
    }
  }
  auto img = image::ReadImage((dir / "cam.png").string());
  ASSERT_TRUE(img.ok());
  EXPECT_EQ(img->rgba, r.photos[0].image.rgba);
  std::ifstream jf(dir / "ground-truth.json");
  auto j = nlohmann::json::parse(jf);
  EXPECT_EQ(j["format"], "pointwall-ground-truth");
  EXPECT_EQ(j["version"], 1);
  EXPECT_EQ(j["stations"][0]["points"], st.scan.point_count());
  EXPECT_EQ(j["cameras"][0]["width"], 400);
  // world_to_camera maps a world point to camera coordinates that project onto the same pixel.
  Vec3d x{0.3, 5.0, 1.4};
  Vec3d pc;
  for (int row = 0; row < 3; ++row)
    pc[row] = double(j["cameras"][0]["world_to_camera"]["R"][row][0]) * x.x +
              double(j["cameras"][0]["world_to_camera"]["R"][row][1]) * x.y +
              double(j["cameras"][0]["world_to_camera"]["R"][row][2]) * x.z +
              double(j["cameras"][0]["world_to_camera"]["t"][row]);
  double u, v;
  ASSERT_TRUE(sim::ProjectToPixel(r.photos[0].camera, x, false, u, v));
  EXPECT_NEAR(double(j["cameras"][0]["fx"]) * pc.x / pc.z + double(j["cameras"][0]["cx"]), u, 1e-9);
  EXPECT_NEAR(double(j["cameras"][0]["fy"]) * pc.y / pc.z + double(j["cameras"][0]["cy"]), v, 1e-9);
  std::filesystem::remove_all(dir);
}

TEST(SimulateFiles, BadTruthFiles) {
  auto dir = std::filesystem::temp_directory_path();
  std::string p = (dir / "pw_bad.truth").string();
  sim::StationResult s;
  s.truth.resize(2);
  s.truth[1].push_back({1.5, 0.1, 0.2, 3, 0, 77, {10, 20, 30}});
  ASSERT_TRUE(sim::WriteTruth(p, s).ok());
  std::string good;
  {
    std::ifstream f(p, std::ios::binary);
    good.assign(std::istreambuf_iterator<char>(f), {});
  }
  auto rewrite = [&](const std::string& b) { std::ofstream(p, std::ios::binary) << b; };
  auto ok = sim::ReadTruth(p);
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ((*ok)[1][0].intensity, 77);
  EXPECT_EQ((*ok)[1][0].color, (sim::Rgb8{10, 20, 30}));
  rewrite(good.substr(0, good.size() - 1));
  EXPECT_FALSE(sim::ReadTruth(p).ok());
  std::string bad = good;
  bad[0] = 'X';
  rewrite(bad);
  auto e = sim::ReadTruth(p);
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.error().message.find("magic"), std::string::npos);
  bad = good;
  bad[8] = 9;
  rewrite(bad);
  EXPECT_FALSE(sim::ReadTruth(p).ok());
  rewrite(good.substr(0, 10));
  EXPECT_FALSE(sim::ReadTruth(p).ok());
  std::filesystem::remove(p);
}

// The shipped calibration scene, end to end: its table recovers the scene's bias.
TEST(SimulateScenes, CalibrationBoardRecoversItsBias) {
  auto s = sim::LoadScene(std::string(PW_SOURCE_DIR) + "/config/scenes/calibration-board.toml");
  ASSERT_TRUE(s.ok()) << s.error().message;
  auto r = test::Run(*s);
  auto t = CalibrateBias(r.stations[0].scan, {});
  ASSERT_TRUE(t.ok()) << t.error().message;
  const sim::Effect* b = s->Find(sim::EffectType::kIntensityBias);
  ASSERT_NE(b, nullptr);
  int checked = 0;
  for (int i = 0; i < 256; ++i) {
    if (t->count[i] < 300) continue;
    ++checked;
    EXPECT_NEAR(t->bias[i], b->Bias(i), 0.0015) << i;
  }
  EXPECT_GT(checked, 150);
}

}  // namespace
}  // namespace pw::prep

namespace pw::prep {
namespace {

// The shipped scenes fit together: the table calibrated on the board scene removes the office
// scene's bias, leaving its 12.7 mm noise.
TEST(SimulateScenes, BoardTableCorrectsTheOffice) {
  auto board = sim::LoadScene(std::string(PW_SOURCE_DIR) + "/config/scenes/calibration-board.toml");
  auto office = sim::LoadScene(std::string(PW_SOURCE_DIR) + "/config/scenes/office.toml");
  ASSERT_TRUE(board.ok() && office.ok());
  sim::SimulateOptions o;
  o.threads = 2;
  o.photos = false;
  auto rb = sim::Simulate(*board, o);
  auto ro = sim::Simulate(*office, o);
  ASSERT_TRUE(rb.ok() && ro.ok());
  auto t = CalibrateBias(rb->stations[0].scan, {});
  ASSERT_TRUE(t.ok()) << t.error().message;
  double before = 0, after = 0;
  uint64_t n = 0;
  for (const auto& st : ro->stations) {
    io::RtpiScan c = st.scan;
    ApplyBias(c, *t);
    for (size_t j = 0; j < st.truth.size(); ++j)
      for (size_t k = 0; k < st.truth[j].size(); ++k) {
        const auto& tr = st.truth[j][k];
        if (tr.flags & sim::kFlagMixed) continue;
        double e0 = st.scan.strips[j].samples[k].r - tr.r, e1 = c.strips[j].samples[k].r - tr.r;
        before += e0 * e0;
        after += e1 * e1;
        ++n;
      }
  }
  before = std::sqrt(before / n);
  after = std::sqrt(after / n);
  std::printf(
      "[ office ] %llu samples: RMS range error %.2f mm before, %.2f mm after bias-correct\n",
      static_cast<unsigned long long>(n), before * 1e3, after * 1e3);
  EXPECT_LT(after, before - 0.001);
  EXPECT_NEAR(after, 0.0127, 0.0127 * 0.03);
}

}  // namespace
}  // namespace pw::prep
