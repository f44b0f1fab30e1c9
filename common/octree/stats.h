// Per-node point spacing and the model's intensity distribution (docs/formats/model.md,
// "Spacing" and "Intensity range"): computed by oct-gen and oct-add, checked by oct-verify,
// read by the renderer (splat sizes, intensity stretch).
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace pw::octree {

// A node's spacing is measured on its first kSpacingSample points (a uniform random sample:
// records are shuffled), as the distances of the first kSpacingQueries of them to their nearest
// neighbours among those.
inline constexpr size_t kSpacingSample = 2048;
inline constexpr size_t kSpacingQueries = 256;

// The spacing of a node whose records are `recs` (n records of record_bytes, positions as int32
// q at offset 0, in the node's stored order): 1/sqrt(surface density), estimated from the median
// r of the nearest-neighbour distances of its first min(m, kSpacingQueries) points among its
// first m = min(n, kSpacingSample) points as
// r * sqrt(pi / ln 2) * sqrt(m / n) (exact in expectation for uniformly random points on a
// surface; for a regular grid of pitch h it gives about 2.1 h). `resolution` is metres per q
// unit, `side` the node's cube side in metres. Degenerate cases: no points 0; one point, or a
// median neighbour farther than four cells of the search grid, EstimateSpacing; coincident
// points at least `resolution`. Deterministic: the same records give the same double.
double MeasureSpacing(const uint8_t* recs, size_t n, size_t record_bytes, double resolution,
                      double side);
// The estimate of format version 1: side / sqrt(n) (0 without points).
double EstimateSpacing(double side, uint64_t n);

// Histogram of stored intensities (float in [0, 1], taken as the 16-bit value
// v = nearbyint(clamp(i, 0, 1) * 65535)) in 4096 bins: v itself below 1024, above that the top
// ten significant bits of v (bins 0.1 % to 0.2 % wide).
class IntensityHistogram {
 public:
  static constexpr int kBins = 4096;
  static int BinOf(uint32_t v16);
  static uint32_t BinLow(int bin);  // smallest 16-bit value of the bin
  IntensityHistogram() : counts_(kBins, 0) {}
  void Add(float intensity) { ++counts_[size_t(BinOf(Quantize(intensity)))]; }
  void AddValue(uint32_t v16, uint64_t count) { counts_[size_t(BinOf(v16))] += count; }
  void Merge(const IntensityHistogram& o);
  uint64_t total() const;
  bool operator==(const IntensityHistogram& o) const { return counts_ == o.counts_; }
  // (BinLow(bin), count) of every non-empty bin, in order.
  std::vector<std::pair<uint32_t, uint64_t>> Sparse() const;
  // Robust range in [0, 1]: the lowest value of the bins holding the 1st and the 99th
  // percentile (ranks floor(0.01 (N - 1)) and ceil(0.99 (N - 1)) of N values), / 65535.
  // {0, 0} when empty.
  std::pair<double, double> Range() const;
  static uint32_t Quantize(float intensity);

 private:
  std::vector<uint64_t> counts_;
};

}  // namespace pw::octree
