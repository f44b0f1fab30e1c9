#include "acquisition/bias.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include "core/format.h"

namespace pw::prep {

const char* ToString(BinSource s) {
  switch (s) {
    case BinSource::kMeasured:
      return "measured";
    case BinSource::kInterpolated:
      return "interpolated";
    case BinSource::kExtrapolated:
      return "extrapolated";
  }
  return "?";
}

bool FillBiasBins(BiasTable& t) {
  std::vector<int> filled;
  for (int b = 0; b < kIntensityBins; ++b)
    if (t.source[b] == BinSource::kMeasured) filled.push_back(b);
  if (filled.empty()) return false;
  for (int b = 0; b < kIntensityBins; ++b) {
    if (t.source[b] == BinSource::kMeasured) continue;
    auto it = std::lower_bound(filled.begin(), filled.end(), b);
    if (it == filled.begin()) {
      t.bias[b] = t.bias[filled.front()];
      t.source[b] = BinSource::kExtrapolated;
    } else if (it == filled.end()) {
      t.bias[b] = t.bias[filled.back()];
      t.source[b] = BinSource::kExtrapolated;
    } else {
      int hi = *it, lo = *(it - 1);
      double w = double(b - lo) / double(hi - lo);
      t.bias[b] = (1 - w) * t.bias[lo] + w * t.bias[hi];
      t.source[b] = BinSource::kInterpolated;
    }
  }
  return true;
}

core::Result<BiasTable> CalibrateBias(const io::RtpiScan& scan, const BiasCalibrateOptions& opt) {
  const std::string name = scan.name.empty() ? std::string("scan") : scan.name;
  if (opt.use_lo < 0 || opt.use_hi > 255 || opt.use_lo > opt.use_hi)
    return core::Fail(name, ": bias-calibrate: bad intensity range ", std::to_string(opt.use_lo),
                      "..", std::to_string(opt.use_hi));
  if (opt.min_samples < 1) return core::Fail(name, ": bias-calibrate: min_samples must be >= 1");
  // Scanner-frame points: the scanner sits at the origin, so the ray of a sample is p / |p|.
  std::vector<core::Vec3d> pts;
  std::vector<uint8_t> bins;
  std::vector<double> ranges;
  pts.reserve(scan.point_count());
  Histogram hist;
  for (const auto& st : scan.strips)
    for (const auto& s : st.samples) {
      if (!(s.r > 0) || !std::isfinite(s.r) || !std::isfinite(s.theta) || !std::isfinite(s.phi))
        continue;
      pts.push_back(io::RtpiToLocal(s));
      ranges.push_back(s.r);
      int b = IntensityBin(s.intensity);
      bins.push_back(uint8_t(b));
      ++hist.counts[b];
    }
  if (pts.size() < 3) return core::Fail(name, ": bias-calibrate: scan has fewer than 3 points");

  BiasTable t;
  t.min_samples = opt.min_samples;
  t.use_lo = opt.use_lo;
  t.use_hi = opt.use_hi;
  if (opt.background_lo >= 0 && opt.background_hi >= opt.background_lo) {
    t.background_lo = opt.background_lo;
    t.background_hi = std::min(opt.background_hi, 255);
  } else {
    int mode = int(std::max_element(hist.counts.begin(), hist.counts.end()) - hist.counts.begin());
    t.background_lo = std::max(0, mode - 2);
    t.background_hi = std::min(255, mode + 2);
  }
  std::vector<core::Vec3d> bg;
  for (size_t k = 0; k < pts.size(); ++k)
    if (bins[k] >= t.background_lo && bins[k] <= t.background_hi) bg.push_back(pts[k]);
  if (bg.size() < 3)
    return core::Fail(name, ": bias-calibrate: only ", std::to_string(bg.size()),
                      " background points with intensity ", std::to_string(t.background_lo), "..",
                      std::to_string(t.background_hi));
  RobustPlaneOptions ro;
  ro.iterations = opt.trim_iterations;
  ro.sigma_k = opt.trim_sigma;
  std::vector<size_t> kept;
  PlaneFit f = FitPlaneRobust(bg, ro, &kept);
  if (!f.ok())
    return core::Fail(name, ": bias-calibrate: background plane fit of ", std::to_string(bg.size()),
                      " points: ", ToString(f.status));
  core::Vec3d n = f.normal;
  double d = core::Dot(n, f.centroid);
  if (d < 0) {  // orient away from the scanner: positive residual = measured too far
    n = -n;
    d = -d;
  }
  if (!(d > 0))
    return core::Fail(name, ": bias-calibrate: the background plane passes through the scanner");
  t.plane_normal = n;
  t.plane_d = d;
  t.plane_rms = f.rms;
  t.plane_points = kept.size();

  std::array<double, kIntensityBins> sum{};
  for (size_t k = 0; k < pts.size(); ++k) {
    int b = bins[k];
    if (b < opt.use_lo || b > opt.use_hi) continue;
    double un = core::Dot(pts[k], n) / ranges[k];  // u . n with u = p / r
    if (un < 1e-6) continue;                       // ray parallel to or away from the board
    double delta = ranges[k] - d / un;
    if (!std::isfinite(delta) || std::abs(delta) > opt.max_residual) continue;
    sum[b] += delta;
    ++t.count[b];
  }
  for (int b = 0; b < kIntensityBins; ++b) {
    bool ok = t.count[b] >= uint64_t(opt.min_samples) && b >= opt.use_lo && b <= opt.use_hi;
    t.source[b] = ok ? BinSource::kMeasured : BinSource::kInterpolated;
    t.bias[b] = ok ? sum[b] / double(t.count[b]) : 0.0;
  }
  if (!FillBiasBins(t))
    return core::Fail(name, ": bias-calibrate: no intensity bin has ",
                      std::to_string(opt.min_samples), " or more samples on the board");
  return t;
}

uint64_t ApplyBias(io::RtpiScan& scan, const BiasTable& t) {
  uint64_t n = 0;
  for (auto& st : scan.strips)
    for (auto& s : st.samples) {
      s.r -= t.bias[IntensityBin(s.intensity)];
      ++n;
    }
  return n;
}

// ---- File format (docs/formats/bias-table.md) ----

namespace {

constexpr const char* kMagic = "pointwall-bias-table";
constexpr int kVersion = 1;

std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream is(line);
  std::string w;
  while (is >> w) out.push_back(w);
  return out;
}

bool ParseDouble(const std::string& s, double& v) {
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(v);
}

template <class Int>
bool ParseInt(const std::string& s, Int& v) {
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

}  // namespace

std::string FormatBiasTable(const BiasTable& t) {
  std::string o;
  o += std::string(kMagic) + " " + std::to_string(kVersion) + "\n";
  o += "# Per-intensity radial range bias: corrected r = r - bias[bin], bin = round(255 * i).\n";
  o += "# Positive bias = measured too far. See docs/formats/bias-table.md.\n";
  o += "bins 256\n";
  o += "min_samples " + std::to_string(t.min_samples) + "\n";
  o += "use_range " + std::to_string(t.use_lo) + " " + std::to_string(t.use_hi) + "\n";
  o += "background " + std::to_string(t.background_lo) + " " + std::to_string(t.background_hi) +
       "\n";
  o += "plane " + core::FormatNumber(t.plane_normal.x) + " " +
       core::FormatNumber(t.plane_normal.y) + " " + core::FormatNumber(t.plane_normal.z) + " " +
       core::FormatNumber(t.plane_d) + "\n";
  o += "plane_rms " + core::FormatNumber(t.plane_rms) + "\n";
  o += "plane_points " + std::to_string(t.plane_points) + "\n";
  o += "# bin bias_m count source\n";
  for (int b = 0; b < kIntensityBins; ++b)
    o += std::to_string(b) + " " + core::FormatNumber(t.bias[b]) + " " +
         std::to_string(t.count[b]) + " " + ToString(t.source[b]) + "\n";
  o += "end\n";
  return o;
}

core::Result<BiasTable> ParseBiasTable(const std::string& text, const std::string& name) {
  BiasTable t;
  std::istringstream is(text);
  std::string line;
  int lineno = 0, next_bin = 0;
  bool header = false, ended = false, have_bins = false;
  auto err = [&](const std::string& what) {
    return core::Fail(name, ": line ", std::to_string(lineno), ": ", what);
  };
  while (std::getline(is, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    auto w = Split(line);
    if (w.empty() || w[0][0] == '#') continue;
    if (ended) return err("text after 'end'");
    if (!header) {
      if (w.size() != 2 || w[0] != kMagic)
        return err(std::string("not a bias table (expected '") + kMagic + " " +
                   std::to_string(kVersion) + "')");
      int v = 0;
      if (!ParseInt(w[1], v) || v != kVersion)
        return err("unsupported version '" + w[1] + "' (this build reads " +
                   std::to_string(kVersion) + ")");
      header = true;
      continue;
    }
    const std::string& k = w[0];
    if (k == "bins") {
      int n = 0;
      if (w.size() != 2 || !ParseInt(w[1], n) || n != kIntensityBins)
        return err("bins must be 256");
      have_bins = true;
    } else if (k == "min_samples") {
      if (w.size() != 2 || !ParseInt(w[1], t.min_samples) || t.min_samples < 1)
        return err("bad min_samples");
    } else if (k == "use_range" || k == "background") {
      int a = 0, b = 0;
      if (w.size() != 3 || !ParseInt(w[1], a) || !ParseInt(w[2], b) || a < 0 || b > 255 || a > b)
        return err("bad " + k + " (two bins lo <= hi in 0..255)");
      (k == "use_range" ? t.use_lo : t.background_lo) = a;
      (k == "use_range" ? t.use_hi : t.background_hi) = b;
    } else if (k == "plane") {
      if (w.size() != 5 || !ParseDouble(w[1], t.plane_normal.x) ||
          !ParseDouble(w[2], t.plane_normal.y) || !ParseDouble(w[3], t.plane_normal.z) ||
          !ParseDouble(w[4], t.plane_d))
        return err("bad plane (nx ny nz d, finite)");
    } else if (k == "plane_rms") {
      if (w.size() != 2 || !ParseDouble(w[1], t.plane_rms)) return err("bad plane_rms");
    } else if (k == "plane_points") {
      if (w.size() != 2 || !ParseInt(w[1], t.plane_points)) return err("bad plane_points");
    } else if (k == "end") {
      ended = true;
    } else {
      int b = -1;
      if (!ParseInt(k, b)) return err("unknown key '" + k + "'");
      if (!have_bins) return err("bin rows before 'bins 256'");
      if (b != next_bin)
        return err("bin " + k + " out of order (expected " + std::to_string(next_bin) + ")");
      if (w.size() != 4) return err("bin row needs: bin bias_m count source");
      if (!ParseDouble(w[1], t.bias[b]))
        return err("bin " + k + ": bias '" + w[1] + "' is not a finite number");
      if (!ParseInt(w[2], t.count[b])) return err("bin " + k + ": bad count '" + w[2] + "'");
      if (w[3] == "measured")
        t.source[b] = BinSource::kMeasured;
      else if (w[3] == "interpolated")
        t.source[b] = BinSource::kInterpolated;
      else if (w[3] == "extrapolated")
        t.source[b] = BinSource::kExtrapolated;
      else
        return err("bin " + k + ": unknown source '" + w[3] + "'");
      ++next_bin;
    }
  }
  if (!header) return core::Fail(name, ": empty file (expected '", kMagic, " 1')");
  if (next_bin != kIntensityBins)
    return core::Fail(name, ": truncated: ", std::to_string(next_bin), " of 256 bin rows");
  if (!ended) return core::Fail(name, ": truncated: missing 'end' line");
  return t;
}

core::Status WriteBiasTable(const std::string& path, const BiasTable& t) {
  std::ofstream f(path, std::ios::binary);
  if (!f) return core::Fail(path, ": cannot open for writing");
  std::string s = FormatBiasTable(t);
  f.write(s.data(), std::streamsize(s.size()));
  f.close();
  if (!f) return core::Fail(path, ": write failed");
  return core::Ok();
}

core::Result<BiasTable> ReadBiasTable(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return core::Fail(path, ": cannot open");
  std::ostringstream ss;
  ss << f.rdbuf();
  if (ss.str().size() > (1u << 20)) return core::Fail(path, ": too large for a bias table");
  return ParseBiasTable(ss.str(), path);
}

}  // namespace pw::prep
