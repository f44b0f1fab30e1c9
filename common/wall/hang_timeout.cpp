#include "wall/hang_timeout.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace pw::wall {

HangTimeout::HangTimeout(double min_s, double factor, size_t window)
    : min_s_(min_s), factor_(factor), window_(std::max<size_t>(window, 1)) {}

void HangTimeout::AddFrame(double slowest_tile_ms) {
  if (!std::isfinite(slowest_tile_ms) || slowest_tile_ms < 0) return;
  recent_.push_back(slowest_tile_ms);
  while (recent_.size() > window_) recent_.pop_front();
}

double HangTimeout::median_ms() const {
  if (recent_.empty()) return 0;
  std::vector<double> v(recent_.begin(), recent_.end());
  const size_t n = v.size();
  std::nth_element(v.begin(), v.begin() + long(n / 2), v.end());
  double hi = v[n / 2];
  if (n % 2) return hi;
  double lo = *std::max_element(v.begin(), v.begin() + long(n / 2));
  return (lo + hi) / 2;
}

double HangTimeout::seconds() const { return std::max(min_s_, factor_ * median_ms() / 1000.0); }

}  // namespace pw::wall
