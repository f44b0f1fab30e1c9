// Bias table (docs/algorithms.md section 2 test cases 3, 4, 5) and its file format.
#include "acquisition/bias.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "acquisition/rng.h"
#include "acquisition_test_util.h"

namespace pw::prep {
namespace {

// Test 3: a board at about 50 degrees incidence, 3 m away, 1.6 x 1.2 m; the ramp (inner 80 %)
// has the true radial bias B(i) = 0.02 (1 - i / 125) m, the white surround (i = 250) none,
// 5 mm range noise. The surround is four frame rectangles around the ramp, so that the bias
// can be restricted to the ramp object.
const char* kBoardScene = R"(
[scene]
seed = 99
[[object]]
name = "ramp"
type = "calibration_board"
origin = [2.509727, -0.411384, -0.48]
u = [0.980536, 0.822768, 0.0]
v = [0.0, 0.0, 0.96]
margin = [0.0, 0.0]
ramp = [0, 255]
[[object]]
name = "frame-bottom"
type = "plane"
origin = [2.38716, -0.51423, -0.6]
u = [1.22567, 1.02846, 0.0]
v = [0.0, 0.0, 0.12]
intensity = 250
[[object]]
name = "frame-top"
type = "plane"
origin = [2.38716, -0.51423, 0.48]
u = [1.22567, 1.02846, 0.0]
v = [0.0, 0.0, 0.12]
intensity = 250
[[object]]
name = "frame-left"
type = "plane"
origin = [2.38716, -0.51423, -0.48]
u = [0.122567, 0.102846, 0.0]
v = [0.0, 0.0, 0.96]
intensity = 250
[[object]]
name = "frame-right"
type = "plane"
origin = [3.490263, 0.411384, -0.48]
u = [0.122567, 0.102846, 0.0]
v = [0.0, 0.0, 0.96]
intensity = 250
[[station]]
name = "board"
position = [0.0, 0.0, 0.0]
hfov_deg = 28.0
vfov_deg = 30.0
h_step_deg = 0.0474
v_step_deg = 0.0474
min_range = 0.3
max_range = 12.0
[[effect]]
type = "intensity_bias"
kind = "linear"
b0 = 0.02
slope = -0.00016
objects = ["ramp"]
[[effect]]
type = "range_noise"
sigma = 0.005
)";

double TrueBias(int i) { return 0.02 * (1 - i / 125.0); }

TEST(Bias, BoardRadialTableAndCorrection) {
  sim::Scene scene = test::SceneFromText(kBoardScene);
  ASSERT_EQ(scene.objects.size(), 5u);
  sim::SimulationResult sr = test::Run(scene);
  ASSERT_EQ(sr.stations.size(), 1u);
  const sim::StationResult& st = sr.stations[0];
  const uint64_t n = st.scan.point_count();
  EXPECT_GT(n, 180000u);
  EXPECT_LT(n, 230000u);
  // Incidence: the board normal is 50 degrees from the line of sight to its centre.
  auto t = CalibrateBias(st.scan, {});
  ASSERT_TRUE(t.ok()) << t.error().message;
  EXPECT_EQ(t->background_lo, 248);
  EXPECT_EQ(t->background_hi, 252);
  EXPECT_NEAR(std::acos(t->plane_normal.x) * 180 / 3.14159265358979, 50.0, 0.05);
  int checked = 0;
  for (int b = 0; b < 256; ++b) {
    EXPECT_TRUE(std::isfinite(t->bias[b])) << b;
    // Bin 250 mixes the unbiased surround (~70k samples) with the ramp's i = 250 samples
    // (true bias -0.02): the table holds the mixture there by construction, so it is not
    // compared with B(250).
    if (t->count[b] < 400 || b == 250) continue;
    ++checked;
    EXPECT_NEAR(t->bias[b], TrueBias(b), 0.001)
        << "bin " << b << " (" << t->count[b] << " samples)";
  }
  EXPECT_GT(checked, 100);
  // The paper's height residual would read B cos(incidence) = 0.64 B; the radial one reads B.
  EXPECT_NEAR(t->bias[0], 0.02, 0.001);

  // RMS range error on the ramp before and after r' = r - H(i).
  io::RtpiScan corrected = st.scan;
  ApplyBias(corrected, *t);
  double before = 0, after = 0;
  uint64_t m = 0;
  for (size_t j = 0; j < st.scan.strips.size(); ++j)
    for (size_t k = 0; k < st.scan.strips[j].samples.size(); ++k) {
      const auto& tr = st.truth[j][k];
      if (scene.objects[tr.object].name != "ramp") continue;
      double e0 = st.scan.strips[j].samples[k].r - tr.r;
      double e1 = corrected.strips[j].samples[k].r - tr.r;
      before += e0 * e0;
      after += e1 * e1;
      ++m;
    }
  before = std::sqrt(before / m);
  after = std::sqrt(after / m);
  std::printf(
      "[ board ] %llu points, %llu on the ramp: ramp RMS error %.2f mm before, %.2f mm after\n",
      static_cast<unsigned long long>(n), static_cast<unsigned long long>(m), before * 1e3,
      after * 1e3);
  EXPECT_NEAR(before, 0.0128, 0.0006);
  EXPECT_LT(after, 0.0053);
  EXPECT_GT(after, 0.0047);
}

// A noise-free background plane x = 2 (scanner frame) with intensity 250, on a grid of rays.
io::RtpiScan PlaneScan(int n_side = 30) {
  io::RtpiScan s;
  s.name = "plane";
  for (int j = 0; j < n_side; ++j) {
    io::RtpiStrip strip;
    double theta = -0.3 + 0.6 * j / (n_side - 1);
    for (int k = 0; k < n_side; ++k) {
      double phi = -0.3 + 0.6 * k / (n_side - 1);
      io::RtpiSample smp;
      smp.theta = theta;
      smp.phi = phi;
      smp.r = 2.0 / (std::cos(phi) * std::cos(theta));  // on x = 2
      smp.intensity = 250 / 255.0f;
      strip.samples.push_back(smp);
    }
    s.strips.push_back(strip);
  }
  return s;
}

double PlaneRange(double theta, double phi) { return 2.0 / (std::cos(phi) * std::cos(theta)); }

TEST(Bias, SignConventionPointBehindPlane) {
  io::RtpiScan s = PlaneScan();
  io::RtpiSample p;
  p.theta = 0.1;
  p.phi = 0.05;
  p.r = PlaneRange(p.theta, p.phi) + 0.01;  // 1 cm behind the plane, seen from the scanner
  p.intensity = 10 / 255.0f;
  s.strips[0].samples.push_back(p);
  BiasCalibrateOptions o;
  o.min_samples = 1;
  auto t = CalibrateBias(s, o);
  ASSERT_TRUE(t.ok()) << t.error().message;
  EXPECT_GT(t->plane_d, 0);
  EXPECT_NEAR(t->plane_normal.x, 1.0, 1e-9);  // oriented away from the scanner
  EXPECT_NEAR(t->bias[10], 0.01, 1e-9);
  EXPECT_EQ(t->source[10], BinSource::kMeasured);
  EXPECT_NEAR(t->bias[250], 0.0, 1e-9);
  io::RtpiScan c = s;
  ApplyBias(c, *t);
  const auto& q = c.strips[0].samples.back();
  EXPECT_NEAR(p.r - q.r, 0.01, 1e-9);  // corrected range 1 cm shorter
  EXPECT_NEAR(q.r, PlaneRange(p.theta, p.phi), 1e-9);
}

TEST(Bias, EmptyBinsInterpolatedNeverNaN) {
  io::RtpiScan s = PlaneScan();
  // Measured bins 20 (+1 cm), 60 (+3 cm), 100 (-1 cm), 40 samples each; bin 80 has only 5
  // samples of a wild value and must be interpolated, not measured.
  auto add = [&](int bin, double bias, int count) {
    io::RtpiStrip st;
    for (int k = 0; k < count; ++k) {
      io::RtpiSample p;
      p.theta = -0.2 + 0.01 * k;
      p.phi = 0.001 * bin;
      p.r = PlaneRange(p.theta, p.phi) + bias;
      p.intensity = bin / 255.0f;
      st.samples.push_back(p);
    }
    s.strips.push_back(st);
  };
  add(20, 0.01, 40);
  add(60, 0.03, 40);
  add(100, -0.01, 40);
  add(80, 0.09, 5);
  auto t = CalibrateBias(s, {});
  ASSERT_TRUE(t.ok()) << t.error().message;
  for (int b = 0; b < 256; ++b) ASSERT_TRUE(std::isfinite(t->bias[b])) << b;
  EXPECT_NEAR(t->bias[20], 0.01, 1e-9);
  EXPECT_NEAR(t->bias[40], 0.02, 1e-9);  // halfway between bins 20 and 60
  EXPECT_EQ(t->source[40], BinSource::kInterpolated);
  EXPECT_EQ(t->source[80], BinSource::kInterpolated);
  EXPECT_NEAR(t->bias[80], 0.01, 1e-9);  // between 0.03 @ 60 and -0.01 @ 100, the 5 samples ignored
  EXPECT_EQ(t->count[80], 5u);
  EXPECT_NEAR(t->bias[0], 0.01, 1e-9);  // below the first measured bin: copied
  EXPECT_EQ(t->source[0], BinSource::kExtrapolated);
  EXPECT_NEAR(t->bias[175], -0.005, 1e-9);  // between -0.01 @ 100 and 0 @ 250
  EXPECT_NEAR(t->bias[255], t->bias[250], 1e-12);
  EXPECT_EQ(t->source[255], BinSource::kExtrapolated);
}

TEST(Bias, CutRangeBinsAreNeverMeasured) {
  io::RtpiScan s = PlaneScan();
  io::RtpiStrip st;
  for (int k = 0; k < 40; ++k) {
    io::RtpiSample p;
    p.theta = -0.2 + 0.01 * k;
    p.phi = 0.0;
    p.r = PlaneRange(p.theta, p.phi) + 0.05;
    p.intensity = 5 / 255.0f;
    st.samples.push_back(p);
  }
  s.strips.push_back(st);
  BiasCalibrateOptions o;
  o.use_lo = 20;
  auto t = CalibrateBias(s, o);
  ASSERT_TRUE(t.ok());
  EXPECT_NE(t->source[5], BinSource::kMeasured);
  EXPECT_NEAR(t->bias[5], 0.0, 1e-9);  // from the background, not the 5 cm outliers
}

TEST(Bias, DegenerateBackgroundFails) {
  io::RtpiScan s;
  io::RtpiStrip st;
  for (int k = 0; k < 50; ++k) {  // one vertical strip at one azimuth, on a plane: a line
    io::RtpiSample p;
    p.theta = 0.1;
    p.phi = -0.2 + 0.008 * k;
    p.r = PlaneRange(p.theta, p.phi);
    p.intensity = 1.0f;
    st.samples.push_back(p);
  }
  s.strips.push_back(st);
  auto t = CalibrateBias(s, {});
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.error().message.find("degenerate"), std::string::npos) << t.error().message;
  EXPECT_FALSE(CalibrateBias(io::RtpiScan{}, {}).ok());
}

TEST(BiasTableFile, RoundTripExact) {
  BiasTable t;
  for (int b = 0; b < 256; ++b) {
    t.bias[b] = 0.02 * (1 - b / 125.0) + 1e-17 * b;
    t.count[b] = uint64_t(b * 7);
    t.source[b] = b % 3 == 0 ? BinSource::kMeasured
                             : (b % 3 == 1 ? BinSource::kInterpolated : BinSource::kExtrapolated);
  }
  t.min_samples = 33;
  t.plane_normal = {0.6, 0.8, 0.0};
  t.plane_d = 3.0000000000000004;
  t.plane_rms = 0.0050001;
  t.plane_points = 123456;
  t.background_lo = 247;
  t.background_hi = 253;
  t.use_lo = 3;
  t.use_hi = 240;
  std::string path = (std::filesystem::temp_directory_path() / "pw_bias_roundtrip.table").string();
  ASSERT_TRUE(WriteBiasTable(path, t).ok());
  auto r = ReadBiasTable(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  for (int b = 0; b < 256; ++b) {
    EXPECT_EQ(r->bias[b], t.bias[b]);
    EXPECT_EQ(r->count[b], t.count[b]);
    EXPECT_EQ(r->source[b], t.source[b]);
  }
  EXPECT_EQ(r->min_samples, 33);
  EXPECT_EQ(r->plane_d, t.plane_d);
  EXPECT_EQ(r->plane_rms, t.plane_rms);
  EXPECT_EQ(r->plane_points, t.plane_points);
  EXPECT_EQ(r->background_lo, 247);
  EXPECT_EQ(r->use_hi, 240);
  std::filesystem::remove(path);
}

TEST(BiasTableFile, BadFilesGiveOneLineErrors) {
  BiasTable t;
  std::string good = FormatBiasTable(t);
  auto expect_error = [](const std::string& text, const std::string& needle) {
    auto r = ParseBiasTable(text, "x.table");
    ASSERT_FALSE(r.ok()) << "accepted: " << text.substr(0, 60);
    EXPECT_NE(r.error().message.find(needle), std::string::npos) << r.error().message;
    EXPECT_EQ(r.error().message.find('\n'), std::string::npos);
    EXPECT_EQ(r.error().message.rfind("x.table", 0), 0u);
  };
  expect_error("", "empty");
  expect_error("hello 1\n", "not a bias table");
  std::string v2 = good;
  v2.replace(v2.find(" 1\n"), 3, " 2\n");
  expect_error(v2, "unsupported version");
  expect_error(good.substr(0, good.rfind('\n', good.size() / 2) + 1), "truncated: ");
  expect_error(good.substr(0, good.size() / 2 + 3), "line");
  std::string nan = good;
  nan.replace(nan.find("\n17 0 "), 6, "\n17 nan ");
  expect_error(nan, "line");
  std::string order = good;
  order.replace(order.find("\n17 "), 4, "\n18 ");
  expect_error(order, "out of order");
  std::string after = good + "0 0 0 measured\n";
  expect_error(after, "after 'end'");
}

}  // namespace
}  // namespace pw::prep
