// rtpi intensity tools (paper 000 section 3): histogram, cut, equalize, and the histogram's
// terminal chart, CSV and PNG plot. Intensities are stored as floats in [0, 1]; the tools work
// on the scanner's 8-bit values, bin(i) = round(255 * i) clamped to 0..255.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>

#include "image/image.h"
#include "io/rtpi.h"

namespace pw::prep {

constexpr int kIntensityBins = 256;

int IntensityBin(float intensity);  // round(255 * i), clamped; NaN -> 0
inline float BinIntensity(int bin) { return float(bin) / 255.0f; }

struct Histogram {
  std::array<uint64_t, kIntensityBins> counts{};
  uint64_t total() const;
  int min_bin() const;  // -1 when empty
  int max_bin() const;
  double mean() const;             // in bin units
  int percentile(double p) const;  // smallest bin with CDF >= p (p in [0,1]); -1 when empty
};

Histogram ComputeHistogram(const io::RtpiScan& scan);
void Accumulate(Histogram& h, const io::RtpiScan& scan);

// Terminal chart: `rows` lines, each grouping 256/rows bins, bars scaled to `width` characters.
std::string HistogramChart(const Histogram& h, int rows = 32, int width = 60);
std::string HistogramCsv(const Histogram& h);  // "bin,intensity,count\n" then 256 rows
std::string HistogramJson(const Histogram& h);
// A bar plot with axes and tick labels, drawn by our own raster code (no library). With
// log_scale, bar heights are log(1 + count) / log(1 + max) (for a dominant background bin).
image::Image PlotHistogram(const Histogram& h, int width = 640, int height = 360,
                           bool log_scale = false);

// Keeps the samples with lo <= bin <= hi (inclusive). Returns the number removed.
uint64_t CutIntensity(io::RtpiScan& scan, int lo, int hi);

// Histogram equalisation: bin b -> round(out_lo + (out_hi - out_lo) * (cdf(b) - cdf(b_min)) /
// (N - cdf(b_min))), where cdf(b) counts samples with bin <= b. Returns the 256-entry map.
std::array<int, kIntensityBins> EqualizationMap(const Histogram& h, int out_lo = 0,
                                                int out_hi = 255);
void ApplyIntensityMap(io::RtpiScan& scan, const std::array<int, kIntensityBins>& map);

}  // namespace pw::prep
