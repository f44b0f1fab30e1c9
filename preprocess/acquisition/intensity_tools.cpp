#include "acquisition/intensity_tools.h"

#include <algorithm>
#include <charconv>
#include <cmath>

#include "core/format.h"

namespace pw::prep {

int IntensityBin(float intensity) {
  if (!(intensity > 0)) return 0;  // also NaN
  if (intensity >= 1) return 255;
  return std::clamp(int(std::lround(double(intensity) * 255.0)), 0, 255);
}

uint64_t Histogram::total() const {
  uint64_t n = 0;
  for (auto c : counts) n += c;
  return n;
}

int Histogram::min_bin() const {
  for (int b = 0; b < kIntensityBins; ++b)
    if (counts[b]) return b;
  return -1;
}

int Histogram::max_bin() const {
  for (int b = kIntensityBins - 1; b >= 0; --b)
    if (counts[b]) return b;
  return -1;
}

double Histogram::mean() const {
  double s = 0;
  uint64_t n = 0;
  for (int b = 0; b < kIntensityBins; ++b) {
    s += double(b) * double(counts[b]);
    n += counts[b];
  }
  return n ? s / double(n) : 0;
}

int Histogram::percentile(double p) const {
  uint64_t n = total();
  if (!n) return -1;
  uint64_t acc = 0;
  for (int b = 0; b < kIntensityBins; ++b) {
    acc += counts[b];
    if (double(acc) >= p * double(n)) return b;
  }
  return max_bin();
}

void Accumulate(Histogram& h, const io::RtpiScan& scan) {
  for (const auto& st : scan.strips)
    for (const auto& s : st.samples) ++h.counts[IntensityBin(s.intensity)];
}

Histogram ComputeHistogram(const io::RtpiScan& scan) {
  Histogram h;
  Accumulate(h, scan);
  return h;
}

std::string HistogramChart(const Histogram& h, int rows, int width) {
  rows = std::clamp(rows, 1, kIntensityBins);
  width = std::max(width, 1);
  const int per = (kIntensityBins + rows - 1) / rows;
  std::vector<uint64_t> g;
  std::vector<int> lo_bin;
  for (int b = 0; b < kIntensityBins; b += per) {
    uint64_t s = 0;
    for (int k = b; k < std::min(b + per, kIntensityBins); ++k) s += h.counts[k];
    g.push_back(s);
    lo_bin.push_back(b);
  }
  uint64_t mx = *std::max_element(g.begin(), g.end());
  std::string out;
  char line[64];
  for (size_t r = 0; r < g.size(); ++r) {
    int hi = std::min(lo_bin[r] + per, kIntensityBins) - 1;
    std::snprintf(line, sizeof line, "%3d-%3d %10llu |", lo_bin[r], hi,
                  static_cast<unsigned long long>(g[r]));
    out += line;
    int len = mx ? int(std::lround(double(g[r]) / double(mx) * width)) : 0;
    if (g[r] && len == 0) len = 1;  // a non-empty group is never drawn as empty
    out.append(size_t(len), '#');
    out += '\n';
  }
  return out;
}

namespace {}  // namespace

std::string HistogramCsv(const Histogram& h) {
  std::string out = "bin,intensity,count\n";
  for (int b = 0; b < kIntensityBins; ++b)
    out += std::to_string(b) + "," + core::FormatNumber(BinIntensity(b)) + "," +
           std::to_string(h.counts[b]) + "\n";
  return out;
}

std::string HistogramJson(const Histogram& h) {
  std::string out = "{\"total\":" + std::to_string(h.total());
  out += ",\"min_bin\":" + std::to_string(h.min_bin());
  out += ",\"max_bin\":" + std::to_string(h.max_bin());
  out += ",\"mean_bin\":" + core::FormatNumber(h.mean());
  out += ",\"p01\":" + std::to_string(h.percentile(0.01));
  out += ",\"p50\":" + std::to_string(h.percentile(0.5));
  out += ",\"p99\":" + std::to_string(h.percentile(0.99));
  out += ",\"counts\":[";
  for (int b = 0; b < kIntensityBins; ++b) {
    if (b) out += ',';
    out += std::to_string(h.counts[b]);
  }
  out += "]}";
  return out;
}

// ---- A tiny raster: filled rectangles, lines and 3x5 digits ----

namespace {

struct Rgb {
  uint8_t r, g, b;
};

void Fill(image::Image& img, int x0, int y0, int x1, int y1, Rgb c) {
  x0 = std::max(x0, 0);
  y0 = std::max(y0, 0);
  x1 = std::min(x1, img.width - 1);
  y1 = std::min(y1, img.height - 1);
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      uint8_t* p = img.at(x, y);
      p[0] = c.r;
      p[1] = c.g;
      p[2] = c.b;
      p[3] = 255;
    }
}

// 3x5 glyphs for 0-9, '-' ; each row is 3 bits, MSB left.
constexpr uint8_t kGlyphs[11][5] = {{7, 5, 5, 5, 7}, {2, 6, 2, 2, 7}, {7, 1, 7, 4, 7},
                                    {7, 1, 7, 1, 7}, {5, 5, 7, 1, 1}, {7, 4, 7, 1, 7},
                                    {7, 4, 7, 5, 7}, {7, 1, 1, 1, 1}, {7, 5, 7, 5, 7},
                                    {7, 5, 7, 1, 7}, {0, 0, 7, 0, 0}};

// Draws `text` (digits and '-') with its top-left at (x, y), each glyph cell scale x scale.
int DrawText(image::Image& img, int x, int y, const std::string& text, int scale, Rgb c) {
  for (char ch : text) {
    int g = ch == '-' ? 10 : (ch >= '0' && ch <= '9' ? ch - '0' : -1);
    if (g >= 0)
      for (int r = 0; r < 5; ++r)
        for (int k = 0; k < 3; ++k)
          if (kGlyphs[g][r] & (4 >> k))
            Fill(img, x + k * scale, y + r * scale, x + (k + 1) * scale - 1,
                 y + (r + 1) * scale - 1, c);
    x += 4 * scale;
  }
  return x;
}

int TextWidth(const std::string& text, int scale) { return int(text.size()) * 4 * scale - scale; }

}  // namespace

image::Image PlotHistogram(const Histogram& h, int width, int height, bool log_scale) {
  width = std::max(width, 160);
  height = std::max(height, 100);
  image::Image img(width, height);
  const Rgb white{255, 255, 255}, black{0, 0, 0}, bar{40, 90, 200}, grid{220, 220, 220};
  Fill(img, 0, 0, width - 1, height - 1, white);
  const int scale = 2;
  const uint64_t mx = std::max<uint64_t>(1, *std::max_element(h.counts.begin(), h.counts.end()));
  const std::string mx_label = std::to_string(mx);
  const int left = TextWidth(mx_label, scale) + 12, right = 10, top = 10, bottom = 5 * scale + 14;
  const int pw = width - left - right, ph = height - top - bottom;
  const int x_axis = top + ph;  // row of the x axis
  // Horizontal grid lines at quarters of the maximum.
  for (int q = 1; q <= 4; ++q) {
    int y = x_axis - int(std::lround(ph * q / 4.0));
    Fill(img, left, y, left + pw, y, grid);
  }
  // Bars: bin b spans columns [left + b * pw / 256, left + (b + 1) * pw / 256).
  for (int b = 0; b < kIntensityBins; ++b) {
    if (!h.counts[b]) continue;
    int x0 = left + int(int64_t(b) * pw / kIntensityBins);
    int x1 = std::max(x0, left + int(int64_t(b + 1) * pw / kIntensityBins) - 1);
    double f = log_scale ? std::log1p(double(h.counts[b])) / std::log1p(double(mx))
                         : double(h.counts[b]) / double(mx);
    int len = std::max(1, int(std::lround(f * ph)));
    Fill(img, x0, x_axis - len, x1, x_axis - 1, bar);
  }
  // Axes.
  Fill(img, left - 1, top, left - 1, x_axis, black);
  Fill(img, left - 1, x_axis, left + pw, x_axis, black);
  // Tick labels: intensities along x, the maximum count on y.
  for (int t : {0, 64, 128, 192, 255}) {
    int x = left + int(int64_t(t) * pw / kIntensityBins);
    Fill(img, x, x_axis, x, x_axis + 4, black);
    std::string s = std::to_string(t);
    int tx = std::clamp(x - TextWidth(s, scale) / 2, 0, width - TextWidth(s, scale));
    DrawText(img, tx, x_axis + 7, s, scale, black);
  }
  Fill(img, left - 5, top, left - 1, top, black);
  DrawText(img, 4, top, mx_label, scale, black);
  DrawText(img, 4 + TextWidth(mx_label, scale) - TextWidth("0", scale), x_axis - 5 * scale, "0",
           scale, black);
  return img;
}

uint64_t CutIntensity(io::RtpiScan& scan, int lo, int hi) {
  uint64_t removed = 0;
  for (auto& st : scan.strips) {
    auto& v = st.samples;
    auto it = std::remove_if(v.begin(), v.end(), [&](const io::RtpiSample& s) {
      int b = IntensityBin(s.intensity);
      return b < lo || b > hi;
    });
    removed += uint64_t(v.end() - it);
    v.erase(it, v.end());
  }
  return removed;
}

std::array<int, kIntensityBins> EqualizationMap(const Histogram& h, int out_lo, int out_hi) {
  std::array<int, kIntensityBins> map{};
  const uint64_t n = h.total();
  const int bmin = h.min_bin();
  if (n == 0) {
    for (int b = 0; b < kIntensityBins; ++b) map[b] = b;
    return map;
  }
  const uint64_t cmin = h.counts[bmin];
  uint64_t acc = 0;
  for (int b = 0; b < kIntensityBins; ++b) {
    acc += h.counts[b];
    if (n == cmin) {  // a single occupied bin: nothing to spread, keep it
      map[b] = b;
      continue;
    }
    double f = acc <= cmin ? 0.0 : double(acc - cmin) / double(n - cmin);
    map[b] = std::clamp(int(std::lround(out_lo + (out_hi - out_lo) * f)), 0, 255);
  }
  return map;
}

void ApplyIntensityMap(io::RtpiScan& scan, const std::array<int, kIntensityBins>& map) {
  for (auto& st : scan.strips)
    for (auto& s : st.samples) s.intensity = BinIntensity(map[IntensityBin(s.intensity)]);
}

}  // namespace pw::prep
