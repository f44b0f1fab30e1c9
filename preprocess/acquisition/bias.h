// Intensity-dependent range bias (paper 000 section 3, docs/algorithms.md section 2, robust
// version): calibrate a per-intensity table of radial residuals from a scan of the calibration
// board, store it (docs/formats/bias-table.md) and correct scans with r' = r - H(i).
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "acquisition/intensity_tools.h"
#include "acquisition/plane_fit.h"
#include "core/result.h"
#include "io/rtpi.h"

namespace pw::prep {

enum class BinSource : uint8_t {
  kMeasured,      // mean of >= min_samples radial residuals
  kInterpolated,  // linear between the nearest measured bins below and above
  kExtrapolated,  // copied from the nearest measured bin (no measured bin on one side)
};

const char* ToString(BinSource s);

struct BiasTable {
  std::array<double, kIntensityBins> bias{};     // metres; positive = measured too far
  std::array<uint64_t, kIntensityBins> count{};  // samples that fell into the bin
  std::array<BinSource, kIntensityBins> source{};
  int min_samples = 20;
  // Calibration record (scanner frame of the calibration scan): n . x = d, n points away from
  // the scanner (d > 0).
  core::Vec3d plane_normal{0, 0, 1};
  double plane_d = 0;
  double plane_rms = 0;
  uint64_t plane_points = 0;
  int background_lo = 0, background_hi = 255;
  int use_lo = 0, use_hi = 255;  // bins outside were never measured (rtpi-cut range)
};

struct BiasCalibrateOptions {
  int min_samples = 20;    // m_min: bins with fewer samples are interpolated
  int background_lo = -1;  // background (white surround) bins; -1: the mode bin +- 2
  int background_hi = -1;
  int use_lo = 0, use_hi = 255;  // only these bins are measured (the reliable range)
  double max_residual = 0.10;    // |delta| above this (m) is not board: ignored
  int trim_iterations = 3;       // 3-sigma refits of the background plane
  double trim_sigma = 3.0;
};

// Fits the background plane robustly (double, centred, trimmed refits), orients it away from
// the scanner and averages the radial residual delta = r - d / (u . n) per intensity bin.
// Fails when the background has too few points or is degenerate, or no bin is measured.
core::Result<BiasTable> CalibrateBias(const io::RtpiScan& scan, const BiasCalibrateOptions& opt);

// Fills bins with count < min_samples (or outside use_lo..use_hi) from the measured ones.
// Returns false when no bin is measured.
bool FillBiasBins(BiasTable& t);

// r' = r - H(bin(i)) for every sample. Returns the number of samples corrected.
uint64_t ApplyBias(io::RtpiScan& scan, const BiasTable& t);

core::Status WriteBiasTable(const std::string& path, const BiasTable& t);
core::Result<BiasTable> ReadBiasTable(const std::string& path);
std::string FormatBiasTable(const BiasTable& t);
core::Result<BiasTable> ParseBiasTable(const std::string& text, const std::string& name);

}  // namespace pw::prep
