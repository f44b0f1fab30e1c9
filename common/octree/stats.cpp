#include "octree/stats.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

namespace pw::octree {

double EstimateSpacing(double side, uint64_t n) {
  if (n == 0) return 0;
  return side / std::sqrt(double(n));
}

double MeasureSpacing(const uint8_t* recs, size_t n, size_t record_bytes, double resolution,
                      double side) {
  if (n == 0) return 0;
  const size_t m = std::min(n, kSpacingSample);
  if (m < 2) return EstimateSpacing(side, n);
  std::vector<std::array<int64_t, 3>> q(m);
  std::array<int64_t, 3> lo{}, hi{};
  for (size_t i = 0; i < m; ++i) {
    int32_t v[3];
    std::memcpy(v, recs + i * record_bytes, 12);
    for (int a = 0; a < 3; ++a) {
      q[i][a] = v[a];
      lo[a] = i == 0 ? v[a] : std::min<int64_t>(lo[a], v[a]);
      hi[a] = i == 0 ? v[a] : std::max<int64_t>(hi[a], v[a]);
    }
  }
  // Search grid: cells of about the expected neighbour distance of m points on the node's
  // face, at least one q unit; at most 2^20 cells per axis.
  const int64_t extent = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  int64_t cell = std::max<int64_t>(1, int64_t(double(extent) / std::sqrt(double(m))));
  while (extent / cell >= (int64_t{1} << 20)) cell *= 2;
  auto cell_of = [&](const std::array<int64_t, 3>& p, int a) { return (p[a] - lo[a]) / cell; };
  auto key = [](int64_t x, int64_t y, int64_t z) {
    return (uint64_t(x) << 42) | (uint64_t(y) << 21) | uint64_t(z);
  };
  std::vector<std::pair<uint64_t, uint32_t>> cells(m);
  for (size_t i = 0; i < m; ++i)
    cells[i] = {key(cell_of(q[i], 0), cell_of(q[i], 1), cell_of(q[i], 2)), uint32_t(i)};
  std::sort(cells.begin(), cells.end());
  const int64_t ncell = extent / cell;  // largest cell coordinate
  constexpr int kMaxRing = 4;
  const size_t nq = std::min(m, kSpacingQueries);
  std::vector<double> nn(nq);
  for (size_t i = 0; i < nq; ++i) {
    const int64_t cx = cell_of(q[i], 0), cy = cell_of(q[i], 1), cz = cell_of(q[i], 2);
    int64_t best = std::numeric_limits<int64_t>::max();
    for (int r = 0; r <= kMaxRing; ++r) {
      for (int64_t dz = -r; dz <= r; ++dz)
        for (int64_t dy = -r; dy <= r; ++dy)
          for (int64_t dx = -r; dx <= r; ++dx) {
            if (std::max({std::abs(dx), std::abs(dy), std::abs(dz)}) != r) continue;  // the shell
            const int64_t x = cx + dx, y = cy + dy, z = cz + dz;
            if (x < 0 || y < 0 || z < 0 || x > ncell || y > ncell || z > ncell) continue;
            const uint64_t k = key(x, y, z);
            auto it = std::lower_bound(cells.begin(), cells.end(), std::make_pair(k, uint32_t(0)));
            for (; it != cells.end() && it->first == k; ++it) {
              if (it->second == i) continue;
              const auto& p = q[it->second];
              const int64_t ex = p[0] - q[i][0], ey = p[1] - q[i][1], ez = p[2] - q[i][2];
              best = std::min(best, ex * ex + ey * ey + ez * ez);
            }
          }
      // Every point within r cells of q's cell has been seen: a neighbour closer than r cells
      // (r * cell q units) is the nearest.
      if (best <= int64_t(r) * cell * int64_t(r) * cell) break;
    }
    nn[i] = best == std::numeric_limits<int64_t>::max() ? std::numeric_limits<double>::infinity()
                                                        : std::sqrt(double(best));
  }
  const size_t mid = (nq - 1) / 2;
  std::nth_element(nn.begin(), nn.begin() + long(mid), nn.end());
  const double median = nn[mid];
  if (!std::isfinite(median)) return EstimateSpacing(side, n);
  const double kPoisson = std::sqrt(3.14159265358979323846 / std::log(2.0));
  const double s = median * resolution * kPoisson * std::sqrt(double(m) / double(n));
  return std::max(s, resolution);
}

int IntensityHistogram::BinOf(uint32_t v) {
  if (v < 1024) return int(v);
  const int k = std::bit_width(v) - 1;  // 10..15
  const uint32_t top = v >> (k - 9);    // 512..1023
  return 1024 + (k - 10) * 512 + int(top - 512);
}

uint32_t IntensityHistogram::BinLow(int bin) {
  if (bin < 1024) return uint32_t(bin);
  const int k = 10 + (bin - 1024) / 512;
  const uint32_t top = uint32_t(512 + (bin - 1024) % 512);
  return top << (k - 9);
}

uint32_t IntensityHistogram::Quantize(float intensity) {
  const double c = intensity > 0 ? std::min(double(intensity), 1.0) : 0.0;  // NaN -> 0
  return uint32_t(std::nearbyint(c * 65535.0));
}

void IntensityHistogram::Merge(const IntensityHistogram& o) {
  for (size_t b = 0; b < counts_.size(); ++b) counts_[b] += o.counts_[b];
}

uint64_t IntensityHistogram::total() const {
  uint64_t t = 0;
  for (uint64_t c : counts_) t += c;
  return t;
}

std::vector<std::pair<uint32_t, uint64_t>> IntensityHistogram::Sparse() const {
  std::vector<std::pair<uint32_t, uint64_t>> out;
  for (int b = 0; b < kBins; ++b)
    if (counts_[size_t(b)]) out.emplace_back(BinLow(b), counts_[size_t(b)]);
  return out;
}

std::pair<double, double> IntensityHistogram::Range() const {
  const uint64_t n = total();
  if (n == 0) return {0.0, 0.0};
  const uint64_t r_lo = uint64_t(std::floor(0.01 * double(n - 1)));
  const uint64_t r_hi = uint64_t(std::ceil(0.99 * double(n - 1)));
  auto value_at = [&](uint64_t rank) {
    uint64_t seen = 0;
    for (int b = 0; b < kBins; ++b) {
      seen += counts_[size_t(b)];
      if (seen > rank) return BinLow(b);
    }
    return BinLow(kBins - 1);
  };
  return {double(value_at(r_lo)) / 65535.0, double(value_at(r_hi)) / 65535.0};
}

}  // namespace pw::octree
