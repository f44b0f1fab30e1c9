// rtpi-histogram, rtpi-cut, rtpi-equalize.
#include "acquisition/intensity_tools.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "acquisition/rng.h"

namespace pw::prep {
namespace {

// A scan whose 8-bit intensities follow a clamped Gaussian (mean, sd).
io::RtpiScan GaussianScan(int n, double mean, double sd, uint64_t seed) {
  sim::Rng rng(seed);
  io::RtpiScan s;
  s.strips.resize(100);
  for (int i = 0; i < n; ++i) {
    io::RtpiSample p;
    p.r = 1 + i * 1e-6;
    p.theta = (i % 100) * 0.01;
    p.phi = 0.001 * (i / 100);
    int b = std::clamp(int(std::lround(mean + sd * rng.Gauss())), 0, 255);
    p.intensity = b / 255.0f;
    s.strips[size_t(i % 100)].samples.push_back(p);
  }
  return s;
}

TEST(Intensity, BinRoundsAndClamps) {
  for (int b = 0; b < 256; ++b) EXPECT_EQ(IntensityBin(b / 255.0f), b);
  EXPECT_EQ(IntensityBin(-0.5f), 0);
  EXPECT_EQ(IntensityBin(1.5f), 255);
  EXPECT_EQ(IntensityBin(std::nanf("")), 0);
  EXPECT_EQ(IntensityBin(0.5f / 255.0f - 1e-4f), 0);
  EXPECT_EQ(IntensityBin(0.5f / 255.0f + 1e-4f), 1);
}

TEST(Intensity, HistogramCountsChartCsvJson) {
  io::RtpiScan s = GaussianScan(20000, 100, 30, 1);
  Histogram h = ComputeHistogram(s);
  EXPECT_EQ(h.total(), 20000u);
  uint64_t direct = 0;
  for (const auto& st : s.strips)
    for (const auto& p : st.samples) direct += IntensityBin(p.intensity) == 100;
  EXPECT_EQ(h.counts[100], direct);
  EXPECT_NEAR(h.mean(), 100, 1.0);
  EXPECT_NEAR(h.percentile(0.5), 100, 2);
  std::string chart = HistogramChart(h, 16, 40);
  EXPECT_EQ(std::count(chart.begin(), chart.end(), '\n'), 16);
  // The fullest row (bins 96-111) has the longest bar: exactly 40 characters.
  size_t at = chart.find(" 96-111");
  ASSERT_NE(at, std::string::npos) << chart;
  size_t bar = chart.find('|', at);
  size_t eol = chart.find('\n', at);
  EXPECT_EQ(eol - bar - 1, 40u) << chart;
  std::string csv = HistogramCsv(h);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 257);
  EXPECT_NE(csv.find("\n100,0.39215687,"), std::string::npos) << csv.substr(0, 200);
  std::string js = HistogramJson(h);
  EXPECT_NE(js.find("\"total\":20000"), std::string::npos);
}

TEST(Intensity, PlotDrawsBarsProportionally) {
  Histogram h;
  h.counts[0] = 100;
  h.counts[128] = 50;
  h.counts[255] = 25;
  image::Image img = PlotHistogram(h, 640, 360);
  ASSERT_EQ(img.width, 640);
  ASSERT_EQ(img.height, 360);
  // Measure bar heights: count bar-coloured pixels in each column, take the max per bin region.
  auto bar_height = [&](int x) {
    int n = 0;
    for (int y = 0; y < img.height; ++y) {
      const uint8_t* p = img.at(x, y);
      n += p[0] == 40 && p[1] == 90 && p[2] == 200;
    }
    return n;
  };
  int h0 = 0, h128 = 0, h255 = 0, bar_columns = 0;
  for (int x = 0; x < img.width; ++x) {
    int v = bar_height(x);
    if (!v) continue;
    ++bar_columns;
    if (x < img.width / 4)
      h0 = std::max(h0, v);
    else if (x < 3 * img.width / 4)
      h128 = std::max(h128, v);
    else
      h255 = std::max(h255, v);
  }
  ASSERT_GT(h0, 100);
  EXPECT_NEAR(h128, h0 / 2.0, 1.0);
  EXPECT_NEAR(h255, h0 / 4.0, 1.0);
  EXPECT_LE(bar_columns, 3 * 3);  // three bars, each about 640 / 256 columns wide
  // Log scale: heights log(1 + c) / log(1 + max).
  image::Image lg = PlotHistogram(h, 640, 360, true);
  int g0 = 0, g128 = 0, g255 = 0;
  for (int x = 0; x < lg.width; ++x) {
    int v = 0;
    for (int y = 0; y < lg.height; ++y) {
      const uint8_t* p = lg.at(x, y);
      v += p[0] == 40 && p[1] == 90 && p[2] == 200;
    }
    int& slot = x < lg.width / 4 ? g0 : (x < 3 * lg.width / 4 ? g128 : g255);
    slot = std::max(slot, v);
  }
  EXPECT_EQ(g0, h0);
  EXPECT_NEAR(g128, g0 * std::log1p(50.0) / std::log1p(100.0), 1.0);
  EXPECT_NEAR(g255, g0 * std::log1p(25.0) / std::log1p(100.0), 1.0);
}

TEST(Intensity, CutKeepsExactlyTheRange) {
  io::RtpiScan s = GaussianScan(30000, 128, 60, 2);
  Histogram before = ComputeHistogram(s);
  uint64_t in_range = 0;
  for (int b = 40; b <= 200; ++b) in_range += before.counts[b];
  uint64_t removed = CutIntensity(s, 40, 200);
  EXPECT_EQ(s.point_count(), in_range);
  EXPECT_EQ(removed, before.total() - in_range);
  Histogram after = ComputeHistogram(s);
  for (int b = 0; b < 256; ++b)
    EXPECT_EQ(after.counts[b], (b >= 40 && b <= 200) ? before.counts[b] : 0u) << b;
  // Order within strips is kept.
  for (const auto& st : s.strips)
    for (size_t k = 1; k < st.samples.size(); ++k) EXPECT_LT(st.samples[k - 1].r, st.samples[k].r);
}

TEST(Intensity, EqualizeGivesNearFlatCdf) {
  io::RtpiScan s = GaussianScan(200000, 90, 35, 3);  // far from flat, hardly clamped
  Histogram h0 = ComputeHistogram(s);
  auto map = EqualizationMap(h0);
  for (int b = 1; b < 256; ++b) EXPECT_GE(map[b], map[b - 1]);  // monotone
  ApplyIntensityMap(s, map);
  Histogram h = ComputeHistogram(s);
  EXPECT_EQ(h.total(), h0.total());
  // The largest input bin holds ~1 %, so the output CDF stays
  // within ~2 % of the uniform one (equalisation cannot split a bin).
  uint64_t max_bin = 0;
  for (int b = 0; b < 256; ++b) max_bin = std::max(max_bin, h0.counts[b]);
  double tol = 1.5 * double(max_bin) / double(h0.total()) + 1.0 / 255;
  double cdf = double(h.counts[0]) / double(h.total());
  double worst = 0;
  for (int v = 1; v < 256; ++v) {
    cdf += double(h.counts[v]) / double(h.total());
    if (h.counts[v]) worst = std::max(worst, std::abs(cdf - v / 255.0));
  }
  EXPECT_LT(worst, tol) << "max |CDF - uniform| " << worst;
  EXPECT_EQ(h.max_bin(), 255);
  // The input was far from flat.
  double cdf0 = 0, worst0 = 0;
  for (int v = 0; v < 256; ++v) {
    cdf0 += double(h0.counts[v]) / double(h0.total());
    worst0 = std::max(worst0, std::abs(cdf0 - v / 255.0));
  }
  EXPECT_GT(worst0, 0.1);
}

TEST(Intensity, EqualizeDegenerateHistograms) {
  Histogram empty;
  auto m = EqualizationMap(empty);
  for (int b = 0; b < 256; ++b) EXPECT_EQ(m[b], b);
  Histogram one;
  one.counts[77] = 1000;
  m = EqualizationMap(one);
  EXPECT_EQ(m[77], 77);  // nothing to spread
}

}  // namespace
}  // namespace pw::prep
